//! The DEM engine against closed forms, an independent ODE integration, conservation laws and
//! thread-count determinism.

use talus::core::dem::boundary::Boundary;
use talus::core::dem::config::{PairTable, build_contact_law};
use talus::core::dem::contact::{
    ContactChunk, ContactHistory, ContactLaw, ContactWork, LANES, project_to_tangent_plane,
};
use talus::core::dem::field::Field;
use talus::core::dem::io::{Packing, lammps_data_string, read_lammps_data};
use talus::core::dem::neighbor::GRAIN_BLOCK;
use talus::core::dem::particles::{Particles, Vec3};
use talus::core::dem::probe::{CollisionSetup, collide, reference_head_on};
use talus::core::dem::simulation::Simulation;
use talus::plugins::contact::hertz::{HERTZ_TIME_INTEGRAL, Hertz};
use talus::plugins::fields::direct::Direct;
use talus::plugins::fields::tree::Tree;

fn law(text: &str) -> ContactLaw {
    let t: toml::Table = text.parse().unwrap();
    build_contact_law(t["contact"].as_table().unwrap(), "contact").unwrap_or_else(|e| panic!("{e}"))
}

const HERTZ_ELASTIC: &str = "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n";
const HERTZ_DASHPOT: &str = "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.damping]\nmodel = \"linear-dashpot\"\ncoefficient = 0.3\n";
const HOOKE_DASHPOT: &str = "[contact.normal]\nmodel = \"hooke\"\nstiffness = 1.0e3\n[contact.damping]\nmodel = \"linear-dashpot\"\ncoefficient = 0.3\n";

fn setup(speed: f64) -> CollisionSetup {
    CollisionSetup {
        radius: 0.05,
        density: 1.5,
        speed,
        angle_deg: 0.0,
        dt: None,
        spin: 0.0,
        record: false,
    }
}

fn m_eff(s: &CollisionSetup) -> f64 {
    0.5 * s.density * 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3)
}

/// Elastic Hertz impact: ξ_max = (5 m* v² / (4 k))^{2/5}, t_c = 2 I ξ_max / v with
/// I = (2/5) Γ(2/5) Γ(1/2) / Γ(9/10) (energy conservation), e = 1.
#[test]
fn hertz_contact_time_and_overlap_match_closed_form() {
    // the constant, by quadrature of ∫₀¹ (1 − u^{5/2})^{-1/2} du with u = 1 − s² (removes the
    // endpoint singularity): ∫₀¹ 2 s / sqrt(1 − (1 − s²)^{5/2}) ds
    let n = 200_000;
    let integral: f64 = (0..n)
        .map(|k| {
            let s = (k as f64 + 0.5) / n as f64;
            2.0 * s / (1.0 - (1.0 - s * s).powf(2.5)).sqrt()
        })
        .sum::<f64>()
        / n as f64;
    assert!((integral - HERTZ_TIME_INTEGRAL).abs() < 1e-5, "{integral}");
    for v in [0.1, 1.0, 10.0] {
        let s = setup(v);
        let r = collide(law(HERTZ_ELASTIC), &s).unwrap();
        let h = Hertz { stiffness: 1.0e5 };
        let xi = h.max_overlap(m_eff(&s), v);
        let tc = 2.0 * HERTZ_TIME_INTEGRAL * xi / v;
        assert!(
            (r.max_overlap / xi - 1.0).abs() < 5e-3,
            "v={v}: {} vs {xi}",
            r.max_overlap
        );
        assert!(
            (r.contact_time.unwrap() / tc - 1.0).abs() < 5e-3,
            "v={v}: {:?} vs {tc}",
            r.contact_time
        );
        assert!(
            (r.restitution - 1.0).abs() < 5e-3,
            "v={v}: e={}",
            r.restitution
        );
    }
}

/// The engine's three figures agree with an RK4 integration of the same force law to 0.5 %.
#[test]
fn probe_matches_exact_integration_of_the_force_law() {
    for text in [HERTZ_DASHPOT, HOOKE_DASHPOT] {
        for v in [0.1, 1.0, 10.0] {
            let s = setup(v);
            let r = collide(law(text), &s).unwrap();
            let f = reference_head_on(&law(text), m_eff(&s), 0.5 * s.radius, v);
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            assert!(
                rel(r.restitution, f.restitution) < 5e-3,
                "{text} v={v}: e {} vs {}",
                r.restitution,
                f.restitution
            );
            assert!(
                rel(r.contact_time.unwrap(), f.contact_time.unwrap()) < 5e-3,
                "v={v}: t_c"
            );
            assert!(rel(r.max_overlap, f.max_overlap) < 5e-3, "v={v}: overlap");
        }
    }
}

#[test]
fn restitution_depends_on_speed_for_hertz_dashpot_not_for_hooke_dashpot() {
    let e = |text: &str, v: f64| collide(law(text), &setup(v)).unwrap().restitution;
    let (h1, h2) = (e(HERTZ_DASHPOT, 0.1), e(HERTZ_DASHPOT, 10.0));
    assert!(
        h2 > h1 * 1.1,
        "Hertz + dashpot: e(0.1) = {h1}, e(10) = {h2}"
    );
    let (k1, k2) = (e(HOOKE_DASHPOT, 0.1), e(HOOKE_DASHPOT, 10.0));
    assert!(
        ((k1 - k2) / k1).abs() < 2e-3,
        "Hooke + dashpot: e(0.1) = {k1}, e(10) = {k2}"
    );
    // and the restitution-calibrated damping hits its target at any speed
    let target = "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.damping]\nmodel = \"restitution\"\ncoefficient = 0.5\n";
    for v in [0.1, 1.0, 10.0] {
        let r = e(target, v);
        assert!((r - 0.5).abs() < 5e-3, "v={v}: e={r}");
    }
}

