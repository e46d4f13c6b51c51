//! The finite-element stress field of a spinning, self-gravitating body
//! (`talus::core::fem`, `ShapeField`) against the closed forms it must reproduce: the
//! Dobrovolskis field of the sphere, Holsapple's averaged stress of the ellipsoid, and the
//! symmetries and balance of the discrete solution.

use nalgebra::Vector3;
use talus::core::analytic::bounds::region_bounds;
use talus::core::analytic::elastic::ElasticField;
use talus::core::analytic::shape_bounds::shape_region_bounds;
use talus::core::analytic::shape_field::ShapeField;
use talus::core::layout::{Material, Region};
use talus::core::shape::ellipsoid_averaged_stress;
use talus::plugins::shapes::ellipsoid::Ellipsoid;
use talus::plugins::shapes::sphere::Sphere;
use talus::plugins::yield_criteria::MohrCoulomb;

const NU: f64 = 0.25;
const SPIN: f64 = 0.6;
const PHI: f64 = 35.0 * std::f64::consts::PI / 180.0;

fn region(name: &str, inner: f64, outer: f64) -> Region {
    Region {
        name: name.into(),
        inner_radius: inner,
        outer_radius: outer,
        material: Material { cohesion: 0.0 },
    }
}

fn core_shell(rb: f64) -> Vec<Region> {
    vec![region("core", 0.0, rb), region("shell", rb, 1.0)]
}

/// The largest nodal stress error of region `r` against the sphere's closed form at
/// `SPIN`, relative to the largest closed-form stress component there.
fn sphere_nodal_error(field: &ShapeField, r: usize) -> f64 {
    let exact = ElasticField::new(SPIN, NU);
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for (k, &node) in field.gravity[r].nodes.iter().enumerate() {
        let x = field.mesh.nodes[node as usize];
        let s = exact.stress(&Vector3::new(x[0], x[1], x[2]));
        let want = [
            s[(0, 0)],
            s[(1, 1)],
            s[(2, 2)],
            s[(1, 2)],
            s[(0, 2)],
            s[(0, 1)],
        ];
        let got = field.nodal_voigt(r, k, SPIN);
        for c in 0..6 {
            err = err.max((got[c] - want[c]).abs());
            scale = scale.max(want[c].abs());
        }
    }
    err / scale
}

/// Quadratic elements converge at second order in the stress: refining from 4 to 8 levels
/// cuts the worst nodal error (at the surface) by at least 3 (2² = 4 in the limit).
#[test]
fn sphere_field_converges_at_second_order() {
    let errors: Vec<f64> = [4usize, 8]
        .iter()
        .map(|&n| {
            sphere_nodal_error(
                &ShapeField::solve(&Sphere {}, None, &core_shell(0.5), NU, n).unwrap(),
                1,
            )
        })
        .collect();
    let rate = (errors[0] / errors[1]).log2();
    assert!(
        errors[1] < 0.01 && rate > 1.6,
        "errors {errors:?}, rate {rate:.2}"
    );
}

/// At 8 levels (about 10⁵ unknowns) the bounds of a core and a shell match the closed form
/// to 1e-3 (normalised by π ρ² G R²): the upper-bound (averaged) cohesion, the averaged
/// principal stresses and the global lower-bound cohesion (measured: 3e-4 for the core,
/// 3e-5 for the shell).
#[test]
fn sphere_bounds_match_the_closed_form() {
    let regions = core_shell(0.5);
    let field = ShapeField::solve(&Sphere {}, None, &regions, NU, 8).unwrap();
    let exact = ElasticField::new(SPIN, NU);
    let mc = MohrCoulomb::default();
    for (r, reg) in regions.iter().enumerate() {
        let want = region_bounds(&exact, reg, &mc, PHI);
        let got = shape_region_bounds(&field, r, SPIN, &mc, PHI);
        let (lo, hi) = (want.lowest_cohesion, want.highest_cohesion_global);
        assert!(
            (got.lowest_cohesion - lo).abs() < 1e-3,
            "{}: {got:?} {want:?}",
            reg.name
        );
        assert!(
            (got.highest_cohesion_global - hi).abs() < 1e-3,
            "{}: {got:?} {want:?}",
            reg.name
        );
        for c in 0..3 {
            let (a, b) = (
                got.average_principal_stress[c],
                want.average_principal_stress[c],
            );
            assert!(
                (a - b).abs() < 1e-3 * b.abs().max(0.1),
                "{}: {a} vs {b}",
                reg.name
            );
        }
    }
}

