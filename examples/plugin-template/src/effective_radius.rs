//! A contact cohesion F_c = 4π R*² σ_yy with R* = r_i r_j / (r_i + r_j): for equal spheres the
//! same pull as Sánchez & Scheeres (π a² σ_yy), weaker between unequal ones.

use serde::{Deserialize, Serialize};
use talus::core::prelude::*;

/// Cohesion through the effective radius of the pair.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectiveRadius {
    /// σ_yy (stress). In an experiment, leave it out to take each region's strength.
    pub tensile_strength: f64,
}

#[typetag::serde(name = "effective-radius")]
impl CohesionModel for EffectiveRadius {
    /// Attraction (force, ≥ 0) while the grains overlap.
    fn force(&self, w: &ContactWork) -> f64 {
        let r = w.effective_radius;
        4.0 * std::f64::consts::PI * r * r * self.tensile_strength
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "effective-radius",
        summary: "F_c = 4 pi R*^2 sigma_yy while in contact (template)",
        params: &[ParamSpec {
            name: "tensile_strength",
            unit: "stress",
            default: None,
            kind: ParamKind::non_negative(),
            description: "sigma_yy of the contact",
        }],
        example: "model = \"effective-radius\"\ntensile_strength = 10.0",
    }
}
