//! Neighbour search: a hashed cell grid builds a Verlet list of candidate pairs within
//! a_i + a_j + skin; the list is rebuilt when any grain has moved more than skin/2 since the
//! last build. Contact history is carried over to the new list by pair identity (a merge of
//! the two sorted lists).

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::ContactHistory;
use super::particles::{Particles, Vec3};
use super::team::{Member, Team};
use std::sync::Mutex;

/// Candidate pairs (i < j), one list per contact law.
type PairsByLaw = Vec<Vec<(u32, u32)>>;

/// The Verlet pair list, grouped by contact law.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

    /// Positions at the last build (empty before the first).
    pub fn reference(&self) -> &[Vec3] {
        &self.reference
    }

    /// Squared displacement since the last build beyond which the list is stale, (skin/2)².
    pub fn rebuild_distance2(&self) -> f64 {
        0.25 * self.skin * self.skin
    }

    /// Whether the list must be rebuilt (a grain moved more than skin/2, or the grain count
    /// changed).
    pub fn needs_rebuild(&self, p: &Particles, boundary: &Boundary) -> bool {
        if self.reference.len() != p.len() {
            return true;
        }
        let limit = self.rebuild_distance2();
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
        self.build_on(p, boundary, table, history, None)
    }

    /// [`NeighborList::build`] with the candidate search split over a thread team (runs of
    /// cells holding about equal numbers of grains); the list is the same for any team.
    pub fn build_on(
        &mut self,
        p: &Particles,
        boundary: &Boundary,
        table: &PairTable,
        history: &[ContactHistory],
        team: Option<&Team>,
    ) -> Vec<ContactHistory> {
        let old_pairs = std::mem::take(&mut self.pairs);
        let old_groups = std::mem::take(&mut self.groups);
        let n = p.len();
        let max_r = p.radius.iter().cloned().fold(0.0, f64::max);
        let grid = CellGrid::new(p, boundary, 2.0 * max_r + self.skin);
        let laws = table.laws.len();
        let size = team.map_or(1, Team::size);
        let found: Vec<Mutex<PairsByLaw>> = (0..size).map(|_| Mutex::new(Vec::new())).collect();
        let skin = self.skin;
        let search = |member: Member<'_>| {
            // cells [first, last) hold about n / size grains
            let ncell = grid.start.len() - 1;
            let cut = |k: usize| {
                let target = n * k / member.size;
                grid.start
                    .partition_point(|&s| (s as usize) < target)
                    .min(ncell)
            };
            let (first, last) = if member.index + 1 == member.size {
                (cut(member.index), ncell)
            } else {
                (cut(member.index), cut(member.index + 1))
            };
            let mut by_law: PairsByLaw = vec![Vec::new(); laws];
            grid.for_each_candidate(first..last, |i, j| {
                let (iu, ju) = (i as usize, j as usize);
                let reach = p.radius[iu] + p.radius[ju] + skin;
                if boundary
                    .displacement(&p.position[iu], &p.position[ju])
                    .norm_squared()
                    < reach * reach
                {
                    let (a, b) = if i < j { (i, j) } else { (j, i) };
                    let law = table.law_of(p.material[iu], p.material[ju]);
                    by_law[law as usize].push((a, b));
                }
            });
            *found[member.index]
                .lock()
                .unwrap_or_else(|e| e.into_inner()) = by_law;
        };
        match team {
            Some(t) => t.run(search),
            None => search(Member::alone()),
        }
        let mut by_law: Vec<Vec<(u32, u32)>> = vec![Vec::new(); laws];
        for part in found {
            let part = part.into_inner().unwrap_or_else(|e| e.into_inner());
            for (law, list) in part.into_iter().enumerate() {
                by_law[law].extend(list);
            }
        }
        for list in &mut by_law {
            list.sort_unstable();
            if grid.needs_dedup {
                list.dedup();
            }
        }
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
        // carry the springs over: a pair keeps its law, and both lists are sorted by (i, j)
        // within each law's group, so one merge pass per group finds the survivors
        let mut carried = vec![ContactHistory::default(); self.pairs.len()];
        if history.len() != old_pairs.len() {
            return carried; // no history aligned with the old list: nothing to carry
        }
        for &(start, end, law) in &self.groups {
            let Some(&(old_start, old_end, _)) = old_groups.iter().find(|g| g.2 == law) else {
                continue;
            };
            let old = &old_pairs[old_start..old_end];
            let mut o = 0;
            for (k, pair) in self.pairs[start..end].iter().enumerate() {
                while o < old.len() && old[o] < *pair {
                    o += 1;
                }
                if o < old.len() && old[o] == *pair {
                    carried[start + k] = history[old_start + o];
                }
            }
        }
        carried
    }
}

