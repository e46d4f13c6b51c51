//! The yield-criterion extension point.
//!
//! A criterion judges a stress state (tension positive) for a material with friction angle φ
//! (radians) and cohesion c (same stress unit as the stress). Implementations are registered
//! plugins (`talus-plugins` ships `mohr-coulomb` and `drucker-prager`); a user's crate can add
//! its own — see `examples/custom_yield.rs`.

use crate::stress::PrincipalStresses;
use std::fmt::Debug;

/// An isotropic, pressure-dependent yield criterion.
///
/// Config tables name the implementation with `model = "..."`; the remaining keys are the
/// plugin's own parameters (e.g. `fit` for Drucker-Prager). The friction angle and cohesion are
/// properties of the material, passed to every call.
#[typetag::serde(tag = "model")]
pub trait YieldCriterion: Send + Sync + Debug {
    /// A short human-readable label for plots and tables, e.g. `Drucker-Prager (compression)`.
    fn label(&self) -> String;

    /// The yield function f(σ; φ, c): negative inside the elastic domain, zero at yield,
    /// positive beyond. Must decrease strictly as the cohesion grows. Unit: stress.
    fn yield_function(&self, stress: &PrincipalStresses, friction_angle: f64, cohesion: f64)
    -> f64;

    /// The cohesion at which `stress` is exactly at yield (signed: a negative value means the
    /// state needs no cohesion at all). Unit: stress.
    ///
    /// The default finds the root of [`YieldCriterion::yield_function`] in c by bracketing and
    /// bisection, so that a plugin only has to provide the yield function; criteria linear in c
    /// should override it with the closed form.
    fn cohesion_at_yield(&self, stress: &PrincipalStresses, friction_angle: f64) -> f64 {
        cohesion_root(|c| self.yield_function(stress, friction_angle, c), stress)
    }

    /// Extra checks on the plugin's parameters beyond the registry's ranges.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Root in c of a yield function that decreases in c, by bracket expansion and bisection to
/// machine precision. Returns NaN if no sign change is found within 1e12 times the stress scale.
pub fn cohesion_root(f: impl Fn(f64) -> f64, stress: &PrincipalStresses) -> f64 {
    let scale = stress
        .0
        .iter()
        .fold(0.0f64, |m, s| m.max(s.abs()))
        .max(1e-300);
    let (mut lo, mut hi) = (-scale, scale);
    let mut tries = 0;
    while f(lo) < 0.0 {
        lo *= 2.0;
        tries += 1;
        if tries > 40 {
            return f64::NAN;
        }
    }
    tries = 0;
    while f(hi) > 0.0 {
        hi *= 2.0;
        tries += 1;
        if tries > 40 {
            return f64::NAN;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_recovers_a_linear_root() {
        let s = PrincipalStresses([0.2, -0.1, -0.7]);
        let root = cohesion_root(|c| 0.3 - 2.0 * c, &s);
        assert!((root - 0.15).abs() < 1e-14);
        let negative = cohesion_root(|c| -0.4 - c, &s);
        assert!((negative + 0.4).abs() < 1e-14);
    }
}
