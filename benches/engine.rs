//! Criterion benches: the contact kernel, a full step on dense beds of 3000 and 30000 grains,
//! a Verlet-list rebuild (one thread and a team of two) and self-gravity per step at 3000 grains (direct vs tree). Run: `cargo bench --bench engine`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use talus::bed::{bed_simulation, lattice_bed};
use talus::core::dem::contact::{ContactHistory, ContactWork};
use talus::core::dem::field::Field;
use talus::core::dem::particles::Vec3;
use talus::plugins::fields::direct::Direct;
use talus::plugins::fields::fmm::Fmm;
use talus::plugins::fields::tree::Tree;

fn contact_kernel(c: &mut Criterion) {
    let sim = bed_simulation(lattice_bed(4, 4, 4));
    let law = &sim.table.laws[0];
    let mut works: Vec<ContactWork> = (0..4096)
        .map(|k| ContactWork {
            active: true,
            normal: Vec3::new(1.0, 0.01 * (k % 7) as f64, 0.0).normalize(),
            overlap: 1e-5 * (1 + k % 5) as f64,
            overlap_rate: 1e-3 * ((k % 3) as f64 - 1.0),
            radius_i: 0.03,
            radius_j: 0.03,
            effective_radius: 0.015,
            effective_mass: 0.1,
            rolling_inertia: 1e-4,
            lever_i: 0.03,
            lever_j: 0.03,
            tangential_velocity: Vec3::new(0.0, 1e-3, 0.0),
            relative_spin: Vec3::new(0.0, 0.0, 0.1),
            ..Default::default()
        })
        .collect();
    let mut hist = vec![ContactHistory::default(); works.len()];
    c.bench_function("contact_kernel_4096", |b| {
        b.iter(|| law.evaluate(black_box(&mut works), &mut hist, 1e-4))
    });
}

fn full_step(c: &mut Criterion) {
    for (name, dims) in [
        ("step_bed_3000", (10, 10, 30)),
        ("step_bed_30000", (30, 25, 40)),
    ] {
        let mut sim = bed_simulation(lattice_bed(dims.0, dims.1, dims.2));
        sim.run(20).expect("bed runs");
        c.bench_function(name, |b| b.iter(|| sim.advance().expect("step")));
    }
}

fn neighbor_build(c: &mut Criterion) {
    let mut sim = bed_simulation(lattice_bed(10, 10, 30));
    sim.run(5).expect("bed runs");
    let history = sim.histories().to_vec();
    let (p, b, t) = (&sim.particles, &sim.boundary, &sim.table);
    let mut list = sim.neighbors.clone();
    c.bench_function("neighbor_build_3000", |bench| {
        bench.iter(|| list.build(black_box(p), b, t, &history))
    });
    // (a team of two is started for every build here, as `build_threaded` does; inside a
    // simulation the team lives as long as the simulation)
    c.bench_function("neighbor_build_3000_team_of_2", |bench| {
        bench.iter(|| list.build_threaded(black_box(p), b, t, &history, 2))
    });
}

fn gravity(c: &mut Criterion) {
    let bed = lattice_bed(10, 10, 30).particles;
    let mut acc = vec![Vec3::zeros(); bed.len()];
    let direct = Direct::new(1.0);
    let tree = Tree::new(1.0);
    c.bench_function("gravity_direct_3000", |b| {
        b.iter(|| direct.accelerations(0.0, black_box(&bed), &mut acc))
    });
    c.bench_function("gravity_tree_3000", |b| {
        b.iter(|| tree.accelerations(0.0, black_box(&bed), &mut acc))
    });
    let fmm = Fmm::new(1.0);
    c.bench_function("gravity_fmm_3000", |b| {
        b.iter(|| fmm.accelerations(0.0, black_box(&bed), &mut acc))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = contact_kernel, full_step, neighbor_build, gravity
}
criterion_main!(benches);
