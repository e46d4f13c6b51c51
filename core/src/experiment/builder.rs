//! Aggregate builder (HSS15 §3): a random cloud of frictionless, cohesionless grains collapses
//! under its own gravity inside a rigid spherical wall that shrinks to the body radius; the
//! aggregate settles (first with, then without the wall) and is quenched to rest.

use super::config::{AggregateSpec, ContactSpec, TimeSpec};
use super::measure::{body_state, coordination_number, main_body};
use super::scaling::{hertz_half_period, hertz_impact, hertz_stiffness_for_overlap};
use crate::dem::boundary::{Boundary, Wall};
use crate::dem::config::{PairTable, build_contact_law};
use crate::dem::field::Field;
use crate::dem::particles::{Particles, Vec3};
use crate::dem::simulation::{EngineError, Simulation};
use std::f64::consts::PI;

/// Quantities derived from the specs before anything runs, recorded with the results.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Derived {
    /// Smallest grain radius.
    pub min_radius: f64,
    /// Largest grain radius.
    pub max_radius: f64,
    /// Mean grain radius.
    pub mean_radius: f64,
    /// Grain density (so that the bulk density is 1 at the guessed porosity).
    pub grain_density: f64,
    /// Hertz k_n.
    pub k_n: f64,
    /// Linearised normal stiffness at the target overlap, 1.5 k_n sqrt(δ a).
    pub k_linear: f64,
    /// Tangential stiffness.
    pub k_t: f64,
    /// Time step.
    pub dt: f64,
}

/// Grain sizes, stiffness and time step from the specs. With N grains of radii uniform in
/// [q r, r] filling the unit sphere at porosity ε: N ⟨a³⟩ = 1 − ε, ⟨a³⟩ = r³ (1 − q⁴) / (4 (1 − q)).
pub fn derive(a: &AggregateSpec, c: &ContactSpec, t: &TimeSpec) -> Derived {
    let q = a.radius_ratio;
    let eps = a.porosity_guess;
    let mean_cube = if (1.0 - q).abs() < 1e-12 {
        1.0
    } else {
        (1.0 - q.powi(4)) / (4.0 * (1.0 - q))
    };
    let max_radius = ((1.0 - eps) / (a.particles as f64 * mean_cube)).cbrt();
    let min_radius = q * max_radius;
    let mean_radius = 0.5 * (min_radius + max_radius);
    let grain_density = 1.0 / (1.0 - eps);
    let k_n = hertz_stiffness_for_overlap(mean_radius, a.overlap_target, eps, a.coordination_guess);
    let overlap = a.overlap_target * mean_radius;
    let k_linear = 1.5 * k_n * overlap.sqrt();
    let m_eff = 0.5 * grain_density * 4.0 / 3.0 * PI * min_radius.powi(3);
    let static_half = hertz_half_period(k_n, overlap, m_eff);
    let (_, impact) = hertz_impact(k_n, m_eff, t.impact_speed);
    Derived {
        min_radius,
        max_radius,
        mean_radius,
        grain_density,
        k_n,
        k_linear,
        k_t: c.tangential_ratio * k_linear,
        dt: static_half.min(impact) / t.steps_per_contact,
    }
}

/// The spin-up's time step: the shortest, over the laws of `table`, of the half period of the
/// normal spring linearised at the target overlap, π sqrt(m*/k_lin), and of an elastic head-on
/// impact at `time.impact_speed` ([`crate::dem::contact::NormalModel::contact_time`]), for two of the smallest
/// grains, divided by `time.steps_per_contact`. For the overlap-targeted Hertz law this is
/// the build's step [`Derived::dt`], to the bit.
pub fn law_time_step(
    table: &PairTable,
    d: &Derived,
    auto: &super::contact_spec::AutoInputs,
    time: &TimeSpec,
) -> f64 {
    let m_eff = 0.5 * d.grain_density * 4.0 / 3.0 * PI * d.min_radius.powi(3);
    let r_eff = 0.5 * d.min_radius;
    table
        .laws
        .iter()
        .map(|law| {
            let k_lin = auto.linear_stiffness(law.normal.as_ref());
            let static_half = PI * (m_eff / k_lin).sqrt();
            let impact = law.normal.contact_time(m_eff, r_eff, time.impact_speed);
            static_half.min(impact)
        })
        .fold(f64::INFINITY, f64::min)
        / time.steps_per_contact
}

