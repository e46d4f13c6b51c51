//! Rolling resistance of Ai et al. (2011, Powder Technol. 206:269) type C: an elastic-plastic
//! spring-dashpot torque on the relative rolling rotation. The spring torque M_k is turned into
//! the current tangent plane, loaded by −k_r Δθ_r (Δθ_r = (ω_i − ω_j)_⊥ dt, twist removed) and
//! capped at μ_r R* |F_n|; a viscous part −C_r (ω_i − ω_j)_⊥, C_r = 2 η_r sqrt(I_r k_r), acts
//! while the spring is below the cap (off at full mobilisation, as LIGGGHTS's `epsd`). Default
//! k_r = 2.25 S μ_r² R*² with S the current (tangent) normal stiffness (Ai et al.'s 3-D value).
//! Twisting resistance is not modelled.

use super::CapForce;
use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{
    ContactHistory, ContactWork, RollingModel, project_to_tangent_plane,
};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Ai type C rolling resistance.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringLimit {
    /// Rolling friction coefficient μ_r.
    pub friction: f64,
    /// Rolling stiffness k_r (torque per radian); absent: 2.25 S μ_r² R*².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Damping ratio η_r of the viscous part.
    #[serde(default)]
    pub damping_ratio: f64,
    /// Which normal force bounds the torque.
    #[serde(default)]
    pub cap: CapForce,
}

#[typetag::serde(name = "spring-limit")]
impl RollingModel for SpringLimit {
    #[inline]
    fn update(&self, w: &mut ContactWork, h: &mut ContactHistory, dt: f64) {
        let n = w.normal;
        let rel = w.relative_spin - n * w.relative_spin.dot(&n);
        let r = w.effective_radius;
        let kr = self
            .stiffness
            .unwrap_or(2.25 * w.stiffness * self.friction * self.friction * r * r);
        let mut m = project_to_tangent_plane(h.rolling, &n) - rel * (kr * dt);
        let limit = self.friction * r * self.cap.of(w);
        let mag2 = m.norm_squared();
        let damping = if mag2 >= limit * limit {
            if mag2 > 0.0 {
                m *= limit / mag2.sqrt();
            }
            talus_core::dem::particles::Vec3::zeros()
        } else {
            -rel * (2.0 * self.damping_ratio * (w.rolling_inertia * kr).sqrt())
        };
        h.rolling = m;
        w.rolling = m + damping;
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactRolling,
        name: "spring-limit",
        summary: "Ai et al. 2011 type C rolling resistance: spring torque capped at mu_r R* |F_n|, viscous part",
        params: &[
            ParamSpec { name: "friction", unit: "-", default: None, kind: ParamKind::non_negative(), description: "rolling coefficient mu_r" },
            ParamSpec { name: "stiffness", unit: "torque/rad", default: Some("2.25 S mu_r^2 R*^2"), kind: ParamKind::positive(), description: "rolling stiffness k_r" },
            ParamSpec { name: "damping_ratio", unit: "-", default: Some("0.0"), kind: ParamKind::non_negative(), description: "eta_r of the viscous part" },
            ParamSpec { name: "cap", unit: "", default: Some("\"total\""), kind: ParamKind::Choice { allowed: &["total", "repulsive"] }, description: "normal force bounding the torque" },
        ],
        example: "model = \"spring-limit\"\nfriction = 0.8\nstiffness = 1.0\ndamping_ratio = 0.3\ncap = \"total\"",
    }
}
