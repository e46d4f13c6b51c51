//! Who does which grain block in a force evaluation, and in what order.
//!
//! The contact pass of a block (its pairs, those whose i lies in it) writes the block's own
//! force sums and the cross slots of the later blocks its pairs reach; the gather of a block
//! (kicks and drift of its grains) may start once the contact pass is done for the block and
//! for every earlier block whose pairs reach it, its *dependencies*.
//!
//! Each step the blocks are split into one contiguous run per team member, of about equal
//! estimated cost. A member's contact pass takes first the blocks of its run that a later
//! member's blocks depend on (so that nobody waits for them at the end), then the rest, then
//! helps with what is left of the others' runs. In the gather a member takes the blocks it did
//! in the contact pass (their sums are still in its cache), lowest ready one first; once none
//! of its own is left it takes ready ones of the others, from the highest down (a block's
//! contact pass lasts tens of microseconds, so the member that finishes its run first would
//! otherwise idle while another finishes its last block). A block's gather is handed out in
//! [`GATHER_PARTS`] consecutive parts, so that at the end of a step the members run out of
//! work within a fraction of a block of each other. Who does a block, and when, never changes
//! what it computes: the results are the same for any team size.

use super::contact::LANES;
use super::contact_pass::ChunkState;
use super::neighbor::{NeighborList, block_grains, block_of};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Contacts per work chunk of the contact pass (one [`ContactChunk`](super::contact::ContactChunk)).
pub(crate) const CHUNK: usize = LANES;

/// Cost model of a block, in units of a candidate pair out of contact: a touching pair costs
/// this many more (it runs the contact law), measured on dense beds.
const TOUCHING_PAIR_EXTRA_COST: usize = 3;
/// Cost of a grain's gather (the sums, the kicks and the drift), in the same units.
const GRAIN_GATHER_COST: usize = 2;

/// A work chunk of the contact pass: the pairs `start..end` of the list, all of one law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Chunk {
    /// First pair (index into the list's pairs).
    pub(crate) start: usize,
    /// One past the last pair.
    pub(crate) end: usize,
    /// The pairs' contact law (index into the pair table's laws).
    pub(crate) law: u16,
}

/// Parts a block's gather is claimed in (see the module notes).
pub(crate) const GATHER_PARTS: usize = 4;

/// The grains of part `part` of block `block`'s gather among `n` grains: consecutive parts of
/// nearly equal size, covering the block.
pub(crate) fn gather_part(block: usize, part: usize, n: usize) -> std::ops::Range<usize> {
    let g = block_grains(block, n);
    let at = |k: usize| g.start + g.len() * k / GATHER_PARTS;
    at(part)..at(part + 1)
}

/// Where a block stands in an evaluation, alone on two cache lines (one member sets it while
/// another polls it).
#[repr(align(128))]
struct Stamp {
    /// the evaluation whose contact pass last finished the block
    done: AtomicU64,
    /// the member that did it (valid once `done` is current)
    owner: AtomicUsize,
    /// gather parts claimed: `epoch * GATHER_PARTS + parts claimed in evaluation epoch` (any
    /// smaller value: none yet in this evaluation)
    gathered: AtomicU64,
}

impl Stamp {
    fn new() -> Self {
        Self {
            done: AtomicU64::new(0),
            owner: AtomicUsize::new(0),
            gathered: AtomicU64::new(0),
        }
    }

    /// Parts of the block's gather claimed in evaluation `epoch`.
    fn claimed(&self, epoch: u64) -> usize {
        let base = epoch * GATHER_PARTS as u64;
        self.gathered.load(Ordering::Acquire).saturating_sub(base) as usize
    }

    /// Whether every part of the block's gather is claimed in evaluation `epoch`.
    fn all_claimed(&self, epoch: u64) -> bool {
        self.claimed(epoch) >= GATHER_PARTS
    }

    /// Claim the next unclaimed part of the block's gather in evaluation `epoch`, if any.
    fn claim_part(&self, epoch: u64) -> Option<usize> {
        let base = epoch * GATHER_PARTS as u64;
        let part = |v: u64| v.saturating_sub(base) as usize;
        self.gathered
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |now| {
                (part(now) < GATHER_PARTS).then(|| base + part(now) as u64 + 1)
            })
            .ok()
            .map(part)
    }
}

/// What [`BlockSchedule::claim_gather`] found for a member.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum GatherClaim {
    /// This part (block, part) of a block's gather is the member's now.
    Part(usize, usize),
    /// Gather parts remain unclaimed, none of them ready yet.
    Wait,
    /// Every part of every block's gather is claimed.
    Done,
}

