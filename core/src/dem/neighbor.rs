//! Neighbour search: a hashed cell grid builds a Verlet list of candidate pairs within
//! a_i + a_j + skin (plus the largest reach of a law whose contacts live beyond touch,
//! [`super::config::PairTable::reach_bound`]); the list is rebuilt when any grain has moved
//! more than skin/2 since the last build. Contact history is carried over to the new list by pair identity (a merge of
//! the two sorted lists).
//!
//! **Order.** Grains fall in blocks of [`GRAIN_BLOCK`] consecutive indices. Pairs are ordered
//! by (block of i, contact law, i, j): the engine hands out whole blocks, sums the forces of a
//! block's own pairs on the spot, and only the pairs whose j lies in a later block (the
//! [`NeighborList::cross`] lists) are summed afterwards. Numbering the grains along a
//! space-filling curve ([`Particles::spatial_order`]) keeps those few.

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::ContactHistory;
use super::particles::{Particles, Vec3};
use super::team::{Disjoint, Member, Team, WorkRuns};
use std::sync::Mutex;

/// Grains per block of the pair list's order (see the module notes).
pub const GRAIN_BLOCK: usize = 256;

/// Pieces of the cell grid per team member in the candidate search of a list build.
const SEARCH_PIECES_PER_MEMBER: usize = 8;

/// The block of grain `i`.
#[inline(always)]
pub fn block_of(i: u32) -> usize {
    i as usize / GRAIN_BLOCK
}

/// The grains of block `b` among `n` (the last block may be short).
#[inline]
pub fn block_grains(b: usize, n: usize) -> std::ops::Range<usize> {
    (b * GRAIN_BLOCK).min(n)..((b + 1) * GRAIN_BLOCK).min(n)
}

/// The Verlet pair list in its canonical order (see the module notes).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    /// Verlet skin (length).
    pub skin: f64,
    /// Candidate pairs (i < j), ordered by (block of i, law, i, j).
    pub pairs: Vec<(u32, u32)>,
    /// (start, end, law index) of each run of `pairs` with one block of i and one law, in
    /// list order.
    pub groups: Vec<(usize, usize, u16)>,
    /// CSR offsets into `groups` per grain block: the groups of block b are
    /// `groups[block_groups[b]..block_groups[b + 1]]`.
    #[serde(default)]
    pub block_groups: Vec<u32>,
    /// CSR offsets into `cross` per grain.
    #[serde(default)]
    pub cross_start: Vec<u32>,
    /// Per grain j: the pairs (i, j) whose i lies in an earlier block, in list order.
    #[serde(default)]
    pub cross: Vec<u32>,
    /// Per pair: its position in `cross` (`u32::MAX` for a pair within one block), where the
    /// contact pass leaves what the pair does to its j for the gather to read in grain order.
    #[serde(default)]
    pub cross_slot: Vec<u32>,
    /// Positions at the last build.
    reference: Vec<Vec3>,
    /// Number of builds so far.
    pub builds: u64,
}

/// One grain block's pairs in order, their laws and their carried springs, and its pairs
/// whose j lies in a later block.
#[derive(Default)]
struct BlockPairs {
    pairs: Vec<(u32, u32)>,
    laws: Vec<u16>,
    carried: Vec<ContactHistory>,
    /// (j, position in `pairs`) of the pairs reaching a later block, sorted
    cross: Vec<(u32, u32)>,
    /// (later block, its entries in `cross`), in block order
    reach: Vec<(usize, std::ops::Range<usize>)>,
}

impl BlockPairs {
    /// Fill `cross` and `reach` from `pairs` (block `b`'s).
    fn find_cross(&mut self, b: usize) {
        self.cross.clear();
        self.cross.extend(
            self.pairs
                .iter()
                .enumerate()
                .filter(|&(_, &(_, j))| block_of(j) != b)
                .map(|(k, &(_, j))| (j, k as u32)),
        );
        // the entries are distinct: unstable is stable here
        self.cross.sort_unstable();
        self.reach.clear();
        let cross = &self.cross;
        self.reach.extend(
            runs_of(cross.len(), |k| block_of(cross[k].0))
                .map(|run| (block_of(cross[run.start].0), run)),
        );
    }

