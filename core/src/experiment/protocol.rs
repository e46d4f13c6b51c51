//! The spin-up protocol extension point: when, and by how much, the aggregate's spin is raised.
//!
//! Times and spins are normalised (time unit 1/sqrt(π G ρ_b), spin unit sqrt(π G ρ_b)).
//! Increments are applied as a rigid rotation about the aggregate's centre of mass and current
//! spin axis: v += Δω × (x − x_c) and ω_grain += Δω for every grain of the main body, so no
//! sliding or rolling is injected at the contacts.

use std::fmt::Debug;

/// A spin-up schedule.
#[typetag::serde(tag = "model")]
pub trait SpinProtocol: Send + Sync + Debug {
    /// Total scheduled spin increment due in the interval (t_prev, t] (normalised). Must be a
    /// pure function of its arguments, so that a resumed run repeats it exactly.
    fn increment_between(&self, t_prev: f64, t: f64) -> f64;

    /// Time at which the ramp to the initial spin is complete; the peak search starts here.
    fn ramp_end(&self) -> f64;

    /// Stop this long after the last spin peak, if it has not been exceeded since.
    fn stop_after_peak(&self) -> f64;

    /// Hard stop time.
    fn max_time(&self) -> f64;

    /// Checks across parameters beyond the registry's ranges (e.g. a maximum spin above the
    /// initial one); the message names the keys.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

impl crate::registry::PluginChecks for dyn SpinProtocol {
    fn plugin_checks(&self) -> Result<(), String> {
        self.validate()
    }
}
