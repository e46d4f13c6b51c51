//! Limit-analysis bounds and critical spins against HSS15's published numbers and against
//! internal consistency (lower ≤ upper, DP = MC on averaged stress, roots are roots).

use talus::core::analytic::SEED_SSDEM_PEAKS;
use talus::core::analytic::bounds::{averaged_demand, point_demand, seed_point};
use talus::core::analytic::critical_spin::region_critical_spins;
use talus::core::analytic::elastic::ElasticField;
use talus::core::analytic::study::LimitStudy;
use talus::core::layout::{BodyLayout, Material, Region};
use talus::core::yield_criterion::YieldCriterion;
use talus::plugins::layouts::{CoreShell, Homogeneous};
use talus::plugins::yield_criteria::{DruckerPrager, MohrCoulomb};

const PHI: f64 = 35.0 * std::f64::consts::PI / 180.0;
const NU: f64 = 0.25;

fn study(layout: Box<dyn BodyLayout>, criterion: Box<dyn YieldCriterion>) -> LimitStudy {
    LimitStudy {
        friction_angle: PHI,
        poisson_ratio: NU,
        criterion,
        layout,
    }
}

fn shell(rb: f64) -> Region {
    Region {
        name: "shell".into(),
        inner_radius: rb,
        outer_radius: 1.0,
        material: Material { cohesion: 0.1 },
    }
}

/// Seed §4.1 worked example at spin 1.3: "the range of cohesion of the surface shell as
/// 0.04 - 0.3" (minimum of the lowest cohesion, reached as R_b → 1; maximum of the highest,
/// at R_b = 0) and "that of the internal core as > 0.14". Values read off HSS15's figure,
/// so the tolerance is that of reading a plot.
#[test]
fn seed_worked_example_at_spin_1_3() {
    let f = ElasticField::new(1.3, NU);
    let mc = MohrCoulomb::default();
    let radii: Vec<f64> = (0..=99).map(|i| i as f64 / 100.0).collect();
    let shell_lowest = radii
        .iter()
        .map(|&r| averaged_demand(&f, &shell(r), &mc, PHI))
        .fold(f64::INFINITY, f64::min);
    let shell_highest = radii
        .iter()
        .map(|&r| point_demand(&f, seed_point(&shell(r)), &mc, PHI))
        .fold(0.0, f64::max);
    let core = |r: f64| Region {
        name: "core".into(),
        inner_radius: 0.0,
        outer_radius: r,
        material: Material { cohesion: 0.5 },
    };
    let core_lowest = radii[1..]
        .iter()
        .map(|&r| averaged_demand(&f, &core(r), &mc, PHI))
        .fold(f64::INFINITY, f64::min);
    assert!(
        (0.025..0.05).contains(&shell_lowest),
        "shell lowest {shell_lowest}"
    );
    assert!(
        (0.28..0.32).contains(&shell_highest),
        "shell highest {shell_highest}"
    );
    assert!(
        (0.135..0.15).contains(&core_lowest),
        "core lowest {core_lowest}"
    );
}

/// Seed §4.2 / Fig. 4: "The SSDEM result is perfectly enclosed by the upper and lower bound
/// conditions" (shell cohesion 0.1): every published peak lies between the two spins.
#[test]
fn seed_ssdem_peaks_lie_inside_the_shell_bounds() {
    for (rb, peak) in SEED_SSDEM_PEAKS {
        let s = region_critical_spins(&shell(rb), 0.1, &MohrCoulomb::default(), PHI, NU);
        let (lo, up) = (s.lower_bound_spin.unwrap(), s.upper_bound_spin.unwrap());
        assert!(lo < peak && peak < up, "R_b={rb}: {lo} < {peak} < {up}?");
        // the whole-shell lower bound can only be lower
        assert!(s.lower_bound_spin_global.unwrap() <= lo + 1e-9);
    }
}

