//! Hertz normal force F_e = k_n ξ^{3/2} (seed eq. 19; k_n = (4/3) E* sqrt(R*) for a physical
//! Young's modulus, but the seed uses one k_n for every pair, and so does this model).

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{ContactWork, NormalModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// ∫₀¹ (1 − u^{5/2})^{-1/2} du = (2/5) Γ(2/5) Γ(1/2) / Γ(9/10): the Hertz contact-time integral.
pub const HERTZ_TIME_INTEGRAL: f64 = 1.471_637_592_162_352;

/// Hertz normal spring.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hertz {
    /// k_n, force / length^{3/2}.
    pub stiffness: f64,
}

impl Hertz {
    /// Largest overlap of an elastic head-on impact: (5 m* v² / (4 k_n))^{2/5}.
    pub fn max_overlap(&self, m_eff: f64, speed: f64) -> f64 {
        (5.0 * m_eff * speed * speed / (4.0 * self.stiffness)).powf(0.4)
    }
}

#[typetag::serde(name = "hertz")]
impl NormalModel for Hertz {
    #[inline]
    fn elastic(&self, overlap: f64, _w: &ContactWork) -> (f64, f64) {
        let s = overlap.sqrt();
        (self.stiffness * overlap * s, 1.5 * self.stiffness * s)
    }

    /// t_c = 2 I ξ_max / v with I the Hertz time integral (energy conservation).
    fn contact_time(&self, m_eff: f64, _r_eff: f64, speed: f64) -> f64 {
        2.0 * HERTZ_TIME_INTEGRAL * self.max_overlap(m_eff, speed) / speed
    }

    fn power_law_exponent(&self) -> Option<f64> {
        Some(1.5)
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactNormal,
        name: "hertz",
        summary: "Hertz spring F = k_n xi^(3/2) (seed eq. 19)",
        params: &[ParamSpec { name: "stiffness", unit: "force/length^1.5", default: None, kind: ParamKind::positive(), description: "k_n" }],
        example: "model = \"hertz\"\nstiffness = 1.0e5",
    }
}
