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
    ContactChunk, ContactHistory, ContactWork, RollingModel, tangent_projection,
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

/// What the rolling torque of a contact is computed from (besides its spring).
#[derive(Debug, Clone, Copy)]
pub struct RollingInputs {
    /// Unit normal n̂.
    pub normal: [f64; 3],
    /// Relative spin ω_i − ω_j.
    pub relative_spin: [f64; 3],
    /// R*.
    pub effective_radius: f64,
    /// Tangent normal stiffness S = dF_e/dξ.
    pub normal_stiffness: f64,
    /// Rolling inertia I_r.
    pub rolling_inertia: f64,
    /// The normal force that bounds the torque.
    pub cap: f64,
}

impl SpringLimit {
    /// The one formula of the model, branch-free so that a loop over chunk lanes vectorises:
    /// from the stored spring torque M_k and the contact's inputs over a step `dt`, the torque
    /// on i and the new spring torque.
    #[inline(always)]
    pub fn step(&self, spring: [f64; 3], x: &RollingInputs, dt: f64) -> ([f64; 3], [f64; 3]) {
        let (mu, n, w) = (self.friction, x.normal, x.relative_spin);
        let along = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
        // the rolling part of the relative spin (twist removed); written out component by
        // component so that a lane loop vectorises
        let rel = [
            w[0] - n[0] * along,
            w[1] - n[1] * along,
            w[2] - n[2] * along,
        ];
        let r = x.effective_radius;
        let kr = self
            .stiffness
            .unwrap_or(2.25 * x.normal_stiffness * mu * mu * r * r);
        let proj = tangent_projection(spring, n);
        let turn = kr * dt;
        let m = [
            proj[0] - rel[0] * turn,
            proj[1] - rel[1] * turn,
            proj[2] - rel[2] * turn,
        ];
        let limit = mu * r * x.cap;
        let mag2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        // at full mobilisation the spring sits on the cap and the viscous part is off
        let capped = mag2 >= limit * limit;
        let scale = if capped && mag2 > 0.0 {
            limit / mag2.sqrt()
        } else {
            1.0
        };
        let viscous = 2.0 * self.damping_ratio * (x.rolling_inertia * kr).sqrt();
        let kept = [m[0] * scale, m[1] * scale, m[2] * scale];
        let damp = |v: f64| if capped { 0.0 } else { -v * viscous };
        let torque = [
            kept[0] + damp(rel[0]),
            kept[1] + damp(rel[1]),
            kept[2] + damp(rel[2]),
        ];
        (torque, kept)
    }
}

#[typetag::serde(name = "spring-limit")]
impl RollingModel for SpringLimit {
    #[inline]
    fn update(&self, w: &mut ContactWork, h: &mut ContactHistory, dt: f64) {
        let inputs = RollingInputs {
            normal: w.normal.into(),
            relative_spin: w.relative_spin.into(),
            effective_radius: w.effective_radius,
            normal_stiffness: w.stiffness,
            rolling_inertia: w.rolling_inertia,
            cap: self.cap.of(w),
        };
        let (torque, kept) = self.step(h.rolling.into(), &inputs, dt);
        w.rolling = torque.into();
        h.rolling = kept.into();
    }

    /// [`SpringLimit::step`] lane by lane.
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        spring_limit_rolling_lanes(self, c, dt)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `SpringLimit`'s `apply`, compiled for the CPU's widest SIMD units.
    fn spring_limit_rolling_lanes(this: &SpringLimit, c: &mut ContactChunk, dt: f64) {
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
            let inputs = RollingInputs {
                normal: [nx[q], ny[q], nz[q]],
                relative_spin: [wx[q], wy[q], wz[q]],
                effective_radius: rs[q],
                normal_stiffness: stiff[q],
                rolling_inertia: inertia[q],
                cap: this.cap.value(rep[q], coh[q]),
            };
            let (torque, kept) = this.step([sx[q], sy[q], sz[q]], &inputs, dt);
            [ox[q], oy[q], oz[q]] = torque;
            [sx[q], sy[q], sz[q]] = kept;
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