    /// The groups of these pairs (runs of one law), numbered from `first`.
    fn groups(&self, first: usize) -> Vec<(usize, usize, u16)> {
        runs_of(self.laws.len(), |k| self.laws[k])
            .map(|run| (first + run.start, first + run.end, self.laws[run.start]))
            .collect()
    }
}

/// The maximal runs of consecutive indices in `0..n` with equal `key`, in order.
fn runs_of<K: PartialEq>(
    n: usize,
    key: impl Fn(usize) -> K,
) -> impl Iterator<Item = std::ops::Range<usize>> {
    let mut k = 0;
    std::iter::from_fn(move || {
        if k >= n {
            return None;
        }
        let (start, first) = (k, key(k));
        k += 1;
        while k < n && key(k) == first {
            k += 1;
        }
        Some(start..k)
    })
}

/// Sort key of a pair in the canonical order.
#[inline(always)]
fn key(law: u16, (i, j): (u32, u32)) -> (usize, u16, u32, u32) {
    (block_of(i), law, i, j)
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

    /// Put the pairs (any order, any grouping; `i < j` within a pair) into the canonical order
    /// and rebuild the groups and cross lists for `n` grains; returns the permutation applied
    /// (new pair k was old pair `order[k]`), for the caller's per-pair records. A list already
    /// in order gets the identity.
    pub fn canonicalize(&mut self, p: &Particles, table: &PairTable) -> Vec<usize> {
        let n = p.len();
        let law_of: Vec<u16> = self
            .pairs
            .iter()
            .map(|&(i, j)| table.law_of(p.material[i as usize], p.material[j as usize]))
            .collect();
        let mut order: Vec<usize> = (0..self.pairs.len()).collect();
        order.sort_by_key(|&k| key(law_of[k], self.pairs[k]));
        let pairs: Vec<(u32, u32)> = order.iter().map(|&k| self.pairs[k]).collect();
        let laws: Vec<u16> = order.iter().map(|&k| law_of[k]).collect();
        self.set_ordered(pairs, &laws, n);
        order
    }

    /// Install `pairs`, already in canonical order with their laws: groups, block groups and
    /// cross lists.
    fn set_ordered(&mut self, pairs: Vec<(u32, u32)>, laws: &[u16], n: usize) {
        self.pairs = pairs;
        self.groups.clear();
        let blocks = n.div_ceil(GRAIN_BLOCK);
        self.block_groups = vec![0; blocks + 1];
        for run in runs_of(self.pairs.len(), |k| (block_of(self.pairs[k].0), laws[k])) {
            let (b, l) = (block_of(self.pairs[run.start].0), laws[run.start]);
            self.groups.push((run.start, run.end, l));
            self.block_groups[b + 1] += 1;
        }
        for b in 0..blocks {
            self.block_groups[b + 1] += self.block_groups[b];
        }
        let mut count = vec![0u32; n + 1];
        for &(i, j) in &self.pairs {
            if block_of(i) != block_of(j) {
                count[j as usize + 1] += 1;
            }
        }
        for g in 0..n {
            count[g + 1] += count[g];
        }
        let mut fill = count.clone();
        self.cross = vec![0; count[n] as usize];
        self.cross_slot = vec![u32::MAX; self.pairs.len()];
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            if block_of(i) != block_of(j) {
                self.cross[fill[j as usize] as usize] = k as u32;
                self.cross_slot[k] = fill[j as usize];
                fill[j as usize] += 1;
            }
        }
        self.cross_start = count;
    }

    /// Whether the groups and cross lists fit `n` grains (false for a list read from a
    /// checkpoint of an older layout, or set by hand).
    pub fn is_indexed(&self, n: usize) -> bool {
        self.block_groups.len() == n.div_ceil(GRAIN_BLOCK) + 1
            && self.cross_start.len() == n + 1
            && self.cross_slot.len() == self.pairs.len()
            && self.groups.last().map_or(0, |g| g.1) == self.pairs.len()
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
        let n = p.len();
        // springs carry over from a list in order for these grains with a history aligned to it
        let carry = self.is_indexed(n) && history.len() == self.pairs.len();
        let (old_ranges, old_laws) = if carry {
            (Some(self.block_ranges()), self.pair_laws())
        } else {
            (None, Vec::new())
        };
        let old_pairs = std::mem::take(&mut self.pairs);
        let max_r = p.radius.iter().cloned().fold(0.0, f64::max);
        // formed contacts of a law with a reach live on up to that gap: list them as far
        let reach = table.reach_bound(max_r);
        let grid = CellGrid::new(p, boundary, 2.0 * max_r + self.skin + reach);
        let size = team.map_or(1, Team::size);
        // the cells cut into pieces of about equal grain counts, several per member, each
        // member taking its own run of pieces first and then helping with the others' (the
        // pairs per grain vary across a bed, so equal grain counts alone balance poorly); the
        // pairs found do not depend on who searches which piece
        let pieces = if size == 1 {
            1
        } else {
            SEARCH_PIECES_PER_MEMBER * size
        };
        let ncell = grid.start.len() - 1;
        // first cell of piece k (the last piece runs to the end)
        let cut = |k: usize| {
            if k == pieces {
                return ncell;
            }
            let target = n * k / pieces;
            grid.start
                .partition_point(|&s| (s as usize) < target)
                .min(ncell)
        };
        let piece_cells: Vec<std::ops::Range<usize>> =
            (0..pieces).map(|k| cut(k)..cut(k + 1)).collect();
        let found: Vec<Mutex<Vec<(u32, u32)>>> =
            (0..pieces).map(|_| Mutex::new(Vec::new())).collect();
        let runs = WorkRuns::new(&(0..=size).map(|m| m * pieces / size).collect::<Vec<_>>());
        let skin = self.skin + reach;
        let search = |member: Member<'_>| {
            while let Some(k) = runs.claim(member.index) {
                let mut mine = Vec::new();
                grid.pairs_within(piece_cells[k].clone(), skin, boundary, &mut mine);
                *found[k].lock().unwrap_or_else(|e| e.into_inner()) = mine;
            }
        };
        match team {
            Some(t) => t.run(search),
            None => search(Member::alone()),
        }
        // bucket the pairs by i (a counting sort), each bucket sorted by j
        let found: Vec<Vec<(u32, u32)>> = found
            .into_iter()
            .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()))
            .collect();
        let mut start = vec![0u32; n + 1];
        for &(i, _) in found.iter().flatten() {
            start[i as usize + 1] += 1;
        }
        for g in 0..n {
            start[g + 1] += start[g];
        }
        let mut fill = start.clone();
        let mut partner = vec![0u32; start[n] as usize];
        for &(i, j) in found.iter().flatten() {
            partner[fill[i as usize] as usize] = j;
            fill[i as usize] += 1;
        }
        // per grain block, in parallel: sort each grain's partners, lay the block's pairs out
        // by law, and carry the springs over from the old list's pairs of the same block (both
        // lists are in the canonical order, so a merge per block finds the survivors; a pair
        // keeps its law)
        let blocks = n.div_ceil(GRAIN_BLOCK);
        let laws_n = table.laws.len();
        let partners = Disjoint::new(&mut partner);
        let laid: Vec<Mutex<BlockPairs>> = (0..blocks)
            .map(|_| Mutex::new(BlockPairs::default()))
            .collect();
        let lay_out = |member: Member<'_>| {
            for b in member.share(blocks) {
                let grains = block_grains(b, n);
                let span = start[grains.start] as usize..start[grains.end] as usize;
                // SAFETY: the blocks' partner ranges are disjoint
                let list = unsafe { partners.part(span.clone()) };
                let mut out = BlockPairs::default();
                for g in grains.clone() {
                    let own = start[g] as usize - span.start..start[g + 1] as usize - span.start;
                    list[own].sort_unstable();
                }
                for law in 0..laws_n as u16 {
                    for g in grains.clone() {
                        let own =
                            start[g] as usize - span.start..start[g + 1] as usize - span.start;
                        let mut last = u32::MAX;
                        for &j in &list[own] {
                            // a periodic axis of fewer than 3 cells can list a pair twice
                            if j == last && grid.needs_dedup {
                                continue;
                            }
                            last = j;
                            let l = table.law_of(p.material[g], p.material[j as usize]);
                            if laws_n == 1 || l == law {
                                out.pairs.push((g as u32, j));
                                out.laws.push(law);
                            }
                        }
                    }
                }
                out.carried = vec![ContactHistory::default(); out.pairs.len()];
                if let Some(old) = old_ranges.as_ref().map(|r| r[b].clone()) {
                    let mut o = old.start;
                    for (k, &pair) in out.pairs.iter().enumerate() {
                        let now = key(out.laws[k], pair);
                        while o < old.end && key(old_laws[o], old_pairs[o]) < now {
                            o += 1;
                        }
                        if o < old.end && key(old_laws[o], old_pairs[o]) == now {
                            out.carried[k] = history[o];
                        }
                    }
                }
                out.find_cross(b);
                *laid[b].lock().unwrap_or_else(|e| e.into_inner()) = out;
            }
        };
        match team {
            Some(t) => t.run(lay_out),
            None => lay_out(Member::alone()),
        }
        let laid: Vec<BlockPairs> = laid
            .into_iter()
            .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()))
            .collect();
        // (the old pairs' storage is reused)
        self.pairs = old_pairs;
        let carried = self.install(&laid, n, team);
        self.reference = p.position.clone();
        self.builds += 1;
        carried
    }

    /// Install the blocks' pairs laid out by a build as the list (the same pairs, groups and
    /// cross lists as [`NeighborList::set_ordered`] of their concatenation), the copying and
    /// the cross lists shared by the team; returns the blocks' carried springs, concatenated.
    fn install(
        &mut self,
        laid: &[BlockPairs],
        n: usize,
        team: Option<&Team>,
    ) -> Vec<ContactHistory> {
        let blocks = laid.len();
        // where each block's pairs go, and, per block, the earlier blocks' pairs reaching it
        let mut first_pair = vec![0usize; blocks + 1];
        let mut sources: Vec<Vec<(usize, std::ops::Range<usize>)>> = vec![Vec::new(); blocks];
        for (b, block) in laid.iter().enumerate() {
            first_pair[b + 1] = first_pair[b] + block.pairs.len();
            for (c, r) in &block.reach {
                sources[*c].push((b, r.clone()));
            }
        }
        let mut first_cross = vec![0usize; blocks + 1];
        for c in 0..blocks {
            first_cross[c + 1] =
                first_cross[c] + sources[c].iter().map(|(_, r)| r.len()).sum::<usize>();
        }
        let (total, crossing) = (first_pair[blocks], first_cross[blocks]);
        self.pairs.clear();
        self.pairs.resize(total, (0, 0));
        self.cross.clear();
        self.cross.resize(crossing, 0);
        self.cross_slot.clear();
        self.cross_slot.resize(total, u32::MAX);
        self.cross_start.clear();
        self.cross_start.resize(n + 1, 0);
        self.cross_start[n] = crossing as u32;
        let mut carried = vec![ContactHistory::default(); total];
        let block_groups: Vec<Mutex<Vec<(usize, usize, u16)>>> =
            (0..blocks).map(|_| Mutex::new(Vec::new())).collect();
        let (pairs, springs) = (Disjoint::new(&mut self.pairs), Disjoint::new(&mut carried));
        let (cross, slots) = (
            Disjoint::new(&mut self.cross),
            Disjoint::new(&mut self.cross_slot),
        );
        let starts = Disjoint::new(&mut self.cross_start);
        let fill = |member: Member<'_>| {
            for x in member.share(blocks) {
                // block x as the pairs' i: its pairs, springs and groups
                let block = &laid[x];
                let span = first_pair[x]..first_pair[x + 1];
                // SAFETY: the blocks' spans are disjoint
                unsafe {
                    pairs.part(span.clone()).copy_from_slice(&block.pairs);
                    springs.part(span.clone()).copy_from_slice(&block.carried);
                }
                *block_groups[x].lock().unwrap_or_else(|e| e.into_inner()) =
                    block.groups(span.start);
                // block x as the pairs' j: its grains' cross lists, a counting sort of the
                // reaching pairs (in list order: by block, then by position) by grain
                let grains = block_grains(x, n);
                let mut at = vec![0usize; grains.len() + 1];
                for (b, r) in &sources[x] {
                    for &(j, _) in &laid[*b].cross[r.clone()] {
                        at[j as usize - grains.start + 1] += 1;
                    }
                }
                for g in 0..grains.len() {
                    at[g + 1] += at[g];
                }
                // SAFETY: the blocks' grains and cross ranges are disjoint; a pair's slot is
                // written by the block of its j alone
                let (own_starts, own_cross) = unsafe {
                    (
                        starts.part(grains.clone()),
                        cross.part(first_cross[x]..first_cross[x + 1]),
                    )
                };
                for (g, s) in own_starts.iter_mut().enumerate() {
                    *s = (first_cross[x] + at[g]) as u32;
                }
                for (b, r) in &sources[x] {
                    for &(j, k) in &laid[*b].cross[r.clone()] {
                        let g = j as usize - grains.start;
                        let pair = first_pair[*b] + k as usize;
                        own_cross[at[g]] = pair as u32;
                        // SAFETY: as above
                        unsafe { slots.write(pair, (first_cross[x] + at[g]) as u32) };
                        at[g] += 1;
                    }
                }
            }
        };
        match team {
            Some(t) => t.run(fill),
            None => fill(Member::alone()),
        }
        self.groups.clear();
        self.block_groups.clear();
        self.block_groups.push(0);
        for groups in block_groups {
            self.groups
                .extend(groups.into_inner().unwrap_or_else(|e| e.into_inner()));
            self.block_groups.push(self.groups.len() as u32);
        }
        carried
    }

    /// Per grain block, the range of the pairs whose i lies in it (a list in order).
    fn block_ranges(&self) -> Vec<std::ops::Range<usize>> {
        self.block_groups
            .windows(2)
            .map(|w| {
                let (first, last) = (w[0] as usize, w[1] as usize);
                if first == last {
                    0..0
                } else {
                    self.groups[first].0..self.groups[last - 1].1
                }
            })
            .collect()
    }

    /// The law of every pair, from the groups.
    fn pair_laws(&self) -> Vec<u16> {
        let mut law = vec![0; self.pairs.len()];
        for &(s, e, l) in &self.groups {
            law[s..e].fill(l);
        }
        law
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
    /// (x, y, z, radius) of the grains in cell order
    packed: Vec<[f64; 4]>,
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
        let packed = order
            .iter()
            .map(|&i| {
                let x = &p.position[i as usize];
                [x[0], x[1], x[2], p.radius[i as usize]]
            })
            .collect();
        Self {
            dims,
            periodic,
            start,
            order,
            packed,
            needs_dedup,
        }
    }

    /// Push every pair (i < j) of grains within a_i + a_j + skin (minimum image, exactly as
    /// [`Boundary::displacement`] computes it) whose first cell is in `cells` (see
    /// [`CellGrid::for_each_cell_pair`]).
    fn pairs_within(
        &self,
        cells: std::ops::Range<usize>,
        skin: f64,
        boundary: &Boundary,
        out: &mut Vec<(u32, u32)>,
    ) {
        // per axis: the period and half of it (infinite on open axes: never wraps)
        let len = [0, 1, 2].map(|k| boundary.periodic[k].map_or(f64::INFINITY, |[l, h]| h - l));
        let half = len.map(|l| 0.5 * l);
        let (packed, order) = (&self.packed[..], &self.order[..]);
        // grain `u` (cell-order position a) against those of `others`
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn against(
            a: usize,
            others: std::ops::Range<usize>,
            packed: &[[f64; 4]],
            order: &[u32],
            half: &[f64; 3],
            len: &[f64; 3],
            skin: f64,
            out: &mut Vec<(u32, u32)>,
        ) {
            let u = packed[a];
            for (w, &j) in packed[others.clone()].iter().zip(&order[others]) {
                let mut d2 = 0.0;
                for k in 0..3 {
                    let mut d = w[k] - u[k];
                    if d > half[k] {
                        d -= len[k];
                    } else if d < -half[k] {
                        d += len[k];
                    }
                    d2 += d * d;
                }
                let reach = u[3] + w[3] + skin;
                if d2 < reach * reach {
                    let i = order[a];
                    out.push(if i < j { (i, j) } else { (j, i) });
                }
            }
        }
        if self.needs_dedup {
            self.for_each_cell_pair(cells, |own, other| {
                for a in own.clone() {
                    let others = if own == other {
                        a + 1..own.end
                    } else {
                        other.clone()
                    };
                    against(a, others, packed, order, &half, &len, skin, out);
                }
            });
            return;
        }
        // rows of cells along x are contiguous in the cell order: the half stencil is the own
        // cell (after a) with the next cell in x, and four rows of three cells
        let d = self.dims;
        let span = |first: i64, last: i64| {
            self.start[first as usize] as usize..self.start[last as usize + 1] as usize
        };
        for id in cells {
            let own = self.start[id] as usize..self.start[id + 1] as usize;
            if own.is_empty() {
                continue;
            }
            let c = id as i64;
            let (cx, cy, cz) = (c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1]));
            // the own cell and the next in x (wrapped: not contiguous)
            let next = if cx + 1 < d[0] {
                Some(c + 1)
            } else if self.periodic[0] {
                Some(c + 1 - d[0])
            } else {
                None
            };
            for a in own.clone() {
                match next {
                    Some(q) if q == c + 1 => against(
                        a,
                        a + 1..span(q, q).end,
                        packed,
                        order,
                        &half,
                        &len,
                        skin,
                        out,
                    ),
                    Some(q) => {
                        against(a, a + 1..own.end, packed, order, &half, &len, skin, out);
                        against(a, span(q, q), packed, order, &half, &len, skin, out);
                    }
                    None => against(a, a + 1..own.end, packed, order, &half, &len, skin, out),
                }
            }
            for (dy, dz) in [(1, 0), (-1, 1), (0, 1), (1, 1)] {
                let wrap = |q: i64, k: usize| {
                    if (0..d[k]).contains(&q) {
                        Some(q)
                    } else if self.periodic[k] {
                        Some(q.rem_euclid(d[k]))
                    } else {
                        None
                    }
                };
                let (Some(y), Some(z)) = (wrap(cy + dy, 1), wrap(cz + dz, 2)) else {
                    continue;
                };
                let row = (z * d[1] + y) * d[0];
                // x from cx - 1 to cx + 1: one contiguous run inside, a wrapped cell apart
                let (lo, hi) = ((cx - 1).max(0), (cx + 1).min(d[0] - 1));
                let mut runs = [Some(span(row + lo, row + hi)), None];
                if self.periodic[0] && cx == 0 {
                    runs[1] = Some(span(row + d[0] - 1, row + d[0] - 1));
                } else if self.periodic[0] && cx == d[0] - 1 {
                    runs[1] = Some(span(row, row));
                }
                for run in runs.into_iter().flatten() {
                    if run.is_empty() {
                        continue;
                    }
                    for a in own.clone() {
                        against(a, run.clone(), packed, order, &half, &len, skin, out);
                    }
                }
            }
        }
    }

    /// Call `f(own, other)` for every non-empty cell in `cells` with itself and with each of
    /// its neighbours in the half stencil (13 of the 26; a neighbour may come twice when
    /// `needs_dedup`); the ranges are positions in the cell order (`order`, `packed`). Every
    /// pair of grains in the same or adjacent cells is then in exactly one call (the own
    /// cell's pairs: b after a).
    fn for_each_cell_pair(
        &self,
        cells: std::ops::Range<usize>,
        mut f: impl FnMut(std::ops::Range<usize>, std::ops::Range<usize>),
    ) {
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
            let own = self.start[id] as usize..self.start[id + 1] as usize;
            if own.is_empty() {
                continue;
            }
            f(own.clone(), own.clone());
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
                let other = self.start[nid] as usize..self.start[nid + 1] as usize;
                if !other.is_empty() {
                    f(own.clone(), other);
                }
            }
        }
    }
}