/// Check `dt` against the step limits of every law of `table`
/// ([`crate::dem::step_limit::StepLimits`]) for two of the smallest grains meeting at
/// `time.impact_speed`, pressed at the target overlap. The error says which law and limit
/// bind and the `steps_per_contact` that would pass.
pub fn check_time_step(
    table: &PairTable,
    d: &Derived,
    auto: &super::contact_spec::AutoInputs,
    time: &TimeSpec,
    dt: f64,
) -> Result<(), String> {
    use crate::dem::step_limit::{PairScale, StepLimits};
    let pair = PairScale::equal_spheres(
        d.min_radius,
        d.grain_density,
        time.impact_speed,
        auto.overlap_fraction * d.mean_radius,
    );
    for (k, law) in table.laws.iter().enumerate() {
        let limits = StepLimits::of(law, &pair);
        if let Err(e) = limits.check(dt) {
            let (limit, _) = limits.binding();
            let steps = time.steps_per_contact * dt / limit;
            return Err(format!(
                "the law of {}: {e}; time.steps_per_contact = {} or more would resolve it{}",
                law_users(table, k),
                if steps < 1e6 {
                    format!("{}", steps.ceil())
                } else {
                    format!("{steps:.3e}")
                },
                if steps > 1e4 {
                    " (a stiffness that far out of scale is more likely a typo)"
                } else {
                    ""
                }
            ));
        }
    }
    Ok(())
}

/// The material pairs that use law `k` of `table` ("shell", "core-shell", ...).
fn law_users(table: &PairTable, k: usize) -> String {
    let n = table.materials.len();
    let mut users = Vec::new();
    for a in 0..n {
        for b in a..n {
            if table.law_of(a as u16, b as u16) as usize == k {
                users.push(if a == b {
                    table.materials[a].clone()
                } else {
                    format!("{}-{}", table.materials[a], table.materials[b])
                });
            }
        }
    }
    users.join(", ")
}

/// What the build produced.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BuildReport {
    /// Grains in the main body.
    pub grains: usize,
    /// Porosity from the DEEVE.
    pub porosity: f64,
    /// Porosity of the ball of half the mean DEEVE radius about the centre of mass
    /// ([`crate::experiment::measure::interior_porosity`]): the packing's own, for the lab's
    /// `target_porosity = "aggregate"` (absent in aggregates built before it was reported).
    #[serde(default)]
    pub interior_porosity: Option<f64>,
    /// Mean contacts per grain.
    pub coordination: f64,
    /// Mean DEEVE radius (abc)^{1/3}.
    pub radius: f64,
    /// DEEVE semi-axes.
    pub deeve_axes: [f64; 3],
    /// Bulk density.
    pub bulk_density: f64,
    /// Largest overlap / smaller radius at the end.
    pub max_overlap_ratio: f64,
    /// Steps taken.
    pub steps: u64,
}

/// A small deterministic generator (SplitMix64).
#[derive(Debug, Clone)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The random cloud: radii uniform in [min, max], centres uniform in a ball of radius
/// `spec.cloud_radius`, no overlaps.
pub fn random_cloud(spec: &AggregateSpec, d: &Derived) -> Result<Particles, String> {
    let mut rng = SplitMix(spec.seed ^ 0x7A1_0005);
    let mut p = Particles::default();
    let rc = spec.cloud_radius;
    let cell = 2.0 * d.max_radius;
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let key = |x: &Vec3| [0, 1, 2].map(|k| (x[k] / cell).floor() as i64);
    while p.len() < spec.particles {
        let a = d.min_radius + (d.max_radius - d.min_radius) * rng.uniform();
        let mut placed = false;
        for _ in 0..10_000 {
            let x = Vec3::new(
                rng.uniform() * 2.0 - 1.0,
                rng.uniform() * 2.0 - 1.0,
                rng.uniform() * 2.0 - 1.0,
            ) * (rc - a);
            if x.norm() > rc - a {
                continue;
            }
            let k = key(&x);
            let mut free = true;
            'n: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            for &j in list {
                                if (p.position[j] - x).norm() < a + p.radius[j] {
                                    free = false;
                                    break 'n;
                                }
                            }
                        }
                    }
                }
            }
            if free {
                grid.entry(k).or_default().push(p.len());
                p.push(x, a, d.grain_density, 0);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(format!(
                "cannot place {} grains without overlap in a cloud of radius {rc}; raise aggregate.cloud_radius",
                spec.particles
            ));
        }
    }
    Ok(p)
}