/// Holsapple's averaged-stress theory for a cohesionless homogeneous sphere, φ = 35°:
/// σ̄ = ((Ω²−4/3)/5, same, −4/15) at yield with MC: (σ1−σ3) sec φ + (σ1+σ3) tan φ = 0 gives
/// Ω² = 4/3 − (4/3)(sec φ − tan φ)/(sec φ + tan φ) in closed form.
#[test]
fn cohesionless_homogeneous_upper_bound_has_closed_form() {
    let (sec, tan) = (1.0 / PHI.cos(), PHI.tan());
    let expect = (4.0 / 3.0 - 4.0 / 3.0 * (sec - tan) / (sec + tan)).sqrt();
    let st = study(
        Box::new(Homogeneous {
            body: Material { cohesion: 0.0 },
        }),
        Box::new(MohrCoulomb::default()),
    );
    let c = st.critical_spins(|g| g.material.cohesion);
    assert!(
        (c[0].upper_bound_spin.unwrap() - expect).abs() < 1e-9,
        "{:?} vs {expect}",
        c[0]
    );
    assert!((expect - 0.986).abs() < 1e-3); // evaluated independently of talus
}

#[test]
fn drucker_prager_compression_equals_mohr_coulomb_on_averaged_stress() {
    for rb in [0.0, 0.3, 0.5, 0.8, 0.95] {
        for w in [0.5, 1.0, 1.2, 1.5] {
            let f = ElasticField::new(w, NU);
            let a = averaged_demand(&f, &shell(rb), &MohrCoulomb::default(), PHI);
            let b = averaged_demand(&f, &shell(rb), &DruckerPrager::default(), PHI);
            assert!((a - b).abs() < 1e-12, "R_b={rb} Ω={w}: {a} vs {b}");
        }
        let a = region_critical_spins(&shell(rb), 0.1, &MohrCoulomb::default(), PHI, NU);
        let b = region_critical_spins(&shell(rb), 0.1, &DruckerPrager::default(), PHI, NU);
        assert!((a.upper_bound_spin.unwrap() - b.upper_bound_spin.unwrap()).abs() < 1e-9);
    }
}

/// Critical spins are roots: the demand there equals the cohesion, and is below it just before.
#[test]
fn critical_spins_are_first_crossings() {
    let mc = MohrCoulomb::default();
    for rb in [0.0, 0.5, 0.9] {
        for y in [0.05, 0.1, 0.3] {
            let s = region_critical_spins(&shell(rb), y, &mc, PHI, NU);
            let w = s.upper_bound_spin.unwrap();
            assert!(
                (averaged_demand(&ElasticField::new(w, NU), &shell(rb), &mc, PHI) - y).abs() < 1e-9
            );
            assert!(averaged_demand(&ElasticField::new(w - 1e-3, NU), &shell(rb), &mc, PHI) < y);
            let w = s.lower_bound_spin.unwrap();
            let d = point_demand(&ElasticField::new(w, NU), seed_point(&shell(rb)), &mc, PHI);
            assert!((d - y).abs() < 1e-9);
            assert!(s.lower_bound_spin.unwrap() < s.upper_bound_spin.unwrap());
        }
    }
}

/// Seed §2.2: the core's lower-bound condition is at the centre, where σ = (k1, k1, k9).
#[test]
fn core_seed_point_is_the_centre_stress() {
    let st = study(
        Box::new(CoreShell::new(0.5)),
        Box::new(MohrCoulomb::default()),
    );
    let b = st.bounds(1.2);
    let f = ElasticField::new(1.2, NU);
    let (s1, s3) = (f.k1.max(f.k9), f.k1.min(f.k9));
    let expect = 0.5 * (s1 - s3) / PHI.cos() + 0.5 * (s1 + s3) * PHI.tan();
    assert_eq!(b[0].region, "core");
    assert!((b[0].highest_cohesion - expect).abs() < 1e-12);
    // the interface governs the shell near failure spins (HSS15 §2.2)
    assert!((b[1].highest_cohesion_global - b[1].highest_cohesion).abs() < 1e-9);
}

/// At rest the field is spherically symmetric and the free surface governs the shell: there
/// σ_rr = 0 and both tangential stresses equal −k13 (= −k14 at Ω = 0), a state that needs
/// cohesion under MC although the interface does not.
#[test]
fn free_surface_governs_at_rest() {
    let st = study(
        Box::new(CoreShell::new(0.3)),
        Box::new(MohrCoulomb::default()),
    );
    let b = st.bounds(0.0);
    let f = ElasticField::new(0.0, NU);
    assert!((f.k13 - f.k14).abs() < 1e-15);
    let expect = 0.5 * f.k13 / PHI.cos() - 0.5 * f.k13 * PHI.tan();
    let shell = &b[1];
    assert!(
        (shell.highest_cohesion_global - expect).abs() < 1e-9,
        "{shell:?} vs {expect}"
    );
    assert!((shell.highest_cohesion_global_location.radius - 1.0).abs() < 1e-9);
    assert!(shell.highest_cohesion < 0.0 && shell.highest_cohesion_global > 0.04);
}

