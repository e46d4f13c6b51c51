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
    /// Brent's method ([`cohesion_root`]), so that a plugin only has to provide the yield
    /// function; criteria linear in c may override it with the closed form.
    fn cohesion_at_yield(&self, stress: &PrincipalStresses, friction_angle: f64) -> f64 {
        cohesion_root_near(
            |c| self.yield_function(stress, friction_angle, c),
            stress,
            mohr_coulomb_demand(stress, friction_angle),
        )
    }

    /// Whether [`YieldCriterion::cohesion_at_yield`] is a closed form (cheaper than the yield
    /// function's root); searches then ask it directly.
    fn cohesion_is_closed_form(&self) -> bool {
        false
    }

    /// [`YieldCriterion::cohesion_at_yield`] if it is at least `floor`, else `None`. Without a
    /// closed form this asks the yield function once, f(σ; φ, floor) ≥ 0 (f decreases in c),
    /// and finds the root only then: that is how the search for a region's most demanding
    /// point skips the points that cannot beat the best so far. With one, it evaluates it
    /// once (both agree to the bit).
    fn cohesion_at_yield_if_at_least(
        &self,
        stress: &PrincipalStresses,
        friction_angle: f64,
        floor: f64,
    ) -> Option<f64> {
        if self.cohesion_is_closed_form() {
            let c = self.cohesion_at_yield(stress, friction_angle);
            return (c >= floor).then_some(c);
        }
        (self.yield_function(stress, friction_angle, floor) >= 0.0)
            .then(|| self.cohesion_at_yield(stress, friction_angle))
    }

    /// Extra checks on the plugin's parameters beyond the registry's ranges.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Root in c of a yield function that decreases in c: the bracket is expanded by doubling
/// from ± the stress scale, then closed by Brent's method (inverse quadratic interpolation and
/// secant steps, safeguarded by bisection; Brent 1973, ch. 4) to machine precision. A plugin
/// whose yield function is smooth in c gets its root in about ten evaluations instead of the
/// ~60 of bisection. Returns NaN if no sign change is found within 1e12 times the stress scale.
pub fn cohesion_root(f: impl Fn(f64) -> f64, stress: &PrincipalStresses) -> f64 {
    match bracket_decreasing(&f, stress) {
        Some((lo, f_lo, hi, f_hi)) => brent(&f, lo, f_lo, hi, f_hi),
        None => f64::NAN,
    }
}

/// The Mohr-Coulomb cohesion at yield, ½(σ1 − σ3) sec φ + ½(σ1 + σ3) tan φ (tension
/// positive): the starting guess of the default root finder, since the cohesion demanded by
/// any pressure-dependent criterion fitted to the same φ lies near it.
pub fn mohr_coulomb_demand(stress: &PrincipalStresses, friction_angle: f64) -> f64 {
    let (s1, s3) = (stress.max(), stress.min());
    0.5 * (s1 - s3) / friction_angle.cos() + 0.5 * (s1 + s3) * friction_angle.tan()
}

/// [`cohesion_root`] started from a guess: the bracket grows from `guess` in the direction of
/// the root (steps of a tenth of the guess, growing fourfold), so a good guess closes it in two
/// or three evaluations and Brent's method then starts with a secant step on a tight bracket.
/// Falls back to [`cohesion_root`] when the guess is not finite or no bracket appears.
pub fn cohesion_root_near(f: impl Fn(f64) -> f64, stress: &PrincipalStresses, guess: f64) -> f64 {
    let scale = stress
        .0
        .iter()
        .fold(0.0f64, |m, s| m.max(s.abs()))
        .max(1e-300);
    if !guess.is_finite() {
        return cohesion_root(f, stress);
    }
    let f_guess = f(guess);
    if f_guess == 0.0 {
        return guess;
    }
    // f decreases in c: the root lies above the guess where f(guess) > 0
    let direction = if f_guess > 0.0 { 1.0 } else { -1.0 };
    let mut step = 0.1 * guess.abs() + 1e-3 * scale;
    let (mut near, mut f_near) = (guess, f_guess);
    for _ in 0..40 {
        let far = near + direction * step;
        let f_far = f(far);
        if !f_far.is_finite() {
            break;
        }
        if f_far.signum() != f_guess.signum() {
            let (lo, f_lo, hi, f_hi) = if direction > 0.0 {
                (near, f_near, far, f_far)
            } else {
                (far, f_far, near, f_near)
            };
            return brent(&f, lo, f_lo, hi, f_hi);
        }
        (near, f_near) = (far, f_far);
        step *= 4.0;
    }
    cohesion_root(f, stress)
}

