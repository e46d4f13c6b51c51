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
        let dt = super::builder::law_time_step(&table, &d, &auto, &cfg.time);
        super::builder::check_time_step(&table, &d, &auto, &cfg.time, dt)
            .map_err(|e| ConfigError::new("time.steps_per_contact", format!("case {i}: {e}")))?;
        case_dt.push(dt);
    }
    let shortest = case_dt.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(Preflight {
        max_steps: cfg.spinup.max_time() / shortest,
        case_dt,
        memory_bytes,
    })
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
