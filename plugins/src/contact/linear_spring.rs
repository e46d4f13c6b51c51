//! Tangential linear spring with history and a Coulomb cap (Silbert et al. 2001; Herrmann &
//! Luding 1998; HSS15 §3). Each step the spring u_t is turned rigidly into the current tangent
//! plane (length kept), advanced by v_t dt, and the trial force f* = −k_t u_t − γ_t v_t is
//! capped at μ|F_n|; when capped, the spring is reset to reproduce the capped force
//! (u_t = −(f + γ_t v_t)/k_t).

use super::CapForce;
use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{
    ContactChunk, ContactHistory, ContactWork, TangentialModel, tangent_projection,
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

impl LinearSpring {
    /// The one formula of the model, branch-free so that a loop over chunk lanes vectorises:
    /// from the stored spring u_t, the normal n̂, the tangential velocity v_t, the normal
    /// force `cap` that bounds friction and the step `dt`, the force on i and the new spring.
    #[inline(always)]
    pub fn step(
        &self,
        spring: [f64; 3],
        normal: [f64; 3],
        v_t: [f64; 3],
        cap: f64,
        dt: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let (k, d) = (self.stiffness, self.damping);
        let proj = tangent_projection(spring, normal);
        // written out component by component (array `map` closures are not always inlined
        // in a lane loop, and then it does not vectorise)
        let u = [
            proj[0] + v_t[0] * dt,
            proj[1] + v_t[1] * dt,
            proj[2] + v_t[2] * dt,
        ];
        let trial = [
            -u[0] * k - v_t[0] * d,
            -u[1] * k - v_t[1] * d,
            -u[2] * k - v_t[2] * d,
        ];
        let limit = self.friction * cap;
        let mag2 = trial[0] * trial[0] + trial[1] * trial[1] + trial[2] * trial[2];
        // sliding: the force sits on the Coulomb cone and the spring reproduces it
        let slide = mag2 > limit * limit;
        let scale = limit / mag2.sqrt();
        let f = [trial[0] * scale, trial[1] * scale, trial[2] * scale];
        let pick = |a: f64, b: f64| if slide { a } else { b };
        let force = [
            pick(f[0], trial[0]),
            pick(f[1], trial[1]),
            pick(f[2], trial[2]),
        ];
        let kept = [
            pick(-(f[0] + v_t[0] * d) / k, u[0]),
            pick(-(f[1] + v_t[1] * d) / k, u[1]),
            pick(-(f[2] + v_t[2] * d) / k, u[2]),
        ];
        (force, kept)
    }
}

#[typetag::serde(name = "linear-spring")]
impl TangentialModel for LinearSpring {
    #[inline]
    fn update(&self, w: &mut ContactWork, h: &mut ContactHistory, dt: f64) {
        let (f, u) = self.step(
            h.tangential.into(),
            w.normal.into(),
            w.tangential_velocity.into(),
            self.cap.of(w),
            dt,
        );
        w.tangential = f.into();
        h.tangential = u.into();
    }

    /// [`LinearSpring::step`] lane by lane.
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        linear_spring_tangential_lanes(self, c, dt)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `LinearSpring`'s `apply`, compiled for the CPU's widest SIMD units.
    fn linear_spring_tangential_lanes(this: &LinearSpring, c: &mut ContactChunk, dt: f64) {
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
            let (f, u) = this.step(
                [sx[q], sy[q], sz[q]],
                [nx[q], ny[q], nz[q]],
                [vx[q], vy[q], vz[q]],
                this.cap.value(rep[q], coh[q]),
                dt,
            );
            [tx[q], ty[q], tz[q]] = f;
            [sx[q], sy[q], sz[q]] = u;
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
            ParamSpec { name: "cap", unit: "", default: Some("\"total\""), kind: ParamKind::Choice { allowed: &["total", "repulsive"] }, description: "normal force bounding friction: total |F_r - F_c| (HSS15) or repulsive F_r" },
        ],
        example: "model = \"linear-spring\"\nstiffness = 2.0e4\nfriction = 0.5\ndamping = 0.0\ncap = \"total\"",
    }
}
