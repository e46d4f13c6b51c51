//! HSS15's protocol: discrete spin increments Δω every hold time (HSS15 §3: 5.5e-3 every
//! 3000 s, about 2 time units at ρ_b ≈ 2100 kg/m³), after a ramp to an initial spin.
//!
//! The ramp raises the spin from rest to `initial_spin` in steps of at most `ramp_increment`
//! every `ramp_hold`. Starting near 0.9 is safe: every analytic bound of HSS15's cases lies
//! above Ω = 1.07 (lower bounds 1.078-1.120 for shell cohesion 0.1, by `talus analytic
//! critical-spin`), so the aggregate only responds elastically below it, and the ramp's steps
//! are small enough that the transient they excite is damped within a hold.

use serde::{Deserialize, Serialize};
use talus_core::experiment::protocol::SpinProtocol;
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Ramp, then Δω every hold.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepIncrements {
    /// Spin reached by the ramp (normalised).
    pub initial_spin: f64,
    /// Largest ramp step.
    #[serde(default = "ramp_increment")]
    pub ramp_increment: f64,
    /// Time between ramp steps.
    #[serde(default = "ramp_hold")]
    pub ramp_hold: f64,
    /// Δω after the ramp (seed: 5.5e-3).
    pub increment: f64,
    /// Time between increments (seed: 3000 s ≈ 2 time units).
    pub hold: f64,
    /// Stop this long after the last peak.
    pub stop_after_peak: f64,
    /// Highest scheduled spin (the run stops after reaching it and `stop_after_peak`).
    #[serde(default = "max_spin")]
    pub max_spin: f64,
}

fn ramp_increment() -> f64 {
    0.1
}
fn ramp_hold() -> f64 {
    0.5
}
fn max_spin() -> f64 {
    2.0
}

impl StepIncrements {
    fn ramp_steps(&self) -> u64 {
        (self.initial_spin / self.ramp_increment).ceil().max(0.0) as u64
    }

    /// Cumulative scheduled spin at time t (increments at t = k·ramp_hold for k < ramp steps,
    /// then at ramp_end + k·hold, k ≥ 1).
    pub fn scheduled(&self, t: f64) -> f64 {
        if t < 0.0 {
            return 0.0;
        }
        let n = self.ramp_steps();
        let k = ((t / self.ramp_hold).floor() as u64 + 1).min(n);
        let ramp = (k as f64 * self.ramp_increment).min(self.initial_spin);
        let t_end = self.ramp_end();
        if t < t_end + self.hold {
            return ramp;
        }
        let steps = ((t - t_end) / self.hold).floor();
        let cap = ((self.max_spin - self.initial_spin) / self.increment)
            .floor()
            .max(0.0);
        ramp + steps.min(cap) * self.increment
    }
}

#[typetag::serde(name = "step-increments")]
impl SpinProtocol for StepIncrements {
    fn increment_between(&self, t_prev: f64, t: f64) -> f64 {
        if t_prev < 0.0 {
            return self.scheduled(t);
        }
        self.scheduled(t) - self.scheduled(t_prev)
    }

    fn ramp_end(&self) -> f64 {
        self.ramp_steps() as f64 * self.ramp_hold
    }

    fn stop_after_peak(&self) -> f64 {
        self.stop_after_peak
    }

    fn max_time(&self) -> f64 {
        self.ramp_end()
            + self.hold * ((self.max_spin - self.initial_spin) / self.increment).max(0.0)
            + self.stop_after_peak
    }

    fn validate(&self) -> Result<(), String> {
        if self.max_spin <= self.initial_spin {
            return Err(format!(
                "max_spin {} must exceed initial_spin {}: no increment would be applied",
                self.max_spin, self.initial_spin
            ));
        }
        Ok(())
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::SpinProtocol,
        name: "step-increments",
        summary: "ramp to an initial spin, then spin increments every hold time (HSS15 section 3)",
        params: &[
            ParamSpec { name: "initial_spin", unit: "sqrt(pi G rho)", default: None, kind: ParamKind::Number { min: 0.0, max: 3.0, min_inclusive: true, max_inclusive: true }, description: "spin reached by the ramp" },
            ParamSpec { name: "ramp_increment", unit: "sqrt(pi G rho)", default: Some("0.1"), kind: ParamKind::positive(), description: "largest ramp step" },
            ParamSpec { name: "ramp_hold", unit: "1/sqrt(pi G rho)", default: Some("0.5"), kind: ParamKind::positive(), description: "time between ramp steps" },
            ParamSpec { name: "increment", unit: "sqrt(pi G rho)", default: None, kind: ParamKind::positive(), description: "spin increment after the ramp (HSS15 5.5e-3)" },
            ParamSpec { name: "hold", unit: "1/sqrt(pi G rho)", default: None, kind: ParamKind::positive(), description: "time between increments (seed ~2)" },
            ParamSpec { name: "stop_after_peak", unit: "1/sqrt(pi G rho)", default: None, kind: ParamKind::positive(), description: "stop this long after the last spin peak" },
            ParamSpec { name: "max_spin", unit: "sqrt(pi G rho)", default: Some("2.0"), kind: ParamKind::positive(), description: "highest scheduled spin" },
        ],
        example: "model = \"step-increments\"\ninitial_spin = 0.9\nramp_increment = 0.1\nramp_hold = 0.5\nincrement = 0.0055\nhold = 2.0\nstop_after_peak = 10.0\nmax_spin = 2.0",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_ramps_then_steps() {
        let p = StepIncrements {
            initial_spin: 0.95,
            ramp_increment: 0.1,
            ramp_hold: 0.5,
            increment: 0.01,
            hold: 2.0,
            stop_after_peak: 5.0,
            max_spin: 1.0,
        };
        assert_eq!(p.ramp_end(), 5.0); // 10 ramp steps
        assert!((p.scheduled(0.0) - 0.1).abs() < 1e-12);
        assert!((p.scheduled(4.99) - 0.95).abs() < 1e-12);
        assert!((p.scheduled(6.9) - 0.95).abs() < 1e-12);
        assert!((p.scheduled(7.0) - 0.96).abs() < 1e-12);
        assert!((p.scheduled(100.0) - 1.0).abs() < 1e-9); // capped at max_spin
        // increments over consecutive intervals add up to the schedule
        let mut t = -1.0;
        let mut total = 0.0;
        while t < 20.0 {
            total += p.increment_between(t, t + 0.013);
            t += 0.013;
        }
        assert!((total - p.scheduled(t)).abs() < 1e-12);
    }
}
