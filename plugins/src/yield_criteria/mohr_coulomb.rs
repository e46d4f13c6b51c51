//! Mohr-Coulomb: (σ1 − σ3) sec φ + (σ1 + σ3) tan φ ≤ 2c (HSS15 eq. 1; tension positive,
//! σ1 the largest and σ3 the smallest principal stress).

use serde::{Deserialize, Serialize};
use talus_core::registry::{Category, PluginDescriptor};
use talus_core::stress::PrincipalStresses;
use talus_core::yield_criterion::YieldCriterion;

/// The Mohr-Coulomb criterion. No parameters of its own.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MohrCoulomb {}

impl MohrCoulomb {
    /// ½(σ1 − σ3) sec φ + ½(σ1 + σ3) tan φ: the cohesion at which the state is at yield.
    pub fn demand(stress: &PrincipalStresses, friction_angle: f64) -> f64 {
        let (s1, s3) = (stress.max(), stress.min());
        0.5 * (s1 - s3) / friction_angle.cos() + 0.5 * (s1 + s3) * friction_angle.tan()
    }
}

#[typetag::serde(name = "mohr-coulomb")]
impl YieldCriterion for MohrCoulomb {
    fn label(&self) -> String {
        "Mohr-Coulomb".into()
    }

    fn yield_function(
        &self,
        stress: &PrincipalStresses,
        friction_angle: f64,
        cohesion: f64,
    ) -> f64 {
        Self::demand(stress, friction_angle) - cohesion
    }

    fn cohesion_at_yield(&self, stress: &PrincipalStresses, friction_angle: f64) -> f64 {
        Self::demand(stress, friction_angle)
    }

    fn cohesion_is_closed_form(&self) -> bool {
        true
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::YieldCriterion,
        name: "mohr-coulomb",
        summary: "Mohr-Coulomb: (s1-s3) sec(phi) + (s1+s3) tan(phi) <= 2c, tension positive",
        params: &[],
        example: r#"model = "mohr-coulomb""#,
    }
}