/// Build the aggregate. `progress(fraction)` is called now and then.
pub fn build_aggregate(
    spec: &AggregateSpec,
    d: &Derived,
    gravity: Box<dyn Field>,
    progress: &dyn Fn(f64),
) -> Result<(Particles, BuildReport), String> {
    let cloud = random_cloud(spec, d)?;
    let law_t: toml::Table = format!(
        "[normal]\nmodel = \"hertz\"\nstiffness = {:e}\n[damping]\nmodel = \"restitution\"\ncoefficient = {}\n",
        d.k_n, spec.restitution
    )
    .parse()
    .map_err(|e| format!("internal: {e}"))?;
    let law = build_contact_law(&law_t, "aggregate").map_err(|e| e.to_string())?;
    // the wall stops one grain radius outside the nominal surface: grain centres then reach
    // r ≈ 1 and the wall never forces the packing denser than it can settle
    let rc = spec.cloud_radius + d.max_radius;
    let r_final = 1.0 + d.max_radius;
    let wall = Wall::Sphere {
        centre: [0.0; 3],
        radius: rc,
        radius_rate: -(rc - r_final) / spec.compaction_time,
        min_radius: r_final,
    };
    let boundary = Boundary {
        periodic: [None; 3],
        walls: vec![wall],
        strain_rate: None,
    };
    let mut sim = Simulation::new(
        cloud,
        PairTable::single("grain", law),
        vec![gravity],
        boundary,
        d.dt,
        0.2 * d.mean_radius,
    );
    let t_wall = spec.compaction_time + 0.5 * spec.settle_time;
    let t_end = spec.compaction_time + spec.settle_time;
    let run_to = |sim: &mut Simulation, t: f64| -> Result<(), EngineError> {
        let mut k = 0u64;
        while sim.time < t {
            sim.advance()?;
            k += 1;
            if k.is_multiple_of(500) {
                progress(sim.time / t_end);
            }
        }
        Ok(())
    };
    run_to(&mut sim, t_wall).map_err(|e| format!("aggregate build (compaction): {e}"))?;
    sim.boundary.walls.clear();
    run_to(&mut sim, t_end).map_err(|e| format!("aggregate build (settling): {e}"))?;
    // quench, centre, and measure
    let contacts = sim.contacts();
    let members = main_body(sim.particles.len(), &contacts);
    let state = body_state(&sim.particles, &members);
    let coordination = coordination_number(&contacts, &members);
    let mut p = Particles::default();
    for (i, _) in members.iter().enumerate().filter(|m| *m.1) {
        {
            let rho = sim.particles.mass[i] / (4.0 / 3.0 * PI * sim.particles.radius[i].powi(3));
            p.push(
                sim.particles.position[i] - state.centre,
                sim.particles.radius[i],
                rho,
                0,
            );
        }
    }
    let report = BuildReport {
        grains: p.len(),
        porosity: state.porosity,
        interior_porosity: Some(crate::experiment::measure::interior_porosity(
            &p,
            Vec3::zeros(),
            state.radius(),
        )),
        coordination,
        radius: state.radius(),
        deeve_axes: state.deeve_axes,
        bulk_density: state.bulk_density,
        max_overlap_ratio: sim.stats.max_overlap_ratio,
        steps: sim.step,
    };
    Ok((p, report))
}
