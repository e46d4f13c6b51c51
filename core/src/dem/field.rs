//! External fields and self-gravity: the [`Field`] extension point. Plugins ship `uniform`,
//! `direct` (O(N²) self-gravity, the reference) and `tree` (Barnes-Hut).

use super::particles::{Particles, Vec3};
use std::fmt::Debug;

/// A body force per unit mass acting on every grain.
#[typetag::serde(tag = "model")]
pub trait Field: Send + Sync + Debug {
    /// Write the acceleration of every grain into `acc` (overwrite, do not add), at simulated
    /// time `time` (the time of `particles`' positions; a field that changes with time, such
    /// as an orbiting companion's tide, reads it; self-gravity ignores it).
    fn accelerations(&self, time: f64, particles: &Particles, acc: &mut [Vec3]);

    /// Checks across parameters beyond the registry's ranges (e.g. a direction that must not
    /// be zero), run when the field is built from its table; `Err` is a message for the user.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    /// The acceleration, when it is the same for every grain at every time and in every state
    /// (a uniform field). The engine then uses it directly and never calls
    /// [`Field::accelerations`] in the time step; `None` (the default) for anything else.
    fn same_everywhere(&self) -> Option<Vec3> {
        None
    }

    /// Evaluate the field only every n-th step and apply it there as an impulse n·dt·a
    /// (impulse multiple time stepping, Tuckerman, Berne & Martyna 1992; 1 = every step).
    /// This keeps the integrator symplectic and, for pairwise fields such as direct gravity,
    /// conserves linear and angular momentum exactly; the price is an error of order
    /// (n·dt/T)² with T the time over which the field seen by a grain changes (for
    /// self-gravity about 1/sqrt(G ρ)). Reusing a stale field at every step instead would
    /// lag the motion and, in a rotating body, exert a spurious torque.
    fn refresh_interval(&self) -> u64 {
        1
    }

    /// Potential energy of the configuration in this field, if defined (for conservation checks).
    fn potential_energy(&self, _particles: &Particles) -> Option<f64> {
        None
    }
}

impl crate::registry::PluginChecks for dyn Field {
    fn plugin_checks(&self) -> Result<(), String> {
        self.validate()
    }
}
