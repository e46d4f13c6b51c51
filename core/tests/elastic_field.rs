//! The elastic field of a spinning self-gravitating sphere must satisfy the physics it claims:
//! equilibrium with the body force, a traction-free surface and strain compatibility; and its
//! region averages must match the closed forms, the seed's printed averages, and Holsapple
//! (2007, eq. 4.12) for a homogeneous sphere.

use nalgebra::{Matrix3, Vector3};
use talus_core::analytic::elastic::{ElasticField, mean_r_squared};

const SPINS: [f64; 4] = [0.0, 0.7, 1.13, 1.6];
const POISSON: [f64; 4] = [-0.3, 0.0, 0.25, 0.45];

/// Deterministic pseudo-random points in the unit ball (a small LCG; no dependency needed).
fn points(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut out = Vec::new();
    while out.len() < n {
        let p = Vector3::new(next(), next(), next());
        if p.norm() < 1.0 {
            out.push(p);
        }
    }
    out
}

fn divergence(f: &ElasticField, p: &Vector3<f64>, h: f64) -> Vector3<f64> {
    let mut div = Vector3::zeros();
    for j in 0..3 {
        let mut e = Vector3::zeros();
        e[j] = h;
        let d = (f.stress(&(p + e)) - f.stress(&(p - e))) / (2.0 * h);
        for i in 0..3 {
            div[i] += d[(i, j)];
        }
    }
    div
}

#[test]
fn field_is_in_equilibrium_with_the_body_force() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            for p in points(50, 1) {
                let residual = divergence(&f, &p, 1e-3) + f.body_force(&p);
                assert!(residual.norm() < 1e-9, "Ω={w} ν={nu} p={p:?}: {residual:?}");
            }
        }
    }
}

#[test]
fn surface_is_traction_free() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            for p in points(50, 2) {
                let n = p.normalize();
                let t = f.stress(&n) * n;
                assert!(t.norm() < 1e-13, "Ω={w} ν={nu} n={n:?}: traction {t:?}");
            }
        }
    }
}

/// Beltrami-Michell compatibility for a body force b with ∂jσij + bi = 0:
/// ∇²σij + ∂i∂j I1 /(1+ν) = −ν/(1−ν) δij ∂k bk − (∂i bj + ∂j bi).
/// This pins the field as the *elastic* solution, not just any equilibrium field.
#[test]
fn field_satisfies_beltrami_michell_compatibility() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            let grad_b = Matrix3::from_diagonal(&Vector3::new(f.bx, f.bx, f.bz));
            let div_b = grad_b.trace();
            let h = 1e-2;
            let p = Vector3::new(0.21, -0.33, 0.14);
            let sigma = |q: Vector3<f64>| f.stress(&q);
            let second = |i: usize, j: usize, g: &dyn Fn(Vector3<f64>) -> f64| {
                let (mut ei, mut ej) = (Vector3::zeros(), Vector3::zeros());
                ei[i] = h;
                ej[j] = h;
                (g(p + ei + ej) - g(p + ei - ej) - g(p - ei + ej) + g(p - ei - ej)) / (4.0 * h * h)
            };
            for i in 0..3 {
                for j in 0..3 {
                    let comp = |q: Vector3<f64>| sigma(q)[(i, j)];
                    let lap: f64 = (0..3).map(|k| second(k, k, &comp)).sum();
                    let trace = |q: Vector3<f64>| sigma(q).trace();
                    let lhs = lap + second(i, j, &trace) / (1.0 + nu);
                    let delta = if i == j { 1.0 } else { 0.0 };
                    let rhs = -nu / (1.0 - nu) * delta * div_b - (grad_b[(i, j)] + grad_b[(j, i)]);
                    assert!(
                        (lhs - rhs).abs() < 1e-8,
                        "Ω={w} ν={nu} ({i},{j}): {lhs} vs {rhs}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_printed_field_is_not_traction_free() {
    // Seed eq. 2 as printed: σxx = k1(1−r²) − k13 x² − k14 z² (and σyy with y²). Its traction on
    // the surface point (1/√2, 1/√2, 0)... is zero by symmetry, so use a point with x ≠ y.
    let f = ElasticField::new(1.2, 0.25);
    let n = Vector3::new(0.8, 0.6, 0.0);
    let printed_sxx = -f.k13 * n.x * n.x;
    let tx = printed_sxx * n.x + f.k13 * n.x * n.y * n.y;
    assert!(
        tx.abs() > 1e-2,
        "the printed σxx would be traction-free: {tx}"
    );
    // the corrected one is
    assert!((f.stress(&n) * n).norm() < 1e-14);
}

/// Numerical volume average of the field over inner ≤ r ≤ outer: Gauss-Legendre in r and cos θ
/// (exact for the polynomial integrand), trapezoid in azimuth (exact for trigonometric
/// polynomials of low degree).
fn quadrature_average(f: &ElasticField, inner: f64, outer: f64) -> Matrix3<f64> {
    const X: [f64; 5] = [
        -0.906_179_845_938_664,
        -0.538_469_310_105_683,
        0.0,
        0.538_469_310_105_683,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.236_926_885_056_189,
        0.478_628_670_499_366,
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
    ];
    let naz = 16;
    let (mut sum, mut vol) = (Matrix3::zeros(), 0.0);
    for (xr, wr) in X.iter().zip(W) {
        let r = 0.5 * (outer + inner) + 0.5 * (outer - inner) * xr;
        let wr = wr * 0.5 * (outer - inner) * r * r;
        for (mu, wm) in X.iter().zip(W) {
            let s = (1.0 - mu * mu).sqrt();
            for k in 0..naz {
                let psi = 2.0 * std::f64::consts::PI * k as f64 / naz as f64;
                let p = Vector3::new(r * s * psi.cos(), r * s * psi.sin(), r * mu);
                let w = wr * wm;
                sum += f.stress(&p) * w;
                vol += w;
            }
        }
    }
    sum / vol
}

#[test]
fn closed_form_averages_match_quadrature() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            for (a, b) in [(0.0, 1.0), (0.0, 0.5), (0.5, 1.0), (0.3, 0.9), (0.9, 1.0)] {
                let diff = (f.region_average(a, b) - quadrature_average(&f, a, b))
                    .abs()
                    .max();
                assert!(diff < 1e-12, "Ω={w} ν={nu} [{a},{b}]: {diff}");
            }
        }
    }
}