/// Holsapple's identity ∫σ dV = ∫x⊗f dV holds for the discrete solution of an ellipsoid:
/// its averaged stress is the closed form to 1e-3 at a coarse mesh, along x, y, z, and the
/// field keeps the ellipsoid's mirror symmetries.
#[test]
fn ellipsoid_average_matches_holsapple_and_is_symmetric() {
    let shape = Ellipsoid {
        axes: [1.0, 0.8, 0.6],
    };
    let field = ShapeField::solve(&shape, None, &[region("body", 0.0, 1.0)], NU, 6).unwrap();
    let axes = talus::core::shape::equal_volume_axes(shape.axes);
    let want = ellipsoid_averaged_stress(axes, SPIN);
    let got = field.average_voigt(0, SPIN);
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..3 {
        assert!(
            (got[c] - want[c]).abs() < 1e-3 * scale,
            "σ̄[{c}] = {} vs {}",
            got[c],
            want[c]
        );
    }
    for (c, shear) in got.iter().enumerate().skip(3) {
        assert!(shear.abs() < 1e-9 * scale, "shear average {c}: {shear}");
    }
    assert!(
        field.imbalance.iter().all(|i| *i < 1e-9),
        "{:?}",
        field.imbalance
    );
    mirror_symmetry(&field);
}

/// Under x → −x the field maps σ_xy, σ_xz to their negatives and keeps the rest (to 1e-6:
/// the solve's round-off; a mesh or load that broke the symmetry would show at 1e-3).
fn mirror_symmetry(field: &ShapeField) {
    let r = &field.gravity[0];
    let index: std::collections::HashMap<[i64; 3], usize> = r
        .nodes
        .iter()
        .enumerate()
        .map(|(k, &n)| (key(field.mesh.nodes[n as usize]), k))
        .collect();
    let mut checked = 0;
    for (k, &n) in r.nodes.iter().enumerate() {
        let x = field.mesh.nodes[n as usize];
        let Some(&m) = index.get(&key([-x[0], x[1], x[2]])) else {
            continue;
        };
        let (a, b) = (field.nodal_voigt(0, k, SPIN), field.nodal_voigt(0, m, SPIN));
        let sign = [1.0, 1.0, 1.0, 1.0, -1.0, -1.0];
        for c in 0..6 {
            assert!(
                (a[c] - sign[c] * b[c]).abs() < 1e-6,
                "node {x:?} component {c}: {} vs {}",
                a[c],
                b[c]
            );
        }
        checked += 1;
    }
    assert!(checked > r.nodes.len() / 2, "only {checked} mirrored pairs");
}

fn key(x: [f64; 3]) -> [i64; 3] {
    x.map(|c| (c * 1e9).round() as i64)
}

/// The whole-body average of `field` (region averages weighted by their volumes) against
/// Holsapple's closed form of `axes` at `SPIN`, relative to its largest component.
fn whole_body_average_error(field: &ShapeField, axes: [f64; 3]) -> f64 {
    let want = ellipsoid_averaged_stress(talus::core::shape::equal_volume_axes(axes), SPIN);
    let volume: f64 = field.gravity.iter().map(|r| r.volume).sum();
    let got: Vec<f64> = (0..3)
        .map(|c| {
            (0..field.regions.len())
                .map(|r| field.average_voigt(r, SPIN)[c] * field.gravity[r].volume)
                .sum::<f64>()
                / volume
        })
        .collect();
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (0..3)
        .map(|c| (got[c] - want[c]).abs() / scale)
        .fold(0.0, f64::max)
}

