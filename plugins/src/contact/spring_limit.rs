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
    ContactChunk, ContactHistory, ContactWork, RollingModel, project_to_tangent_plane,
    tangent_projection,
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

    /// The same arithmetic as [`SpringLimit::update`], lane by lane and without branches.
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        let mu = self.friction;
        let n = c.len;
        let ContactChunk {
            normal,
            relative_spin,
            effective_radius,
            rolling_inertia,
            stiffness,
            repulsive,
            cohesion,
            rolling_spring,
            rolling,
            ..
        } = c;
        let (nx, ny, nz) = (&normal[0][..n], &normal[1][..n], &normal[2][..n]);
        let (wx, wy, wz) = (
            &relative_spin[0][..n],
            &relative_spin[1][..n],
            &relative_spin[2][..n],
        );
        let (rs, inertia, stiff) = (
            &effective_radius[..n],
            &rolling_inertia[..n],
            &stiffness[..n],
        );
        let (rep, coh) = (&repulsive[..n], &cohesion[..n]);
        let [sx, sy, sz] = rolling_spring;
        let (sx, sy, sz) = (&mut sx[..n], &mut sy[..n], &mut sz[..n]);
        let [ox, oy, oz] = rolling;
        let (ox, oy, oz) = (&mut ox[..n], &mut oy[..n], &mut oz[..n]);
        for q in 0..n {
            let along = wx[q] * nx[q] + wy[q] * ny[q] + wz[q] * nz[q];
            let rel = [
                wx[q] - nx[q] * along,
                wy[q] - ny[q] * along,
                wz[q] - nz[q] * along,
            ];
            let r = rs[q];
            let kr = self.stiffness.unwrap_or(2.25 * stiff[q] * mu * mu * r * r);
            let proj = tangent_projection([sx[q], sy[q], sz[q]], [nx[q], ny[q], nz[q]]);
            let step = kr * dt;
            let m = [
                proj[0] - rel[0] * step,
                proj[1] - rel[1] * step,
                proj[2] - rel[2] * step,
            ];
            let cap = self.cap.value(rep[q], coh[q]);
            let limit = mu * r * cap;
            let mag2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
            let capped = mag2 >= limit * limit;
            let scale = if capped && mag2 > 0.0 {
                limit / mag2.sqrt()
            } else {
                1.0
            };
            let viscous = 2.0 * self.damping_ratio * (inertia[q] * kr).sqrt();
            let mk = [m[0] * scale, m[1] * scale, m[2] * scale];
            let damp = |x: f64| if capped { 0.0 } else { -x * viscous };
            sx[q] = mk[0];
            sy[q] = mk[1];
            sz[q] = mk[2];
            ox[q] = mk[0] + damp(rel[0]);
            oy[q] = mk[1] + damp(rel[1]);
            oz[q] = mk[2] + damp(rel[2]);
        }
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