/// The block layout of the current pair list and the plan of the current evaluation.
#[derive(Default)]
pub(crate) struct BlockSchedule {
    /// The work chunks of the current pair list, in list order.
    chunks: Vec<Chunk>,
    /// CSR: the chunks of grain block b are `chunks[block_chunks[b]..block_chunks[b + 1]]`.
    block_chunks: Vec<usize>,
    /// CSR per block c: the earlier blocks whose pairs reach grains of c.
    dep_start: Vec<u32>,
    deps: Vec<u32>,
    /// per block b: the last block that b's pairs reach (b itself if none later).
    reach: Vec<usize>,
    /// first block of each member's run, then the block count.
    split: Vec<usize>,
    /// the blocks in the order the members take them: member k's run occupies positions
    /// `split[k]..split[k + 1]`, the blocks other members depend on first.
    order: Vec<usize>,
    /// per block: its progress in the current evaluation.
    stamps: Vec<Stamp>,
}

impl std::fmt::Debug for BlockSchedule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "BlockSchedule({} blocks)", self.blocks())
    }
}

impl BlockSchedule {
    /// Number of grain blocks.
    pub(crate) fn blocks(&self) -> usize {
        self.block_chunks.len().saturating_sub(1)
    }

    /// The work chunks, in list order.
    pub(crate) fn chunks(&self) -> &[Chunk] {
        &self.chunks
    }

    /// The indices (into [`BlockSchedule::chunks`]) of block `b`'s chunks.
    pub(crate) fn chunks_of(&self, b: usize) -> std::ops::Range<usize> {
        self.block_chunks[b]..self.block_chunks[b + 1]
    }

    /// Pairs covered by the chunks (the list length they were laid out for).
    pub(crate) fn pairs_laid_out(&self) -> usize {
        self.chunks.last().map_or(0, |c| c.end)
    }

    /// Lay out the work of a new pair list: each block's groups of one law cut into chunks of
    /// at most [`CHUNK`] pairs, in list order, and which blocks each block's pairs reach.
    pub(crate) fn lay_out_list(&mut self, list: &NeighborList) {
        self.chunks.clear();
        self.block_chunks.clear();
        self.block_chunks.push(0);
        let bg = &list.block_groups;
        for b in 0..bg.len().saturating_sub(1) {
            for &(start, end, law) in &list.groups[bg[b] as usize..bg[b + 1] as usize] {
                self.chunks
                    .extend((start..end).step_by(CHUNK).map(|s| Chunk {
                        start: s,
                        end: (s + CHUNK).min(end),
                        law,
                    }));
            }
            self.block_chunks.push(self.chunks.len());
        }
        self.lay_out(&list.pairs);
    }

    /// Find which blocks each block's pairs (over `pairs`) reach, from the chunks laid out.
    fn lay_out(&mut self, pairs: &[(u32, u32)]) {
        let blocks = self.blocks();
        // (reached block, reaching block), one per distinct couple
        let mut reached: Vec<(u32, u32)> = Vec::new();
        let mut mine: Vec<u32> = Vec::new();
        self.reach.clear();
        for b in 0..blocks {
            mine.clear();
            let (first, last) = (self.block_chunks[b], self.block_chunks[b + 1]);
            for c in &self.chunks[first..last] {
                mine.extend(
                    pairs[c.start..c.end]
                        .iter()
                        .map(|&(_, j)| block_of(j) as u32)
                        .filter(|&c| c as usize != b),
                );
            }
            mine.sort_unstable();
            mine.dedup();
            self.reach.push(mine.last().map_or(b, |&c| c as usize));
            reached.extend(mine.iter().map(|&c| (c, b as u32)));
        }
        reached.sort_unstable();
        self.dep_start.clear();
        self.dep_start.resize(blocks + 1, 0);
        for &(c, _) in &reached {
            self.dep_start[c as usize + 1] += 1;
        }
        for c in 0..blocks {
            self.dep_start[c + 1] += self.dep_start[c];
        }
        self.deps.clear();
        self.deps.extend(reached.iter().map(|&(_, b)| b));
        if self.stamps.len() != blocks {
            self.stamps = (0..blocks).map(|_| Stamp::new()).collect();
        }
    }