fn pressed_contact(overlap: f64, v_t: Vec3, spin: Vec3) -> ContactWork {
    ContactWork {
        i: 0,
        j: 1,
        active: true,
        normal: Vec3::x(),
        overlap,
        radius_i: 0.05,
        radius_j: 0.04,
        effective_radius: 0.05 * 0.04 / 0.09,
        effective_mass: 1e-3,
        rolling_inertia: 1e-6,
        lever_i: 0.05 - overlap / 2.0,
        lever_j: 0.04 - overlap / 2.0,
        tangential_velocity: v_t,
        relative_spin: spin,
        ..Default::default()
    }
}

/// Sliding saturates at μ|F_n| and rolling at μ_r R* |F_n|, with cohesion in |F_n| (total).
#[test]
fn coulomb_and_rolling_caps_hold() {
    let l = law(
        "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 2.0\n[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = 1.0e3\nfriction = 0.5\n[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.8\ndamping_ratio = 0.0\n",
    );
    let mut w = [pressed_contact(
        1e-3,
        Vec3::new(0.0, 0.3, 0.1),
        Vec3::new(0.0, 2.0, -1.0),
    )];
    let mut h = [ContactHistory::default()];
    let mut below = false;
    for step in 0..2000 {
        l.evaluate(&mut w, &mut h, 1e-4);
        let fn_total = w[0].normal_force().abs();
        let ft = w[0].tangential.norm();
        let mr = w[0].rolling.norm();
        assert!(
            ft <= 0.5 * fn_total * (1.0 + 1e-12),
            "step {step}: {ft} > mu |F_n| = {}",
            0.5 * fn_total
        );
        assert!(
            mr <= 0.8 * w[0].effective_radius * fn_total * (1.0 + 1e-12),
            "step {step}"
        );
        assert!(w[0].tangential.dot(&w[0].normal).abs() < 1e-12 * ft.max(1e-300));
        below |= ft < 0.5 * fn_total * 0.99;
        if step == 1999 {
            // persistent sliding and rolling saturate the caps
            assert!((ft / (0.5 * fn_total) - 1.0).abs() < 1e-9);
            assert!((mr / (0.8 * w[0].effective_radius * fn_total) - 1.0).abs() < 1e-9);
            // friction opposes sliding, rolling torque opposes relative spin
            assert!(w[0].tangential.dot(&w[0].tangential_velocity) < 0.0);
            assert!(w[0].rolling.dot(&w[0].relative_spin) < 0.0);
        }
    }
    assert!(below, "the spring should load elastically before it slides");
    // cohesion lowers |F_n| = F_r − F_c below the elastic force
    assert!(w[0].normal_force() < w[0].elastic);
}

#[test]
fn spring_history_turns_with_the_contact_plane() {
    let u = Vec3::new(0.0, 3.0, 4.0);
    let n = Vec3::new(1.0, 1.0, 0.0).normalize();
    let p = project_to_tangent_plane(u, &n);
    assert!(p.dot(&n).abs() < 1e-12);
    assert!((p.norm() - 5.0).abs() < 1e-12);
}

fn run_two_body_orbit(steps_per_orbit: u64, orbits: u64) -> (f64, f64, f64) {
    // equal masses m = 1 at separation a = 1, G = 1: circular speed of each sqrt(G m / (4 a)) * ... use
    // an eccentric orbit: 0.8 of the circular speed
    let g = 1.0;
    let mut p = Particles::default();
    p.push(
        Vec3::new(-0.5, 0.0, 0.0),
        1e-3,
        1.0 / (4.0 / 3.0 * std::f64::consts::PI * 1e-9),
        0,
    );
    p.push(
        Vec3::new(0.5, 0.0, 0.0),
        1e-3,
        1.0 / (4.0 / 3.0 * std::f64::consts::PI * 1e-9),
        0,
    );
    let vc = (g * 2.0 / 1.0f64).sqrt() * 0.5; // each body's circular speed about the centre
    p.velocity[0] = Vec3::new(0.0, -0.8 * vc, 0.0);
    p.velocity[1] = Vec3::new(0.0, 0.8 * vc, 0.0);
    let field = Direct::new(g);
    let e0 = p.kinetic_energy() + field.potential_energy(&p).unwrap();
    let l0 = p.angular_momentum().z;
    // period of the relative orbit: semi-major axis from the vis-viva equation
    let mu = g * 2.0;
    let v_rel = 1.6 * vc;
    let a = 1.0 / (2.0 / 1.0 - v_rel * v_rel / mu);
    let period = 2.0 * std::f64::consts::PI * (a.powi(3) / mu).sqrt();
    let dt = period / steps_per_orbit as f64;
    let fields: Vec<Box<dyn Field>> = vec![Box::new(field.clone())];
    let mut sim = Simulation::new(
        p,
        PairTable::single("m", law(HERTZ_ELASTIC)),
        fields,
        Boundary::default(),
        dt,
        1e-4,
    );
    let mut worst = 0.0f64;
    for _ in 0..orbits {
        sim.run(steps_per_orbit).unwrap();
        let e = sim.particles.kinetic_energy() + field.potential_energy(&sim.particles).unwrap();
        worst = worst.max(((e - e0) / e0).abs());
    }
    let l = sim.particles.angular_momentum().z;
    let back =
        (sim.particles.position[1] - sim.particles.position[0] - Vec3::new(1.0, 0.0, 0.0)).norm();
    (worst, ((l - l0) / l0).abs(), back)
}

/// Leapfrog is symplectic: energy error stays bounded over many orbits, angular momentum is
/// conserved to rounding, and the orbit closes.
#[test]
fn kepler_orbit_conserves_energy_and_angular_momentum() {
    let (de, dl, back) = run_two_body_orbit(2000, 50);
    assert!(de < 1e-4, "energy drift {de}");
    assert!(dl < 1e-12, "angular momentum drift {dl}");
    assert!(back < 0.05, "orbit does not close: {back}");
}

