//! Hertz normal force F_e = k_n ξ^{3/2} (HSS15 eq. 19; k_n = (4/3) E* sqrt(R*) for a physical
//! Young's modulus, but HSS15 use one k_n for every pair, and so does this model).

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{ContactChunk, ContactWork, NormalModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

pub use talus_core::dem::hertz_closed_form::HERTZ_TIME_INTEGRAL;
use talus_core::dem::hertz_closed_form::hertz_impact;

/// Hertz normal spring.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hertz {
    /// k_n, force / length^{3/2}.
    pub stiffness: f64,
}

impl Hertz {
    /// The one Hertz formula: (F_e, dF_e/dξ) = (k_n ξ^{3/2}, (3/2) k_n ξ^{1/2}) at ξ > 0.
    #[inline(always)]
    pub fn spring(&self, overlap: f64) -> (f64, f64) {
        let s = overlap.sqrt();
        (self.stiffness * overlap * s, 1.5 * self.stiffness * s)
    }

    /// Largest overlap of an elastic head-on impact: (5 m* v² / (4 k_n))^{2/5}.
    pub fn max_overlap(&self, m_eff: f64, speed: f64) -> f64 {
        hertz_impact(self.stiffness, m_eff, speed).0
    }
}

#[typetag::serde(name = "hertz")]
impl NormalModel for Hertz {
    #[inline]
    fn elastic(&self, overlap: f64, _w: &ContactWork) -> (f64, f64) {
        self.spring(overlap)
    }

    fn apply(&self, c: &mut ContactChunk) {
        hertz_normal_lanes(self, c)
    }

    /// t_c = 2 I ξ_max / v with I the Hertz time integral (energy conservation).
    fn contact_time(&self, m_eff: f64, _r_eff: f64, speed: f64) -> f64 {
        hertz_impact(self.stiffness, m_eff, speed).1
    }

    fn power_law_exponent(&self) -> Option<f64> {
        Some(1.5)
    }

    fn hertz_stiffness(&self) -> Option<f64> {
        Some(self.stiffness)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `Hertz`'s `apply`, compiled for the CPU's widest SIMD units.
    fn hertz_normal_lanes(this: &Hertz, c: &mut ContactChunk) {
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
        name: "hertz",
        summary: "Hertz spring F = k_n xi^(3/2) (HSS15 eq. 19)",
        params: &[ParamSpec { name: "stiffness", unit: "force/length^1.5", default: None, kind: ParamKind::positive(), description: "k_n" }],
        example: "model = \"hertz\"\nstiffness = 1.0e5",
    }
}
