//! The elastic stress field of a uniformly rotating, self-gravitating, homogeneous triaxial
//! ellipsoid, exact (the triaxial case of Dobrovolskis 1982, Icarus 52:136, derived here
//! afresh as a polynomial solution).
//!
//! Normalised as everywhere: lengths by the equal-volume radius R (semi-axes a b c = 1),
//! stresses by π ρ² G R², spin by sqrt(π G ρ), tension positive, spin about +z.
//!
//! **Derivation.** The body force is linear, fᵢ = kᵢ xᵢ with k = (Ω² − 2A_x, Ω² − 2A_y,
//! −2A_z) (Chandrasekhar's coefficients, [`crate::shape::gravity_coefficients`]), and the body
//! is symmetric under each reflection xᵢ → −xᵢ, so the displacement can be sought as the
//! cubic uᵢ = xᵢ (pᵢ₀ + Σₖ pᵢₖ xₖ²), odd in xᵢ and even in the others (which also excludes
//! every rigid motion). Its strain and stress (Lamé λ, μ = 1) are
//! σᵢᵢ = Sᵢ₀ + Σₖ Sᵢₖ xₖ² and σᵢⱼ = Tᵢⱼ xᵢ xⱼ (i ≠ j), with Eᵢ₀ = pᵢ₀,
//! Eᵢₖ = pᵢₖ + 2 δᵢₖ pᵢᵢ, Sᵢ₀ = λ Σₘ Eₘ₀ + 2 Eᵢ₀, Sᵢₖ = λ Σₘ Eₘₖ + 2 Eᵢₖ,
//! Tᵢⱼ = 2 (pᵢⱼ + pⱼᵢ). Then
//! - equilibrium ∂ⱼσᵢⱼ + fᵢ = 0 is, for each i, 2 Sᵢᵢ + Σ_{j≠i} Tᵢⱼ + kᵢ = 0;
//! - the traction σ n on the surface Σ xₖ²/aₖ² = 1 (n ∝ xₖ/aₖ²) is xᵢ Qᵢ(x) with the even
//!   quadratic Qᵢ = Sᵢ₀/aᵢ² + Σₖ (Sᵢₖ/aᵢ² + [k ≠ i] Tᵢₖ/aₖ²) xₖ², which vanishes on the
//!   surface if and only if it is a multiple of 1 − Σ xₖ²/aₖ²: for each i and k,
//!   Sᵢₖ/aᵢ² + [k ≠ i] Tᵢₖ/aₖ² + Sᵢ₀/(aᵢ² aₖ²) = 0.
//!
//! That is 3 + 9 linear equations for the 12 coefficients p; the elastic solution is unique,
//! so their solution is *the* field. For the sphere it is the field of
//! [`crate::analytic::elastic`] (tested to 1e-12), and its volume average is Holsapple's
//! closed form ([`crate::shape::ellipsoid_averaged_stress`], tested).

use crate::shape::gravity_coefficients;
use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Points of one octant of the body between the scaled copies at radius fractions `inner`
/// and `outer`, at which the lower bound looks for the most demanding element, each with its
/// radius fraction t (the point lies on the surface scaled by t):
/// x = t (a u_x, b u_y, c u_z) for 21 values of t spread evenly over [`inner`, `outer`]
/// (both boundaries included) and unit u every 90°/24 in latitude and 90°/12 in longitude,
/// the axes included. The field is even under each reflection xᵢ → −xᵢ up to the signs of
/// the shears, which do not change the principal stresses, so one octant is the whole body.
pub fn octant_points(axes: [f64; 3], inner: f64, outer: f64) -> Vec<(Vector3<f64>, f64)> {
    let (radii, lats, lons) = (20, 24, 12);
    let mut points = Vec::new();
    for i in 0..=radii {
        let r = inner + (outer - inner) * i as f64 / radii as f64;
        if r == 0.0 {
            points.push((Vector3::zeros(), 0.0));
            continue;
        }
        for j in 0..=lats {
            let lat = std::f64::consts::FRAC_PI_2 * j as f64 / lats as f64;
            let lon_count = if j == lats { 0 } else { lons };
            for k in 0..=lon_count {
                let lon = std::f64::consts::FRAC_PI_2 * k as f64 / lons as f64;
                let u = [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()];
                points.push((Vector3::from([0, 1, 2].map(|m| r * axes[m] * u[m])), r));
            }
        }
    }
    points
}

