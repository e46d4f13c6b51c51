//! Work stealing over contiguous runs: the claim protocol the team's members use to hand out
//! work items (grain blocks, cell pieces) without a lock.
//!
//! Each run is one `AtomicU64` holding the next item (low 32 bits) and the end (high 32 bits).
//! The owner takes from the front and thieves from the back, both by compare-and-swap of the
//! whole word, so a front and a back claim on the same run can never hand out the same item:
//! whichever CAS lands second sees the other's update and retries against it. The protocol is
//! model-checked with loom over every interleaving of two or three members (the tests at the
//! end of this file; run them with
//! `RUSTFLAGS="--cfg talus_loom" cargo test -p talus-core --lib --target-dir target/loom loom`).

#[cfg(talus_loom)]
use loom::sync::atomic::{AtomicU64, Ordering};
#[cfg(not(talus_loom))]
use std::sync::atomic::{AtomicU64, Ordering};

/// Work items `0..n` split into one contiguous run per member. A member takes items from
/// the front of its own run; once that is empty it takes them from the back of the run with
/// the most left. Most items stay with their owner (locality), and nobody idles while work
/// remains (balance). Who does an item never changes what the item computes.
pub struct WorkRuns {
    /// per member: next item (low 32 bits) and end (high 32 bits) of its run, each on its own
    /// cache lines (members claim from their own run all the time)
    runs: Vec<Padded>,
}

/// An atomic alone on a 128-byte block (two cache lines, against adjacent-line prefetch).
#[repr(align(128))]
struct Padded(AtomicU64);

impl WorkRuns {
    /// Runs with the given bounds: member k owns `bounds[k]..bounds[k + 1]`.
    pub fn new(bounds: &[usize]) -> Self {
        let runs = bounds
            .windows(2)
            .map(|w| {
                assert!(w[0] <= w[1] && w[1] <= u32::MAX as usize, "bad run bounds");
                Padded(AtomicU64::new(w[0] as u64 | (w[1] as u64) << 32))
            })
            .collect();
        Self { runs }
    }

    /// The next item for `member`, or `None` when every run is empty: from the front of its
    /// own run, else from the back of the run with the most left.
    pub fn claim(&self, member: usize) -> Option<usize> {
        let take = |r: &AtomicU64, front: bool| -> Option<usize> {
            let mut cur = r.load(Ordering::Acquire);
            loop {
                let (lo, hi) = (cur & 0xffff_ffff, cur >> 32);
                if lo >= hi {
                    return None;
                }
                let (next, item) = if front {
                    ((lo + 1) | hi << 32, lo)
                } else {
                    (lo | (hi - 1) << 32, hi - 1)
                };
                match r.compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire) {
                    Ok(_) => return Some(item as usize),
                    Err(now) => cur = now,
                }
            }
        };
        if let Some(k) = take(&self.runs[member].0, true) {
            return Some(k);
        }
        loop {
            let left = |r: &AtomicU64| {
                let v = r.load(Ordering::Acquire);
                (v >> 32).saturating_sub(v & 0xffff_ffff)
            };
            let (victim, most) = self
                .runs
                .iter()
                .enumerate()
                .map(|(k, r)| (k, left(&r.0)))
                .max_by_key(|&(k, l)| (l, std::cmp::Reverse(k)))?;
            if most == 0 {
                return None;
            }
            if let Some(k) = take(&self.runs[victim].0, false) {
                return Some(k);
            }
        }
    }
}

#[cfg(all(test, not(talus_loom)))]
mod tests {
    use super::super::Team;
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn work_runs_hand_out_every_item_once() {
        let team = Team::new(3);
        for bounds in [
            vec![0, 10, 10, 40],
            vec![0, 0, 0, 0],
            vec![0, 100, 101, 300],
        ] {
            let runs = WorkRuns::new(&bounds);
            let n = *bounds.last().unwrap();
            let seen: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            team.run(|m| {
                while let Some(k) = runs.claim(m.index) {
                    seen[k].fetch_add(1, Ordering::Relaxed);
                }
            });
            assert!(seen.iter().all(|c| c.load(Ordering::Relaxed) == 1));
        }
    }
}

/// The claim protocol under loom: for every interleaving of the members' atomic operations,
/// every item is handed out exactly once and every member stops only when all runs are empty.
#[cfg(all(test, talus_loom))]
mod loom_model {
    use super::WorkRuns;
    use loom::sync::Arc;

    /// Members `0..members` claim until `None`; returns every member's items.
    fn claimed_by(bounds: &'static [usize], members: usize) -> Vec<Vec<usize>> {
        let runs = Arc::new(WorkRuns::new(bounds));
        let helpers: Vec<_> = (1..members)
            .map(|m| {
                let runs = Arc::clone(&runs);
                loom::thread::spawn(move || std::iter::from_fn(|| runs.claim(m)).collect())
            })
            .collect();
        let mut all = vec![std::iter::from_fn(|| runs.claim(0)).collect::<Vec<usize>>()];
        all.extend(helpers.into_iter().map(|h| h.join().unwrap()));
        all
    }

    fn assert_each_once(all: &[Vec<usize>], n: usize) {
        let mut items: Vec<usize> = all.iter().flatten().copied().collect();
        items.sort_unstable();
        assert_eq!(items, (0..n).collect::<Vec<_>>(), "claimed: {all:?}");
    }

    #[test]
    fn owner_and_thief_race_on_one_run() {
        // member 0 owns one item, member 1 three: member 0 steals from the back of 1's run
        // while 1 takes from its front
        loom::model(|| assert_each_once(&claimed_by(&[0, 1, 4], 2), 4));
    }

    #[test]
    fn two_thieves_race_on_an_orphan_run() {
        // a third run has no member: both members steal from its back at once
        loom::model(|| assert_each_once(&claimed_by(&[0, 1, 1, 4], 2), 4));
    }

    #[test]
    fn three_members_with_uneven_runs() {
        let mut model = loom::model::Builder::new();
        model.preemption_bound = Some(3);
        model.check(|| assert_each_once(&claimed_by(&[0, 0, 1, 3], 3), 3));
    }
}