/// Same root as [`cohesion_root`] by plain bisection (the reference the tests hold Brent to).
pub fn cohesion_root_bisection(f: impl Fn(f64) -> f64, stress: &PrincipalStresses) -> f64 {
    let Some((mut lo, _, mut hi, _)) = bracket_decreasing(&f, stress) else {
        return f64::NAN;
    };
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

/// (lo, f(lo), hi, f(hi)) with f(lo) ≥ 0 ≥ f(hi), found by doubling from ± the stress scale.
fn bracket_decreasing(
    f: &impl Fn(f64) -> f64,
    stress: &PrincipalStresses,
) -> Option<(f64, f64, f64, f64)> {
    let scale = stress
        .0
        .iter()
        .fold(0.0f64, |m, s| m.max(s.abs()))
        .max(1e-300);
    let (mut lo, mut hi) = (-scale, scale);
    let (mut f_lo, mut f_hi) = (f(lo), f(hi));
    for _ in 0..=40 {
        if f_lo >= 0.0 {
            break;
        }
        lo *= 2.0;
        f_lo = f(lo);
    }
    for _ in 0..=40 {
        if f_hi <= 0.0 {
            break;
        }
        hi *= 2.0;
        f_hi = f(hi);
    }
    (f_lo >= 0.0 && f_hi <= 0.0 && f_lo.is_finite() && f_hi.is_finite())
        .then_some((lo, f_lo, hi, f_hi))
}

/// Brent's root finder on a bracket [a, b] with f(a), f(b) of opposite signs (or zero), to
/// the last representable bit of the root.
fn brent(f: &impl Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> f64 {
    let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..200 {
        if fb.signum() == fc.signum() {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + f64::MIN_POSITIVE;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // interpolation: secant if a == c, else inverse quadratic
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let (q0, r) = (fa / fc, fb / fc);
                (
                    s * (2.0 * m * q0 * (q0 - r) - (b - a) * (r - 1.0)),
                    (q0 - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
                // an interpolation step this small means the iterate is converged (the
                // error of a superlinear method is far below its last correction)
                if d.abs() <= 1e-14 * b.abs().max(c.abs()) {
                    return b + d;
                }
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_matches_bisection_to_1e_12_on_nonlinear_yield_functions() {
        let states = [
            PrincipalStresses([0.2, -0.1, -0.7]),
            PrincipalStresses([-0.05, -0.3, -0.9]),
            PrincipalStresses([1e-4, -2e-4, -3e-3]),
            PrincipalStresses([5.0, 1.0, -40.0]),
        ];
        // a Matsuoka-Nakai-like cone: strongly nonlinear in c through the apex shift
        let cone = |s: &PrincipalStresses, c: f64| {
            let p = s.0.map(|x| c / 0.7f64.tan() - x);
            if p.iter().any(|&x| x <= 0.0) {
                return 1.0 + p.iter().map(|x| (-x).max(0.0)).sum::<f64>();
            }
            let (i1, i2, i3) = (
                p[0] + p[1] + p[2],
                p[0] * p[1] + p[1] * p[2] + p[2] * p[0],
                p[0] * p[1] * p[2],
            );
            i1 * i2 / i3 / 10.0 - 1.0
        };
        for s in &states {
            let scale = s.0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for f in [
                &(|c: f64| cone(s, c)) as &dyn Fn(f64) -> f64,
                &|c: f64| (0.3 * scale - c).powi(3) - 0.01 * c,
                &|c: f64| (scale - c).tanh(),
            ] {
                let (b, r) = (cohesion_root(f, s), cohesion_root_bisection(f, s));
                let near = cohesion_root_near(f, s, mohr_coulomb_demand(s, 0.7));
                assert!(b.is_finite() && r.is_finite(), "{b} {r}");
                assert!((b - r).abs() <= 1e-12 * scale.max(b.abs()), "{b} vs {r}");
                assert!(
                    (near - r).abs() <= 1e-12 * scale.max(r.abs()),
                    "{near} vs {r}"
                );
            }
        }
    }

    #[test]
    fn a_guessed_start_finds_the_same_root() {
        let s = PrincipalStresses([0.2, -0.1, -0.7]);
        for guess in [0.4, 0.35, 0.9, -3.0, 1e6, f64::NAN] {
            let calls = std::cell::Cell::new(0);
            let f = |c: f64| {
                calls.set(calls.get() + 1);
                (0.4 - c) * (1.0 + c * c)
            };
            let root = cohesion_root_near(f, &s, guess);
            assert!((root - 0.4).abs() < 1e-15, "{guess}: {root}");
            if guess == 0.35 {
                assert!(calls.get() <= 10, "{} evaluations", calls.get());
            }
        }
    }

    #[test]
    fn brent_needs_few_evaluations() {
        let s = PrincipalStresses([0.2, -0.1, -0.7]);
        let calls = std::cell::Cell::new(0);
        let root = cohesion_root(
            |c| {
                calls.set(calls.get() + 1);
                (0.4 - c) * (1.0 + c * c)
            },
            &s,
        );
        assert!((root - 0.4).abs() < 1e-15, "{root}");
        assert!(calls.get() <= 20, "{} evaluations", calls.get());
    }

    #[test]
    fn no_root_is_nan() {
        let s = PrincipalStresses([0.2, -0.1, -0.7]);
        assert!(cohesion_root(|_| 1.0, &s).is_nan());
    }

    #[test]
    fn bisection_recovers_a_linear_root() {
        let s = PrincipalStresses([0.2, -0.1, -0.7]);
        let root = cohesion_root(|c| 0.3 - 2.0 * c, &s);
        assert!((root - 0.15).abs() < 1e-14);
        let negative = cohesion_root(|c| -0.4 - c, &s);
        assert!((negative + 0.4).abs() < 1e-14);
    }
}

/// Mohr-Coulomb by its yield function, for the tests of this crate (the plugin lives in
/// talus-plugins).
#[cfg(test)]
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct MohrCoulombForTests;

#[cfg(test)]
#[typetag::serde(name = "mohr-coulomb-for-tests")]
impl YieldCriterion for MohrCoulombForTests {
    fn label(&self) -> String {
        "Mohr-Coulomb".into()
    }
    fn yield_function(&self, s: &PrincipalStresses, phi: f64, c: f64) -> f64 {
        mohr_coulomb_demand(s, phi) - c
    }
}

impl crate::registry::PluginChecks for dyn YieldCriterion {
    fn plugin_checks(&self) -> Result<(), String> {
        self.validate()
    }
}
