//! The gravity bed of `benches/gravity/compare.sh`: N bodies uniform in the unit ball (total
//! mass 1, G = 1), written to a CSV for the peers, and talus's fields timed on them.
//!
//! `cargo run --release --example gravity_bed -- --grains 3000 --write bodies.csv`
//! (`--field fmm` times one field only, the direct reference is still computed;
//! `--order P --theta T --leaf L` set the fmm's parameters, defaults otherwise; `--gap-ms G`
//! idles G ms before each timed evaluation, as a run's contact steps do between refreshes).
//! Prints the best (`_ms_per_eval`) and the median (`_median_ms_per_eval`) evaluation.
//!
//! Prints `talus_<field>_ms_per_eval` (best of several repetitions) and
//! `talus_<field>_rms_error` (rms relative force error against direct summation, on every
//! body up to 30 000 and on 2 000 sampled bodies above) for `direct` and `direct-f32` (up to
//! 30 000 bodies),
//! `tree` and `fmm` at their defaults.

use std::io::Write;

/// The allocator of the `talus` binary (see src/main.rs), so that the bed times what a run gets.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use std::time::{Duration, Instant};
use talus::core::dem::field::Field;
use talus::core::dem::particles::{Particles, Vec3};
use talus::plugins::fields::direct_f32::DirectF32;
use talus::plugins::fields::{direct::Direct, direct::Sources, fmm::Fmm, tree::Tree};

/// Largest N at which every body's direct sum is computed.
const FULL_DIRECT: usize = 30_000;

fn uniform_ball(n: usize) -> Particles {
    let mut p = talus::bed::random_ball(n, 12345);
    let m = 1.0 / n as f64;
    p.mass.iter_mut().for_each(|v| *v = m);
    p
}

/// Direct accelerations of the bodies `sinks` (G = 1).
fn direct_at(p: &Particles, sinks: &[usize]) -> Vec<Vec3> {
    let src = Sources::gather(p, 0..p.len());
    sinks
        .iter()
        .map(|&i| {
            talus::plugins::fields::direct::pair_sum(&src, 0..p.len(), &p.position[i], 1.0, 0.0)
        })
        .collect()
}

/// Best and median wall time of one evaluation, ms, over repetitions filling about a second
/// (`gap` idle between evaluations, as a run's contact steps leave between two refreshes).
fn time_field(f: &dyn Field, p: &Particles, gap: Duration) -> (f64, f64, Vec<Vec3>) {
    let mut a = vec![Vec3::zeros(); p.len()];
    let mut times = Vec::new();
    let started = Instant::now();
    while times.len() < 3 || (started.elapsed().as_secs_f64() < 1.0 && times.len() < 50) {
        std::thread::sleep(gap);
        let t = Instant::now();
        f.accelerations(0.0, p, &mut a);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2], a)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|k| args.get(k + 1))
    };
    let gap = Duration::from_secs_f64(
        value("--gap-ms").map_or(0.0, |v| v.parse::<f64>().expect("--gap-ms MS")) * 1e-3,
    );
    let n: usize = value("--grains").map_or(3000, |v| v.parse().expect("--grains N"));
    let p = uniform_ball(n);
    let mut fmm = Fmm::new(1.0);
    if let Some(v) = value("--order") {
        fmm.order = v.parse().expect("--order P");
    }
    if let Some(v) = value("--theta") {
        fmm.opening_angle = v.parse().expect("--theta T");
    }
    if let Some(v) = value("--leaf") {
        fmm.leaf_size = v.parse().expect("--leaf L");
    }
    if let Some(path) = value("--write") {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path).expect("bodies file"));
        writeln!(f, "m,x,y,z").unwrap();
        for k in 0..n {
            let x = p.position[k];
            writeln!(f, "{:e},{:e},{:e},{:e}", p.mass[k], x.x, x.y, x.z).unwrap();
        }
    }
    let sinks: Vec<usize> = if n <= FULL_DIRECT {
        (0..n).collect()
    } else {
        (0..2000).map(|k| k * (n / 2000)).collect()
    };
    let reference = direct_at(&p, &sinks);
    let mut fields: Vec<(&str, Box<dyn Field>)> =
        vec![("tree", Box::new(Tree::new(1.0))), ("fmm", Box::new(fmm))];
    if n <= FULL_DIRECT {
        fields.insert(0, ("direct", Box::new(Direct::new(1.0))));
        fields.insert(1, ("direct-f32", Box::new(DirectF32::new(1.0))));
    }
    if let Some(only) = value("--field") {
        fields.retain(|(name, _)| name == only);
    }
    println!("grains {n}");
    println!("threads {}", rayon::current_num_threads());
    for (name, f) in &fields {
        let (ms, median, a) = time_field(f.as_ref(), &p, gap);
        let err: f64 = sinks
            .iter()
            .zip(&reference)
            .map(|(&i, d)| (a[i] - d).norm_squared() / d.norm_squared())
            .sum::<f64>();
        println!("talus_{name}_ms_per_eval {ms:.3}");
        println!("talus_{name}_median_ms_per_eval {median:.3}");
        println!(
            "talus_{name}_rms_error {:.2e}",
            (err / sinks.len() as f64).sqrt()
        );
    }
}
