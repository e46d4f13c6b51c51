//! Neighbour search: a hashed cell grid builds a Verlet list of candidate pairs within
//! a_i + a_j + skin; the list is rebuilt when any grain has moved more than skin/2 since the
//! last build. Contact history is carried over to the new list by pair identity.

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::ContactHistory;
use super::particles::{Particles, Vec3};
use std::collections::HashMap;

/// The Verlet pair list, grouped by contact law.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Verlet skin (length).
    pub skin: f64,
    /// Candidate pairs (i < j), grouped by law, each group sorted by (i, j).
    pub pairs: Vec<(u32, u32)>,
    /// (start, end, law index) of each group of `pairs`.
    pub groups: Vec<(usize, usize, u16)>,
    /// CSR offsets into `adjacency` per grain.
    pub adjacency_start: Vec<u32>,
    /// Pair indices touching each grain: `pair << 1 | 1` when the grain is the pair's `j`.
    pub adjacency: Vec<u32>,
    /// Positions at the last build.
    reference: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
}

impl NeighborList {
    /// An empty list with a given skin.
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ..Default::default()
        }
    }

    /// Whether the list must be rebuilt (a grain moved more than skin/2, or the grain count
    /// changed).
    pub fn needs_rebuild(&self, p: &Particles, boundary: &Boundary) -> bool {
        if self.reference.len() != p.len() {
            return true;
        }
        let limit = 0.25 * self.skin * self.skin;
        p.position
            .iter()
            .zip(&self.reference)
            .any(|(x, r)| boundary.displacement(r, x).norm_squared() > limit)
    }

    /// Rebuild the list; returns the history of the new pairs, carried over from `history`
    /// (indexed like the old `pairs`).
    pub fn build(
        &mut self,
        p: &Particles,
        boundary: &Boundary,
        table: &PairTable,
        history: &[ContactHistory],
    ) -> Vec<ContactHistory> {
        let mut kept: HashMap<(u32, u32), ContactHistory> = HashMap::new();
        for (pair, h) in self.pairs.iter().zip(history) {
            if *h != ContactHistory::default() {
                kept.insert(*pair, *h);
            }
        }
        let n = p.len();
        let max_r = p.radius.iter().cloned().fold(0.0, f64::max);
        let cell = (2.0 * max_r + self.skin).max(1e-300);
        let key = |x: &Vec3| -> [i64; 3] { [0, 1, 2].map(|k| (x[k] / cell).floor() as i64) };
        let ncell: [Option<i64>; 3] = [0, 1, 2].map(|k| {
            boundary.periodic[k].map(|[lo, hi]| (((hi - lo) / cell).floor() as i64).max(1))
        });
        // periodic axes: wrap cell indices; cells are measured from lo
        let cell_of = |x: &Vec3| -> [i64; 3] {
            let mut c = key(x);
            for k in 0..3 {
                if let (Some(m), Some([lo, _])) = (ncell[k], boundary.periodic[k]) {
                    c[k] = (((x[k] - lo) / cell).floor() as i64).rem_euclid(m);
                }
            }
            c
        };
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for i in 0..n {
            grid.entry(cell_of(&p.position[i]))
                .or_default()
                .push(i as u32);
        }
        let mut by_law: Vec<Vec<(u32, u32)>> = vec![Vec::new(); table.laws.len()];
        let mut cand: Vec<u32> = Vec::new();
        for i in 0..n {
            let c = cell_of(&p.position[i]);
            cand.clear();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let mut q = [c[0] + dx, c[1] + dy, c[2] + dz];
                        for k in 0..3 {
                            if let Some(m) = ncell[k] {
                                q[k] = q[k].rem_euclid(m);
                            }
                        }
                        if let Some(list) = grid.get(&q) {
                            cand.extend(list.iter().filter(|&&j| j as usize > i));
                        }
                    }
                }
            }
            cand.sort_unstable();
            cand.dedup();
            for &j in &cand {
                let ju = j as usize;
                let reach = p.radius[i] + p.radius[ju] + self.skin;
                if boundary
                    .displacement(&p.position[i], &p.position[ju])
                    .norm_squared()
                    < reach * reach
                {
                    let law = table.law_of(p.material[i], p.material[ju]);
                    by_law[law as usize].push((i as u32, j));
                }
            }
        }
        self.pairs.clear();
        self.groups.clear();
        for (law, list) in by_law.into_iter().enumerate() {
            let start = self.pairs.len();
            self.pairs.extend(list);
            if self.pairs.len() > start {
                self.groups.push((start, self.pairs.len(), law as u16));
            }
        }
        // adjacency (CSR), pairs in increasing index for a fixed summation order
        let mut count = vec![0u32; n + 1];
        for &(i, j) in &self.pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        self.adjacency = vec![0; self.pairs.len() * 2];
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            self.adjacency[fill[i as usize] as usize] = (k as u32) << 1;
            fill[i as usize] += 1;
            self.adjacency[fill[j as usize] as usize] = ((k as u32) << 1) | 1;
            fill[j as usize] += 1;
        }
        self.adjacency_start = count;
        self.reference = p.position.clone();
        self.builds += 1;
        self.pairs
            .iter()
            .map(|pr| kept.get(pr).copied().unwrap_or_default())
            .collect()
    }
}
