//! The halo of a domain decomposition of a settled bed (`talus::halo`): for each rank count,
//! the ghost copies per grain, the ghosts that cross between ranks, messages and bytes per
//! step, and the share of the bed's contacts whose grains fall on different ranks, as
//! `docs/scaling.md` quotes them.
//!
//! `cargo run --release --example halo_bed -- FILE.data [RANKS=2,4,8,16,32,64] [SKIN=0.006]`
//!
//! The ghost cutoff is the largest grain diameter plus the Verlet skin (m), LAMMPS's own
//! (`neighbor 0.006 bin` in `benches/lammps/prep.in`); the bed is periodic in x and y.

use talus::bed::{bed_simulation, read_bed};
use talus::halo::{bisect, cross_rank_share, measure};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: halo_bed FILE.data [RANKS=2,4,8,16,32,64] [SKIN=0.006]";
    let fail = |msg: String| -> ! {
        eprintln!("{msg}\n{usage}");
        std::process::exit(2)
    };
    let path = args
        .get(1)
        .unwrap_or_else(|| fail("missing FILE.data".into()));
    let ranks: Vec<usize> = args
        .get(2)
        .map_or("2,4,8,16,32,64", String::as_str)
        .split(',')
        .map(|r| match r.parse() {
            Ok(k) if k > 0 => k,
            _ => fail(format!("RANKS: `{r}` is not a positive whole number")),
        })
        .collect();
    let skin: f64 = args
        .get(3)
        .map_or(Ok(0.006), |s| s.parse())
        .unwrap_or_else(|_| fail("SKIN: not a number".into()));
    let bed = read_bed(std::path::Path::new(path)).unwrap_or_else(|e| fail(e));
    let p = &bed.particles;
    let n = p.len();
    // the bed's contacts as it lies, from the engine itself
    let mut sim = bed_simulation(bed.clone());
    sim.compute_forces().unwrap_or_else(|e| fail(e.to_string()));
    let contacts: Vec<(usize, usize)> = sim
        .contacts()
        .iter()
        .map(|c| (c.i as usize, c.j as usize))
        .collect();
    let cutoff = 2.0 * p.radius.iter().copied().fold(0.0, f64::max) + skin;
    println!(
        "grains {n} contacts {} ghost_cutoff_m {cutoff:.4}",
        contacts.len()
    );
    println!(
        "ranks grains_per_rank ghosts_per_grain remote_ghosts_per_grain messages_per_rank \
         bytes_per_step_per_rank imbalance cross_rank_contacts"
    );
    for &k in &ranks {
        let (owner, boxes) = bisect(&p.position, bed.bounds, k);
        let h = measure(
            &p.position,
            bed.bounds,
            [true, true, false],
            &owner,
            &boxes,
            cutoff,
        );
        println!(
            "{k} {} {:.4} {:.4} {:.2} {:.0} {:.3} {:.4}",
            n / k,
            h.ghost_fraction(n),
            h.remote_ghosts as f64 / n as f64,
            h.messages as f64 / k as f64,
            h.bytes_per_step() as f64 / k as f64,
            h.max_owned as f64 * k as f64 / n as f64,
            cross_rank_share(&contacts, &owner)
        );
    }
}
