//! External fields and self-gravity: the [`Field`] extension point. Plugins ship `uniform`,
//! `direct` (O(N²) self-gravity, the reference) and `tree` (Barnes-Hut).

use super::particles::{Particles, Vec3};
use std::fmt::Debug;

/// A body force per unit mass acting on every grain.
#[typetag::serde(tag = "model")]
pub trait Field: Send + Sync + Debug {
    /// Write the acceleration of every grain into `acc` (overwrite, do not add).
    fn accelerations(&self, particles: &Particles, acc: &mut [Vec3]);

    /// Recompute the field only every this many steps and reuse it in between (1 = every step).
    /// Reusing a field makes the force lag the motion: over n steps a grain moving at speed v
    /// sees the field at a point up to n·v·dt away, a relative force error of about n·v·dt/L
    /// with L the scale over which the field varies (the body radius for self-gravity).
    fn refresh_interval(&self) -> u64 {
        1
    }

    /// Potential energy of the configuration in this field, if defined (for conservation checks).
    fn potential_energy(&self, _particles: &Particles) -> Option<f64> {
        None
    }
}
