//! Where a case's wall time went: the engine's stages plus the experiment's own work
//! (measurements and output), accumulated over every session of a resumed case.

use crate::dem::stage_times::StageTimes;
use serde::{Deserialize, Serialize};

/// Wall time of a case by stage, seconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunTiming {
    /// The engine's stages (list builds, fields, contact pass, gather, drift).
    pub engine: StageTimes,
    /// Samples of the body (spin, demands, lofted grains) and the final judgement.
    pub measurements: f64,
    /// Series rows, checkpoints, snapshots and the final files.
    pub output: f64,
    /// The case's whole wall time.
    pub total: f64,
}

impl RunTiming {
    /// This tally plus a session's: the engine's timers, the measurement and output seconds
    /// and the session's wall time.
    pub fn plus_session(
        &self,
        engine: &StageTimes,
        measurements: f64,
        output: f64,
        wall: f64,
    ) -> Self {
        let mut t = self.clone();
        t.engine.add(engine);
        t.measurements += measurements;
        t.output += output;
        t.total += wall;
        t
    }

    /// The named stages with their seconds, in the order of a step, then the remainder
    /// ("other": setup, spin increments, bookkeeping).
    pub fn stages(&self) -> Vec<(&'static str, f64)> {
        let e = &self.engine;
        let known = e.engine_seconds() + self.measurements + self.output;
        vec![
            ("list builds", e.list_builds),
            ("gravity", e.fields),
            ("contact pass", e.contacts),
            ("gather and integration", e.gather + e.drift),
            ("measurements", self.measurements),
            ("output", self.output),
            ("other", (self.total - known).max(0.0)),
        ]
    }

    /// One line: each stage's share of the total, e.g. "gravity 61 %, contact pass 22 %, …".
    pub fn shares(&self) -> String {
        let total = self.total.max(f64::MIN_POSITIVE);
        self.stages()
            .iter()
            .map(|(name, s)| format!("{name} {:.0} %", 100.0 * s / total))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