fn random_cloud(n: usize, seed: u64) -> Particles {
    talus::bed::random_ball(n, seed)
}

/// Barnes-Hut with quadrupoles at θ = 0.5: rms relative force error below 1e-3 against direct
/// summation (3000 grains).
#[test]
fn tree_matches_direct_gravity() {
    let p = random_cloud(3000, 7);
    let mut a_direct = vec![Vec3::zeros(); p.len()];
    let mut a_tree = vec![Vec3::zeros(); p.len()];
    Direct::new(1.0).accelerations(0.0, &p, &mut a_direct);
    let tree = Tree::new(1.0);
    tree.accelerations(0.0, &p, &mut a_tree);
    let rms = |a: &[Vec3]| {
        let s: f64 = a
            .iter()
            .zip(&a_direct)
            .map(|(t, d)| (t - d).norm_squared() / d.norm_squared())
            .sum();
        (s / a.len() as f64).sqrt()
    };
    let err = rms(&a_tree);
    assert!(err < 1e-3, "rms relative error {err}");
    // monopole only is worse, and a wider angle is worse still
    let mono = Tree {
        quadrupole: false,
        ..tree.clone()
    };
    mono.accelerations(0.0, &p, &mut a_tree);
    let err_mono = rms(&a_tree);
    assert!(err_mono > err, "monopole {err_mono} vs quadrupole {err}");
}

/// A jittered cubic lattice of grains (no initial overlaps) falling inward and swirling.
fn cloud_simulation(n: usize) -> Simulation {
    cloud_simulation_with_refresh(n, 1)
}

fn cloud_simulation_with_refresh(n: usize, refresh_every: u64) -> Simulation {
    let jitter = random_cloud(n, 11);
    let mut p = Particles::default();
    let side = (n as f64).cbrt().ceil() as i32;
    'fill: for a in 0..side {
        for b in 0..side {
            for c in 0..side {
                if p.len() == n {
                    break 'fill;
                }
                let k = p.len();
                let x = (Vec3::new(a as f64, b as f64, c as f64)
                    - Vec3::repeat(0.5 * (side - 1) as f64))
                    * 0.065
                    + jitter.position[k] * 0.002;
                p.push(x, jitter.radius[k], 1.0, 0);
                p.velocity[k] = -x * 4.0 + Vec3::new(-x.y, x.x, 0.0) * 2.0;
            }
        }
    }
    let l = law(
        "[contact.normal]\nmodel = \"hertz\"\nstiffness = 2.0e4\n[contact.damping]\nmodel = \"linear-dashpot\"\ncoefficient = 0.01\n[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 0.5\n[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = 5.0e3\nfriction = 0.5\n[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.8\ndamping_ratio = 0.3\n",
    );
    let fields: Vec<Box<dyn Field>> = vec![Box::new(Direct {
        gravitational_constant: 1.0,
        softening: 0.0,
        refresh_every,
    })];
    Simulation::new(
        p,
        PairTable::single("grain", l),
        fields,
        Boundary::default(),
        2e-5,
        0.01,
    )
}

/// Contacts (all slots) and self-gravity act in equal and opposite pairs, with torques whose
/// lever arms add to the centre distance: linear and angular momentum (orbital + spin) are
/// conserved to rounding.
#[test]
fn collapsing_cloud_conserves_momenta() {
    // every step, and with gravity applied as an impulse every 4 steps
    for refresh in [1, 4] {
        check_cloud_momenta(refresh);
    }
}

fn check_cloud_momenta(refresh: u64) {
    let mut sim = cloud_simulation_with_refresh(600, refresh);
    let p0 = sim.particles.linear_momentum();
    let l0 = sim.particles.angular_momentum();
    let scale_p: f64 = sim
        .particles
        .mass
        .iter()
        .zip(&sim.particles.velocity)
        .map(|(m, v)| m * v.norm())
        .sum();
    let scale_l: f64 = (0..sim.particles.len())
        .map(|i| {
            sim.particles.mass[i]
                * sim.particles.position[i].norm()
                * sim.particles.velocity[i].norm()
        })
        .sum();
    let mut touched = 0;
    for _ in 0..20 {
        sim.run(100).unwrap();
        touched = touched.max(sim.stats.contacts);
    }
    assert!(touched > 50, "the cloud should collide: {touched} contacts");
    let dp = (sim.particles.linear_momentum() - p0).norm() / scale_p;
    let dl = (sim.particles.angular_momentum() - l0).norm() / scale_l;
    assert!(dp < 1e-12, "linear momentum drift {dp}");
    assert!(dl < 1e-10, "angular momentum drift {dl}");
    let spin: f64 = sim.particles.spin.iter().map(|w| w.norm()).sum();
    assert!(spin > 0.0, "friction and rolling should spin grains");
}

/// The contact list handed to measurements (Love-Weber stress, clusters) carries the forces the
/// integrator applied: without fields, each grain's force is the sum over its contacts; normals
/// are unit vectors and normal forces match the normal part of the pair force.
#[test]
fn contact_list_matches_the_applied_forces() {
    let mut sim = cloud_simulation(GRAIN_BLOCK + 200);
    sim.fields.clear();
    sim.run(2000).unwrap();
    let contacts = sim.contacts();
    assert!(contacts.len() > 50, "{} contacts", contacts.len());
    assert_eq!(contacts.len(), sim.stats.contacts);
    let mut sum = vec![Vec3::zeros(); sim.particles.len()];
    for c in &contacts {
        assert!(c.i < c.j && c.overlap > 0.0);
        assert!((c.normal.norm() - 1.0).abs() < 1e-12);
        let fn_from_force = -c.force.dot(&c.normal);
        assert!(
            (fn_from_force - c.normal_force).abs() <= 1e-9 * c.force.norm().max(1e-300),
            "{fn_from_force} vs {}",
            c.normal_force
        );
        sum[c.i as usize] += c.force;
        sum[c.j as usize] -= c.force;
    }
    let scale = sim.forces().iter().map(|f| f.norm()).fold(0.0, f64::max);
    for (g, f) in sim.forces().iter().enumerate() {
        assert!(
            (f - sum[g]).norm() <= 1e-12 * scale,
            "grain {g}: {f} vs {}",
            sum[g]
        );
    }
}

