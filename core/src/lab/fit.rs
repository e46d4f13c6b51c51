//! The friction angle and cohesion of a criterion fitted to measured peak states.
//!
//! For any registered criterion, the fit is the (φ, c) that makes the peaks lie on the yield
//! surface in the least-squares sense of cohesion: each peak σ_i demands the cohesion
//! c_i(φ) = `cohesion_at_yield(σ_i, φ)`; for a given φ the best c is their mean, and φ minimises
//! Σ (c_i(φ) − c)² (golden-section search over 1°-70°, the sum being smooth in φ; a best φ at either bound
//! is an error, as are peaks that span no range of mean stress). The residual
//! rms is in stress units; the standard error of c is rms / sqrt(n − 1).

use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use serde::{Deserialize, Serialize};

/// A fitted criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// Cohesion (stress).
    pub cohesion: f64,
    /// Its standard error (stress; `None`, null in JSON, with fewer than three peaks).
    pub cohesion_error: Option<f64>,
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

/// Bounds of the friction-angle search, degrees.
const SEARCH_DEG: (f64, f64) = (1.0, 70.0);

/// Fit `criterion` to `peaks` (tension positive). The error says why the peaks do not
/// determine both φ and c: fewer than two peaks, peaks that span no range of mean stress
/// (duplicate confining pressures on one stress path), or a best φ at the search bound.
pub fn fit(criterion: &dyn YieldCriterion, peaks: &[PrincipalStresses]) -> Result<Fit, String> {
    if peaks.len() < 2 {
        return Err(format!(
            "{} peak(s): a fit of phi and c needs two or more",
            peaks.len()
        ));
    }
    check_pressure_span(peaks)?;
    let phi = best_friction_angle(criterion, peaks);
    let at_bound = [SEARCH_DEG.0, SEARCH_DEG.1]
        .iter()
        .any(|b| (phi.to_degrees() - b).abs() < 1e-4);
    if at_bound {
        return Err(format!(
            "the best friction angle is the search bound {:.1} deg (searched {}-{} deg): the \
             peaks are not on one {} surface of positive cohesion",
            phi.to_degrees(),
            SEARCH_DEG.0,
            SEARCH_DEG.1,
            criterion.label()
        ));
    }
    let (ss, c) = spread(criterion, peaks, phi);
    let n = peaks.len() as f64;
    Ok(Fit {
        cohesion: c,
        // two parameters fitted: residual variance ss/(n − 2), standard error of the mean c
        cohesion_error: (peaks.len() >= 3).then(|| (ss / (n - 2.0) / n).sqrt()),
        friction_angle_deg: phi.to_degrees(),
        rms: (ss / n).sqrt(),
    })
}

/// Refuse peaks whose mean stresses are all equal (to 1e-9 of their stress scale): a
/// pressure-dependent criterion's φ is then undetermined.
fn check_pressure_span(peaks: &[PrincipalStresses]) -> Result<(), String> {
    let mean = |s: &PrincipalStresses| s.0.iter().sum::<f64>() / 3.0;
    let scale = peaks
        .iter()
        .flat_map(|s| s.0.iter())
        .fold(0f64, |m, x| m.max(x.abs()));
    let (lo, hi) = peaks
        .iter()
        .map(mean)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p), h.max(p))
        });
    let span = hi - lo;
    if span.is_nan() || span <= 1e-9 * scale {
        return Err(format!(
            "the {} peaks all have mean stress {lo:.6e}: phi and c are not both determined; \
             test at two or more different confining pressures",
            peaks.len()
        ));
    }
    Ok(())
}

/// The φ (radians) minimising the spread of the peaks' cohesion demands: golden-section
/// search over [`SEARCH_DEG`].
fn best_friction_angle(criterion: &dyn YieldCriterion, peaks: &[PrincipalStresses]) -> f64 {
    let (mut a, mut b) = (SEARCH_DEG.0.to_radians(), SEARCH_DEG.1.to_radians());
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
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::yield_criterion::MohrCoulombForTests as MohrCoulomb;

    /// Compression peaks of Mohr-Coulomb (φ, c) at confining pressures `ps` (tension
    /// positive): σ1 = −(p (1 + sin φ) + 2 c cos φ) / (1 − sin φ), σ2 = σ3 = −p.
    fn mc_peaks(phi_deg: f64, c: f64, ps: &[f64]) -> Vec<PrincipalStresses> {
        let (s, co) = phi_deg.to_radians().sin_cos();
        ps.iter()
            .map(|&p| {
                let major = (p * (1.0 + s) + 2.0 * c * co) / (1.0 - s);
                PrincipalStresses([-p, -p, -major])
            })
            .collect()
    }

    #[test]
    fn exact_mohr_coulomb_peaks_give_back_their_phi_and_c() {
        let peaks = mc_peaks(35.0, 0.1, &[0.05, 0.2, 0.6]);
        let f = fit(&MohrCoulomb, &peaks).expect("a determined fit");
        assert!((f.friction_angle_deg - 35.0).abs() < 1e-4, "{f:?}");
        assert!((f.cohesion - 0.1).abs() < 1e-6, "{f:?}");
        assert!(f.cohesion_error.expect("three peaks") < 1e-6);
    }

    #[test]
    fn duplicate_confining_pressures_are_refused_not_fitted_at_the_bound() {
        let peaks = mc_peaks(35.0, 0.1, &[0.2, 0.2]);
        let e = fit(&MohrCoulomb, &peaks).expect_err("undetermined");
        assert!(e.contains("different confining pressures"), "{e}");
    }

    #[test]
    fn a_friction_angle_beyond_the_search_range_is_an_error() {
        let peaks = mc_peaks(80.0, 0.1, &[0.05, 0.2, 0.6]);
        let e = fit(&MohrCoulomb, &peaks).expect_err("phi above 70 deg");
        assert!(e.contains("search bound 70.0"), "{e}");
    }

    #[test]
    fn two_peaks_have_no_cohesion_error() {
        let f = fit(&MohrCoulomb, &mc_peaks(30.0, 0.0, &[0.1, 0.4])).unwrap();
        assert_eq!(f.cohesion_error, None);
    }
}
