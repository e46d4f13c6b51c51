//! Self-gravity fields against direct summation: the fast multipole field's force and
//! potential errors, their fall with the expansion order, momentum balance, independence of
//! the thread count, and degenerate inputs; the same for the single-precision direct sum.

use talus::core::dem::field::Field;
use talus::core::dem::particles::{Particles, Vec3};
use talus::plugins::fields::direct::Direct;
use talus::plugins::fields::direct_f32::DirectF32;
use talus::plugins::fields::fmm::Fmm;

use talus::bed::random_ball as ball;

fn field(f: &dyn Field, p: &Particles) -> Vec<Vec3> {
    let mut a = vec![Vec3::zeros(); p.len()];
    f.accelerations(0.0, p, &mut a);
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
    let (force, torque) = net_force_and_torque(&field(&f, &p), &p);
    assert!(force < 1e-5, "net force {force}");
    assert!(torque < 1e-4, "net torque {torque}");
}

/// One and two threads give bit-identical accelerations.
#[test]
fn fmm_does_not_depend_on_threads() {
    assert_eq!(on_threads(1, &Fmm::new(1.0), &ball(1500, 11)), {
        on_threads(2, &Fmm::new(1.0), &ball(1500, 11))
    });
}

/// The field of `f` on `p` computed by a pool of `threads` threads.
fn on_threads(threads: usize, f: &dyn Field, p: &Particles) -> Vec<Vec3> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| field(f, p))
}

/// No grains, one grain, two grains (to the f32 precision of the near sums), and two grains
/// at one place (no NaN).
#[test]
fn fmm_degenerate_inputs() {
    assert_degenerate_inputs(&Fmm::new(1.0));
}

/// No grains, one grain, two grains a unit apart (Newton's law for both to f32 precision), and
/// two grains at one place (finite).
fn assert_degenerate_inputs(f: &dyn Field) {
    assert!(field(f, &Particles::default()).is_empty());
    let mut p = Particles::default();
    p.push(Vec3::new(0.3, 0.0, 0.0), 0.1, 1.0, 0);
    assert_eq!(field(f, &p), vec![Vec3::zeros()]);
    p.push(Vec3::new(-0.7, 0.0, 0.0), 0.1, 1.0, 0);
    let a = field(f, &p);
    assert!((a[0].x + p.mass[1]).abs() < 1e-6 * p.mass[1], "{:?}", a[0]);
    assert!((a[1].x - p.mass[0]).abs() < 1e-6 * p.mass[0], "{:?}", a[1]);
    p.position[1] = p.position[0];
    assert!(field(f, &p).iter().all(|a| a.iter().all(|v| v.is_finite())));
}

/// Net force and torque of a field over the grains, each against its scale (Σ m |a| and
/// Σ m |x| |a|).
fn net_force_and_torque(a: &[Vec3], p: &Particles) -> (f64, f64) {
    let (mut force, mut torque, mut scale_f, mut scale_t) =
        (Vec3::zeros(), Vec3::zeros(), 0.0, 0.0);
    for ((ak, m), x) in a.iter().zip(&p.mass).zip(&p.position) {
        let fa = ak * *m;
        force += fa;
        torque += x.cross(&fa);
        scale_f += fa.norm();
        scale_t += x.norm() * fa.norm();
    }
    (force.norm() / scale_f, torque.norm() / scale_t)
}

/// The single-precision direct sum carries only f32 rounding: below 2e-6 rms against the f64
/// sum (but not exact), far from the origin too (the sums are taken about the centre of
/// mass), with the f64 potential energy to 1e-6; each pair is computed once for both grains,
/// so the net force and torque vanish to rounding.
#[test]
fn direct_f32_matches_direct_to_single_precision() {
    let mut p = ball(2000, 9);
    p.position
        .iter_mut()
        .for_each(|x| *x += Vec3::new(-2.0e4, 1.0e3, 7.0));
    for m in p.mass.iter_mut().step_by(3) {
        *m *= 2.5;
    }
    let f = DirectF32 {
        tile: 96,
        ..DirectF32::new(0.7)
    };
    let exact = field(&Direct::new(0.7), &p);
    let a = field(&f, &p);
    let err = rms_relative(&a, &exact);
    assert!(err < 2e-6 && err > 0.0, "rms relative error {err}");
    let u = f.potential_energy(&p).unwrap();
    let u_exact = Direct::new(0.7).potential_energy(&p).unwrap();
    assert!(((u - u_exact) / u_exact).abs() < 1e-6, "{u} vs {u_exact}");
    let centred = {
        let mut q = p.clone();
        q.position
            .iter_mut()
            .for_each(|x| *x -= Vec3::new(-2.0e4, 1.0e3, 7.0));
        q
    };
    let (force, torque) = net_force_and_torque(&a, &centred);
    assert!(force < 1e-6, "net force {force}");
    assert!(torque < 1e-6, "net torque {torque}");
}

/// The tile size changes the order of the sums only: results agree to rounding for tiles of
/// one grain, of a few, and of more than all; one and two threads are bit-identical.
#[test]
fn direct_f32_tiles_and_threads() {
    let p = ball(700, 4);
    let with_tile = |tile| {
        field(
            &DirectF32 {
                tile,
                ..DirectF32::new(1.0)
            },
            &p,
        )
    };
    let reference = with_tile(128);
    for tile in [1, 7, 5000] {
        let err = rms_relative(&with_tile(tile), &reference);
        assert!(err < 1e-6 && err > 0.0, "tile {tile}: {err}");
    }
    let f = DirectF32 {
        tile: 50,
        ..DirectF32::new(1.0)
    };
    assert_eq!(on_threads(1, &f, &p), on_threads(2, &f, &p));
}

/// The degenerate inputs of `fmm`, and no force at all between two grains at one place.
#[test]
fn direct_f32_degenerate_inputs() {
    let f = DirectF32::new(1.0);
    assert_degenerate_inputs(&f);
    let mut p = Particles::default();
    p.push(Vec3::new(0.3, 0.0, 0.0), 0.1, 1.0, 0);
    p.push(Vec3::new(0.3, 0.0, 0.0), 0.1, 1.0, 0);
    assert!(field(&f, &p).iter().all(|a| a.norm() == 0.0));
}
