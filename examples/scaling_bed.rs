//! Thread scaling of talus on a settled bed, measured inside one process: each round runs the
//! same segment of steps twice from the same state, once on one thread and once on N, in
//! alternating order, and checks that both end in the same state. Pairing the two timings of
//! a round (same work, a second or so apart) cancels most of a shared machine's drift.
//!
//! `cargo run --release --example scaling_bed -- FILE.data [ROUNDS=15] [STEPS=2000] [THREADS=2]`
//!
//! Each round also runs N independent copies of the same segment at once, each alone on its own
//! one-thread pool: no data shared, no synchronisation. Their combined rate over the one-thread
//! rate is what this machine's N cores give this very workload (shared caches, memory, clock
//! and hypervisor included), the ceiling for any team of N.
//!
//! Prints per round the rates and ratios, then
//! `talus_1_thread_particle_steps_per_s X`, `talus_N_threads_particle_steps_per_s Y` (medians),
//! `scaling S` (median of the per-round ratios Y/X), `independent_copies C` (median of the
//! per-round combined-rate ratios) and `efficiency E` (median of the per-round S/C).

use talus::bed::{bed_simulation, read_bed, state_fingerprint};
use talus::core::dem::simulation::Simulation;
use talus_plugins as _;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn fail(msg: impl std::fmt::Display) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(1)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: scaling_bed FILE.data [ROUNDS=15] [STEPS=2000] [THREADS=2]";
    let path = args.get(1).unwrap_or_else(|| {
        eprintln!("{usage}");
        std::process::exit(2)
    });
    let num = |k: usize, d: u64| {
        args.get(k).map_or(d, |s| match s.parse::<u64>() {
            Ok(v) if v > 0 => v,
            _ => {
                eprintln!("{usage}");
                std::process::exit(2)
            }
        })
    };
    let (rounds, steps, threads) = (num(2, 15), num(3, 2000), num(4, 2) as usize);
    let packing = read_bed(std::path::Path::new(path)).unwrap_or_else(|e| fail(e));
    let n = packing.particles.len() as f64;
    let pool = |k: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .unwrap_or_else(|e| fail(e))
    };
    let (one, many) = (pool(1), pool(threads));
    let singles: Vec<rayon::ThreadPool> = (0..threads).map(|_| pool(1)).collect();
    let mut sims: Vec<Simulation> = (0..threads)
        .map(|_| bed_simulation(packing.clone()))
        .collect();
    let mut sim = bed_simulation(packing);
    one.install(|| sim.run(500)).unwrap_or_else(|e| fail(e));
    let mut rates = (Vec::new(), Vec::new());
    let mut ratios = Vec::new();
    let (mut copies, mut efficiencies) = (Vec::new(), Vec::new());
    for round in 0..rounds {
        let start = sim.export_state();
        // time one segment from `start` on a pool; returns the rate and the end state's print
        let segment = |p: &rayon::ThreadPool, sim: &mut Simulation| {
            sim.import_state(start.clone());
            let t = std::time::Instant::now();
            p.install(|| sim.run(steps)).unwrap_or_else(|e| fail(e));
            (
                n * steps as f64 / t.elapsed().as_secs_f64(),
                state_fingerprint(sim),
            )
        };
        let ((r1, f1), (rn, fn_)) = if round % 2 == 0 {
            let a = segment(&one, &mut sim);
            (a, segment(&many, &mut sim))
        } else {
            let b = segment(&many, &mut sim);
            (segment(&one, &mut sim), b)
        };
        if f1 != fn_ {
            fail(format!(
                "round {round}: 1 and {threads} threads end in different states ({f1:016x} vs {fn_:016x})"
            ));
        }
        // the same segment as N independent copies at once, one per single-thread pool
        for s in &mut sims {
            s.import_state(start.clone());
        }
        let t = std::time::Instant::now();
        std::thread::scope(|scope| {
            for (p, s) in singles.iter().zip(sims.iter_mut()) {
                scope.spawn(move || p.install(|| s.run(steps)).unwrap_or_else(|e| fail(e)));
            }
        });
        let rc = threads as f64 * n * steps as f64 / t.elapsed().as_secs_f64();
        if let Some(s) = sims.iter().find(|s| state_fingerprint(s) != f1) {
            fail(format!(
                "round {round}: an independent copy ended in another state ({:016x} vs {f1:016x})",
                state_fingerprint(s)
            ));
        }
        eprintln!(
            "round {round}: 1 thread {r1:.4e}, {threads} threads {rn:.4e}, ratio {:.3}; \
             {threads} independent copies {:.3}",
            rn / r1,
            rc / r1
        );
        rates.0.push(r1);
        rates.1.push(rn);
        ratios.push(rn / r1);
        copies.push(rc / r1);
        efficiencies.push(rn / rc);
    }
    println!(
        "talus_1_thread_particle_steps_per_s {:.6e}",
        median(rates.0)
    );
    println!(
        "talus_{threads}_threads_particle_steps_per_s {:.6e}",
        median(rates.1)
    );
    println!("scaling {:.3}", median(ratios));
    println!("independent_copies {:.3}", median(copies));
    println!("efficiency {:.3}", median(efficiencies));
}
