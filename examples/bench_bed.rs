//! Time talus on a settled bed from a LAMMPS data file (`atom_style sphere`, as the LAMMPS
//! preparation script of `benches/lammps/compare.sh` writes it), with the step count of its
//! LAMMPS benchmark run.
//!
//! `cargo run --release --example bench_bed -- FILE.data [NWARM] [NSTEPS] [THREADS]`
//! prints `talus_particle_steps_per_s X` (grains × NSTEPS / wall seconds of the timed run) and
//! `talus_peak_rss_bytes_per_grain M` (the process's peak resident memory, `VmHWM`, over the
//! grains: binary and allocator included, so only large beds give the cost of a grain).

use talus::bed::{bed_simulation, read_bed, state_fingerprint};
use talus_plugins as _;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: bench_bed FILE.data [NWARM=500] [NSTEPS=5000] [THREADS=1]";
    let path = args.get(1).unwrap_or_else(|| {
        eprintln!("{usage}");
        std::process::exit(2)
    });
    let num = |k: usize, d: u64| {
        args.get(k)
            .map(|s| {
                s.parse::<u64>().unwrap_or_else(|_| {
                    eprintln!("{usage}");
                    std::process::exit(2)
                })
            })
            .unwrap_or(d)
    };
    let (nwarm, nsteps, threads) = (num(2, 500), num(3, 5000), num(4, 1) as usize);
    let packing = read_bed(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let n = packing.particles.len();
        let mut sim = bed_simulation(packing);
        if let Err(e) = sim.run(nwarm) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        let t = std::time::Instant::now();
        if let Err(e) = sim.run(nsteps) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        let secs = t.elapsed().as_secs_f64();
        let fingerprint = state_fingerprint(&sim);
        eprintln!(
            "talus: {n} grains, {} contacts of {} candidate pairs ({} across grain blocks), {} list builds, {nsteps} steps in {secs:.3} s on {threads} thread(s); state fingerprint {fingerprint:016x}",
            sim.stats.contacts,
            sim.neighbors.pairs.len(),
            sim.neighbors.cross.len(),
            sim.neighbors.builds
        );
        println!(
            "talus_particle_steps_per_s {:.6e}",
            n as f64 * nsteps as f64 / secs
        );
        if let Some(bytes) = peak_resident_bytes() {
            println!("talus_peak_rss_bytes_per_grain {:.0}", bytes as f64 / n as f64);
        }
    });
}

/// The process's peak resident set (`VmHWM` of `/proc/self/status`), bytes; `None` where the
/// system does not tell.
fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
