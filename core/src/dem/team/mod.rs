//! A persistent team of threads for the time step: the calling thread leads and works as
//! member 0, helpers wait for the next job by spinning briefly, then yielding (for up to 20 ms
//! in all), then sleeping, or sleep at once when the leader says no job comes soon
//! ([`Team::rest`]).
//!
//! A DEM step is a few short parallel phases (a drift, the contacts, the force gather) of a
//! few hundred microseconds in all. Waking pool threads for every phase costs a noticeable share
//! of that; a team whose members are already spinning when the leader publishes the next job
//! starts in well under a microsecond. Inside a job, members wait for each other's work with
//! [`Member::wait_until`] on a condition the job defines (no barrier).
//!
//! Every member runs the same job with its own index; the job decides how to split the work.
//! Results stay independent of the team size when each output is written by exactly one member
//! and reductions are order-independent (as in the engine). Members share output slices through
//! [`Disjoint`] and hand out work items through [`WorkRuns`].
//!
//! # Publishing a job
//! The leader writes the job pointer into `Shared::job`, resets `done`, then bumps `epoch`
//! (release). A helper that loads the new epoch (acquire) therefore sees the pointer. The
//! leader does not return, and does not touch the cell, before `done` counts every helper
//! (each helper's `done` increment is a release, the leader's load an acquire), so the job
//! outlives every call of it and everything the helpers wrote is visible to the leader after
//! [`Team::run`].
//!
//! # Why a sleeping helper is never left asleep
//! A helper goes to sleep in three steps, all under `lock`: increment `sleepers`, load
//! `epoch`, and wait on `wake` while the epoch is the one it has seen (the wait releases the
//! lock atomically). The leader, after bumping `epoch`, loads `sleepers` and, if it is not
//! zero, takes `lock` and notifies all. All four operations on `epoch` and `sleepers` are
//! sequentially consistent, so they fall in one total order that respects each thread's
//! program order. Either the leader's load of `sleepers` comes after the helper's increment:
//! then the leader notifies, and because it needs `lock` to do so, the notification cannot fall
//! between the helper's epoch check and its wait (the helper holds the lock throughout);
//! or the load comes before the increment: then the epoch bump, earlier still, precedes the
//! helper's epoch load, which sees the new epoch, and the helper does not wait at all. A
//! spurious wake-up only repeats the check. The shutdown in `Drop` bumps the epoch and notifies
//! under the lock unconditionally.

mod disjoint;
mod work_runs;

pub(crate) use disjoint::Disjoint;
pub(crate) use work_runs::WorkRuns;

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

/// Spin iterations before a waiting member starts yielding.
const SPINS: u32 = 1 << 12;
/// How long an idle helper keeps polling (spinning, then yielding) before it sleeps. The
/// leader's serial work between jobs (a Verlet-list rebuild, a watchdog check, output) is
/// usually well under this, and waking a sleeper costs 10 µs to 1 ms on a virtual machine,
/// several time steps' worth. (Intel's OpenMP runtime polls for 200 ms by default.)
const POLL_BEFORE_SLEEP: std::time::Duration = std::time::Duration::from_millis(20);

type Job = dyn Fn(usize) + Sync;

/// State shared by the leader and the helpers.
struct Shared {
    /// Incremented by the leader to publish a job (or the shutdown).
    epoch: AtomicU64,
    /// The published job, valid from an epoch bump until every helper has reported done.
    job: UnsafeCell<Option<*const Job>>,
    /// Helpers finished with the current job.
    done: AtomicUsize,
    /// Set when a member's job panicked; waits give up instead of waiting forever.
    poisoned: AtomicBool,
    quit: AtomicBool,
    /// Set by [`Team::rest`]: idle helpers sleep at once instead of polling (cleared by the
    /// next job).
    resting: AtomicBool,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
    size: usize,
}

// SAFETY: the raw job pointer is only read by helpers between its publication and their
// "done", while the leader keeps the job alive and does not touch the cell.
unsafe impl Sync for Shared {}
// SAFETY: as for `Sync`: the only non-thread-safe field is that cell, used as described.
unsafe impl Send for Shared {}

