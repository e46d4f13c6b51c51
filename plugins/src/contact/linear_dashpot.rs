//! Linear dashpot F_d = γ_n dξ/dt, opposing the overlap rate (HSS15 §3, with the sign fixed:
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

impl LinearDashpot {
    /// The one formula: F_d = γ_n dξ/dt.
    #[inline(always)]
    pub fn dashpot(&self, overlap_rate: f64) -> f64 {
        self.coefficient * overlap_rate
    }
}

#[typetag::serde(name = "linear-dashpot")]
impl DampingModel for LinearDashpot {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.dashpot(w.overlap_rate)
    }

    fn apply(&self, c: &mut ContactChunk) {
        linear_dashpot_damping_lanes(self, c)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `LinearDashpot`'s `apply`, compiled for the CPU's widest SIMD units.
    fn linear_dashpot_damping_lanes(this: &LinearDashpot, c: &mut ContactChunk) {
        let n = c.len;
        let (rate, out) = (&c.overlap_rate[..n], &mut c.damping[..n]);
        for q in 0..n {
            out[q] = this.dashpot(rate[q]);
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
