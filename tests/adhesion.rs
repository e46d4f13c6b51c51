//! Adhesive contacts through the engine: JKR and DMT against their closed forms (pull-off
//! force, the gap at break, the energy of the loading-unloading loop, the energy an impact
//! loses), and the per-contact memory slots may keep.

use std::f64::consts::PI;
use talus::core::dem::boundary::Boundary;
use talus::core::dem::config::{PairTable, build_contact_law};
use talus::core::dem::contact::{
    CohesionModel, ContactLaw, ContactWork, MEMORY_CAPACITY, NormalModel, Slots,
};
use talus::core::dem::particles::{Particles, Vec3};
use talus::core::dem::probe::{CollisionSetup, collide};
use talus::core::dem::pull::{PullSetup, pull};
use talus::core::dem::simulation::Simulation;
use talus::plugins::contact::hertz::Hertz;

const STIFFNESS: f64 = 1.0e5;
const WORK: f64 = 0.05;
const RADIUS: f64 = 0.05;
const DENSITY: f64 = 1.0;

fn law(cohesion: &str) -> ContactLaw {
    let text = format!(
        "[contact.normal]\nmodel = \"hertz\"\nstiffness = {STIFFNESS:e}\n[contact.cohesion]\n{cohesion}\n"
    );
    let t: toml::Table = text.parse().unwrap();
    build_contact_law(t["contact"].as_table().unwrap(), "contact").unwrap_or_else(|e| panic!("{e}"))
}

fn jkr() -> ContactLaw {
    law(&format!("model = \"jkr\"\nwork_of_adhesion = {WORK}"))
}

/// R* of two equal spheres.
const R_EFF: f64 = 0.5 * RADIUS;

/// A² = (2πW R*²/E*)^{2/3} with E* = 3 k_n / (4 √R*): the squared JKR radius at zero overlap.
fn jkr_a2() -> f64 {
    let e_star = 3.0 * STIFFNESS / (4.0 * R_EFF.sqrt());
    (2.0 * PI * WORK * R_EFF * R_EFF / e_star).powf(2.0 / 3.0)
}

/// t_c = 4^{−1/3}, where a JKR contact breaks under imposed separation.
fn t_c() -> f64 {
    4f64.powf(-1.0 / 3.0)
}

/// Energy of the JKR loop: −∫ F dξ over the neck, from the break to zero overlap. With
/// ξ = (A²/R*)(t⁴ − t) and F = πWR*((8/3)t⁶ − 4t³), −∫_{t_c}^{1} F (dξ/dt) dt
/// = −πWA² ∫ (32/3 t⁹ − 56/3 t⁶ + 4t³) dt = πWA² [9/15 + P(t_c)],
/// P(t) = (16/15)t¹⁰ − (8/3)t⁷ + t⁴.
fn jkr_loop_energy() -> f64 {
    let t = t_c();
    let p = 16.0 / 15.0 * t.powi(10) - 8.0 / 3.0 * t.powi(7) + t.powi(4);
    PI * WORK * jkr_a2() * (9.0 / 15.0 + p)
}

fn cycle(law: ContactLaw, steps: usize) -> talus::core::dem::pull::PullResult {
    let s = PullSetup {
        radius: RADIUS,
        density: DENSITY,
        depth: 1e-4,
        steps,
    };
    pull(law, &s).unwrap()
}

#[test]
fn jkr_pull_cycle_matches_the_closed_forms() {
    let steps = 100_000;
    let r = cycle(jkr(), steps);
    let f_c = PI * WORK * R_EFF;
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // the largest pull under displacement control is the pull-off force (3/2)πWR*
    assert!(
        rel(r.max_attraction, 1.5 * f_c) < 1e-6,
        "{}",
        r.max_attraction
    );
    // the contact forms at touch with F = −(4/3)πWR* (the first step past touch, ξ ≲ 1.2e-9)
    assert!(
        rel(r.force_at_formation, -4.0 / 3.0 * f_c) < 1e-3,
        "{}",
        r.force_at_formation
    );
    // it breaks at the gap 3 a_c²/R* = 3 t_c⁴ A²/R*, found within one step
    let gap = 3.0 * t_c().powi(4) * jkr_a2() / R_EFF;
    let step = (1e-4 + 2.0 * gap) / steps as f64;
    let at = r.break_overlap.expect("the contact breaks");
    assert!(
        (at + gap).abs() < step,
        "break at {at:e}, expected {:e}",
        -gap
    );
    // the force just before the break tends to −(5/6)πWR* (as the root of the gap to it)
    assert!(
        rel(r.force_at_break, -5.0 / 6.0 * f_c) < 0.02,
        "{}",
        r.force_at_break
    );
    // the loop's energy: the elastic branch is reversible, the neck is not
    assert!(
        rel(r.dissipated, jkr_loop_energy()) < 2e-3,
        "{} vs {}",
        r.dissipated,
        jkr_loop_energy()
    );
}

