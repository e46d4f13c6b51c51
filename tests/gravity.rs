//! Self-gravity fields against direct summation: the fast multipole field's force and
//! potential errors, their fall with the expansion order, momentum balance, independence of
//! the thread count, and degenerate inputs.

use talus::core::dem::field::Field;
use talus::core::dem::particles::{Particles, Vec3};
use talus::plugins::fields::direct::Direct;
use talus::plugins::fields::fmm::Fmm;

use talus::bed::random_ball as ball;

fn field(f: &dyn Field, p: &Particles) -> Vec<Vec3> {
    let mut a = vec![Vec3::zeros(); p.len()];
    f.accelerations(p, &mut a);
    a
}

/// rms over grains of |a − a_ref| / |a_ref|.
fn rms_relative(a: &[Vec3], reference: &[Vec3]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(reference)
        .map(|(t, d)| (t - d).norm_squared() / d.norm_squared())
        .sum();
    (s / a.len() as f64).sqrt()
}

/// The defaults (order 4, θ = 0.5) keep the rms relative force error below 1e-3 at 3000
/// grains, and the error falls with the order at fixed θ.
#[test]
fn fmm_matches_direct_and_converges_with_order() {
    let p = ball(3000, 7);
    let exact = field(&Direct::new(1.0), &p);
    let default = rms_relative(&field(&Fmm::new(1.0), &p), &exact);
    assert!(default < 1e-3, "rms relative error {default}");
    let mut last = f64::INFINITY;
    for order in [1, 2, 4, 6, 9] {
        let f = Fmm {
            order,
            ..Fmm::new(1.0)
        };
        let err = rms_relative(&field(&f, &p), &exact);
        assert!(
            err < 0.5 * last,
            "order {order}: {err} not well below {last}"
        );
        last = err;
    }
    assert!(last < 1e-5, "order 9: {last}");
}

/// With every pair summed directly (a tiny opening angle), the only error left is that of
/// the single-precision near sums: about 1e-7, and below 2e-6 rms, as `near` promises.
#[test]
fn fmm_near_sums_carry_single_precision() {
    let mut p = ball(1000, 5);
    // far from the origin: the sums are taken about the root's centre, not about zero
    p.position
        .iter_mut()
        .for_each(|x| *x += Vec3::new(1.0e4, -3.0e3, 0.5));
    let exact = field(&Direct::new(1.0), &p);
    let all_near = Fmm {
        opening_angle: 1e-6,
        ..Fmm::new(1.0)
    };
    let err = rms_relative(&field(&all_near, &p), &exact);
    assert!(err < 2e-6, "rms relative error {err}");
    assert!(err > 0.0, "the near sums should not be exact in f32");
}

/// The potential energy agrees with the pair sum, and the field's net force and torque
/// vanish (every near pair is summed from both sides, every far interaction feeds both
/// cells): Σ m a and Σ m x × a are small against Σ m |a| and Σ m |x||a|.
#[test]
fn fmm_energy_and_momentum_balance() {
    let p = ball(2000, 3);
    let f = Fmm::new(0.3);
    let u = f.potential_energy(&p).unwrap();
    let u_exact = Direct::new(0.3).potential_energy(&p).unwrap();
    assert!(((u - u_exact) / u_exact).abs() < 1e-5, "{u} vs {u_exact}");
    let a = field(&f, &p);
    let (mut force, mut torque, mut scale_f, mut scale_t) =
        (Vec3::zeros(), Vec3::zeros(), 0.0, 0.0);
    for ((ak, m), x) in a.iter().zip(&p.mass).zip(&p.position) {
        let fa = ak * *m;
        force += fa;
        torque += x.cross(&fa);
        scale_f += fa.norm();
        scale_t += x.norm() * fa.norm();
    }
    assert!(
        force.norm() / scale_f < 1e-5,
        "net force {}",
        force.norm() / scale_f
    );
    assert!(
        torque.norm() / scale_t < 1e-4,
        "net torque {}",
        torque.norm() / scale_t
    );
}

/// One and two threads give bit-identical accelerations.
#[test]
fn fmm_does_not_depend_on_threads() {
    let p = ball(1500, 11);
    let f = Fmm::new(1.0);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| field(&f, &p))
    };
    assert_eq!(run(1), run(2));
}

/// No grains, one grain, two grains (to the f32 precision of the near sums), and two grains
/// at one place (no NaN).
#[test]
fn fmm_degenerate_inputs() {
    let f = Fmm::new(1.0);
    assert!(field(&f, &Particles::default()).is_empty());
    let mut p = Particles::default();
    p.push(Vec3::new(0.3, 0.0, 0.0), 0.1, 1.0, 0);
    assert_eq!(field(&f, &p), vec![Vec3::zeros()]);
    p.push(Vec3::new(-0.7, 0.0, 0.0), 0.1, 1.0, 0);
    let a = field(&f, &p);
    let expected = p.mass[1] / 1.0;
    assert!((a[0].x + expected).abs() < 1e-6 * expected, "{:?}", a[0]);
    p.position[1] = p.position[0];
    assert!(
        field(&f, &p)
            .iter()
            .all(|a| a.iter().all(|v| v.is_finite()))
    );
}
