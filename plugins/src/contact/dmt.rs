//! DMT adhesion (Derjaguin, Muller & Toporov 1975): a constant pull 2πWR* while the grains
//! overlap, on top of the normal slot (Hertz in the DMT theory), W the work of adhesion. The
//! contact forms and breaks at touch, so loading and unloading follow the same path; the
//! pull-off force is 2πWR*.

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{CohesionModel, ContactChunk, ContactWork};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// DMT adhesion.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dmt {
    /// W, the work of adhesion (energy / area).
    pub work_of_adhesion: f64,
}

impl Dmt {
    /// The one DMT formula: the pull 2πWR* (force) of a pair of effective radius `r_eff`.
    #[inline(always)]
    pub fn pull(&self, r_eff: f64) -> f64 {
        2.0 * std::f64::consts::PI * self.work_of_adhesion * r_eff
    }
}

#[typetag::serde(name = "dmt")]
impl CohesionModel for Dmt {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.pull(w.effective_radius)
    }

    fn apply(&self, c: &mut ContactChunk) {
        dmt_cohesion_lanes(self, c)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `Dmt`'s `apply`, compiled for the CPU's widest SIMD units.
    fn dmt_cohesion_lanes(this: &Dmt, c: &mut ContactChunk) {
        let n = c.len;
        let (r, out) = (&c.effective_radius[..n], &mut c.cohesion[..n]);
        for q in 0..n {
            out[q] = this.pull(r[q]);
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "dmt",
        summary: "DMT adhesion: a constant pull 2 pi W R* while in contact (Derjaguin, Muller & Toporov 1975)",
        params: &[ParamSpec { name: "work_of_adhesion", unit: "energy/area", default: None, kind: ParamKind::non_negative(), description: "W (twice each solid's surface energy)" }],
        example: "model = \"dmt\"\nwork_of_adhesion = 0.05",
    }
}