/// The largest cohesion `criterion` demands (friction angle `friction_angle`, radians) over
/// the region's [`octant_points`] between the radius fractions `inner` and `outer`, and
/// where.
pub fn highest_demand(
    field: &EllipsoidElasticField,
    inner: f64,
    outer: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> Option<(f64, Vector3<f64>)> {
    octant_points(field.axes, inner, outer)
        .into_iter()
        .map(|(x, _)| {
            let p = PrincipalStresses::of(&field.stress(&x));
            (criterion.cohesion_at_yield(&p, friction_angle), x)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// The elastic lower-bound spin of the homogeneous ellipsoid with semi-axes `axes`
/// (normalised) and cohesion `cohesion`: the first spin at which some point of
/// [`octant_points`] yields by `criterion` at friction angle `friction_angle` (radians),
/// Poisson's ratio `poisson_ratio`. `Some(0.0)` if a point yields at rest; `None` if none
/// yields up to [`crate::analytic::critical_spin::MAX_SPIN`].
pub fn lower_bound_spin(
    axes: [f64; 3],
    cohesion: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
    poisson_ratio: f64,
) -> Option<f64> {
    let rest = EllipsoidElasticField::new(axes, 0.0, poisson_ratio)?;
    let one = EllipsoidElasticField::new(axes, 1.0, poisson_ratio)?;
    let points: Vec<Vector3<f64>> = octant_points(axes, 0.0, 1.0)
        .into_iter()
        .map(|(x, _)| x)
        .collect();
    first_yield_spin(&rest, &one, &points, cohesion, criterion, friction_angle)
}

/// The first spin at which some point of `points` yields at cohesion `cohesion`, the field
/// at spin Ω being σ(Ω) = σ(0) + Ω² (σ(1) − σ(0)) from `rest` and `one` (the loads are
/// linear in Ω²).
fn first_yield_spin(
    rest: &EllipsoidElasticField,
    one: &EllipsoidElasticField,
    points: &[Vector3<f64>],
    cohesion: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> Option<f64> {
    use rayon::prelude::*;
    let pairs: Vec<(Matrix3<f64>, Matrix3<f64>)> = points
        .iter()
        .map(|x| {
            let s0 = rest.stress(x);
            (s0, one.stress(x) - s0)
        })
        .collect();
    crate::analytic::critical_spin::first_spin_where(|w| {
        pairs.par_iter().any(|(s0, ds)| {
            let p = PrincipalStresses::of(&(s0 + ds * (w * w)));
            criterion.yield_function(&p, friction_angle, cohesion) >= 0.0
        })
    })
}

/// The critical spins of the region of the ellipsoid `axes` between the scaled copies at
/// `region`'s radius fractions, with cohesion `cohesion`, as the sphere's
/// ([`crate::analytic::critical_spin::region_critical_spins`]): the lower bound at HSS15's
/// point (the region's inner equatorial point on +x, or the centre of a solid region), over
/// the region's points of [`octant_points`], and the upper bound from the exact region
/// average. `None` if the field cannot be solved.
pub fn region_critical_spins(
    axes: [f64; 3],
    region: &crate::layout::Region,
    cohesion: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
    poisson_ratio: f64,
) -> Option<crate::analytic::critical_spin::RegionCriticalSpins> {
    use crate::analytic::critical_spin::{RegionCriticalSpins, first_crossing};
    let rest = EllipsoidElasticField::new(axes, 0.0, poisson_ratio)?;
    let one = EllipsoidElasticField::new(axes, 1.0, poisson_ratio)?;
    let at = |w: f64, x: &Vector3<f64>| {
        let (s0, s1) = (rest.stress(x), one.stress(x));
        PrincipalStresses::of(&(s0 + (s1 - s0) * (w * w)))
    };
    let seed = Vector3::new(region.inner_radius * axes[0], 0.0, 0.0);
    let (inner, outer) = (region.inner_radius, region.outer_radius);
    let points: Vec<Vector3<f64>> = octant_points(axes, inner, outer)
        .into_iter()
        .map(|(x, _)| x)
        .collect();
    // the region's averages at rest and at unit spin, once; the scan combines them
    let (a0, a1) = (
        rest.region_average(inner, outer),
        one.region_average(inner, outer),
    );
    let average = |w: f64| {
        PrincipalStresses::from_unsorted([0, 1, 2].map(|i| a0[i] + (a1[i] - a0[i]) * w * w))
    };
    Some(RegionCriticalSpins {
        region: region.name.clone(),
        cohesion,
        lower_bound_spin: first_crossing(
            |w| criterion.cohesion_at_yield(&at(w, &seed), friction_angle),
            cohesion,
        ),
        lower_bound_spin_global: first_yield_spin(
            &rest,
            &one,
            &points,
            cohesion,
            criterion,
            friction_angle,
        ),
        upper_bound_spin: first_crossing(
            |w| criterion.cohesion_at_yield(&average(w), friction_angle),
            cohesion,
        ),
    })
}

/// The field's coefficients: σᵢᵢ = `s0[i] + Σₖ s[i][k] xₖ²`, σᵢⱼ = `t[i][j] xᵢ xⱼ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipsoidElasticField {
    /// Semi-axes along x, y, z (normalised, a b c = 1).
    pub axes: [f64; 3],
    /// Constant parts Sᵢ₀ of the normal stresses.
    pub s0: [f64; 3],
    /// Quadratic parts Sᵢₖ of the normal stresses.
    pub s: [[f64; 3]; 3],
    /// Shear coefficients Tᵢⱼ (symmetric, zero diagonal).
    pub t: [[f64; 3]; 3],
}

impl EllipsoidElasticField {
    /// The field of the ellipsoid with semi-axes `axes` (normalised to a b c = 1, e.g. by
    /// [`crate::shape::equal_volume_axes`]) at normalised spin `spin` about z, Poisson's
    /// ratio `poisson_ratio` in (−1, 1/2). `None` if the linear system is singular (it is not
    /// for any admissible ν and positive axes).
    pub fn new(axes: [f64; 3], spin: f64, poisson_ratio: f64) -> Option<Self> {
        let coeff = gravity_coefficients(axes);
        let w2 = spin * spin;
        let k = [w2 - 2.0 * coeff[0], w2 - 2.0 * coeff[1], -2.0 * coeff[2]];
        let lambda = 2.0 * poisson_ratio / (1.0 - 2.0 * poisson_ratio);
        let (matrix, rhs) = equations(axes, k, lambda);
        let p = matrix.lu().solve(&rhs)?;
        Some(Self::from_displacement(axes, &p, lambda))
    }

    /// The stress coefficients of the displacement coefficients `p` (unknown order of
    /// [`unknown`]).
    fn from_displacement(axes: [f64; 3], p: &SVector<f64, 12>, lambda: f64) -> Self {
        let map = stress_map(lambda);
        let value = |row: &[f64; 12]| row.iter().zip(p.iter()).map(|(a, b)| a * b).sum::<f64>();
        Self {
            axes,
            s0: [0, 1, 2].map(|i| value(&map.s0[i])),
            s: [0, 1, 2].map(|i| [0, 1, 2].map(|m| value(&map.s[i][m]))),
            t: [0, 1, 2].map(|i| [0, 1, 2].map(|j| value(&map.t[i][j]))),
        }
    }

    /// The stress tensor at the normalised point `x` (inside the body).
    pub fn stress(&self, x: &Vector3<f64>) -> Matrix3<f64> {
        let sq = [x.x * x.x, x.y * x.y, x.z * x.z];
        Matrix3::from_fn(|i, j| {
            if i == j {
                self.s0[i] + (0..3).map(|m| self.s[i][m] * sq[m]).sum::<f64>()
            } else {
                self.t[i][j] * x[i] * x[j]
            }
        })
    }

    /// The volume-averaged stress (σ̄_x, σ̄_y, σ̄_z): ∫ xₖ² dV = V aₖ²/5 over the ellipsoid.
    pub fn averaged_stress(&self) -> [f64; 3] {
        self.scaled_copy_average(1.0)
    }

    /// The averaged stress (σ̄_x, σ̄_y, σ̄_z) over the body scaled by `t` about its centre
    /// (semi-axes t aₖ: ∫ xₖ² dV = V_t t² aₖ²/5); the shear averages vanish by symmetry.
    pub fn scaled_copy_average(&self, t: f64) -> [f64; 3] {
        [0, 1, 2].map(|i| {
            self.s0[i]
                + (0..3)
                    .map(|m| self.s[i][m] * (t * self.axes[m]).powi(2) / 5.0)
                    .sum::<f64>()
        })
    }

    /// The averaged stress over the shell between the scaled copies `inner` < `outer`
    /// (volumes ∝ t³): (outer³ σ̄(outer) − inner³ σ̄(inner)) / (outer³ − inner³).
    pub fn region_average(&self, inner: f64, outer: f64) -> [f64; 3] {
        let (a, b) = (
            self.scaled_copy_average(inner),
            self.scaled_copy_average(outer),
        );
        let (vi, vo) = (inner.powi(3), outer.powi(3));
        [0, 1, 2].map(|i| (vo * b[i] - vi * a[i]) / (vo - vi))
    }
}

/// Index of the unknown pᵢ₀ (`m = None`) or pᵢₘ in the solution vector.
fn unknown(i: usize, m: Option<usize>) -> usize {
    4 * i + m.map_or(0, |m| m + 1)
}

/// The stress coefficients as linear forms of the 12 displacement coefficients.
struct StressMap {
    s0: [[f64; 12]; 3],
    s: [[[f64; 12]; 3]; 3],
    t: [[[f64; 12]; 3]; 3],
}

/// The linear forms Sᵢ₀, Sᵢₖ, Tᵢⱼ of the displacement coefficients (μ = 1).
fn stress_map(lambda: f64) -> StressMap {
    // strain forms: E_i0 = p_i0; E_ik = p_ik + 2 δ_ik p_ii
    let e0 = |i: usize| {
        let mut f = [0.0; 12];
        f[unknown(i, None)] = 1.0;
        f
    };
    let e = |i: usize, k: usize| {
        let mut f = [0.0; 12];
        f[unknown(i, Some(k))] += if i == k { 3.0 } else { 1.0 };
        f
    };
    let add = |a: [f64; 12], b: [f64; 12], scale: f64| {
        let mut f = a;
        for (x, y) in f.iter_mut().zip(b) {
            *x += scale * y;
        }
        f
    };
    let trace0 = (0..3).fold([0.0; 12], |acc, m| add(acc, e0(m), 1.0));
    let trace = |k: usize| (0..3).fold([0.0; 12], |acc, m| add(acc, e(m, k), 1.0));
    StressMap {
        s0: [0, 1, 2].map(|i| add(trace0.map(|v| v * lambda), e0(i), 2.0)),
        s: [0, 1, 2].map(|i| [0, 1, 2].map(|k| add(trace(k).map(|v| v * lambda), e(i, k), 2.0))),
        t: [0, 1, 2].map(|i| {
            [0, 1, 2].map(|j| {
                let mut f = [0.0; 12];
                if i != j {
                    f[unknown(i, Some(j))] += 2.0;
                    f[unknown(j, Some(i))] += 2.0;
                }
                f
            })
        }),
    }
}

/// The 12 equations (3 of equilibrium, 9 of the free surface) as a matrix and right side.
fn equations(axes: [f64; 3], k: [f64; 3], lambda: f64) -> (SMatrix<f64, 12, 12>, SVector<f64, 12>) {
    let map = stress_map(lambda);
    let sq = axes.map(|a| a * a);
    let mut matrix = SMatrix::<f64, 12, 12>::zeros();
    let mut rhs = SVector::<f64, 12>::zeros();
    let mut row = 0;
    for i in 0..3 {
        // 2 S_ii + Σ_{j≠i} T_ij = −k_i
        for c in 0..12 {
            let shear: f64 = (0..3).filter(|&j| j != i).map(|j| map.t[i][j][c]).sum();
            matrix[(row, c)] = 2.0 * map.s[i][i][c] + shear;
        }
        rhs[row] = -k[i];
        row += 1;
        for m in 0..3 {
            // S_im/a_i² + [m≠i] T_im/a_m² + S_i0/(a_i² a_m²) = 0
            for c in 0..12 {
                let shear = if m != i { map.t[i][m][c] / sq[m] } else { 0.0 };
                matrix[(row, c)] = map.s[i][m][c] / sq[i] + shear + map.s0[i][c] / (sq[i] * sq[m]);
            }
            row += 1;
        }
    }
    (matrix, rhs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::elastic::ElasticField;
    use crate::shape::{ellipsoid_averaged_stress, equal_volume_axes};
    use crate::yield_criterion::MohrCoulombForTests;

    /// The sampled lower-bound spin of the sphere is the closed-form analysis's (whose own
    /// search covers the meridian finely) to 1e-4.
    #[test]
    fn the_spheres_lower_bound_spin_is_the_closed_forms() {
        use crate::analytic::critical_spin::region_critical_spins;
        use crate::layout::{Material, Region};
        let mc = MohrCoulombForTests;
        let body = Region {
            name: "body".into(),
            inner_radius: 0.0,
            outer_radius: 1.0,
            material: Material { cohesion: 0.1 },
        };
        let phi = 35f64.to_radians();
        let want = region_critical_spins(&body, 0.1, &mc, phi, 0.25)
            .lower_bound_spin_global
            .unwrap();
        let got = lower_bound_spin([1.0; 3], 0.1, &mc, phi, 0.25).unwrap();
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
    }

    /// For the sphere the polynomial solution is Dobrovolskis' field as talus corrects it.
    #[test]
    fn the_sphere_is_the_closed_form_field() {
        for (spin, nu) in [(0.0, 0.25), (0.8, 0.25), (1.1, 0.4), (0.5, -0.2)] {
            let got = EllipsoidElasticField::new([1.0; 3], spin, nu).unwrap();
            let want = ElasticField::new(spin, nu);
            for x in [
                [0.3, -0.2, 0.5],
                [0.9, 0.1, 0.0],
                [0.0, 0.0, 1.0],
                [0.1, 0.6, -0.7],
            ] {
                let x = Vector3::from(x);
                let d = (got.stress(&x) - want.stress(&x)).abs().max();
                assert!(d < 1e-12, "Ω {spin} ν {nu} at {x:?}: off by {d}");
            }
        }
    }

    /// The field's volume average is Holsapple's closed form, its surface is free of
    /// traction, and it is in equilibrium with the body force (divergence by central
    /// differences), on a triaxial body.
    #[test]
    fn a_triaxial_field_averages_to_holsapple_and_has_a_free_surface() {
        let axes = equal_volume_axes([1.0, 0.8, 0.6]);
        let spin = 0.7;
        let field = EllipsoidElasticField::new(axes, spin, 0.25).unwrap();
        let got = field.averaged_stress();
        let want = ellipsoid_averaged_stress(axes, spin);
        for c in 0..3 {
            assert!((got[c] - want[c]).abs() < 1e-12, "{got:?} vs {want:?}");
        }
        for (theta, phi) in [(0.3f64, 1.1f64), (1.2, -2.0), (2.5, 0.4)] {
            let u = Vector3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            let x = Vector3::from([0, 1, 2].map(|k| axes[k] * u[k]));
            let n = Vector3::from([0, 1, 2].map(|k| x[k] / (axes[k] * axes[k]))).normalize();
            let traction = field.stress(&x) * n;
            assert!(traction.norm() < 1e-12, "traction {traction:?} at {x:?}");
        }
        let coeff = crate::shape::gravity_coefficients(axes);
        let k = [
            spin * spin - 2.0 * coeff[0],
            spin * spin - 2.0 * coeff[1],
            -2.0 * coeff[2],
        ];
        let x = Vector3::new(0.31, -0.22, 0.17);
        let h = 1e-4;
        for i in 0..3 {
            let div: f64 = (0..3)
                .map(|j| {
                    let mut dx = Vector3::zeros();
                    dx[j] = h;
                    (field.stress(&(x + dx))[(i, j)] - field.stress(&(x - dx))[(i, j)]) / (2.0 * h)
                })
                .sum();
            let residual = div + k[i] * x[i];
            assert!(residual.abs() < 1e-8, "equilibrium {i}: {residual}");
        }
    }
}