/// [`cloud_simulation`] collapsing five times faster (its grains collide within a few hundred
/// steps whatever its size).
fn fast_cloud(n: usize) -> Simulation {
    let mut sim = cloud_simulation(n);
    sim.particles.velocity.iter_mut().for_each(|v| *v *= 5.0);
    sim
}

/// Teams of any size do the same arithmetic: a cloud of four grain blocks of the pair order
/// (so forces from pairs across blocks are summed after the blocks' own), with gravity.
#[test]
fn one_and_two_threads_give_identical_results() {
    let n = 2 * GRAIN_BLOCK + 300;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = fast_cloud(n);
            // tree gravity (on the rayon pool) as an impulse every 5 steps
            sim.fields = vec![Box::new(Tree {
                refresh_every: 5,
                ..Tree::new(1.0)
            })];
            let mut touched = 0;
            for _ in 0..4 {
                sim.run(150).unwrap();
                touched = touched.max(sim.stats.contacts);
            }
            assert!(touched > 100, "{touched} contacts");
            assert!(!sim.neighbors.cross.is_empty());
            (sim.particles.position.clone(), sim.particles.spin.clone())
        })
    };
    let (x1, w1) = run(1);
    // up to as many members as the cloud has blocks (4)
    for threads in [2, 3, 4] {
        let (x, w) = run(threads);
        assert!(
            x1 == x && w1 == w,
            "results differ between 1 and {threads} threads"
        );
    }
}

/// A checkpoint whose pair list comes in another order (an older layout, or a list set by
/// hand) is put back in the engine's order with its springs and records: the run continues
/// exactly as from the ordered checkpoint.
#[test]
fn a_reordered_pair_list_resumes_identically() {
    let mut sim = fast_cloud(GRAIN_BLOCK + 200);
    sim.run(600).unwrap();
    let state = sim.export_state();
    assert!(state.history.iter().any(|h| h.tangential != Vec3::zeros()));
    let np = state.neighbors.pairs.len();
    // reverse the list and lump it into one group
    let mut shuffled = state.clone();
    shuffled.neighbors.pairs.reverse();
    shuffled.history.reverse();
    shuffled.pair_forces.reverse();
    shuffled.neighbors.groups = vec![(0, np, 0)];
    let resume = |s: talus::core::dem::simulation::SimulationState| {
        let mut r = fast_cloud(GRAIN_BLOCK + 200);
        r.import_state(s);
        r.run(300).unwrap();
        (r.particles.position.clone(), r.particles.spin.clone())
    };
    assert!(
        resume(state) == resume(shuffled),
        "the reordered list diverged"
    );
}

/// The engine's own watchdog (the probe refuses such an impact before it starts): a spring
/// this soft lets the spheres overlap by far more than its stop threshold.
#[test]
fn watchdog_stops_an_unresolved_impact_with_a_diagnosis() {
    let s = setup(10.0);
    let mut p = Particles::default();
    p.push(Vec3::new(-s.radius, 0.0, 0.0), s.radius, s.density, 0);
    p.push(Vec3::new(s.radius, 0.0, 0.0), s.radius, s.density, 0);
    p.velocity[0] = Vec3::new(0.5 * s.speed, 0.0, 0.0);
    p.velocity[1] = -p.velocity[0];
    let soft = law("[contact.normal]\nmodel = \"hooke\"\nstiffness = 1.0\n");
    let mut sim = Simulation::new(
        p,
        PairTable::single("g", soft),
        Vec::new(),
        Boundary::default(),
        1e-4,
        0.01,
    );
    let err = (0..10_000)
        .find_map(|_| sim.advance().err())
        .expect("the watchdog stops the run")
        .to_string();
    assert!(
        err.contains("grains 0 and 1") && err.contains("time step of at most"),
        "{err}"
    );
}

