//! Contact sub-models, one file each: `normal` (hertz, hooke), `damping` (linear-dashpot,
//! restitution), `cohesion` (sanchez-scheeres, jkr, dmt), `tangential` (linear-spring),
//! `rolling` (spring-limit).

pub mod dmt;
pub mod hertz;
pub mod hooke;
pub mod jkr;
pub mod linear_dashpot;
pub mod linear_spring;
pub mod restitution;
pub mod sanchez_scheeres;
pub mod spring_limit;

use serde::{Deserialize, Serialize};

/// Which normal force bounds friction and rolling resistance: |F_n| of the total normal force
/// (repulsive − cohesive, as HSS15 write), or the repulsive part only.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CapForce {
    /// |F_r − F_c| (HSS15 §3).
    #[default]
    Total,
    /// F_r (elastic + damping, clamped at 0).
    Repulsive,
}

impl CapForce {
    /// The normal force magnitude that bounds friction for a contact.
    #[inline]
    pub fn of(self, w: &talus_core::dem::contact::ContactWork) -> f64 {
        self.value(w.repulsive, w.cohesion)
    }

    /// The same from the repulsive part F_r and the cohesion F_c.
    #[inline(always)]
    pub fn value(self, repulsive: f64, cohesion: f64) -> f64 {
        match self {
            CapForce::Total => (repulsive - cohesion).abs(),
            CapForce::Repulsive => repulsive,
        }
    }
}