/// Wait until `ready()` holds: spin, then yield.
#[inline]
fn spin_until(mut ready: impl FnMut() -> bool, shared: &Shared) {
    let mut k = 0u32;
    while !ready() {
        if shared.poisoned.load(Ordering::Relaxed) {
            panic!("a member of the thread team panicked");
        }
        if k < SPINS {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
        k = k.saturating_add(1);
    }
}

/// A team of `size` threads: the caller of [`Team::run`] and `size - 1` helpers.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Team({})", self.shared.size)
    }
}

/// What a member sees of its team inside a job.
#[derive(Clone, Copy)]
pub struct Member<'a> {
    /// This member's index, 0 for the leader.
    pub index: usize,
    /// Team size.
    pub size: usize,
    shared: Option<&'a Shared>,
}

impl Member<'_> {
    /// The member of a team of one (no synchronisation).
    pub fn alone() -> Member<'static> {
        Member {
            index: 0,
            size: 1,
            shared: None,
        }
    }

    /// Spin (then yield) until `ready()` holds, e.g. until other members have finished the
    /// work this member needs; a member that panicked is reported instead of waited for. A
    /// member working alone must find `ready()` true already.
    pub fn wait_until(&self, mut ready: impl FnMut() -> bool) {
        match self.shared {
            Some(s) => spin_until(ready, s),
            None => assert!(ready(), "a lone member waits for nobody"),
        }
    }

    /// The part `[start, end)` of `0..n` this member takes when `n` items are split into
    /// contiguous, nearly equal parts (the first `n % size` parts one longer).
    pub fn share(&self, n: usize) -> std::ops::Range<usize> {
        let (q, r) = (n / self.size, n % self.size);
        let start = self.index * q + self.index.min(r);
        start..start + q + usize::from(self.index < r)
    }
}

impl Team {
    /// A team of `size` ≥ 1 members (`size - 1` helper threads are spawned).
    pub fn new(size: usize) -> Self {
        let size = size.max(1);
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            done: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
            quit: AtomicBool::new(false),
            resting: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            size,
        });
        let helpers = (1..size)
            .map(|index| {
                let s = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("talus-team-{index}"))
                    .spawn(move || helper_loop(&s, index))
                    .expect("spawn a team thread")
            })
            .collect();
        Self { shared, helpers }
    }

    /// Tell the helpers that no job comes for a while (the caller is about to run other
    /// parallel work, e.g. on the rayon pool, or to return to code that does not use the team):
    /// they sleep at once instead of polling for up to 20 ms and taking a core from that work.
    /// The next [`Team::run`] wakes them.
    pub fn rest(&self) {
        self.shared.resting.store(true, Ordering::SeqCst);
    }

    /// Number of members.
    pub fn size(&self) -> usize {
        self.shared.size
    }

    /// Run `job(member)` on every member; returns when all have finished. A panic in any
    /// member is re-raised here after every member has stopped.
    pub fn run<F: Fn(Member<'_>) + Sync>(&self, job: F) {
        let s = &*self.shared;
        let size = s.size;
        let wrapped = |index: usize| {
            job(Member {
                index,
                size,
                shared: Some(s),
            })
        };
        if size == 1 {
            job(Member::alone());
            return;
        }
        let local: &(dyn Fn(usize) + Sync + '_) = &wrapped;
        // SAFETY: the pointer is only dereferenced by helpers until they report done, and this
        // function does not return (or unwind) before that, so `wrapped` outlives every use.
        let erased: *const Job =
            unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync + '_), &'static Job>(local) };
        // SAFETY: no helper reads the cell before the epoch bump below publishes it
        unsafe { *s.job.get() = Some(erased) };
        s.done.store(0, Ordering::Relaxed);
        s.resting.store(false, Ordering::Relaxed);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        if s.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        let mine = catch_unwind(AssertUnwindSafe(|| wrapped(0)));
        if mine.is_err() {
            s.poisoned.store(true, Ordering::SeqCst);
        }
        // wait for the helpers even when poisoned: they may still read the job
        let mut k = 0u32;
        while s.done.load(Ordering::Acquire) != size - 1 {
            if k < SPINS {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
            k = k.saturating_add(1);
        }
        // SAFETY: every helper has reported done: none reads the cell any more
        unsafe { *s.job.get() = None };
        if let Err(e) = mine {
            resume_unwind(e);
        }
        if s.poisoned.load(Ordering::SeqCst) {
            panic!("a helper of the thread team panicked");
        }
    }
}

