//! Drucker-Prager: α I1 + sqrt(J2) ≤ k (tension positive, so tension raises I1 and the demand).
//!
//! The cone is fitted to Mohr-Coulomb with friction angle φ and cohesion c in one of three ways
//! (Chen & Han 1988, *Plasticity for Structural Engineers*, §5.3):
//!
//! | `fit` | α | k |
//! |---|---|---|
//! | `compression` (default) | 2 sin φ / (√3 (3 − sin φ)) | 6 c cos φ / (√3 (3 − sin φ)) |
//! | `extension` | 2 sin φ / (√3 (3 + sin φ)) | 6 c cos φ / (√3 (3 + sin φ)) |
//! | `inscribed` | tan φ / sqrt(9 + 12 tan² φ) | 3 c / sqrt(9 + 12 tan² φ) |
//!
//! `compression` is the outer cone through MC's compression meridian: the two agree on every
//! state with σ1 = σ2 ≥ σ3 (tension positive), which includes the averaged stress of any
//! spherical region of a spinning sphere. `extension` passes through MC's extension meridian
//! (σ1 ≥ σ2 = σ3); `inscribed` is the largest cone inside the MC pyramid.

use serde::{Deserialize, Serialize};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};
use talus_core::stress::PrincipalStresses;
use talus_core::yield_criterion::YieldCriterion;

/// How the Drucker-Prager cone is matched to Mohr-Coulomb.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DruckerPragerFit {
    /// Through MC's compression meridian (outer cone).
    #[default]
    Compression,
    /// Through MC's extension meridian.
    Extension,
    /// Inscribed in the MC pyramid.
    Inscribed,
}

/// The Drucker-Prager criterion.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DruckerPrager {
    /// How the cone is fitted to Mohr-Coulomb.
    #[serde(default)]
    pub fit: DruckerPragerFit,
}

impl DruckerPrager {
    /// (α, k/c) of the cone at friction angle φ (radians).
    pub fn coefficients(&self, friction_angle: f64) -> (f64, f64) {
        let (s, c) = friction_angle.sin_cos();
        let r3 = 3f64.sqrt();
        match self.fit {
            DruckerPragerFit::Compression => {
                (2.0 * s / (r3 * (3.0 - s)), 6.0 * c / (r3 * (3.0 - s)))
            }
            DruckerPragerFit::Extension => (2.0 * s / (r3 * (3.0 + s)), 6.0 * c / (r3 * (3.0 + s))),
            DruckerPragerFit::Inscribed => {
                let t = friction_angle.tan();
                let d = (9.0 + 12.0 * t * t).sqrt();
                (t / d, 3.0 / d)
            }
        }
    }
}

#[typetag::serde(name = "drucker-prager")]
impl YieldCriterion for DruckerPrager {
    fn label(&self) -> String {
        let fit = match self.fit {
            DruckerPragerFit::Compression => "compression",
            DruckerPragerFit::Extension => "extension",
            DruckerPragerFit::Inscribed => "inscribed",
        };
        format!("Drucker-Prager ({fit})")
    }

    fn yield_function(
        &self,
        stress: &PrincipalStresses,
        friction_angle: f64,
        cohesion: f64,
    ) -> f64 {
        let (alpha, k_per_c) = self.coefficients(friction_angle);
        alpha * stress.i1() + stress.j2().sqrt() - k_per_c * cohesion
    }

    fn cohesion_at_yield(&self, stress: &PrincipalStresses, friction_angle: f64) -> f64 {
        let (alpha, k_per_c) = self.coefficients(friction_angle);
        (alpha * stress.i1() + stress.j2().sqrt()) / k_per_c
    }

    fn cohesion_is_closed_form(&self) -> bool {
        true
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::YieldCriterion,
        name: "drucker-prager",
        summary: "Drucker-Prager cone alpha*I1 + sqrt(J2) <= k fitted to Mohr-Coulomb, tension positive",
        params: &[ParamSpec {
            name: "fit",
            unit: "",
            default: Some("\"compression\""),
            kind: ParamKind::Choice { allowed: &["compression", "extension", "inscribed"] },
            description: "which Mohr-Coulomb meridian the cone passes through (or inscribed in the pyramid)",
        }],
        example: r#"model = "drucker-prager"
fit = "compression""#,
    }
}