/// A dense cell grid over the grains' bounding box (or the periodic box), grains sorted by
/// cell with a counting sort. Cells are at least `min_cell` wide; the cell size grows if the
/// box would need more than 8 cells per grain (e.g. a few grains flung far away).
struct CellGrid {
    dims: [i64; 3],
    periodic: [bool; 3],
    start: Vec<u32>,
    order: Vec<u32>,
    /// a periodic axis with fewer than 3 cells makes the stencil visit a cell twice
    needs_dedup: bool,
}

impl CellGrid {
    fn new(p: &Particles, b: &Boundary, min_cell: f64) -> Self {
        let n = p.len();
        let (mut lo, mut hi) = p.bounding_box();
        let mut periodic = [false; 3];
        for k in 0..3 {
            if let Some([l, h]) = b.periodic[k] {
                lo[k] = l;
                hi[k] = h;
                periodic[k] = true;
            }
        }
        let mut size = min_cell.max(1e-300);
        let budget = (8 * n.max(1)) as f64;
        let count = |size: f64| -> [i64; 3] {
            [0, 1, 2].map(|k| (((hi[k] - lo[k]) / size).floor() as i64).max(1))
        };
        while count(size).iter().map(|&d| d as f64).product::<f64>() > budget {
            size *= 1.5;
        }
        let dims = count(size);
        // periodic axes: cells tile the box exactly; open axes: cells of width `size`
        let cell = [0, 1, 2].map(|k| {
            if periodic[k] {
                (hi[k] - lo[k]) / dims[k] as f64
            } else {
                size
            }
        });
        let needs_dedup = (0..3).any(|k| periodic[k] && dims[k] < 3);
        let ncell = (dims[0] * dims[1] * dims[2]) as usize;
        let mut cell_of = vec![0u32; n];
        let mut start = vec![0u32; ncell + 1];
        for (i, x) in p.position.iter().enumerate() {
            let c = [0, 1, 2]
                .map(|k| (((x[k] - lo[k]) / cell[k]).floor() as i64).clamp(0, dims[k] - 1));
            let id = ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as u32;
            cell_of[i] = id;
            start[id as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for (i, &c) in cell_of.iter().enumerate() {
            order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        Self {
            dims,
            periodic,
            start,
            order,
            needs_dedup,
        }
    }

    /// Call `f(i, j)` once for every pair of grains in the same or adjacent cells whose first
    /// cell (in the half-stencil order) is in `cells` (a pair may come twice when
    /// `needs_dedup`). Uses the half stencil: the own cell with j after i in
    /// cell order, and 13 of the 26 neighbour cells.
    fn for_each_candidate(&self, cells: std::ops::Range<usize>, mut f: impl FnMut(u32, u32)) {
        const HALF: [[i64; 3]; 13] = [
            [1, 0, 0],
            [-1, 1, 0],
            [0, 1, 0],
            [1, 1, 0],
            [-1, -1, 1],
            [0, -1, 1],
            [1, -1, 1],
            [-1, 0, 1],
            [0, 0, 1],
            [1, 0, 1],
            [-1, 1, 1],
            [0, 1, 1],
            [1, 1, 1],
        ];
        let d = self.dims;
        for id in cells {
            let c = id as i64;
            let (cx, cy, cz) = (c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1]));
            let own = &self.order[self.start[id] as usize..self.start[id + 1] as usize];
            if own.is_empty() {
                continue;
            }
            for (a, &i) in own.iter().enumerate() {
                for &j in &own[a + 1..] {
                    f(i, j);
                }
            }
            for off in HALF {
                let mut q = [cx + off[0], cy + off[1], cz + off[2]];
                let mut inside = true;
                for k in 0..3 {
                    if q[k] < 0 || q[k] >= d[k] {
                        if self.periodic[k] {
                            q[k] = q[k].rem_euclid(d[k]);
                        } else {
                            inside = false;
                        }
                    }
                }
                if !inside {
                    continue;
                }
                let nid = ((q[2] * d[1] + q[1]) * d[0] + q[0]) as usize;
                if nid == id {
                    continue;
                }
                let other = &self.order[self.start[nid] as usize..self.start[nid + 1] as usize];
                for &i in own {
                    for &j in other {
                        f(i, j);
                    }
                }
            }
        }
    }
}
