//! Cohesion of Sánchez & Scheeres (HSS15 eq. 21): f_c = 2π r1² r2² / (r1² + r2²) σ_yy toward the
//! partner while in contact (π a² σ_yy for equal spheres).

use serde::{Deserialize, Serialize};
use talus_core::dem::contact::{CohesionModel, ContactChunk, ContactWork};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Interparticle cohesion from a tensile strength.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SanchezScheeres {
    /// σ_yy, the tensile strength of the contact (stress).
    pub tensile_strength: f64,
}

impl SanchezScheeres {
    /// The one formula: f_c = 2π r_i² r_j² / (r_i² + r_j²) σ_yy for grain radii r_i, r_j.
    #[inline(always)]
    pub fn pull(&self, radius_i: f64, radius_j: f64) -> f64 {
        let (a, b) = (radius_i * radius_i, radius_j * radius_j);
        2.0 * std::f64::consts::PI * a * b / (a + b) * self.tensile_strength
    }
}

#[typetag::serde(name = "sanchez-scheeres")]
impl CohesionModel for SanchezScheeres {
    #[inline]
    fn force(&self, w: &ContactWork) -> f64 {
        self.pull(w.radius_i, w.radius_j)
    }

    fn apply(&self, c: &mut ContactChunk) {
        sanchez_scheeres_cohesion_lanes(self, c)
    }
}

talus_core::lane_kernel! {
    /// The lane loop of `SanchezScheeres`'s `apply`, compiled for the CPU's widest SIMD units.
    fn sanchez_scheeres_cohesion_lanes(this: &SanchezScheeres, c: &mut ContactChunk) {
        let n = c.len;
        let (ri, rj, out) = (&c.radius_i[..n], &c.radius_j[..n], &mut c.cohesion[..n]);
        for q in 0..n {
            out[q] = this.pull(ri[q], rj[q]);
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "sanchez-scheeres",
        summary: "f_c = 2 pi r1^2 r2^2/(r1^2+r2^2) sigma_yy toward the partner while in contact (HSS15 eq. 21)",
        params: &[ParamSpec { name: "tensile_strength", unit: "stress", default: None, kind: ParamKind::non_negative(), description: "sigma_yy of the contact" }],
        example: "model = \"sanchez-scheeres\"\ntensile_strength = 10.0",
    }
}
