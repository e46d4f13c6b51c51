//! Damping set by a target restitution coefficient e: F_d = c sqrt(m* S(ξ)) dξ/dt with
//! S = dF_e/dξ the normal stiffness. For a power-law spring F_e = k ξ^p this makes e independent
//! of the impact speed (for Hertz it is the Tsuji et al. 1992 form ∝ ξ^{1/4}); c is calibrated
//! once, when the law is assembled, by integrating the dimensionless impact (clamp included) so
//! that the engine's restitution equals e.

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{ContactChunk, ContactWork, DampingModel, NormalModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Restitution-calibrated damping.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Restitution {
    /// Target normal restitution coefficient e in (0, 1].
    pub coefficient: f64,
    /// The calibrated dimensionless damping c (set by `prepare`).
    #[serde(skip)]
    pub damping_factor: f64,
}

impl Restitution {
    /// The one formula: F_d = c √(m* dF_e/dξ) dξ/dt.
    #[inline(always)]
    pub fn dashpot(&self, effective_mass: f64, stiffness: f64, overlap_rate: f64) -> f64 {
        self.damping_factor * (effective_mass * stiffness).sqrt() * overlap_rate
    }
}

/// Restitution of the dimensionless impact x'' = −max(x^p + c sqrt(p x^{p−1}) x', 0), x(0) = 0,
/// x'(0) = 1, by RK4.
pub fn dimensionless_restitution(p: f64, c: f64) -> f64 {
    let acc = |x: f64, v: f64| {
        if x <= 0.0 {
            return 0.0;
        }
        -(x.powf(p) + c * (p * x.powf(p - 1.0)).sqrt() * v).max(0.0)
    };
    // elastic contact time of this oscillator is O(1); 4000 steps of 1e-3 resolve it
    let h = 1e-3;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..200_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x <= 0.0 {
            return -v;
        }
    }
    0.0
}

#[typetag::serde(name = "restitution")]
impl DampingModel for Restitution {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.dashpot(w.effective_mass, w.stiffness, w.overlap_rate)
    }

    fn apply(&self, c: &mut ContactChunk) {
        restitution_damping_lanes(self, c)
    }

    fn prepare(&mut self, normal: &dyn NormalModel) -> Result<(), String> {
        let p = normal
            .power_law_exponent()
            .ok_or("restitution damping needs a power-law normal model (\"hertz\" or \"hooke\")")?;
        let e = self.coefficient;
        if !(e > 0.0 && e <= 1.0) {
            return Err(format!("coefficient must lie in (0, 1], got {e}"));
        }
        self.damping_factor = damping_factor_for(p, e)?;
        Ok(())
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `Restitution`'s `apply`, compiled for the CPU's widest SIMD units.
    fn restitution_damping_lanes(this: &Restitution, c: &mut ContactChunk) {
        let n = c.len;
        let (m, k, rate) = (
            &c.effective_mass[..n],
            &c.stiffness[..n],
            &c.overlap_rate[..n],
        );
        let out = &mut c.damping[..n];
        for q in 0..n {
            out[q] = this.dashpot(m[q], k[q], rate[q]);
        }
    }
}

/// The dimensionless damping c whose impact restitution is `e` for exponent `p`, by
/// bisection on [`dimensionless_restitution`]; remembered per (p, e) for the life of the
/// process (a pure function, so the memo changes no result: every law of every case of an
/// experiment prepares the same few pairs).
fn damping_factor_for(p: f64, e: f64) -> Result<f64, String> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static MEMO: OnceLock<Mutex<HashMap<(u64, u64), f64>>> = OnceLock::new();
    let memo = MEMO.get_or_init(Default::default);
    let key = (p.to_bits(), e.to_bits());
    if let Some(&c) = memo.lock().expect("memo").get(&key) {
        return Ok(c);
    }
    let c = solve_damping_factor(p, e)?;
    memo.lock().expect("memo").insert(key, c);
    Ok(c)
}

fn solve_damping_factor(p: f64, e: f64) -> Result<f64, String> {
    let (mut lo, mut hi) = (0.0, 1.0);
    while dimensionless_restitution(p, hi) > e {
        hi *= 2.0;
        if hi > 1e3 {
            return Err(format!("restitution {e} is too small to reach"));
        }
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if dimensionless_restitution(p, mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactDamping,
        name: "restitution",
        summary: "F_d = c sqrt(m* dF/dxi) d(xi)/dt, c calibrated to a target restitution (speed-independent for hertz/hooke)",
        params: &[ParamSpec { name: "coefficient", unit: "-", default: None, kind: ParamKind::Number { min: 0.0, max: 1.0, min_inclusive: false, max_inclusive: true }, description: "target normal restitution e" }],
        example: "model = \"restitution\"\ncoefficient = 0.5",
    }
}