#[test]
fn closed_form_averages_match_the_seeds_printed_averages() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            for rb in [0.1f64, 0.5, 0.7, 0.9] {
                // seed eqs. 15-16 (shell) and 17-18 (core)
                let g = (rb.powi(3) - rb.powi(5)) / (1.0 - rb.powi(3));
                let h = (1.0 - rb.powi(5)) / (1.0 - rb.powi(3));
                let shell = f.region_average(rb, 1.0);
                assert!((shell[(0, 0)] - (-f.k1 * g + f.bx / 5.0 * h)).abs() < 1e-13);
                assert!((shell[(2, 2)] - (-f.k9 * g + f.bz / 5.0 * h)).abs() < 1e-13);
                let core = f.region_average(0.0, rb);
                assert!(
                    (core[(0, 0)] - (f.k1 * (1.0 - rb * rb) + f.bx * rb * rb / 5.0)).abs() < 1e-13
                );
                assert!(
                    (core[(2, 2)] - (f.k9 * (1.0 - rb * rb) + f.bz * rb * rb / 5.0)).abs() < 1e-13
                );
            }
        }
    }
}

/// Holsapple (2007, Icarus 187:500, eq. 4.12) for a sphere of radius R (A_x = A_y = A_z = 2/3):
/// σ̄_x = σ̄_y = (ρω² − 2πρ²G·2/3) R²/5, σ̄_z = −2πρ²G·(2/3) R²/5; normalised by π ρ² G R²:
/// (Ω² − 4/3)/5 and −4/15, whatever ν.
#[test]
fn whole_body_average_reduces_to_holsapple_2007() {
    for &w in &SPINS {
        for &nu in &POISSON {
            let f = ElasticField::new(w, nu);
            let expect = Vector3::new(
                (w * w - 4.0 / 3.0) / 5.0,
                (w * w - 4.0 / 3.0) / 5.0,
                -4.0 / 15.0,
            );
            for avg in [
                f.region_average(0.0, 1.0),
                f.region_average(0.0, 1.0 - 1e-13),
            ] {
                let d = Vector3::new(avg[(0, 0)], avg[(1, 1)], avg[(2, 2)]) - expect;
                assert!(d.norm() < 1e-11, "Ω={w} ν={nu}: {d:?}");
            }
        }
    }
}

#[test]
fn mean_r_squared_limits() {
    assert!((mean_r_squared(0.0, 1.0) - 0.6).abs() < 1e-15);
    assert!((mean_r_squared(0.7, 0.7) - 0.49).abs() < 1e-12);
    assert!((mean_r_squared(0.5, 0.5 + 1e-9) - 0.25).abs() < 1e-6);
}