fn helper_loop(s: &Shared, index: usize) {
    let mut seen = 0u64;
    loop {
        // wait for a new epoch: spin, yield, then sleep
        let mut k = 0u32;
        let mut since: Option<std::time::Instant> = None;
        loop {
            let e = s.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                break;
            }
            let resting = s.resting.load(Ordering::Relaxed);
            if k < SPINS && !resting {
                std::hint::spin_loop();
            } else if !resting
                && (!k.is_multiple_of(64)
                    || since.get_or_insert_with(std::time::Instant::now).elapsed()
                        < POLL_BEFORE_SLEEP)
            {
                std::thread::yield_now();
            } else {
                let mut g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
                s.sleepers.fetch_add(1, Ordering::SeqCst);
                while s.epoch.load(Ordering::SeqCst) == seen {
                    g = s.wake.wait(g).unwrap_or_else(|e| e.into_inner());
                }
                s.sleepers.fetch_sub(1, Ordering::SeqCst);
                continue;
            }
            k = k.wrapping_add(1);
        }
        if s.quit.load(Ordering::Acquire) {
            return;
        }
        // SAFETY: published by the leader before the epoch bump; alive until we report done
        let job = unsafe { (*s.job.get()).expect("a published job") };
        // SAFETY: the job outlives this call (the leader waits for our "done")
        let r = catch_unwind(AssertUnwindSafe(|| unsafe { (*job)(index) }));
        if r.is_err() {
            s.poisoned.store(true, Ordering::SeqCst);
        }
        s.done.fetch_add(1, Ordering::Release);
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        let s = &*self.shared;
        s.quit.store(true, Ordering::SeqCst);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_member_runs_each_job_once_and_its_writes_reach_the_leader() {
        let team = Team::new(3);
        let last = [
            AtomicUsize::new(0),
            AtomicUsize::new(0),
            AtomicUsize::new(0),
        ];
        for round in 1..=200 {
            team.run(|m| {
                assert_eq!(m.size, 3);
                let before = last[m.index].swap(round, Ordering::Relaxed);
                assert_eq!(before, round - 1, "member {} ran twice or skipped", m.index);
            });
            // `run` returned: every member's write is visible here
            assert!(last.iter().all(|a| a.load(Ordering::Relaxed) == round));
        }
    }

    #[test]
    fn members_wait_for_each_other_inside_a_job() {
        let team = Team::new(3);
        for _ in 0..50 {
            let arrived = AtomicUsize::new(0);
            let seen_all = AtomicUsize::new(0);
            team.run(|m| {
                arrived.fetch_add(1, Ordering::AcqRel);
                m.wait_until(|| arrived.load(Ordering::Acquire) == 3);
                seen_all.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(seen_all.load(Ordering::Relaxed), 3);
        }
    }

    #[test]
    fn a_resting_team_wakes_for_the_next_job() {
        let team = Team::new(3);
        let ran = AtomicUsize::new(0);
        for round in 0..20 {
            team.rest();
            // long enough for the helpers to fall asleep (or not: both must work)
            if round % 2 == 0 {
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            team.run(|_| {
                ran.fetch_add(1, Ordering::Relaxed);
            });
        }
        assert_eq!(ran.load(Ordering::Relaxed), 60);
        assert!(!team.shared.resting.load(Ordering::Relaxed));
    }

    #[test]
    fn shares_cover_the_range_once() {
        for size in 1..6 {
            for n in [0, 1, 5, 17, 100] {
                let mut next = 0;
                for index in 0..size {
                    let r = Member {
                        index,
                        size,
                        shared: None,
                    }
                    .share(n);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
    }

    #[test]
    fn a_panicking_helper_is_reported_to_the_leader() {
        let team = Team::new(2);
        let r = catch_unwind(AssertUnwindSafe(|| {
            team.run(|m| {
                if m.index == 1 {
                    panic!("boom");
                }
                // the others wait for a signal that never comes: the panic must end the wait
                m.wait_until(|| false);
            })
        }));
        assert!(r.is_err());
    }
}
