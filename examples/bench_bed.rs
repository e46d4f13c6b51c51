//! Time talus on a settled bed from a LAMMPS data file (as written by
//! `../shared/bench/lammps/prep.in`), with the same step count as `bench.in`.
//!
//! `cargo run --release --example bench_bed -- FILE.data [NWARM] [NSTEPS] [THREADS]`
//! prints `talus_particle_steps_per_s X` (grains × NSTEPS / wall seconds of the timed run).

use talus::bed::bed_simulation;
use talus::core::dem::io::read_lammps_data;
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
    let mut packing = read_lammps_data(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    // grains renumbered along a space-filling curve, as the experiments do (LAMMPS sorts its
    // atoms spatially too, every 1000 steps by default)
    packing.particles = packing
        .particles
        .permuted(&packing.particles.spatial_order());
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
        // a fingerprint of the final state: equal across builds that do the same arithmetic
        let fingerprint = sim
            .particles
            .position
            .iter()
            .chain(&sim.particles.spin)
            .flat_map(|v| v.iter())
            .fold(0u64, |h, x| (h ^ x.to_bits()).wrapping_mul(0x100_0000_01b3));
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
    });
}
