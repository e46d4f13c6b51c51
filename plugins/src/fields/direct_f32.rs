//! Direct-summation self-gravity in single precision with double accumulation, O(N²) but
//! vectorised and each pair of grains computed once: the fastest field at a few thousand
//! grains (the crossover with `fmm` is measured in `docs/benchmarks.md`).
//!
//! a_i = Σ_j G m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}, φ_i = −Σ_j G m_j / (|x_j − x_i|² + ε²)^{1/2},
//! as `direct`, with the arithmetic of `mutual`: the
//! grains measured in f32 from their centre of mass, cut in index order into tiles of
//! `tile` grains, every pair of tiles (and every tile with itself) summed once for both in
//! parallel, and each tile's results added in a fixed order. The relative force error is
//! about 1e-7 per pair and below 2e-6 rms (tested), and the result does not depend on the
//! number of threads.

use super::direct::Sources;
use super::mutual::{Grains, pair_slabs};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use talus_core::dem::field::Field;
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Direct self-gravity in single precision.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectF32 {
    /// G in the config's units.
    pub gravitational_constant: f64,
    /// Plummer softening length ε (0: Newtonian).
    #[serde(default)]
    pub softening: f64,
    /// Recompute every this many steps.
    #[serde(default = "one")]
    pub refresh_every: u64,
    /// Grains per tile (the unit of parallel work), at least 1.
    #[serde(default = "default_tile")]
    pub tile: usize,
}

fn one() -> u64 {
    1
}
fn default_tile() -> usize {
    256
}

impl DirectF32 {
    /// Newtonian, every step, tiles of 256 grains.
    pub fn new(gravitational_constant: f64) -> Self {
        Self {
            gravitational_constant,
            softening: 0.0,
            refresh_every: 1,
            tile: default_tile(),
        }
    }

    /// The acceleration a = G Σ m d / r³ and the potential φ = −G Σ m / r of every grain.
    pub fn evaluate(&self, p: &Particles) -> (Vec<Vec3>, Vec<f64>) {
        let tile = self.tile.max(1);
        self.evaluate_in_batches(p, (SLAB_BYTES / (64 * tile)).max(1))
    }

    /// [`Self::evaluate`], `batch` pairs of tiles at a time: each batch's slabs are added to
    /// the tiles' sums before the next is computed, so the slabs take 64 bytes per grain of a
    /// tile per pair of the batch (at most about `SLAB_BYTES`), and the sums are added in
    /// the same order whatever the batch.
    fn evaluate_in_batches(&self, p: &Particles, batch: usize) -> (Vec<Vec3>, Vec<f64>) {
        let n = p.len();
        let src = Sources::gather(p, 0..n);
        let mass: f64 = src.m.iter().sum();
        let centre = [&src.x, &src.y, &src.z].map(|v| {
            let moment: f64 = v.iter().zip(&src.m).map(|(x, m)| x * m).sum();
            if mass > 0.0 { moment / mass } else { 0.0 }
        });
        let grains = Grains::relative(&src, centre);
        let tile = self.tile.max(1);
        let tiles = tiles(n, tile);
        let pairs = tile_pairs(&tiles);
        let eps2 = (self.softening * self.softening) as f32;
        let batch = batch.max(1);
        let mut sums = vec![[0.0; 4]; n];
        for (k, chunk) in pairs.chunks(batch).enumerate() {
            let (slabs, offsets) = pair_slabs(&grains, chunk, eps2);
            let window = Batch {
                first: k * batch,
                slabs: &slabs,
                offsets: &offsets,
            };
            sums.par_chunks_mut(tile)
                .enumerate()
                .for_each(|(t, mine)| add_tile(t, &tiles, &window, mine));
        }
        let g = self.gravitational_constant;
        sums.iter()
            .map(|s| (Vec3::new(s[0], s[1], s[2]) * g, -g * s[3]))
            .unzip()
    }
}

/// The slabs of one evaluation's pairs of tiles are held at most this many bytes at a time.
const SLAB_BYTES: usize = 64 << 20;

/// The slabs of a batch of the list of pairs of tiles: pairs `first..first + offsets.len() − 1`.
struct Batch<'a> {
    first: usize,
    slabs: &'a [[f64; 4]],
    offsets: &'a [usize],
}