    /// Plan an evaluation of `n` grains for `members` team members: split the blocks into
    /// contiguous runs of about equal estimated cost and order each run. A block's cost is
    /// judged by the pairs its chunks had touching at the last evaluation (`states`, one per
    /// chunk), its candidate pairs and its grains (the constants above). The split decides only
    /// who computes what, never the result.
    pub(crate) fn plan(&mut self, members: usize, n: usize, states: &[ChunkState]) {
        let cost = |b: usize| {
            let pairs: usize = self
                .chunks_of(b)
                .map(|c| {
                    let chunk = &self.chunks[c];
                    TOUCHING_PAIR_EXTRA_COST * states[c].touching as usize
                        + (chunk.end - chunk.start)
                })
                .sum();
            pairs + GRAIN_GATHER_COST * block_grains(b, n).len()
        };
        // (one member takes every block: no costs needed)
        let costs: Vec<usize> = if members > 1 {
            (0..self.blocks()).map(cost).collect()
        } else {
            Vec::new()
        };
        self.plan_by(members, &costs);
    }

    /// [`BlockSchedule::plan`] with the given cost of each block (unread for one member).
    fn plan_by(&mut self, members: usize, costs: &[usize]) {
        let blocks = self.blocks();
        self.split.clear();
        self.split.push(0);
        if members > 1 {
            let total: usize = costs.iter().sum();
            let mut acc = 0;
            for (b, c) in costs.iter().enumerate() {
                // a block goes to the next run when most of it lies past this run's share
                if (2 * acc + c) * members >= 2 * total * self.split.len() {
                    self.split.push(b);
                    if self.split.len() == members {
                        break;
                    }
                }
                acc += c;
            }
        }
        self.split.resize(members, blocks);
        self.split.push(blocks);
        self.order.clear();
        for run in self.split.windows(2) {
            let (start, end) = (run[0], run[1]);
            // the blocks some later run depends on first, then the others; each group from
            // the back (the later blocks of a run tend to be the ones the next run reads)
            let exported = |b: &usize| self.reach[*b] >= end;
            self.order
                .extend((start..end).rev().filter(|b| exported(b)));
            self.order
                .extend((start..end).rev().filter(|b| !exported(b)));
        }
    }

    /// Bounds of the members' runs over [`BlockSchedule::order`] positions, for
    /// [`WorkRuns`](super::team::WorkRuns).
    pub(crate) fn split(&self) -> &[usize] {
        &self.split
    }

    /// The block at position `k` of the plan.
    pub(crate) fn block_at(&self, k: usize) -> usize {
        self.order[k]
    }

    /// Mark the contact pass of `block` done by `member` in evaluation `epoch`.
    pub(crate) fn finish(&self, block: usize, epoch: u64, member: usize) {
        let stamp = &self.stamps[block];
        stamp.owner.store(member, Ordering::Relaxed);
        stamp.done.store(epoch, Ordering::Release);
    }

    /// The next gather part for `member` in evaluation `epoch`: parts of its own ready blocks,
    /// lowest block first, then of the others' ready ones, highest first (see the module
    /// notes). A part is claimed once per evaluation, by whoever gets it first; a block's parts
    /// go out in order.
    pub(crate) fn claim_gather(&self, member: usize, epoch: u64) -> GatherClaim {
        let mut pending = false;
        let blocks = self.blocks();
        let own = (0..blocks).map(|b| (b, true));
        let others = (0..blocks).rev().map(|b| (b, false));
        for (b, mine) in own.chain(others) {
            let stamp = &self.stamps[b];
            if stamp.all_claimed(epoch) {
                continue;
            }
            pending = true;
            let owned = stamp.done.load(Ordering::Acquire) == epoch
                && (stamp.owner.load(Ordering::Relaxed) == member) == mine;
            if owned
                && self.ready(b, epoch)
                && let Some(part) = stamp.claim_part(epoch)
            {
                return GatherClaim::Part(b, part);
            }
        }
        if pending {
            GatherClaim::Wait
        } else {
            GatherClaim::Done
        }
    }

    /// Whether some gather part could be claimed now, or none is left (what a member waiting
    /// on [`GatherClaim::Wait`] waits for).
    pub(crate) fn gather_may_proceed(&self, epoch: u64) -> bool {
        self.stamps.iter().all(|s| s.all_claimed(epoch))
            || (0..self.blocks())
                .any(|b| !self.stamps[b].all_claimed(epoch) && self.ready(b, epoch))
    }

    /// Whether `block` and every block it depends on are done in evaluation `epoch` (after
    /// which the block's forces are complete and its grains may move).
    pub(crate) fn ready(&self, block: usize, epoch: u64) -> bool {
        let is_done = |b: usize| self.stamps[b].done.load(Ordering::Acquire) == epoch;
        let deps = &self.deps[self.dep_start[block] as usize..self.dep_start[block + 1] as usize];
        is_done(block) && deps.iter().all(|&b| is_done(b as usize))
    }

