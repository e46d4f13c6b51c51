//! JKR adhesion (Johnson, Kendall & Roberts 1971) as a cohesion slot on a Hertz normal slot.
//!
//! For an effective radius R*, effective modulus E* and work of adhesion W (energy per area;
//! twice the surface energy of each solid), the JKR contact of radius a has overlap
//! ξ = a²/R* − √(2πWa/E*) and normal force F = 4E*a³/(3R*) − √(8πWE*a³) (repulsive
//! positive). With A = (2πWR*²/E*)^{1/3}, the radius at zero overlap, and a = t²A these read
//! ξ = (A²/R*)(t⁴ − t) and F = πWR*((8/3)t⁶ − 4t³). The contact forms at touch with
//! F = −(4/3)πWR*, passes through its largest pull (3/2)πWR* (the pull-off force) at
//! t³ = 3/4, and under imposed separation breaks where dξ/dt = 0, t_c = 4^{−1/3}: at the gap
//! 3·4^{−4/3} A²/R* (= 3a_c²/R*) with F = −(5/6)πWR*. The slot's reach is that gap.
//!
//! The normal slot gives Hertz's k_n ξ^{3/2} with E* = 3k_n/(4√R*) (talus's `hertz` has one
//! k_n for every pair), and this slot the difference, k_n ξ^{3/2} (for ξ > 0; zero for a neck) − F ≥ 0, so that the
//! pair's total normal force is JKR's. The slot also sets the contact radius a = t²A.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use talus_core::dem::contact::{CohesionModel, ContactChunk, ContactWork, NormalModel};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// t_c = 4^{−1/3}: where a JKR contact under imposed separation breaks (a = t_c² A).
const BREAK_T: f64 = 0.629_960_524_947_436_6;

/// JKR adhesion on a Hertz normal slot.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jkr {
    /// W, the work of adhesion (energy / area).
    pub work_of_adhesion: f64,
    /// k_n of the law's Hertz normal slot (set by `prepare`).
    #[serde(skip)]
    hertz_stiffness: f64,
}

impl Jkr {
    /// A²/R* (length) for a pair of effective radius `r_eff`: (8πW/(3k_n))^{2/3} R*^{2/3}.
    #[inline(always)]
    fn length_scale(&self, r_eff: f64) -> f64 {
        (8.0 * PI * self.work_of_adhesion / (3.0 * self.hertz_stiffness) * r_eff).powf(2.0 / 3.0)
    }

    /// The one JKR formula of this slot: (cohesion ≥ 0, contact radius a) at overlap ξ for
    /// a pair of effective radius `r_eff` (a formed contact; ξ may be negative, a neck).
    #[inline(always)]
    pub fn pair(&self, overlap: f64, r_eff: f64) -> (f64, f64) {
        if self.work_of_adhesion == 0.0 {
            // no adhesion: Hertz's own contact radius
            return (0.0, (r_eff * overlap.max(0.0)).sqrt());
        }
        let scale = self.length_scale(r_eff);
        let t = radius_parameter(overlap / scale);
        let (t3, w) = (t * t * t, self.work_of_adhesion);
        let jkr = PI * w * r_eff * (8.0 / 3.0 * t3 * t3 - 4.0 * t3);
        let hertz = if overlap > 0.0 {
            self.hertz_stiffness * overlap * overlap.sqrt()
        } else {
            0.0
        };
        // A = √(scale · R*)
        ((hertz - jkr).max(0.0), t * t * (scale * r_eff).sqrt())
    }
}

/// The root t ≥ t_c of t⁴ − t = Δ (Newton from the right, where it converges monotonically;
/// Δ below the break value gives t_c).
#[inline(always)]
fn radius_parameter(delta: f64) -> f64 {
    let mut t = 1.0 + delta.max(0.0).sqrt().sqrt();
    for _ in 0..64 {
        let f = t * t * t * t - t - delta;
        let step = f / (4.0 * t * t * t - 1.0);
        t -= step;
        // converged, or past the break (a negative slope), or not a number
        if step.is_nan() || step <= 1e-15 * t {
            break;
        }
    }
    t.max(BREAK_T)
}

#[typetag::serde(name = "jkr")]
impl CohesionModel for Jkr {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.pair(w.overlap, w.effective_radius).0
    }

    fn prepare(&mut self, normal: &dyn NormalModel) -> Result<(), String> {
        self.hertz_stiffness = normal.hertz_stiffness().ok_or_else(|| {
            "jkr builds on a Hertz normal slot (model = \"hertz\"): its E* = 3 k_n / (4 sqrt R*) \
             sets the adhesion"
                .to_string()
        })?;
        Ok(())
    }

    fn has_reach(&self) -> bool {
        self.work_of_adhesion > 0.0
    }

    /// The break gap 3·4^{−4/3} A²/R* (= 3 a_c²/R*).
    fn reach(&self, r_eff: f64) -> f64 {
        3.0 * BREAK_T.powi(4) * self.length_scale(r_eff)
    }

    fn apply(&self, c: &mut ContactChunk) {
        jkr_cohesion_lanes(self, c)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `Jkr`'s `apply`, compiled for the CPU's widest SIMD units.
    fn jkr_cohesion_lanes(this: &Jkr, c: &mut ContactChunk) {
        let n = c.len;
        for q in 0..n {
            let (f, a) = this.pair(c.overlap[q], c.effective_radius[q]);
            c.cohesion[q] = f;
            c.contact_radius[q] = a;
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "jkr",
        summary: "JKR adhesion on a Hertz normal slot: pull-off (3/2) pi W R*, necks that break at a gap 3 a_c^2/R* (Johnson, Kendall & Roberts 1971)",
        params: &[ParamSpec { name: "work_of_adhesion", unit: "energy/area", default: None, kind: ParamKind::non_negative(), description: "W (twice each solid's surface energy)" }],
        example: "model = \"jkr\"\nwork_of_adhesion = 0.05",
    }
}
