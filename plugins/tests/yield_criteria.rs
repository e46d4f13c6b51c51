//! Yield criteria: agreement between Mohr-Coulomb and the Drucker-Prager fits where theory says
//! they coincide, ordering where it says one cone lies inside the other, and agreement between
//! the closed-form cohesion and the generic root finder.

use proptest::prelude::*;
use talus_core::stress::PrincipalStresses;
use talus_core::yield_criterion::{YieldCriterion, cohesion_root};
use talus_plugins::yield_criteria::{DruckerPrager, DruckerPragerFit, MohrCoulomb};

fn dp(fit: DruckerPragerFit) -> DruckerPrager {
    DruckerPrager { fit }
}

proptest! {
    /// σ1 = σ2 ≥ σ3 (tension positive) is MC's compression meridian.
    #[test]
    fn dp_compression_equals_mc_on_axisymmetric_states(s in -2.0f64..1.0, gap in 0.0f64..2.0, phi in 1.0f64..60.0) {
        let p = PrincipalStresses([s, s, s - gap]);
        let phi = phi.to_radians();
        let mc = MohrCoulomb::default().cohesion_at_yield(&p, phi);
        let d = dp(DruckerPragerFit::Compression).cohesion_at_yield(&p, phi);
        prop_assert!((mc - d).abs() < 1e-12 * (1.0 + mc.abs()), "mc {} dp {}", mc, d);
    }

    /// σ1 ≥ σ2 = σ3 is MC's extension meridian.
    #[test]
    fn dp_extension_equals_mc_on_extension_states(s in -2.0f64..1.0, gap in 0.0f64..2.0, phi in 1.0f64..60.0) {
        let p = PrincipalStresses([s + gap, s, s]);
        let phi = phi.to_radians();
        let mc = MohrCoulomb::default().cohesion_at_yield(&p, phi);
        let d = dp(DruckerPragerFit::Extension).cohesion_at_yield(&p, phi);
        prop_assert!((mc - d).abs() < 1e-12 * (1.0 + mc.abs()));
    }

    /// The compression cone circumscribes the MC pyramid (demands no more cohesion than MC);
    /// the inscribed cone lies inside it (demands at least as much).
    #[test]
    fn cone_ordering_around_the_pyramid(a in -2.0f64..1.0, b in -2.0f64..1.0, c in -2.0f64..1.0, phi in 1.0f64..60.0) {
        let p = PrincipalStresses::from_unsorted([a, b, c]);
        let phi = phi.to_radians();
        let mc = MohrCoulomb::default().cohesion_at_yield(&p, phi);
        let outer = dp(DruckerPragerFit::Compression).cohesion_at_yield(&p, phi);
        let inner = dp(DruckerPragerFit::Inscribed).cohesion_at_yield(&p, phi);
        prop_assert!(outer <= mc + 1e-12, "outer {} mc {}", outer, mc);
        prop_assert!(inner >= mc - 1e-12, "inner {} mc {}", inner, mc);
    }

    /// The closed forms are the roots of the yield functions.
    #[test]
    fn closed_form_cohesion_is_the_root(a in -2.0f64..1.0, b in -2.0f64..1.0, c in -2.0f64..1.0, phi in 1.0f64..60.0) {
        let p = PrincipalStresses::from_unsorted([a, b, c]);
        let phi = phi.to_radians();
        let crits: [Box<dyn YieldCriterion>; 4] = [
            Box::new(MohrCoulomb::default()),
            Box::new(dp(DruckerPragerFit::Compression)),
            Box::new(dp(DruckerPragerFit::Extension)),
            Box::new(dp(DruckerPragerFit::Inscribed)),
        ];
        for cr in &crits {
            let closed = cr.cohesion_at_yield(&p, phi);
            let root = cohesion_root(|y| cr.yield_function(&p, phi, y), &p);
            prop_assert!((closed - root).abs() < 1e-10 * (1.0 + closed.abs()));
            prop_assert!(cr.yield_function(&p, phi, closed).abs() < 1e-10);
        }
    }
}

#[test]
fn mohr_coulomb_known_values() {
    // Uniaxial compression q (σ3 = −q): c = q (1 − sin φ) / (2 cos φ).
    let phi = 35f64.to_radians();
    let q = 1.0;
    let c = MohrCoulomb::default().cohesion_at_yield(&PrincipalStresses([0.0, 0.0, -q]), phi);
    assert!((c - q * (1.0 - phi.sin()) / (2.0 * phi.cos())).abs() < 1e-14);
    // Uniaxial tension t: c = t (1 + sin φ) / (2 cos φ).
    let c = MohrCoulomb::default().cohesion_at_yield(&PrincipalStresses([q, 0.0, 0.0]), phi);
    assert!((c - q * (1.0 + phi.sin()) / (2.0 * phi.cos())).abs() < 1e-14);
    // Isotropic compression needs no cohesion.
    let c = MohrCoulomb::default().cohesion_at_yield(&PrincipalStresses([-1.0, -1.0, -1.0]), phi);
    assert!(c < 0.0);
}
