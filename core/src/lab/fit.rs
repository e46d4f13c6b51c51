//! The friction angle and cohesion of a criterion fitted to measured peak states.
//!
//! For any registered criterion, the fit is the (φ, c) that makes the peaks lie on the yield
//! surface in the least-squares sense of cohesion: each peak σ_i demands the cohesion
//! c_i(φ) = `cohesion_at_yield(σ_i, φ)`; for a given φ the best c is their mean, and φ minimises
//! Σ (c_i(φ) − c)² (golden-section search over 1°-70°, the sum being smooth in φ). The residual
//! rms is in stress units; the standard error of c is rms / sqrt(n − 1).

use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use serde::{Deserialize, Serialize};

/// A fitted criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Cohesion (stress).
    pub cohesion: f64,
    /// Its standard error (stress; NaN with fewer than three peaks).
    pub cohesion_error: f64,
    /// Friction angle, degrees.
    pub friction_angle_deg: f64,
    /// Root mean square of the peaks' cohesion demands about the fitted cohesion (stress).
    pub rms: f64,
}

/// The spread Σ (c_i − mean)² and the mean of the peaks' demands at friction angle φ.
fn spread(criterion: &dyn YieldCriterion, peaks: &[PrincipalStresses], phi: f64) -> (f64, f64) {
    let d: Vec<f64> = peaks
        .iter()
        .map(|s| criterion.cohesion_at_yield(s, phi))
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (d.iter().map(|x| (x - mean).powi(2)).sum(), mean)
}

/// Fit `criterion` to `peaks` (tension positive). Needs two peaks or more.
pub fn fit(criterion: &dyn YieldCriterion, peaks: &[PrincipalStresses]) -> Option<Fit> {
    if peaks.len() < 2 {
        return None;
    }
    let (mut a, mut b) = (1f64.to_radians(), 70f64.to_radians());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let f = |phi: f64| spread(criterion, peaks, phi).0;
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while b - a > 1e-9 {
        if f1 <= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
    }
    let phi = 0.5 * (a + b);
    let (ss, c) = spread(criterion, peaks, phi);
    let n = peaks.len() as f64;
    let rms = (ss / n).sqrt();
    Some(Fit {
        cohesion: c,
        // two parameters fitted: residual variance ss/(n − 2), standard error of the mean c
        cohesion_error: if peaks.len() >= 3 {
            (ss / (n - 2.0) / n).sqrt()
        } else {
            f64::NAN
        },
        friction_angle_deg: phi.to_degrees(),
        rms,
    })
}
