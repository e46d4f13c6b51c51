//! The checks `talus check` and `talus run` share, made before any work starts: every case's
//! regions, strengths and contact laws are built as a run builds them (with the porosity and
//! coordination guesses standing in for the aggregate's measured values), the time step is
//! checked against every law's step limits, a named packing is read, and the run's memory is
//! estimated against the machine's.

use super::config::{CohesionMapping, ExperimentConfig};
use super::contact_spec::AutoInputs;
use crate::error::ConfigError;

/// Upper estimate of a run's resident memory per grain (bytes): the grain state, the Verlet
/// list with its contact histories (about 10 pairs per grain), the tree, the checkpoint and
/// the peak state it carries. A 500-grain lab cell measures about 10 MB resident, binary
/// included, so this errs on the safe side.
pub const BYTES_PER_GRAIN: f64 = 16384.0;

/// Most steps a case may be scheduled for: 2000 times the 3000-grain preset's 4.5e5 (a run
/// that long takes days per thousand grains); a schedule beyond it is a typo or an endless
/// run, refused before any work starts.
pub const MAX_STEPS_PER_CASE: f64 = 1.0e9;

/// What the checks found.
#[derive(Debug, Clone, PartialEq)]
pub struct Preflight {
    /// Time step of each case (the build's estimate; the run recomputes it from the aggregate).
    pub case_dt: Vec<f64>,
    /// Steps of the longest case at its scheduled maximum time.
    pub max_steps: f64,
    /// Estimated resident memory of one case (bytes).
    pub memory_bytes: f64,
}

/// Run every check; the error names the key to change.
pub fn preflight(cfg: &ExperimentConfig) -> Result<Preflight, ConfigError> {
    let memory_bytes = BYTES_PER_GRAIN * cfg.aggregate.particles as f64;
    check_memory(memory_bytes, total_memory())?;
    if let Some(path) = &cfg.aggregate.packing {
        crate::dem::io::read_csv(path).map_err(|e| ConfigError::new("aggregate.packing", e))?;
    }
    let d = super::builder::derive(&cfg.aggregate, &cfg.contact, &cfg.time);
    let auto = AutoInputs {
        mean_radius: d.mean_radius,
        overlap_fraction: cfg.aggregate.overlap_target,
        porosity: cfg.aggregate.porosity_guess,
        coordination: cfg.aggregate.coordination_guess,
    };
    let guesses = (
        cfg.aggregate.porosity_guess,
        cfg.aggregate.coordination_guess,
    );
    // normalised units: bulk density 1, R = 1, so π ρ_b² G R² = π G = 1
    let unit = 1.0;
    let mut case_dt = Vec::with_capacity(cfg.cases.len());
    for (i, layout) in cfg.cases.iter().enumerate() {
        let regions = layout.regions();
        let names: Vec<String> = regions.iter().map(|g| g.name.clone()).collect();
        let s = super::run::strengths(cfg, &regions, unit, guesses)
            .map_err(|e| ConfigError::new(cohesion_key(cfg), format!("case {i}: {e}")))?;
        let table = cfg.contact.pair_table(&names, &s, &auto)?;
        check_uniform_load(cfg, &table, &d)?;
        let dt = super::builder::law_time_step(&table, &d, &auto, &cfg.time);
        super::builder::check_time_step(&table, &d, &auto, &cfg.time, dt)
            .map_err(|e| ConfigError::new("time.steps_per_contact", format!("case {i}: {e}")))?;
        case_dt.push(dt);
    }
    let shortest = case_dt.iter().copied().fold(f64::INFINITY, f64::min);
    let longest = case_dt.iter().copied().fold(0.0, f64::max);
    check_refresh(cfg.gravity.refresh_interval(), longest)?;
    let max_steps = cfg.spinup.max_time() / shortest;
    check_step_budget(
        max_steps,
        cfg.spinup.max_time(),
        shortest,
        cfg.aggregate.particles,
    )?;
    Ok(Preflight {
        max_steps,
        case_dt,
        memory_bytes,
    })
}

/// Deepest overlap, in smallest-grain radii, that a uniform field may press a column of grains
/// into: the watchdog's stop limit (20 %), which the run would otherwise meet at its first
/// steps with advice about the time step.
pub const MAX_LOAD_OVERLAP: f64 = 0.2;