/// The grains 0..n cut into consecutive tiles of `tile`.
fn tiles(n: usize, tile: usize) -> Vec<Range<usize>> {
    (0..n.div_ceil(tile))
        .map(|t| t * tile..((t + 1) * tile).min(n))
        .collect()
}

/// Every tile with itself and with each later tile: (0, 0), (0, 1), …, (0, T−1), (1, 1), …
fn tile_pairs(tiles: &[Range<usize>]) -> Vec<[Range<usize>; 2]> {
    let mut pairs = Vec::with_capacity(tiles.len() * (tiles.len() + 1) / 2);
    for (a, ta) in tiles.iter().enumerate() {
        for tb in &tiles[a..] {
            pairs.push([ta.clone(), tb.clone()]);
        }
    }
    pairs
}

/// Tile `t`'s sums from the pairs of `batch`: its parts of the slabs of the pairs (a, t) for
/// a < t, then (t, b) for b ≥ t, in that (list) order, added to `out`. Pair (a, b) is number
/// a·T − a(a−1)/2 + (b − a) of `tile_pairs` with T tiles.
fn add_tile(t: usize, tiles: &[Range<usize>], batch: &Batch, out: &mut [[f64; 4]]) {
    let count = tiles.len();
    let index = |a: usize, b: usize| a * count - a * a.saturating_sub(1) / 2 + (b - a);
    let pairs = batch.first..batch.first + batch.offsets.len() - 1;
    let n = out.len();
    let mut add = |pair: usize, part: usize| {
        if pairs.contains(&pair) {
            let from = batch.offsets[pair - batch.first] + part;
            for (o, s) in out.iter_mut().zip(&batch.slabs[from..from + n]) {
                for (x, y) in o.iter_mut().zip(s) {
                    *x += y;
                }
            }
        }
    };
    for (a, first) in tiles[..t].iter().enumerate() {
        // t is the second tile of the pair: its part follows a's
        add(index(a, t), first.len());
    }
    for b in t..count {
        add(index(t, b), 0);
    }
}

#[typetag::serde(name = "direct-f32")]
impl Field for DirectF32 {
    fn accelerations(&self, _time: f64, p: &Particles, acc: &mut [Vec3]) {
        let (a, _) = self.evaluate(p);
        acc.copy_from_slice(&a);
    }

    fn refresh_interval(&self) -> u64 {
        self.refresh_every
    }

    fn potential_energy(&self, p: &Particles) -> Option<f64> {
        let (_, phi) = self.evaluate(p);
        Some(super::self_energy(&phi, &p.mass))
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Field,
        name: "direct-f32",
        summary: "direct-summation self-gravity in f32 lanes with f64 accumulation, each pair once, O(N^2); fastest at a few thousand grains",
        params: &[
            ParamSpec { name: "gravitational_constant", unit: "length^3/(mass time^2)", default: None, kind: ParamKind::positive(), description: "G" },
            ParamSpec { name: "softening", unit: "length", default: Some("0.0"), kind: ParamKind::non_negative(), description: "Plummer softening" },
            ParamSpec { name: "refresh_every", unit: "steps", default: Some("1"), kind: ParamKind::integer(1, 1_000_000_000), description: "recompute the field every n steps" },
            ParamSpec { name: "tile", unit: "grains", default: Some("256"), kind: ParamKind::integer(1, 1_000_000), description: "grains per tile of parallel work" },
        ],
        example: "model = \"direct-f32\"\ngravitational_constant = 0.3183098861837907\nsoftening = 0.0\nrefresh_every = 1\ntile = 256",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Batches of any size give the same bits: the slabs are added in list order either way.
    #[test]
    fn batches_change_no_bit() {
        let mut p = Particles::default();
        for k in 0..100 {
            let f = k as f64;
            let at =
                Vec3::new((1.3 * f).sin(), (0.7 * f).cos(), (2.9 * f).sin()) * (1.0 + 0.01 * f);
            p.push(at, 0.01, 1.0 + 0.1 * (f * 0.37).sin(), 0);
        }
        let f = DirectF32 {
            tile: 16,
            ..DirectF32::new(1.0)
        };
        let whole = f.evaluate_in_batches(&p, usize::MAX);
        for batch in [1, 2, 7] {
            assert_eq!(f.evaluate_in_batches(&p, batch), whole, "batch {batch}");
        }
    }
}
