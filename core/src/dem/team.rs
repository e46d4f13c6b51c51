//! A persistent team of threads for the time step: the calling thread leads and works as
//! member 0, helpers wait for the next job by spinning briefly, then yielding (for up to 20 ms
//! in all), then sleeping, or sleep at once when the leader says no job comes soon
//! ([`Team::rest`]).
//!
//! A DEM step is a few short parallel phases (a drift, the contacts, the force gather) of a
//! few hundred microseconds in all. Waking pool threads for every phase costs a noticeable share
//! of that; a team whose members are already spinning when the leader publishes the next job
//! starts in well under a microsecond, and a [`Member::barrier`] separates phases inside one job.
//!
//! Every member runs the same job with its own index; the job decides how to split the work.
//! Results stay independent of the team size when each output is written by exactly one member
//! and reductions are order-independent (as in the engine).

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
    /// Set when a member's job panicked; barriers give up instead of waiting forever.
    poisoned: AtomicBool,
    quit: AtomicBool,
    /// Set by [`Team::rest`]: idle helpers sleep at once instead of polling (cleared by the
    /// next job).
    resting: AtomicBool,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
    barrier_count: AtomicUsize,
    barrier_generation: AtomicUsize,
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

    /// Wait until every member of the team has reached this barrier. Writes made before it
    /// are visible to every member after it.
    pub fn barrier(&self) {
        let Some(s) = self.shared else { return };
        let generation = s.barrier_generation.load(Ordering::Acquire);
        if s.barrier_count.fetch_add(1, Ordering::AcqRel) + 1 == s.size {
            s.barrier_count.store(0, Ordering::Relaxed);
            s.barrier_generation.fetch_add(1, Ordering::Release);
        } else {
            spin_until(
                || s.barrier_generation.load(Ordering::Acquire) != generation,
                s,
            );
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
            barrier_count: AtomicUsize::new(0),
            barrier_generation: AtomicUsize::new(0),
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

/// A slice shared by the members of a team for one job, each member writing only its own
/// indices. It does not borrow: the caller keeps the underlying storage alive and unmoved for
/// the job, and promises that no two live parts overlap and that nobody reads what another
/// member is writing in the same phase.
#[derive(Clone, Copy)]
pub struct Disjoint<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: members only touch disjoint parts (or only read), as the callers promise.
unsafe impl<T: Send> Sync for Disjoint<T> {}
// SAFETY: as for `Sync`: the pointer is shared for one job, within which parts are disjoint.
unsafe impl<T: Send> Send for Disjoint<T> {}

impl<T> Disjoint<T> {
    /// Share `v` for one job.
    pub fn new(v: &mut [T]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// The elements `r`, for writing.
    ///
    /// # Safety
    /// No other live reference (from any member) overlaps `r` while the result lives, and the
    /// storage outlives it.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len, "part out of range");
        // SAFETY: in bounds; exclusivity is the caller's promise
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// Copy element `k` out without forming a reference to the rest.
    ///
    /// # Safety
    /// Nobody writes element `k` at the same time.
    pub unsafe fn read(&self, k: usize) -> T
    where
        T: Copy,
    {
        assert!(k < self.len, "read out of range");
        // SAFETY: in bounds; no concurrent writer, the caller's promise
        unsafe { self.ptr.add(k).read() }
    }

    /// Store `v` as element `k` without forming a reference to the rest.
    ///
    /// # Safety
    /// Nobody reads or writes element `k` at the same time.
    pub unsafe fn write(&self, k: usize, v: T) {
        assert!(k < self.len, "write out of range");
        // SAFETY: in bounds; exclusive access to element k, the caller's promise
        unsafe { self.ptr.add(k).write(v) }
    }

    /// All elements, for reading.
    ///
    /// # Safety
    /// Nobody writes any element while the result lives, and the storage outlives it.
    pub unsafe fn all(&self) -> &[T] {
        // SAFETY: the caller's promise
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_member_runs_and_barriers_order_phases() {
        let team = Team::new(3);
        let first = [
            AtomicUsize::new(0),
            AtomicUsize::new(0),
            AtomicUsize::new(0),
        ];
        let seen = AtomicUsize::new(0);
        for round in 1..=200 {
            team.run(|m| {
                first[m.index].store(round, Ordering::Relaxed);
                m.barrier();
                // after the barrier every member's phase-1 write is visible
                if first.iter().all(|a| a.load(Ordering::Relaxed) == round) {
                    seen.fetch_add(1, Ordering::Relaxed);
                }
                m.barrier();
            });
        }
        assert_eq!(seen.load(Ordering::Relaxed), 600);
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
            team.run(|m| {
                ran.fetch_add(1, Ordering::Relaxed);
                m.barrier();
            });
        }
        assert_eq!(ran.load(Ordering::Relaxed), 60);
        assert!(!team.shared.resting.load(Ordering::Relaxed));
    }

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
                m.barrier();
            })
        }));
        assert!(r.is_err());
    }
}
