//! Linear (Hooke) normal force F_e = k ξ, for comparison.

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{ContactChunk, ContactWork, NormalModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Linear normal spring.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hooke {
    /// k, force / length.
    pub stiffness: f64,
}

impl Hooke {
    /// The one Hooke formula: (F_e, dF_e/dξ) = (k ξ, k).
    #[inline(always)]
    pub fn spring(&self, overlap: f64) -> (f64, f64) {
        (self.stiffness * overlap, self.stiffness)
    }
}

#[typetag::serde(name = "hooke")]
impl NormalModel for Hooke {
    #[inline]
    fn elastic(&self, overlap: f64, _w: &ContactWork) -> (f64, f64) {
        self.spring(overlap)
    }

    fn apply(&self, c: &mut ContactChunk) {
        hooke_normal_lanes(self, c)
    }

    /// Half a period of the contact oscillator, π sqrt(m*/k).
    fn contact_time(&self, m_eff: f64, _r_eff: f64, _speed: f64) -> f64 {
        std::f64::consts::PI * (m_eff / self.stiffness).sqrt()
    }

    fn power_law_exponent(&self) -> Option<f64> {
        Some(1.0)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `Hooke`'s `apply`, compiled for the CPU's widest SIMD units.
    fn hooke_normal_lanes(this: &Hooke, c: &mut ContactChunk) {
        let n = c.len;
        let (xi, f, k) = (&c.overlap[..n], &mut c.elastic[..n], &mut c.stiffness[..n]);
        for q in 0..n {
            (f[q], k[q]) = this.spring(xi[q]);
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactNormal,
        name: "hooke",
        summary: "linear spring F = k xi",
        params: &[ParamSpec { name: "stiffness", unit: "force/length", default: None, kind: ParamKind::positive(), description: "k" }],
        example: "model = \"hooke\"\nstiffness = 1.0e4",
    }
}
