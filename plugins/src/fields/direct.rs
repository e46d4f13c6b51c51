//! Direct-summation self-gravity, O(N²): a_i = Σ_j G m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}.
//! The reference for the tree. Each grain sums its partners in index order, so the result does
//! not depend on the number of threads.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use talus_core::dem::field::Field;
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Direct self-gravity.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Direct {
    /// G in the config's units (1/π in the normalised system where π G ρ_bulk = 1).
    pub gravitational_constant: f64,
    /// Plummer softening length ε (0: Newtonian).
    #[serde(default)]
    pub softening: f64,
    /// Recompute every this many steps.
    #[serde(default = "one")]
    pub refresh_every: u64,
}

fn one() -> u64 {
    1
}

/// Acceleration at grain `i` from grains `js` (skipping `i`), softened by `eps2`.
#[inline]
pub fn direct_sum(
    p: &Particles,
    i: usize,
    js: impl Iterator<Item = usize>,
    g: f64,
    eps2: f64,
) -> Vec3 {
    let xi = p.position[i];
    let mut a = Vec3::zeros();
    for j in js {
        if j == i {
            continue;
        }
        let d = p.position[j] - xi;
        let r2 = d.norm_squared() + eps2;
        a += d * (g * p.mass[j] / (r2 * r2.sqrt()));
    }
    a
}

#[typetag::serde(name = "direct")]
impl Field for Direct {
    fn accelerations(&self, p: &Particles, acc: &mut [Vec3]) {
        let (g, e2) = (self.gravitational_constant, self.softening * self.softening);
        acc.par_iter_mut()
            .enumerate()
            .for_each(|(i, a)| *a = direct_sum(p, i, 0..p.len(), g, e2));
    }

    fn refresh_interval(&self) -> u64 {
        self.refresh_every
    }

    fn potential_energy(&self, p: &Particles) -> Option<f64> {
        let (g, e2) = (self.gravitational_constant, self.softening * self.softening);
        let mut u = 0.0;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                u -= g * p.mass[i] * p.mass[j]
                    / ((p.position[j] - p.position[i]).norm_squared() + e2).sqrt();
            }
        }
        Some(u)
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Field,
        name: "direct",
        summary: "direct-summation self-gravity, O(N^2), the reference",
        params: &[
            ParamSpec { name: "gravitational_constant", unit: "length^3/(mass time^2)", default: None, kind: ParamKind::positive(), description: "G" },
            ParamSpec { name: "softening", unit: "length", default: Some("0.0"), kind: ParamKind::non_negative(), description: "Plummer softening" },
            ParamSpec { name: "refresh_every", unit: "steps", default: Some("1"), kind: ParamKind::closed(1.0, 1.0e9), description: "recompute the field every n steps" },
        ],
        example: "model = \"direct\"\ngravitational_constant = 0.3183098861837907\nsoftening = 0.0\nrefresh_every = 1",
    }
}