/// A prolate body of axis ratio 0.25 folded the mesh stretched along the ball's rays at any
/// resolution; warped by the body's axes (an affine map for an ellipsoid) it solves, and
/// its averaged stress is Holsapple's closed form to 1e-3.
#[test]
fn an_elongated_ellipsoid_solves_and_matches_holsapple() {
    let axes = [1.0, 0.25, 0.25];
    let field = ShapeField::solve(
        &Ellipsoid { axes },
        None,
        &[region("body", 0.0, 1.0)],
        NU,
        6,
    )
    .unwrap();
    let error = whole_body_average_error(&field, axes);
    assert!(error < 1e-3, "averaged stress off by {error:.2e}");
}

/// A spherical core of radius 0.5 in the ellipsoid 1 : 0.8 : 0.6: the core region is that
/// ball (volume 4π/3 · 0.5³ to 1e-3; a core shaped like the surface would have the same
/// volume, so the test also asks that its nodes lie on the sphere), and the two regions'
/// volume-weighted averages add up to Holsapple's whole-body average.
#[test]
fn a_spherical_core_in_an_ellipsoid_is_a_ball_and_the_regions_add_up() {
    let axes = [1.0, 0.8, 0.6];
    let field = ShapeField::solve(
        &Ellipsoid { axes },
        Some(&Sphere {}),
        &core_shell(0.5),
        NU,
        6,
    )
    .unwrap();
    let ball = 4.0 * std::f64::consts::PI / 3.0 * 0.125;
    let core_volume = field.gravity[0].volume;
    assert!(
        (core_volume / ball - 1.0).abs() < 1e-3,
        "core volume {core_volume} against {ball}"
    );
    let on_boundary = field.gravity[0]
        .nodes
        .iter()
        .map(|&n| n as usize)
        .filter(|&n| (field.mesh.node_fraction[n] - 0.5).abs() < 1e-12);
    for n in on_boundary {
        let x = field.mesh.nodes[n];
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        assert!((r - 0.5).abs() < 1e-12, "core boundary node at radius {r}");
    }
    let error = whole_body_average_error(&field, axes);
    assert!(error < 1e-3, "region averages add up to {error:.2e} off");
}

/// A spherical core that reaches outside the body is refused, naming the core shape.
#[test]
fn a_core_reaching_outside_the_body_is_refused() {
    let axes = [1.0, 0.8, 0.6];
    let err = ShapeField::solve(
        &Ellipsoid { axes },
        Some(&Sphere {}),
        &core_shell(0.9),
        NU,
        4,
    )
    .unwrap_err();
    assert!(err.contains("core shape") && err.contains("0.9"), "{err}");
}

/// The exact field of the triaxial ellipsoid (`analytic::ellipsoid_elastic`) is what the
/// finite elements converge to, at second order as on the sphere: the worst nodal stress
/// error (relative to the largest exact stress) falls from 4 to 8 levels by a rate above 1.6,
/// and at 8 levels the finite elements' lower-bound cohesion is the exact field's largest
/// demand over the same nodes to 1e-3.
#[test]
fn ellipsoid_field_converges_to_the_exact_triaxial_field() {
    use talus::core::analytic::ellipsoid_elastic::EllipsoidElasticField;
    use talus::core::stress::PrincipalStresses;
    use talus::core::yield_criterion::YieldCriterion;
    let shape = Ellipsoid {
        axes: [1.0, 0.8, 0.6],
    };
    let axes = talus::core::shape::equal_volume_axes(shape.axes);
    let exact = EllipsoidElasticField::new(axes, SPIN, NU).unwrap();
    let regions = [region("body", 0.0, 1.0)];
    let mc = MohrCoulomb::default();
    let mut errors = Vec::new();
    for n in [4usize, 8] {
        let field = ShapeField::solve(&shape, None, &regions, NU, n).unwrap();
        let (mut err, mut scale, mut exact_demand) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
        for (k, &node) in field.gravity[0].nodes.iter().enumerate() {
            let x = field.mesh.nodes[node as usize];
            let s = exact.stress(&Vector3::new(x[0], x[1], x[2]));
            let want = [
                s[(0, 0)],
                s[(1, 1)],
                s[(2, 2)],
                s[(1, 2)],
                s[(0, 2)],
                s[(0, 1)],
            ];
            let got = field.nodal_voigt(0, k, SPIN);
            for c in 0..6 {
                err = err.max((got[c] - want[c]).abs());
                scale = scale.max(want[c].abs());
            }
            let demand = mc.cohesion_at_yield(&PrincipalStresses::of(&s), PHI);
            exact_demand = exact_demand.max(demand);
        }
        errors.push(err / scale);
        if n == 8 {
            let got = shape_region_bounds(&field, 0, SPIN, &mc, PHI).highest_cohesion_global;
            assert!(
                (got - exact_demand).abs() < 1e-3,
                "lower bound {got} against the exact field's {exact_demand}"
            );
        }
    }
    let rate = (errors[0] / errors[1]).log2();
    assert!(
        errors[1] < 0.01 && rate > 1.6,
        "errors {errors:?}, rate {rate:.2}"
    );
}

