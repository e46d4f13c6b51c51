//! Independent jobs (the cases of an experiment, the tests of a lab) run side by side: as many
//! at once as there are cores, each on its own rayon pool with the cores left over, results in
//! job order whatever order they finish in.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The cores this process can run on (its CPU affinity), at least 1.
pub fn available_cores() -> usize {
    std::thread::available_parallelism()
        .map(|c| c.get())
        .unwrap_or(1)
}

/// Run `job(k)` for k in 0..n on all the cores this process can run on: see
/// [`run_side_by_side_on`].
pub fn run_side_by_side<T: Send>(n: usize, job: impl Fn(usize) -> T + Sync) -> Vec<T> {
    run_side_by_side_on(available_cores(), n, job)
}

/// Run `job(k)` for k in 0..n on min(n, cores) workers, each inside a rayon pool of
/// cores / workers threads, and return the results by k.
pub fn run_side_by_side_on<T: Send>(
    cores: usize,
    n: usize,
    job: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let cores = cores.max(1);
    let concurrent = n.min(cores).max(1);
    let threads = (cores / concurrent).max(1);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..concurrent {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a rayon pool");
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= n {
                        break;
                    }
                    let r = pool.install(|| job(k));
                    results.lock().expect("no worker panicked")[k] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_job_order() {
        let r = run_side_by_side(7, |k| k * k);
        assert_eq!(r, vec![0, 1, 4, 9, 16, 25, 36]);
        assert!(run_side_by_side(0, |k| k).is_empty());
    }
}
