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
use super::cell_grid::CellGrid;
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

    /// [`NeighborList::build`] with the candidate search and the layout split over `threads`
    /// threads (started for this call); the list and its springs are the same for any count.
    pub fn build_threaded(
        &mut self,
        p: &Particles,
        boundary: &Boundary,
        table: &PairTable,
        history: &[ContactHistory],
        threads: usize,
    ) -> Vec<ContactHistory> {
        let team = (threads > 1).then(|| Team::new(threads));
        self.build_on(p, boundary, table, history, team.as_ref())
    }

    /// [`NeighborList::build`] with the candidate search split over a thread team (runs of
    /// cells holding about equal numbers of grains); the list is the same for any team.
    pub(crate) fn build_on(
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
        let piece_cells = grid.pieces(pieces);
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
