//! Linear dashpot F_d = γ_n dξ/dt, opposing the overlap rate (seed §3, with the sign fixed:
//! see `talus_core::dem::contact`).

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{ContactChunk, ContactWork, DampingModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Linear dashpot.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearDashpot {
    /// γ_n, force × time / length.
    pub coefficient: f64,
}

#[typetag::serde(name = "linear-dashpot")]
impl DampingModel for LinearDashpot {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.coefficient * w.overlap_rate
    }

    fn apply(&self, c: &mut ContactChunk) {
        for q in 0..c.len {
            c.damping[q] = self.coefficient * c.overlap_rate[q];
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactDamping,
        name: "linear-dashpot",
        summary: "F_d = gamma_n * d(xi)/dt, opposing the overlap rate",
        params: &[ParamSpec { name: "coefficient", unit: "force*time/length", default: None, kind: ParamKind::non_negative(), description: "gamma_n" }],
        example: "model = \"linear-dashpot\"\ncoefficient = 5.0",
    }
}
