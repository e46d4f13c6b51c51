//! Tangential linear spring with history and a Coulomb cap (Silbert et al. 2001; Herrmann &
//! Luding 1998; seed §3). Each step the spring u_t is turned rigidly into the current tangent
//! plane (length kept), advanced by v_t dt, and the trial force f* = −k_t u_t − γ_t v_t is
//! capped at μ|F_n|; when capped, the spring is reset to reproduce the capped force
//! (u_t = −(f + γ_t v_t)/k_t).

use super::CapForce;
use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{
    ContactChunk, ContactHistory, ContactWork, TangentialModel, project_to_tangent_plane,
    tangent_projection,
};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Tangential spring-dashpot with Coulomb limit.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSpring {
    /// k_t, force / length.
    pub stiffness: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// γ_t, force × time / length.
    #[serde(default)]
    pub damping: f64,
    /// Which normal force bounds friction.
    #[serde(default)]
    pub cap: CapForce,
}

#[typetag::serde(name = "linear-spring")]
impl TangentialModel for LinearSpring {
    #[inline]
    fn update(&self, w: &mut ContactWork, h: &mut ContactHistory, dt: f64) {
        let u = project_to_tangent_plane(h.tangential, &w.normal) + w.tangential_velocity * dt;
        let trial = -u * self.stiffness - w.tangential_velocity * self.damping;
        let limit = self.friction * self.cap.of(w);
        let mag2 = trial.norm_squared();
        if mag2 > limit * limit {
            // sliding: the force sits on the Coulomb cone (mag2 > 0 here)
            let f = trial * (limit / mag2.sqrt());
            h.tangential = -(f + w.tangential_velocity * self.damping) / self.stiffness;
            w.tangential = f;
        } else {
            h.tangential = u;
            w.tangential = trial;
        }
    }

    /// The same arithmetic as [`LinearSpring::update`], lane by lane and without branches.
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        let (k, d) = (self.stiffness, self.damping);
        let n = c.len;
        let ContactChunk {
            normal,
            tangential_velocity: vt,
            spring,
            tangential,
            repulsive,
            cohesion,
            ..
        } = c;
        let (nx, ny, nz) = (&normal[0][..n], &normal[1][..n], &normal[2][..n]);
        let (vx, vy, vz) = (&vt[0][..n], &vt[1][..n], &vt[2][..n]);
        let (rep, coh) = (&repulsive[..n], &cohesion[..n]);
        let [sx, sy, sz] = spring;
        let (sx, sy, sz) = (&mut sx[..n], &mut sy[..n], &mut sz[..n]);
        let [tx, ty, tz] = tangential;
        let (tx, ty, tz) = (&mut tx[..n], &mut ty[..n], &mut tz[..n]);
        for q in 0..n {
            let proj = tangent_projection([sx[q], sy[q], sz[q]], [nx[q], ny[q], nz[q]]);
            let u = [
                proj[0] + vx[q] * dt,
                proj[1] + vy[q] * dt,
                proj[2] + vz[q] * dt,
            ];
            let trial = [
                -u[0] * k - vx[q] * d,
                -u[1] * k - vy[q] * d,
                -u[2] * k - vz[q] * d,
            ];
            let cap = self.cap.value(rep[q], coh[q]);
            let limit = self.friction * cap;
            let mag2 = trial[0] * trial[0] + trial[1] * trial[1] + trial[2] * trial[2];
            let slide = mag2 > limit * limit;
            let scale = limit / mag2.sqrt();
            let f = [trial[0] * scale, trial[1] * scale, trial[2] * scale];
            tx[q] = if slide { f[0] } else { trial[0] };
            ty[q] = if slide { f[1] } else { trial[1] };
            tz[q] = if slide { f[2] } else { trial[2] };
            sx[q] = if slide { -(f[0] + vx[q] * d) / k } else { u[0] };
            sy[q] = if slide { -(f[1] + vy[q] * d) / k } else { u[1] };
            sz[q] = if slide { -(f[2] + vz[q] * d) / k } else { u[2] };
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactTangential,
        name: "linear-spring",
        summary: "tangential spring with history, capped at mu |F_n| (Coulomb)",
        params: &[
            ParamSpec { name: "stiffness", unit: "force/length", default: None, kind: ParamKind::positive(), description: "k_t" },
            ParamSpec { name: "friction", unit: "-", default: None, kind: ParamKind::non_negative(), description: "Coulomb coefficient mu" },
            ParamSpec { name: "damping", unit: "force*time/length", default: Some("0.0"), kind: ParamKind::non_negative(), description: "tangential dashpot gamma_t" },
            ParamSpec { name: "cap", unit: "", default: Some("\"total\""), kind: ParamKind::Choice { allowed: &["total", "repulsive"] }, description: "normal force bounding friction: total |F_r - F_c| (seed) or repulsive F_r" },
        ],
        example: "model = \"linear-spring\"\nstiffness = 2.0e4\nfriction = 0.5\ndamping = 0.0\ncap = \"total\"",
    }
}