#[test]
fn lammps_data_round_trip() {
    let mut p = random_cloud(50, 3);
    p.velocity[3] = Vec3::new(1.0, -2.0, 3.0);
    p.spin[7] = Vec3::new(0.5, 0.25, -1.0);
    p.material[5] = 1;
    let pk = Packing {
        particles: p.clone(),
        bounds: [[-1.0, 1.0]; 3],
    };
    let path = std::env::temp_dir().join(format!("talus-lmp-{}.data", std::process::id()));
    std::fs::write(&path, lammps_data_string(&pk, "test")).unwrap();
    let back = read_lammps_data(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(back.particles.len(), 50);
    for i in 0..50 {
        assert!((back.particles.position[i] - p.position[i]).norm() < 1e-15);
        assert!((back.particles.mass[i] / p.mass[i] - 1.0).abs() < 1e-14);
        assert_eq!(back.particles.velocity[i], p.velocity[i]);
        assert_eq!(back.particles.spin[i], p.spin[i]);
        assert_eq!(back.particles.material[i], p.material[i]);
    }
}

/// The benchmark bed (periodic x, y; floor; gravity; full model) runs without tripping the
/// watchdog and keeps its grains above the floor and inside the periodic box.
#[test]
fn benchmark_bed_is_stable() {
    let mut sim = talus::bed::bed_simulation(talus::bed::lattice_bed(6, 6, 6));
    sim.run(300).unwrap();
    assert!(sim.stats.contacts > 400, "contacts: {}", sim.stats.contacts);
    assert!(
        sim.stats.max_overlap_ratio < 0.03,
        "overlap {}",
        sim.stats.max_overlap_ratio
    );
    for x in &sim.particles.position {
        assert!(
            x.z > 0.0 && (0.0..0.36).contains(&x.x) && (0.0..0.36).contains(&x.y),
            "{x:?}"
        );
    }
}

/// Overlaps past the warning threshold are counted (and the first is reported on stderr),
/// without stopping the run.
#[test]
fn watchdog_counts_large_overlaps_without_stopping() {
    let mut p = Particles::default();
    p.push(Vec3::new(-0.05, 0.0, 0.0), 0.05, 1.5, 0);
    p.push(Vec3::new(0.05, 0.0, 0.0), 0.05, 1.5, 0);
    p.velocity[0] = Vec3::new(0.5, 0.0, 0.0);
    p.velocity[1] = Vec3::new(-0.5, 0.0, 0.0);
    // soft spring: the overlap peaks at v sqrt(m*/k) = 18 % of a radius, between the 3 % warning and the
    // 20 % stop thresholds
    let l = law("[contact.normal]\nmodel = \"hooke\"\nstiffness = 5.0\n");
    let mut sim = Simulation::new(
        p,
        PairTable::single("g", l),
        Vec::new(),
        Boundary::default(),
        1e-4,
        0.01,
    );
    sim.run(3000).unwrap();
    assert!(sim.stats.overlap_warnings > 0);
}

/// The shipped models' lane loops (`apply` on a chunk) give bit for bit what their per-contact
/// methods give, for sticking and sliding springs, fresh (zero) and loaded histories, both cap
/// choices and every normal/damping model.
#[test]
fn lane_loops_match_the_per_contact_methods_bit_for_bit() {
    let laws = [
        "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.damping]\nmodel = \"restitution\"\ncoefficient = 0.5\n[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 40.0\n[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = 2.0e4\nfriction = 0.5\ndamping = 0.1\n[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.1\ndamping_ratio = 0.3\n",
        "[contact.normal]\nmodel = \"hooke\"\nstiffness = 1.0e4\n[contact.damping]\nmodel = \"linear-dashpot\"\ncoefficient = 0.2\n[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 5.0\n[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = 5.0e3\nfriction = 0.3\ncap = \"repulsive\"\n[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.2\nstiffness = 0.05\ncap = \"repulsive\"\n",
    ];
    let mut s: u64 = 7;
    let mut uniform = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for text in laws {
        let l = law(text);
        let mut chunk = ContactChunk::boxed();
        let mut works = Vec::new();
        let mut springs = Vec::new();
        for k in 0..LANES {
            let n = Vec3::new(uniform(), uniform(), uniform()).normalize();
            let mut w = pressed_contact(
                1e-4 + 1e-3 * (uniform() + 0.5),
                Vec3::new(uniform(), uniform(), uniform()) * 0.2,
                Vec3::new(uniform(), uniform(), uniform()) * 5.0,
            );
            w.normal = n;
            w.overlap_rate = uniform();
            // a quarter fresh, the rest loaded (some far past the caps)
            let big = if k % 3 == 0 { 1e2 } else { 1e-3 };
            let h = if k % 4 == 0 {
                ContactHistory::default()
            } else {
                ContactHistory {
                    tangential: Vec3::new(uniform(), uniform(), uniform()) * big,
                    rolling: Vec3::new(uniform(), uniform(), uniform()) * big,
                    ..Default::default()
                }
            };
            chunk.set_geometry(k, &w);
            chunk.set_history(k, &h);
            works.push(w);
            springs.push(h);
        }
        chunk.len = LANES;
        l.evaluate_chunk(&mut chunk, 1e-4);
        for k in 0..LANES {
            let (w, h) = (&mut works[k], &mut springs[k]);
            let (f, st) = l.normal.elastic(w.overlap, w);
            (w.elastic, w.stiffness) = (f, st);
            w.damping = l.damping.as_ref().unwrap().force(w);
            w.repulsive = (w.elastic + w.damping).max(0.0);
            w.cohesion = l.cohesion.as_ref().unwrap().force(w);
            l.tangential.as_ref().unwrap().update(w, h, 1e-4);
            l.rolling.as_ref().unwrap().update(w, h, 1e-4);
            let lane = chunk.work(k);
            let bits = |v: &Vec3| v.map(f64::to_bits);
            assert_eq!(
                [w.elastic, w.stiffness, w.damping, w.repulsive, w.cohesion].map(f64::to_bits),
                [
                    lane.elastic,
                    lane.stiffness,
                    lane.damping,
                    lane.repulsive,
                    lane.cohesion
                ]
                .map(f64::to_bits),
                "normal slots, lane {k}"
            );
            assert_eq!(
                bits(&w.tangential),
                bits(&lane.tangential),
                "friction, lane {k}"
            );
            assert_eq!(bits(&w.rolling), bits(&lane.rolling), "rolling, lane {k}");
            let hl = chunk.history(k);
            assert_eq!(
                bits(&h.tangential),
                bits(&hl.tangential),
                "spring, lane {k}"
            );
            assert_eq!(
                bits(&h.rolling),
                bits(&hl.rolling),
                "rolling spring, lane {k}"
            );
        }
    }
}

/// `run(n)` fuses each step's closing kick with the next step's opening kick and drift; it
/// must give bit for bit what n calls of `advance()` give (list rebuilds included).
#[test]
fn run_matches_repeated_advance_bit_for_bit() {
    let mut fused = cloud_simulation(400);
    let mut stepped = cloud_simulation(400);
    fused.run(600).unwrap();
    for _ in 0..600 {
        stepped.advance().unwrap();
    }
    assert!(
        fused.neighbors.builds > 1,
        "the run should rebuild its list"
    );
    assert_eq!(fused.step, stepped.step);
    assert!(
        fused.particles.position == stepped.particles.position
            && fused.particles.velocity == stepped.particles.velocity
            && fused.particles.spin == stepped.particles.spin,
        "run(n) and n x advance() differ"
    );
}

/// The pair list holds every pair within reach once, in the order (block of i, law, i, j),
/// with groups of one block and one law, cross lists of exactly the pairs whose j lies in a
/// later block, and springs that follow their pairs through a rebuild; for two materials with
/// three laws (core, shell, interface).
#[test]
fn pair_list_order_cross_lists_and_carried_springs() {
    use talus::core::dem::neighbor::{NeighborList, block_of};
    let n = 2 * GRAIN_BLOCK + 400;
    let cloud = random_cloud(n, 5);
    let mut p = Particles::default();
    // a dense random packing: positions spread over a box about 11 grain diameters wide
    for k in 0..n {
        p.push(cloud.position[k] * 0.35, 0.03, 1.0, (k % 3 == 0) as u16);
    }
    let hooke = || law("[contact.normal]\nmodel = \"hooke\"\nstiffness = 1.0\n");
    let table = PairTable {
        materials: vec!["shell".into(), "core".into()],
        laws: vec![hooke(), hooke(), hooke()],
        law_index: vec![0, 2, 2, 1],
    };
    let law_of = |(i, j): (u32, u32)| table.law_of(p.material[i as usize], p.material[j as usize]);
    let skin = 0.004;
    // every pair within reach, once: in open space, and in a box periodic in x and y
    let periodic = Boundary {
        periodic: [Some([-0.3, 0.3]), Some([-0.3, 0.3]), None],
        walls: Vec::new(),
        strain_rate: None,
    };
    let mut wrapped = p.clone();
    wrapped.position.iter_mut().for_each(|x| periodic.wrap(x));
    for (b, q) in [(&periodic, &wrapped), (&Boundary::default(), &p)] {
        let mut list = NeighborList::new(skin);
        list.build(q, b, &table, &[]);
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = q.radius[i] + q.radius[j] + skin;
                if b.displacement(&q.position[i], &q.position[j])
                    .norm_squared()
                    < reach * reach
                {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let mut listed = list.pairs.clone();
        listed.sort_unstable();
        assert_eq!(listed, brute);
        assert!(
            brute.len() > 2 * n,
            "a dense packing: {} pairs",
            brute.len()
        );
    }
    let b = Boundary::default();
    let mut list = NeighborList::new(skin);
    let history = list.build(&p, &b, &table, &[]);
    let brute = list.pairs.clone();
    assert!(
        brute.len() > 2 * n,
        "a dense packing: {} pairs",
        brute.len()
    );
    // the order, the groups and the blocks' groups
    let key = |q: (u32, u32)| (block_of(q.0), law_of(q), q.0, q.1);
    assert!(list.pairs.windows(2).all(|w| key(w[0]) < key(w[1])));
    let mut next = 0;
    for (g, &(s, e, l)) in list.groups.iter().enumerate() {
        assert!(s == next && s < e);
        next = e;
        let blk = block_of(list.pairs[s].0);
        assert!(
            list.pairs[s..e]
                .iter()
                .all(|&q| block_of(q.0) == blk && law_of(q) == l)
        );
        let bg = &list.block_groups;
        assert!(bg[blk] as usize <= g && g < bg[blk + 1] as usize);
    }
    assert_eq!(next, list.pairs.len());
    assert!(list.is_indexed(n));
    // cross lists
    let mut expected: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, &(i, j)) in list.pairs.iter().enumerate() {
        if block_of(i) != block_of(j) {
            expected[j as usize].push(k as u32);
        }
    }
    assert!(expected.iter().any(|c| !c.is_empty()));
    for (g, want) in expected.iter().enumerate() {
        let got = &list.cross[list.cross_start[g] as usize..list.cross_start[g + 1] as usize];
        assert_eq!(got, want.as_slice(), "cross list of grain {g}");
    }
    for (k, &slot) in list.cross_slot.iter().enumerate() {
        let (i, j) = list.pairs[k];
        if block_of(i) == block_of(j) {
            assert_eq!(slot, u32::MAX, "pair {k} within a block");
        } else {
            assert_eq!(list.cross[slot as usize], k as u32, "slot of pair {k}");
        }
    }
    // a build installs the same layout as putting its pairs in order from scratch
    let mut again = list.clone();
    assert_eq!(
        again.canonicalize(&p, &table),
        (0..list.pairs.len()).collect::<Vec<_>>()
    );
    assert_eq!(again, list, "a built list and its canonical layout");
    // springs tagged by their pair survive a rebuild after the grains moved a little
    let tag = |(i, j): (u32, u32)| ContactHistory {
        tangential: Vec3::new(i as f64, j as f64, 1.0),
        rolling: Vec3::zeros(),
        ..Default::default()
    };
    assert_eq!(history.len(), list.pairs.len());
    let tagged: Vec<ContactHistory> = list.pairs.iter().map(|&q| tag(q)).collect();
    let old: std::collections::HashSet<(u32, u32)> = list.pairs.iter().cloned().collect();
    let mut moved = p.clone();
    for (k, x) in moved.position.iter_mut().enumerate() {
        x.x += 0.003 * ((k % 7) as f64 / 7.0 - 0.5);
    }
    let carried = list.build(&moved, &b, &table, &tagged);
    let mut kept = 0;
    for (k, &q) in list.pairs.iter().enumerate() {
        if old.contains(&q) {
            assert_eq!(carried[k], tag(q), "spring of pair {q:?}");
            kept += 1;
        } else {
            assert_eq!(carried[k], ContactHistory::default());
        }
    }
    assert!(kept > list.pairs.len() / 2 && kept < list.pairs.len() + old.len());
    // a thread team splits the search and the layout but builds the same list with the same
    // springs, in open space and in the periodic box
    for (bd, q) in [(&periodic, &wrapped), (&b, &moved)] {
        let mut alone = NeighborList::new(skin);
        alone.build(q, bd, &table, &[]);
        let springs: Vec<ContactHistory> = alone.pairs.iter().map(|&q| tag(q)).collect();
        let mut jiggled = q.clone();
        jiggled.position.iter_mut().for_each(|x| x.y += 0.002);
        let mut single = alone.clone();
        let expected = single.build(&jiggled, bd, &table, &springs);
        for size in [2, 3] {
            let mut shared = alone.clone();
            let got = shared.build_threaded(&jiggled, bd, &table, &springs, size);
            assert_eq!(shared, single, "list built by a team of {size}");
            assert_eq!(got, expected, "springs carried by a team of {size}");
        }
    }
}

/// The space-filling order is a permutation that puts consecutive grains close together.
#[test]
fn spatial_order_is_a_local_permutation() {
    let p = random_cloud(3000, 9);
    let order = p.spatial_order();
    let mut seen = order.clone();
    seen.sort_unstable();
    assert_eq!(seen, (0..3000).collect::<Vec<_>>());
    let sorted = p.permuted(&order);
    assert_eq!(sorted.position[10], p.position[order[10]]);
    let mean_step = |q: &Particles| {
        q.position
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum::<f64>()
            / 2999.0
    };
    assert!(
        mean_step(&sorted) < 0.25 * mean_step(&p),
        "{} vs {}",
        mean_step(&sorted),
        mean_step(&p)
    );
}

/// A Sánchez-Scheeres pull is a constant force F_c while the spheres overlap, so an undamped
/// impact with it conserves energy: e = 1 exactly. At V = 0.01 with σ_yy = 10 the pull's
/// impulse in one step of contact time / 400 is about 17 % of m* V: the step that straddles
/// touch or separation decides the outcome (measured: e between 0.85 and 0.99 for steps of
/// 8.5e-6 to 2e-5). The default step bounds that impulse; at several speeds e = 1 within 1 %.
#[test]
fn a_slow_cohesive_impact_is_resolved_by_the_default_step() {
    let cohesive = "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 10.0\n";
    for v in [0.01, 0.013, 0.02] {
        let s = setup(v);
        let r = collide(law(cohesive), &s).unwrap();
        assert!(r.separated, "{r:?}");
        assert!((r.restitution - 1.0).abs() < 0.01, "v {v}: {r:?}");
        let f = reference_head_on(&law(cohesive), m_eff(&s), 0.5 * s.radius, s.speed);
        let t = f.contact_time.unwrap();
        assert!(
            (r.contact_time.unwrap() - t).abs() < 0.01 * t,
            "{r:?} against {f:?}"
        );
        // the step is set by the pull, far below the elastic contact's
        let elastic = collide(law(HERTZ_ELASTIC), &s).unwrap();
        assert!(r.dt < 0.1 * elastic.dt, "{} against {}", r.dt, elastic.dt);
    }
}

/// Equal and opposite spins W about z roll the spheres on each other without sliding. A
/// rolling slot at its limit (spring-limit, Ai et al. 2011 type C) applies μ_r R* F_n to each,
/// so over the impact each spin falls by μ_r R* J / I with J = m* (1 + e) V the normal impulse
/// and I = (2/5) m a²: 1.25 μ_r V / a for equal elastic spheres (R* = a/2). Without a rolling
/// slot the spins are unchanged to the bit.
#[test]
fn rolling_resistance_at_its_limit_removes_the_closed_form_spin() {
    let rolling = "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.1\ndamping_ratio = 0.0\n";
    let spin = 100.0;
    let s = CollisionSetup {
        spin,
        record: true,
        ..setup(1.0)
    };
    let r = collide(law(rolling), &s).unwrap();
    let expected = 1.25 * 0.1 * s.speed / s.radius;
    let drop = spin - r.spins_after[0];
    assert!(
        (drop - expected).abs() < 1e-6 * expected,
        "{drop} against {expected}"
    );
    assert_eq!(r.spins_after[0], -r.spins_after[1]);
    assert!((r.restitution - 1.0).abs() < 1e-3, "{r:?}");
    let free = collide(law(HERTZ_ELASTIC), &s).unwrap();
    assert_eq!(free.spins_after, [spin, -spin]);
    // the time series: one row per step, its deepest overlap the reported one (to the peak
    // interpolation), the spin falling monotonically while in contact
    assert_eq!(r.series.len() as u64, r.steps);
    let deepest = r.series.iter().map(|x| x.overlap).fold(0.0, f64::max);
    assert!((deepest - r.max_overlap).abs() < 1e-3 * r.max_overlap);
    assert!(r.series.windows(2).all(|w| w[1].spin[0] <= w[0].spin[0]));
}

/// The step limits of a linear spring-dashpot are the central-difference stability bound
/// 2/ω (√(1+ζ²) − ζ) × STABILITY_FRACTION, with ω = √(k/m*) for the normal spring and
/// √(k_t/(2/7 m*)) for the tangential one; the contact limit is the half period π/ω / 5.
#[test]
fn step_limits_are_the_stability_bounds_of_the_springs() {
    use talus::core::dem::step_limit::{
        MIN_STEPS_PER_CONTACT, PairScale, STABILITY_FRACTION, StepLimits,
    };
    let (k, c, k_t) = (1.0e3, 0.3, 400.0);
    let law = law(&format!(
        "{HOOKE_DASHPOT}[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = {k_t}\nfriction = 0.5\n"
    ));
    let pair = PairScale::equal_spheres(0.05, 1.5, 0.1, 1e-4);
    let lim = StepLimits::of(&law, &pair);
    let m = pair.mass;
    let bound = |k: f64, c: f64, m: f64| {
        let (w, z) = ((k / m).sqrt(), c / (2.0 * (k * m).sqrt()));
        STABILITY_FRACTION * 2.0 / w * ((1.0 + z * z).sqrt() - z)
    };
    assert!((lim.normal / bound(k, c, m) - 1.0).abs() < 1e-6, "{lim:?}");
    assert!(
        (lim.tangential / bound(k_t, 0.0, 2.0 / 7.0 * m) - 1.0).abs() < 1e-6,
        "{lim:?}"
    );
    assert!(lim.rolling.is_infinite());
    let half_period = std::f64::consts::PI * (m / k).sqrt();
    assert!(
        (lim.contact * MIN_STEPS_PER_CONTACT / half_period - 1.0).abs() < 0.05,
        "{lim:?}"
    );
    assert!(lim.check(0.9 * lim.binding().0).is_ok());
    let e = lim.check(1.1 * lim.binding().0).unwrap_err();
    assert!(e.contains("does not resolve"), "{e}");
}

/// The probe refuses what it cannot resolve instead of printing it (issue: restitution 2.05
/// at radius 1e-3, spheres passing through each other at 1e6, NaN at dt 1e-300): a user step
/// beyond the law's limits, a step so small that the impact would take more than
/// `MAX_PROBE_STEPS`, and any impact that creates energy.
#[test]
fn the_probe_refuses_unresolved_impacts() {
    use talus::core::dem::step_limit::{PairScale, StepLimits};
    let s = setup(0.1);
    let hd = law(HERTZ_DASHPOT);
    let deepest = reference_head_on(&hd, m_eff(&s), 0.5 * s.radius, s.speed).max_overlap;
    let pair = PairScale::equal_spheres(s.radius, s.density, s.speed, deepest);
    let limit = StepLimits::of(&hd, &pair).binding().0;
    let too_long = collide(
        law(HERTZ_DASHPOT),
        &CollisionSetup {
            dt: Some(3.0 * limit),
            ..s
        },
    );
    let e = too_long.expect_err("an unresolved step").to_string();
    assert!(e.contains("does not resolve"), "{e}");
    let tiny = collide(
        law(HERTZ_DASHPOT),
        &CollisionSetup {
            dt: Some(1e-300),
            ..s
        },
    );
    let e = tiny.expect_err("a step too small to finish").to_string();
    assert!(e.contains("steps"), "{e}");
    // a micron grain on this dashpot is damped on a time 1e8 times shorter than its contact
    let micron = collide(
        law(HERTZ_DASHPOT),
        &CollisionSetup {
            radius: 1e-6,
            speed: 1.0,
            ..s
        },
    );
    let e = micron.expect_err("an overdamped micron grain").to_string();
    assert!(e.contains("normal spring-dashpot"), "{e}");
    // at 1e6 the exact Hertz overlap is hundreds of radii: no soft-sphere impact at all
    let fast = collide(law(HERTZ_DASHPOT), &CollisionSetup { speed: 1e6, ..s });
    let e = fast
        .expect_err("an impact deeper than the spheres")
        .to_string();
    assert!(e.contains("radii"), "{e}");
    // the default step resolves small grains and fast impacts alike
    for (radius, speed) in [(1e-3, 1.0), (0.05, 10.0)] {
        let r = collide(law(HERTZ_DASHPOT), &CollisionSetup { radius, speed, ..s })
            .unwrap_or_else(|e| panic!("radius {radius}, speed {speed}: {e}"));
        assert!(
            r.restitution.is_finite() && r.restitution <= 1.0 + 1e-9,
            "radius {radius}, speed {speed}: {r:?}"
        );
        assert!(r.max_overlap > 0.0, "{r:?}");
    }
}

/// A companion on a circular orbit of radius `distance` and angular rate `rate` in the x-y
/// plane, pulling every grain as a point mass `gm` (a tide that turns with time).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct OrbitingCompanion {
    gm: f64,
    distance: f64,
    rate: f64,
}