#[test]
fn jkr_impact_loses_exactly_the_loop_energy() {
    let m_eff = 0.5 * DENSITY * 4.0 / 3.0 * PI * RADIUS.powi(3);
    let loss = jkr_loop_energy();
    // the speed at which the kinetic energy ½ m* V² equals the loop's energy
    let sticking = (2.0 * loss / m_eff).sqrt();
    let impact = |speed: f64| {
        let s = CollisionSetup {
            radius: RADIUS,
            density: DENSITY,
            speed,
            angle_deg: 0.0,
            dt: None,
            spin: 0.0,
            record: false,
        };
        collide(jkr(), &s).unwrap()
    };
    assert!(
        !impact(0.9 * sticking).separated,
        "below the loop energy the spheres stick"
    );
    for factor in [1.5, 4.0] {
        let v = factor * sticking;
        let r = impact(v);
        let expected = (1.0 - loss / (0.5 * m_eff * v * v)).sqrt();
        assert!(
            (r.restitution - expected).abs() < 2e-3,
            "V = {v:e}: e = {} expected {expected}",
            r.restitution
        );
    }
}

#[test]
fn dmt_pulls_2_pi_w_r_and_has_no_loop() {
    let r = cycle(
        law(&format!("model = \"dmt\"\nwork_of_adhesion = {WORK}")),
        20_000,
    );
    let pull_off = 2.0 * PI * WORK * R_EFF;
    // the last step before the break is within 6e-9 of touch, where Hertz adds k ξ^{3/2}
    assert!(
        (r.max_attraction - pull_off).abs() < 1e-4 * pull_off,
        "{} vs {pull_off}",
        r.max_attraction
    );
    assert!(
        r.break_overlap.expect("breaks").abs() < 1e-8,
        "DMT breaks at touch"
    );
    // the paths in and out coincide: only the step straddling touch adds a sliver
    assert!(
        r.dissipated.abs() < 1e-3 * pull_off * 1e-4,
        "{}",
        r.dissipated
    );
}

#[test]
fn jkr_needs_a_hertz_normal_slot() {
    let text = "[contact.normal]\nmodel = \"hooke\"\nstiffness = 1e3\n[contact.cohesion]\nmodel = \"jkr\"\nwork_of_adhesion = 0.05\n";
    let t: toml::Table = text.parse().unwrap();
    let e = build_contact_law(t["contact"].as_table().unwrap(), "contact").unwrap_err();
    assert!(e.to_string().contains("hertz"), "{e}");
}

/// A cohesion slot that counts, in its memory, how many times its contact was evaluated
/// (and pulls nothing).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Counting {
    rows: usize,
}

#[typetag::serde(name = "test-counting")]
impl CohesionModel for Counting {
    fn force(&self, _w: &ContactWork) -> f64 {
        0.0
    }
    fn memory_len(&self) -> usize {
        self.rows
    }
    fn force_with_memory(&self, _w: &ContactWork, memory: &mut [f64]) -> f64 {
        memory[self.rows - 1] += 1.0;
        0.0
    }
}

fn counting_law(rows: usize) -> Result<ContactLaw, String> {
    let normal: Box<dyn NormalModel> = Box::new(Hertz {
        stiffness: STIFFNESS,
    });
    ContactLaw::new(Slots {
        cohesion: Some(Box::new(Counting { rows })),
        ..Slots::normal(normal)
    })
}

/// Two grains overlapping by `overlap` along x, shifted by `shift`, at rest.
fn place(sim: &mut Simulation, overlap: f64, shift: f64) {
    let half = RADIUS - 0.5 * overlap;
    sim.particles.position[0] = Vec3::new(shift - half, 0.0, 0.0);
    sim.particles.position[1] = Vec3::new(shift + half, 0.0, 0.0);
}