/// Refuse a uniform field (`same_everywhere`) so strong that the weight of a column of grains
/// across the body (2 R / mean diameter grains of the mean size) needs more than
/// [`MAX_LOAD_OVERLAP`] of the smallest radius of any law's normal spring to carry it; the
/// error names `gravity` and the strongest acceleration the law holds.
fn check_uniform_load(
    cfg: &ExperimentConfig,
    table: &crate::dem::config::PairTable,
    d: &super::builder::Derived,
) -> Result<(), ConfigError> {
    let Some(a) = cfg.gravity.same_everywhere() else {
        return Ok(());
    };
    let grain_mass = d.grain_density * 4.0 / 3.0 * std::f64::consts::PI * d.mean_radius.powi(3);
    let column = 1.0 / d.mean_radius; // grains across the unit body's diameter
    let per_acceleration = grain_mass * column;
    // |a|, or its largest component where the norm overflows
    let magnitude = Some(a.norm()).filter(|n| n.is_finite()).unwrap_or(a.amax());
    let work = crate::dem::contact::ContactWork::default();
    for law in &table.laws {
        let holds = law.normal.elastic(MAX_LOAD_OVERLAP * d.min_radius, &work).0;
        let allowed = holds / per_acceleration;
        if magnitude.is_nan() || allowed.is_nan() || magnitude > allowed {
            return Err(ConfigError::new(
                "gravity",
                format!(
                    "a uniform acceleration of {magnitude:.3e} weighs a column of grains across \
                     the body with {:.3e}, more than the contact law carries at {:.0} % overlap \
                     of the smallest grains ({holds:.3e}): the grains would be crushed into \
                     each other at the first steps; at most {allowed:.3e} with this law",
                    magnitude * per_acceleration,
                    100.0 * MAX_LOAD_OVERLAP,
                ),
            ));
        }
    }
    Ok(())
}

/// Longest time a field's impulse may stand for, in the body's dynamical time 1/sqrt(G ρ_bulk)
/// (normalised: sqrt(π)): the impulse multiple time stepping's error is of order
/// (n·dt·sqrt(Gρ))², 1 % here, and its kick n·dt·g then stays a tenth of the surface's
/// free-fall speed. The presets' 20 steps are 0.05 % of it.
pub const MAX_REFRESH_TIME: f64 = 0.1;

/// Refuse a gravity refresh interval of `n` steps of `dt` (normalised time) whose impulse
/// n·dt·a would stand for more than [`MAX_REFRESH_TIME`] dynamical times, naming
/// `gravity.refresh_every` and the largest interval allowed.
pub fn check_refresh(n: u64, dt: f64) -> Result<(), ConfigError> {
    let dynamical_time = std::f64::consts::PI.sqrt(); // 1/sqrt(G ρ_bulk), π G ρ_bulk = 1
    let span = n as f64 * dt / dynamical_time;
    if span <= MAX_REFRESH_TIME {
        return Ok(());
    }
    Err(ConfigError::new(
        "gravity.refresh_every",
        format!(
            "{n} steps of dt = {dt:.3e} make each gravity impulse stand for {span:.3e} dynamical \
             times 1/sqrt(G rho), more than {MAX_REFRESH_TIME}: the impulse would kick grains \
             apart; at most {} at this time step",
            (MAX_REFRESH_TIME * dynamical_time / dt).floor()
        ),
    ))
}

/// Refuse a schedule longer than [`MAX_STEPS_PER_CASE`] steps of `dt` (or an endless one),
/// naming the protocol's table and the work it would take.
pub fn check_step_budget(
    steps: f64,
    max_time: f64,
    dt: f64,
    grains: usize,
) -> Result<(), ConfigError> {
    if steps <= MAX_STEPS_PER_CASE {
        return Ok(());
    }
    if !steps.is_finite() {
        return Err(ConfigError::new(
            "spinup",
            format!(
                "the protocol's schedule has no end in time (t = {max_time:e}) at dt = {dt:.3e}; \
                 shorten it (e.g. spinup.stop_after_peak, spinup.max_spin, the holds)"
            ),
        ));
    }
    // 4e6 particle-steps per second: a 2-core machine's contact pass (docs/benchmarks.md)
    let days = steps * grains as f64 / 4.0e6 / 86400.0;
    Err(ConfigError::new(
        "spinup",
        format!(
            "the protocol runs a case to t = {max_time:.4e} at most, {steps:.3e} steps of dt = \
             {dt:.3e} (about {days:.1e} days for {grains} grains): more than the {MAX_STEPS_PER_CASE:e} \
             steps a case may take; shorten the schedule (e.g. spinup.stop_after_peak, \
             spinup.max_spin, the holds)"
        ),
    ))
}

/// The key a strength error belongs to.
fn cohesion_key(cfg: &ExperimentConfig) -> &'static str {
    match cfg.cohesion.mapping {
        CohesionMapping::Calibrated => "cohesion.calibration",
        _ => "cohesion.mapping",
    }
}

/// The machine's memory (bytes), from `/proc/meminfo`; `None` where that is not available.
pub fn total_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuse a run whose estimated memory exceeds the machine's.
pub fn check_memory(needed: f64, available: Option<f64>) -> Result<(), ConfigError> {
    match available {
        Some(total) if needed > total => Err(ConfigError::new(
            "aggregate.particles",
            format!(
                "a run of this size needs about {:.1} GiB ({BYTES_PER_GRAIN} bytes per grain), \
                 more than this machine's {:.1} GiB",
                needed / 2f64.powi(30),
                total / 2f64.powi(30)
            ),
        )),
        _ => Ok(()),
    }
}
