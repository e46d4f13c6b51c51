//! Wall time per stage of the engine (after rapier's counters): what a run's time went to.
//! The contact pass and the gather share one parallel pass without a barrier, so their split
//! is the members' average of the time each spent in its contact phase and after it.

use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Accumulated wall time of the engine's stages, seconds, with the number of times each ran.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Verlet-list builds (cell grid, candidate pairs, history carried over).
    pub list_builds: f64,
    /// How many list builds.
    pub list_build_count: u64,
    /// Field evaluations (self-gravity), all fields together.
    pub fields: f64,
    /// How many field evaluations.
    pub field_evaluations: u64,
    /// The contact pass (geometry, contact laws, per-block sums), members' average.
    pub contacts: f64,
    /// The gather of pair forces, walls, field forces, kicks and the fused drift, members'
    /// average.
    pub gather: f64,
    /// The opening drift of each `run`/`advance` call (the later drifts are fused with the
    /// gather).
    pub drift: f64,
    /// Force evaluations.
    pub evaluations: u64,
}

impl StageTimes {
    /// The sum of the engine stages, seconds.
    pub fn engine_seconds(&self) -> f64 {
        self.list_builds + self.fields + self.contacts + self.gather + self.drift
    }

    /// Add another tally (e.g. a resumed session's) to this one.
    pub fn add(&mut self, o: &StageTimes) {
        self.list_builds += o.list_builds;
        self.list_build_count += o.list_build_count;
        self.fields += o.fields;
        self.field_evaluations += o.field_evaluations;
        self.contacts += o.contacts;
        self.gather += o.gather;
        self.drift += o.drift;
        self.evaluations += o.evaluations;
    }
}

/// Seconds since `t`.
pub(crate) fn since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}