#[test]
fn slot_memory_lives_as_long_as_the_contact() {
    let mut p = Particles::default();
    p.push(Vec3::zeros(), RADIUS, DENSITY, 0);
    p.push(Vec3::zeros(), RADIUS, DENSITY, 0);
    let law = counting_law(2).unwrap();
    let table = PairTable::single("m", law);
    let mut sim = Simulation::new(
        p,
        table,
        Vec::new(),
        Boundary::default(),
        1e-6,
        0.2 * RADIUS,
    );
    let count = |sim: &Simulation| sim.histories()[0].memory[1];
    place(&mut sim, 1e-4, 0.0);
    for k in 1..=5 {
        sim.compute_forces().unwrap();
        assert_eq!(count(&sim), k as f64);
    }
    assert_eq!(
        sim.histories()[0].memory[0],
        0.0,
        "row 0 is not this slot's to write"
    );
    // moved by several skins together: the list is rebuilt, the contact and its memory go on
    let builds = sim.timers.list_build_count;
    place(&mut sim, 1e-4, 3.0 * RADIUS);
    sim.compute_forces().unwrap();
    assert!(sim.timers.list_build_count > builds, "the list was rebuilt");
    assert_eq!(count(&sim), 6.0);
    // apart: the contact opens and forgets; touching again starts afresh
    place(&mut sim, -1e-3, 3.0 * RADIUS);
    sim.compute_forces().unwrap();
    assert_eq!(count(&sim), 0.0);
    place(&mut sim, 1e-4, 3.0 * RADIUS);
    sim.compute_forces().unwrap();
    assert_eq!(count(&sim), 1.0);
}

#[test]
fn slot_memory_beyond_capacity_is_refused() {
    assert!(counting_law(MEMORY_CAPACITY).is_ok());
    let e = counting_law(MEMORY_CAPACITY + 1).unwrap_err();
    assert!(e.contains("at most"), "{e}");
}

#[test]
fn jkr_without_adhesion_is_hertz() {
    let r = cycle(law("model = \"jkr\"\nwork_of_adhesion = 0.0"), 2_000);
    assert_eq!(r.max_attraction, 0.0);
    assert!(r.break_overlap.expect("breaks").abs() < 1e-7);
    let hertz = cycle(law("model = \"dmt\"\nwork_of_adhesion = 0.0"), 2_000);
    let same = r
        .series
        .iter()
        .zip(&hertz.series)
        .all(|(a, b)| a.normal_force == b.normal_force);
    assert!(same, "W = 0 gives Hertz's force at every step");
}

/// A hysteretic normal spring (Walton & Braun 1986): loading F = k₁ξ, unloading and
/// reloading F = k₂(ξ − ξ₀) with ξ₀ = ξ_max (1 − k₁/k₂), ξ_max kept in the contact's memory.
/// Its head-on restitution is e = √(k₁/k₂).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Hysteretic {
    loading: f64,
    unloading: f64,
}

#[typetag::serde(name = "test-hysteretic")]
impl NormalModel for Hysteretic {
    fn elastic(&self, overlap: f64, _w: &ContactWork) -> (f64, f64) {
        (self.loading * overlap, self.loading)
    }
    fn contact_time(&self, m_eff: f64, _r_eff: f64, _speed: f64) -> f64 {
        PI * (m_eff / self.loading).sqrt()
    }
    fn memory_len(&self) -> usize {
        1
    }
    fn elastic_with_memory(
        &self,
        overlap: f64,
        _w: &ContactWork,
        memory: &mut [f64],
    ) -> (f64, f64) {
        memory[0] = memory[0].max(overlap);
        let xi0 = memory[0] * (1.0 - self.loading / self.unloading);
        let unloading = (self.unloading * (overlap - xi0)).max(0.0);
        let force = (self.loading * overlap).min(unloading);
        let stiffness = if force < self.loading * overlap {
            self.unloading
        } else {
            self.loading
        };
        (force.max(0.0), stiffness)
    }
}

/// `probe collision`'s exact reference follows a law with memory through the contact, as
/// the engine does: both give the hysteretic spring's e = √(k₁/k₂) (an integration that
/// forgot the memory would find the loading spring's e = 1).
#[test]
fn the_collision_reference_carries_a_laws_memory() {
    let (k1, k2) = (1.0e3, 4.0e3);
    let law = ContactLaw::new(Slots::normal(Box::new(Hysteretic {
        loading: k1,
        unloading: k2,
    })))
    .unwrap();
    let m = DENSITY * 4.0 / 3.0 * PI * RADIUS.powi(3);
    let reference = talus::core::dem::probe::reference_head_on(&law, 0.5 * m, R_EFF, 0.01);
    let expected = (k1 / k2).sqrt();
    assert!(
        (reference.restitution - expected).abs() < 1e-3,
        "reference e {} vs {expected}",
        reference.restitution
    );
    let s = CollisionSetup {
        radius: RADIUS,
        density: DENSITY,
        speed: 0.01,
        angle_deg: 0.0,
        dt: None,
        spin: 0.0,
        record: false,
    };
    let engine = collide(law, &s).unwrap();
    assert!(
        (engine.restitution - expected).abs() < 1e-2,
        "engine e {} vs {expected}",
        engine.restitution
    );
}