#[test]
fn poisson_ratio_changes_the_bounds_little() {
    // Seed §4.1 footnote (after Holsapple 2008 and Hirabayashi 2014): ν = 0.2 vs 0.33 changes
    // the critical spin by under 2 %. That holds for the averaged-stress (upper) bound. The
    // elastic point (lower) bound is more sensitive: measured here 2.2 % at R_b = 0 and 2.5 % at
    // R_b = 0.9, so it is held to 3 % (a regression bound, not a published number).
    for rb in [0.0, 0.5, 0.9] {
        let a = region_critical_spins(&shell(rb), 0.1, &MohrCoulomb::default(), PHI, 0.2);
        let b = region_critical_spins(&shell(rb), 0.1, &MohrCoulomb::default(), PHI, 0.33);
        let rel = |x: Option<f64>, y: Option<f64>| ((x.unwrap() - y.unwrap()) / x.unwrap()).abs();
        assert!(
            rel(a.upper_bound_spin, b.upper_bound_spin) < 0.02,
            "R_b={rb}"
        );
        assert!(
            rel(a.lower_bound_spin, b.lower_bound_spin) < 0.03,
            "R_b={rb}"
        );
    }
    // With no core the averaged stress does not depend on ν at all (Holsapple 2007).
    let a = region_critical_spins(&shell(0.0), 0.1, &MohrCoulomb::default(), PHI, 0.2);
    let b = region_critical_spins(&shell(0.0), 0.1, &MohrCoulomb::default(), PHI, 0.33);
    assert!((a.upper_bound_spin.unwrap() - b.upper_bound_spin.unwrap()).abs() < 1e-9);
}

/// Mohr-Coulomb given by a yield function alone, nonlinear in c (the same zero set), so that
/// the bounds take the root-finding path and its skip test.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct RootOnlyMohrCoulomb;

#[typetag::serde(name = "test-root-only-mohr-coulomb")]
impl YieldCriterion for RootOnlyMohrCoulomb {
    fn label(&self) -> String {
        "root-only MC".into()
    }
    fn yield_function(
        &self,
        stress: &talus::core::stress::PrincipalStresses,
        friction_angle: f64,
        cohesion: f64,
    ) -> f64 {
        let d = MohrCoulomb {}.cohesion_at_yield(stress, friction_angle) - cohesion;
        d * (1.0 + d * d)
    }
}

#[test]
fn the_most_demanding_point_is_found_alike_by_roots_and_closed_forms() {
    use talus::core::analytic::bounds::global_point_demand;
    for (spin, rb) in [(1.3, 0.0), (1.1, 0.5), (1.5, 0.8)] {
        let field = ElasticField::new(spin, NU);
        let region = shell(rb);
        let (closed, at) = global_point_demand(&field, &region, &MohrCoulomb {}, PHI);
        let (rooted, at_r) = global_point_demand(&field, &region, &RootOnlyMohrCoulomb, PHI);
        assert!(
            (closed - rooted).abs() < 1e-12 * closed.abs().max(1e-3),
            "spin {spin}, core {rb}: {closed} vs {rooted}"
        );
        assert!(
            (at.radius - at_r.radius).abs() < 1e-6
                && (at.latitude_deg - at_r.latitude_deg).abs() < 1e-4
        );
        // no point of a finer scan demands more than the search found
        for i in 0..=60 {
            for j in 0..=45 {
                let r = rb + (1.0 - rb) * i as f64 / 60.0;
                let lat = std::f64::consts::FRAC_PI_2 * j as f64 / 45.0;
                let p = field.principal_on_meridian(r, lat);
                assert!(MohrCoulomb {}.cohesion_at_yield(&p, PHI) <= closed + 1e-12);
            }
        }
    }
}