/// The finite elements' averaged stresses of a core and a shell of the ellipsoid
/// 1 : 0.8 : 0.6 (scaled copies at 0.5) are the exact field's region averages to 1e-3 of the
/// largest, at 6 levels.
#[test]
fn ellipsoid_region_averages_match_the_exact_field() {
    use talus::core::analytic::ellipsoid_elastic::EllipsoidElasticField;
    let shape = Ellipsoid {
        axes: [1.0, 0.8, 0.6],
    };
    let axes = talus::core::shape::equal_volume_axes(shape.axes);
    let exact = EllipsoidElasticField::new(axes, SPIN, NU).unwrap();
    let field = ShapeField::solve(&shape, None, &core_shell(0.5), NU, 6).unwrap();
    for (r, (inner, outer)) in [(0.0, 0.5), (0.5, 1.0)].into_iter().enumerate() {
        let want = exact.region_average(inner, outer);
        let got = field.average_voigt(r, SPIN);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for c in 0..3 {
            assert!(
                (got[c] - want[c]).abs() < 1e-3 * scale,
                "region {r} σ̄[{c}]: {} vs {}",
                got[c],
                want[c]
            );
        }
    }
}

/// A core-shell body (core radius 0.5) that does not say it is concentric, so its regions go
/// through the point query, element by element.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct CoreShellByPoint;

#[typetag::serde(name = "test-core-shell-by-point")]
impl talus::core::layout::BodyLayout for CoreShellByPoint {
    fn regions(&self) -> Vec<Region> {
        core_shell(0.5)
    }
    fn concentric(&self) -> bool {
        false
    }
    fn region_at(&self, x: [f64; 3]) -> usize {
        usize::from(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > 0.25)
    }
}

/// Regions by element reproduce regions by level where they describe the same body: the
/// element centroids of a mesh with a level at r = 0.5 fall on the right side of it, so the
/// two fields are the same elements' and their region stresses agree to rounding.
#[test]
fn regions_by_element_equal_regions_by_level_for_a_concentric_body() {
    let by_level = ShapeField::solve(&Sphere {}, None, &core_shell(0.5), NU, 8).unwrap();
    let by_element =
        ShapeField::solve_by_element(&Sphere {}, &CoreShellByPoint, NU, 8, &|_, _| {}).unwrap();
    assert!(by_element.by_element && !by_level.by_element);
    assert_eq!(by_level.mesh.element_region, by_element.mesh.element_region);
    for r in 0..2 {
        let (a, b) = (
            by_level.average_voigt(r, SPIN),
            by_element.average_voigt(r, SPIN),
        );
        for k in 0..6 {
            assert!(
                (a[k] - b[k]).abs() < 1e-9 * (1.0 + a[k].abs()),
                "region {r}: {a:?} vs {b:?}"
            );
        }
        let mc = MohrCoulomb {};
        let (x, y) = (
            shape_region_bounds(&by_level, r, SPIN, &mc, PHI).highest_cohesion_global,
            shape_region_bounds(&by_element, r, SPIN, &mc, PHI).highest_cohesion_global,
        );
        assert!((x - y).abs() < 1e-9, "region {r}: {x} vs {y}");
    }
}