    /// The earlier blocks whose pairs reach `block`.
    #[cfg(test)]
    fn deps_of(&self, block: usize) -> &[u32] {
        &self.deps[self.dep_start[block] as usize..self.dep_start[block + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::neighbor::GRAIN_BLOCK;

    /// Four blocks, one chunk each: block 0 reaches 2, block 1 reaches 2 and 3.
    fn example() -> BlockSchedule {
        let g = GRAIN_BLOCK as u32;
        let pairs = vec![
            (0, 1),
            (1, 2 * g + 5),
            (g, g + 1),
            (g + 2, 2 * g),
            (g + 3, 3 * g + 1),
            (2 * g, 2 * g + 1),
            (3 * g, 3 * g + 2),
        ];
        let chunks = [(0, 2), (2, 5), (5, 6), (6, 7)]
            .map(|(start, end)| Chunk { start, end, law: 0 })
            .to_vec();
        let mut s = BlockSchedule {
            chunks,
            block_chunks: vec![0, 1, 2, 3, 4],
            ..Default::default()
        };
        s.lay_out(&pairs);
        s
    }

    #[test]
    fn dependencies_are_the_blocks_that_reach_a_block() {
        let s = example();
        assert_eq!(s.deps_of(0), &[] as &[u32]);
        assert_eq!(s.deps_of(1), &[] as &[u32]);
        assert_eq!(s.deps_of(2), &[0, 1]);
        assert_eq!(s.deps_of(3), &[1]);
        assert_eq!(s.reach, vec![2, 3, 2, 3]);
    }

    #[test]
    fn a_block_is_ready_when_it_and_its_dependencies_are_done() {
        let s = example();
        s.finish(2, 7, 0);
        assert!(!s.ready(2, 7));
        s.finish(0, 7, 0);
        assert!(!s.ready(2, 7));
        s.finish(1, 7, 0);
        assert!(s.ready(2, 7));
        assert!(!s.ready(3, 7));
        s.finish(3, 7, 0);
        assert!(s.ready(3, 7));
        // stamps of another evaluation do not count
        assert!(!s.ready(3, 8));
    }

    /// Claim every part of one block's gather for `member`; the block (parts in order).
    fn claim_block(s: &BlockSchedule, member: usize, epoch: u64) -> GatherClaim {
        let first = s.claim_gather(member, epoch);
        let GatherClaim::Part(b, 0) = first else {
            return first;
        };
        for part in 1..GATHER_PARTS {
            assert_eq!(s.claim_gather(member, epoch), GatherClaim::Part(b, part));
        }
        GatherClaim::Part(b, GATHER_PARTS)
    }

    #[test]
    fn gathers_go_to_the_owner_first_then_to_anyone_once_ready() {
        use GatherClaim::*;
        let s = example();
        let all = GATHER_PARTS;
        // member 0 did blocks 0 and 2, member 1 block 3; block 1 (which 2 and 3 need) is not done
        s.finish(0, 1, 0);
        s.finish(2, 1, 0);
        s.finish(3, 1, 1);
        assert_eq!(claim_block(&s, 0, 1), Part(0, all));
        // blocks 2 and 3 wait for block 1
        assert_eq!(s.claim_gather(0, 1), Wait);
        assert_eq!(s.claim_gather(1, 1), Wait);
        assert!(!s.gather_may_proceed(1));
        s.finish(1, 1, 1);
        assert!(s.gather_may_proceed(1));
        // member 1 takes its own lowest (1), then its own 3, then member 0's 2
        assert_eq!(claim_block(&s, 1, 1), Part(1, all));
        assert_eq!(claim_block(&s, 1, 1), Part(3, all));
        assert_eq!(s.claim_gather(1, 1), Part(2, 0));
        // member 0 takes the rest of its block 2, part by part
        for part in 1..all {
            assert_eq!(s.claim_gather(0, 1), Part(2, part));
        }
        assert_eq!(s.claim_gather(0, 1), Done);
        assert_eq!(s.claim_gather(1, 1), Done);
        assert!(s.gather_may_proceed(1));
        // the next evaluation starts afresh
        assert_eq!(s.claim_gather(0, 2), Wait);
    }

    #[test]
    fn gather_parts_cover_a_block_in_order() {
        let n = 3 * GRAIN_BLOCK + 37;
        for block in 0..4 {
            let parts: Vec<_> = (0..GATHER_PARTS)
                .map(|k| gather_part(block, k, n))
                .collect();
            assert_eq!(parts[0].start, block_grains(block, n).start);
            assert_eq!(parts[GATHER_PARTS - 1].end, block_grains(block, n).end);
            assert!(parts.windows(2).all(|w| w[0].end == w[1].start));
            let (lo, hi) = (
                parts.iter().map(|p| p.len()).min().unwrap(),
                parts.iter().map(|p| p.len()).max().unwrap(),
            );
            assert!(hi - lo <= 1 && lo > 0, "{parts:?}");
        }
    }

    #[test]
    fn two_members_claim_each_part_once() {
        let s = example();
        for b in 0..4 {
            s.finish(b, 5, 0);
        }
        let claims = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for member in 0..2 {
                let (s, claims) = (&s, &claims);
                scope.spawn(move || {
                    loop {
                        match s.claim_gather(member, 5) {
                            GatherClaim::Part(b, k) => claims.lock().unwrap().push((b, k)),
                            GatherClaim::Done => break,
                            GatherClaim::Wait => unreachable!("every block is ready"),
                        }
                    }
                });
            }
        });
        let mut got = claims.into_inner().unwrap();
        got.sort_unstable();
        let want: Vec<_> = (0..4)
            .flat_map(|b| (0..GATHER_PARTS).map(move |k| (b, k)))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn runs_cover_every_block_once_and_exported_blocks_come_first() {
        let mut s = example();
        for members in 1..=5 {
            s.plan_by(members, &[5, 1, 1, 5]);
            let split = s.split().to_vec();
            assert_eq!(split.len(), members + 1);
            let mut seen: Vec<usize> = (0..4).map(|k| s.block_at(k)).collect();
            // each run holds the blocks of its own contiguous range
            for run in split.windows(2) {
                for k in run[0]..run[1] {
                    assert!((run[0]..run[1]).contains(&s.block_at(k)));
                }
            }
            seen.sort_unstable();
            assert_eq!(seen, vec![0, 1, 2, 3]);
        }
        // two members of equal cost: runs {0, 1} and {2, 3}; in the first, block 1 (reaching 3)
        // and block 0 (reaching 2) are both exported: from the back
        s.plan_by(2, &[5, 1, 1, 5]);
        assert_eq!(s.split(), &[0, 2, 4]);
        assert_eq!(
            (0..4).map(|k| s.block_at(k)).collect::<Vec<_>>(),
            [1, 0, 3, 2]
        );
        // runs {0, 1, 2} and {3}: only block 1 reaches the second run, so it goes first
        s.plan_by(2, &[1, 1, 1, 5]);
        assert_eq!(s.split(), &[0, 3, 4]);
        assert_eq!(
            (0..4).map(|k| s.block_at(k)).collect::<Vec<_>>(),
            [1, 2, 0, 3]
        );
    }

    #[test]
    fn chunks_hold_one_law_and_at_most_chunk_pairs_each() {
        // block 0: 70 pairs of law 0 then 3 of law 1; block 1: 2 pairs of law 0
        let g = GRAIN_BLOCK as u32;
        let mut pairs: Vec<(u32, u32)> = (0..73).map(|k| (k / 8, 100 + k)).collect();
        pairs.extend([(g, g + 1), (g, g + 2)]);
        let mut list = NeighborList::default();
        list.pairs = pairs;
        list.groups = vec![(0, 70, 0), (70, 73, 1), (73, 75, 0)];
        list.block_groups = vec![0, 2, 3];
        let mut s = BlockSchedule::default();
        s.lay_out_list(&list);
        let chunks = s.chunks();
        assert_eq!(s.blocks(), 2);
        assert_eq!(s.pairs_laid_out(), 75);
        assert!(
            chunks
                .iter()
                .all(|c| c.end - c.start <= CHUNK && c.end > c.start)
        );
        assert!(chunks.windows(2).all(|w| w[0].end == w[1].start));
        for (first, last, law) in [(0, 70, 0), (70, 73, 1), (73, 75, 0)] {
            let inside = chunks.iter().filter(|c| c.start >= first && c.end <= last);
            assert!(inside.clone().all(|c| c.law == law));
            assert_eq!(inside.map(|c| c.end - c.start).sum::<usize>(), last - first);
        }
        assert_eq!(s.chunks_of(1), chunks.len() - 1..chunks.len());
    }

    #[test]
    fn the_cost_model_moves_the_split_towards_the_touching_pairs() {
        // four full blocks of one chunk each, same candidate count: with the touching pairs
        // all in block 0, the first member's run is block 0 alone
        let mut s = example();
        let n = 4 * GRAIN_BLOCK;
        let even = vec![ChunkState::unknown(1); 4];
        s.plan(2, n, &even);
        assert_eq!(s.split(), &[0, 2, 4]);
        let mut busy = even.clone();
        busy[0].touching = 1000;
        s.plan(2, n, &busy);
        assert_eq!(s.split(), &[0, 1, 4]);
    }
}
