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

impl Direct {
    /// Newtonian (unsoftened) direct gravity evaluated every step.
    pub fn new(gravitational_constant: f64) -> Self {
        Self {
            gravitational_constant,
            softening: 0.0,
            refresh_every: 1,
        }
    }
}

/// Positions and masses as separate arrays, for vectorised pair sums.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    /// x coordinates.
    pub x: Vec<f64>,
    /// y coordinates.
    pub y: Vec<f64>,
    /// z coordinates.
    pub z: Vec<f64>,
    /// masses.
    pub m: Vec<f64>,
}

impl Sources {
    /// Empty every array, keeping the capacity.
    pub fn clear(&mut self) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.m] {
            v.clear();
        }
    }

    /// Append the sources `range` of `other`.
    pub fn extend_from(&mut self, other: &Sources, range: std::ops::Range<usize>) {
        self.x.extend_from_slice(&other.x[range.clone()]);
        self.y.extend_from_slice(&other.y[range.clone()]);
        self.z.extend_from_slice(&other.z[range.clone()]);
        self.m.extend_from_slice(&other.m[range]);
    }

    /// The grains in the order given by `order`.
    pub fn gather(p: &Particles, order: impl Iterator<Item = usize>) -> Self {
        let mut s = Sources::default();
        for k in order {
            let x = p.position[k];
            s.x.push(x.x);
            s.y.push(x.y);
            s.z.push(x.z);
            s.m.push(p.mass[k]);
        }
        s
    }
}

const LANES: usize = 4;

/// Σ_j G m_j (x_j − x) / (|x_j − x|² + ε²)^{3/2} over the sources in `range`. A source at
/// exactly `x` (the grain itself) contributes nothing when ε = 0 (its offset is zero). Four
/// fixed accumulator lanes keep the summation order fixed (results do not depend on threads)
/// and let the compiler vectorise the loop.
#[inline]
pub fn pair_sum(s: &Sources, range: std::ops::Range<usize>, x: &Vec3, g: f64, eps2: f64) -> Vec3 {
    let (xs, ys, zs, ms) = (
        &s.x[range.clone()],
        &s.y[range.clone()],
        &s.z[range.clone()],
        &s.m[range],
    );
    let (mut ax, mut ay, mut az) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
    let chunks = xs
        .chunks_exact(LANES)
        .zip(ys.chunks_exact(LANES))
        .zip(zs.chunks_exact(LANES).zip(ms.chunks_exact(LANES)));
    for ((cx, cy), (cz, cm)) in chunks {
        for l in 0..LANES {
            let (dx, dy, dz) = (cx[l] - x.x, cy[l] - x.y, cz[l] - x.z);
            let r2 = (dx * dx + dy * dy + dz * dz + eps2).max(1e-100);
            let w = cm[l] / (r2 * r2.sqrt());
            ax[l] += dx * w;
            ay[l] += dy * w;
            az[l] += dz * w;
        }
    }
    let mut a = Vec3::new(ax.iter().sum(), ay.iter().sum(), az.iter().sum());
    let n = xs.len() / LANES * LANES;
    for k in n..xs.len() {
        let (dx, dy, dz) = (xs[k] - x.x, ys[k] - x.y, zs[k] - x.z);
        let r2 = (dx * dx + dy * dy + dz * dz + eps2).max(1e-100);
        let w = ms[k] / (r2 * r2.sqrt());
        a += Vec3::new(dx, dy, dz) * w;
    }
    a * g
}

#[typetag::serde(name = "direct")]
impl Field for Direct {
    fn accelerations(&self, _time: f64, p: &Particles, acc: &mut [Vec3]) {
        let (g, e2) = (self.gravitational_constant, self.softening * self.softening);
        let src = Sources::gather(p, 0..p.len());
        acc.par_iter_mut()
            .enumerate()
            .for_each(|(i, a)| *a = pair_sum(&src, 0..p.len(), &p.position[i], g, e2));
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
            ParamSpec { name: "refresh_every", unit: "steps", default: Some("1"), kind: ParamKind::integer(1, 1_000_000_000), description: "recompute the field every n steps" },
        ],
        example: "model = \"direct\"\ngravitational_constant = 0.3183098861837907\nsoftening = 0.0\nrefresh_every = 1",
    }
}