impl OrbitingCompanion {
    fn position(&self, t: f64) -> Vec3 {
        Vec3::new((self.rate * t).cos(), (self.rate * t).sin(), 0.0) * self.distance
    }
}

#[typetag::serde(name = "test-orbiting-companion")]
impl Field for OrbitingCompanion {
    fn accelerations(&self, time: f64, p: &Particles, acc: &mut [Vec3]) {
        let c = self.position(time);
        for (a, x) in acc.iter_mut().zip(&p.position) {
            let d = c - x;
            *a = d * (self.gm / d.norm().powi(3));
        }
    }
}

/// A field sees the simulated time: a grain at the centre of a companion's orbit is pulled
/// towards where the companion is now, a = (GM/D²)(cos Ωt, sin Ωt, 0), so its velocity follows
/// v(t) = (GM/(D²Ω)) (sin Ωt, 1 − cos Ωt, 0) (a field blind to time would pull it along +x only).
#[test]
fn a_field_follows_the_time_an_orbiting_companion_turns() {
    let companion = OrbitingCompanion {
        gm: 1.0,
        distance: 1.0e3,
        rate: 2.0,
    };
    let mut p = Particles::default();
    p.push(Vec3::zeros(), 0.01, 1.0, 0);
    let fields: Vec<Box<dyn Field>> = vec![Box::new(companion)];
    let dt = 1e-4;
    let mut sim = Simulation::new(
        p,
        PairTable::single("m", law(HERTZ_ELASTIC)),
        fields,
        Boundary::default(),
        dt,
        1e-3,
    );
    let t = 1.0;
    sim.run((t / dt).round() as u64).unwrap();
    let scale = 1.0 / (1.0e6 * 2.0);
    let want = Vec3::new((2.0 * t).sin(), 1.0 - (2.0 * t).cos(), 0.0) * scale;
    let got = sim.particles.velocity[0];
    assert!(
        (got - want).norm() < 1e-4 * want.norm(),
        "velocity {got:?}, expected {want:?}"
    );
}
