//! A granular bed for benchmarks: the model class of HSS15 (Hertz + dashpot + tangential
//! spring + rolling), periodic in x and y with a floor at z = 0 under uniform gravity, in the SI
//! units of the LAMMPS benchmark bed (radii 0.025-0.035 m, density 2000 kg/m³,
//! E = 5e7 Pa, ν = 0.25, g = 9.81 m/s², dt = 1e-4 s), so that talus and LAMMPS time the same bed.

use talus_core::dem::boundary::{Boundary, Wall};
use talus_core::dem::config::{PairTable, build_contact_law};
use talus_core::dem::field::Field;
use talus_core::dem::io::{Packing, read_lammps_data};
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::dem::simulation::Simulation;

/// The bed's contact law. k_n = (4/3) E* sqrt(R*) with E* = E / (2 (1 − ν²)) and R* = 0.015 m
/// (mean grains); k_t = k_n-linear scale; rolling friction 0.1 as in the LAMMPS inputs.
pub const BED_CONTACT: &str = r#"
[contact.normal]
model = "hertz"
stiffness = 4.36e6
[contact.damping]
model = "restitution"
coefficient = 0.5
[contact.tangential]
model = "linear-spring"
stiffness = 2.0e4
friction = 0.5
[contact.rolling]
model = "spring-limit"
friction = 0.1
damping_ratio = 0.3
"#;

/// A settled bed from a LAMMPS data file (as the benchmark's preparation script writes it), its
/// grains renumbered along a space-filling curve as the experiments do (LAMMPS sorts its atoms
/// spatially too, every 1000 steps by default).
pub fn read_bed(path: &std::path::Path) -> Result<Packing, String> {
    let mut packing = read_lammps_data(path)?;
    packing.particles = packing
        .particles
        .permuted(&packing.particles.spatial_order());
    Ok(packing)
}

/// A fingerprint of the grains' positions and spins: equal across builds and thread counts
/// that do the same arithmetic (FNV-style fold of the bits).
pub fn state_fingerprint(sim: &Simulation) -> u64 {
    sim.particles
        .position
        .iter()
        .chain(&sim.particles.spin)
        .flat_map(|v| v.iter())
        .fold(0u64, |h, x| (h ^ x.to_bits()).wrapping_mul(0x100_0000_01b3))
}

/// A simulation of `packing` with the bed's law, walls and gravity.
pub fn bed_simulation(packing: Packing) -> Simulation {
    let t: toml::Table = BED_CONTACT.parse().expect("valid TOML");
    let law =
        build_contact_law(t["contact"].as_table().expect("table"), "contact").expect("valid law");
    let b = packing.bounds;
    let boundary = Boundary {
        periodic: [Some(b[0]), Some(b[1]), None],
        walls: vec![Wall::Plane {
            point: [0.0, 0.0, 0.0],
            normal: [0.0, 0.0, 1.0],
        }],
        strain_rate: None,
    };
    let g: Box<dyn Field> = Box::new(talus_plugins::fields::uniform::Uniform {
        acceleration: [0.0, 0.0, -9.81],
    });
    Simulation::new(
        packing.particles,
        PairTable::single("grain", law),
        vec![g],
        boundary,
        1e-4,
        0.006,
    )
}

/// A dense bed built without LAMMPS: a simple-cubic stack of `nx × ny × nz` grains of radius
/// 0.030-0.0302 m at spacing 0.06 m, so neighbours overlap by up to 1.3 % of a radius and most
/// grains have six contacts (for benches; the LAMMPS comparison uses the settled bed instead).
pub fn lattice_bed(nx: usize, ny: usize, nz: usize) -> Packing {
    let spacing = 0.06;
    let mut p = Particles::default();
    let mut s: u64 = 12345;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                let x = Vec3::new(
                    (i as f64 + 0.5) * spacing,
                    (j as f64 + 0.5) * spacing,
                    0.03 + k as f64 * spacing,
                );
                p.push(x, 0.030 + 0.0002 * u, 2000.0, 0);
            }
        }
    }
    Packing {
        particles: p,
        bounds: [
            [0.0, nx as f64 * spacing],
            [0.0, ny as f64 * spacing],
            [0.0, nz as f64 * spacing * 1.6],
        ],
    }
}

/// `n` grains at uniformly random places in the unit ball (overlaps allowed), radii
/// 0.02-0.03, unit density, from a fixed linear congruential generator seeded by `seed`: the
/// bodies of the gravity tests and of `benches/gravity`.
pub fn random_ball(n: usize, seed: u64) -> Particles {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut p = Particles::default();
    while p.len() < n {
        let x = Vec3::new(2.0 * next() - 1.0, 2.0 * next() - 1.0, 2.0 * next() - 1.0);
        if x.norm() < 1.0 {
            p.push(x, 0.02 + 0.01 * next(), 1.0, 0);
        }
    }
    p
}
