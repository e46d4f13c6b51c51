//! Particle state, struct-of-arrays. Spheres only: the moment of inertia is (2/5) m a².

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// 3-vector of f64.
pub type Vec3 = Vector3<f64>;

/// The state of all grains. Every array has one entry per grain.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Centre positions.
    pub position: Vec<Vec3>,
    /// Centre velocities.
    pub velocity: Vec<Vec3>,
    /// Angular velocities (rad per time unit).
    pub spin: Vec<Vec3>,
    /// Radii.
    pub radius: Vec<f64>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Material index into the simulation's material list.
    pub material: Vec<u16>,
}

impl Particles {
    /// Number of grains.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Add a grain of radius `radius` and density `density` at rest.
    pub fn push(&mut self, position: Vec3, radius: f64, density: f64, material: u16) {
        self.position.push(position);
        self.velocity.push(Vec3::zeros());
        self.spin.push(Vec3::zeros());
        self.radius.push(radius);
        self.mass
            .push(density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3));
        self.material.push(material);
    }

    /// Moment of inertia of grain `i` about its centre, (2/5) m a² (solid sphere).
    pub fn inertia(&self, i: usize) -> f64 {
        0.4 * self.mass[i] * self.radius[i] * self.radius[i]
    }

    /// Total mass.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Total linear momentum Σ m v.
    pub fn linear_momentum(&self) -> Vec3 {
        self.mass
            .iter()
            .zip(&self.velocity)
            .map(|(m, v)| v * *m)
            .sum()
    }

    /// Total angular momentum about the origin, orbital plus grain spins:
    /// Σ m x × v + Σ I ω.
    pub fn angular_momentum(&self) -> Vec3 {
        (0..self.len())
            .map(|i| {
                self.position[i].cross(&self.velocity[i]) * self.mass[i]
                    + self.spin[i] * self.inertia(i)
            })
            .sum()
    }

    /// Total kinetic energy, translational plus rotational.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                0.5 * self.mass[i] * self.velocity[i].norm_squared()
                    + 0.5 * self.inertia(i) * self.spin[i].norm_squared()
            })
            .sum()
    }

    /// Axis-aligned bounding box of the centres, (lo, hi); (0, 0) when empty.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        if self.is_empty() {
            return (Vec3::zeros(), Vec3::zeros());
        }
        self.position.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), x| (lo.inf(x), hi.sup(x)),
        )
    }

    /// The grains renumbered: grain k of the result is grain `order[k]` of `self` (`order` is
    /// a permutation of 0..len).
    pub fn permuted(&self, order: &[usize]) -> Self {
        assert_eq!(order.len(), self.len(), "a permutation of every grain");
        Self {
            position: order.iter().map(|&i| self.position[i]).collect(),
            velocity: order.iter().map(|&i| self.velocity[i]).collect(),
            spin: order.iter().map(|&i| self.spin[i]).collect(),
            radius: order.iter().map(|&i| self.radius[i]).collect(),
            mass: order.iter().map(|&i| self.mass[i]).collect(),
            material: order.iter().map(|&i| self.material[i]).collect(),
        }
    }

    /// A space-filling order of the grains: sorted along a Morton (Z-order) curve through
    /// cells of one mean grain diameter. Consecutive grains of this order are neighbours in
    /// space, which keeps a contact's two grains close in memory and most of the contacts of
    /// a run of grains inside that run (LAMMPS sorts its atoms spatially for the same reason).
    /// Ties (one cell) keep the original order; the order is a pure function of the positions.
    pub fn spatial_order(&self) -> Vec<usize> {
        let n = self.len();
        if n == 0 {
            return Vec::new();
        }
        let (lo, hi) = self.bounding_box();
        let mean = self.radius.iter().sum::<f64>() / n as f64;
        let span = (hi - lo).max();
        // cells of a grain diameter, at most 2^21 per axis (63-bit keys)
        let cell = (2.0 * mean)
            .max(span / f64::from(1u32 << 21))
            .max(f64::MIN_POSITIVE);
        let key = |x: &Vec3| -> u64 {
            let c = [0, 1, 2].map(|k| {
                let q = ((x[k] - lo[k]) / cell).floor();
                if q.is_finite() {
                    q.clamp(0.0, f64::from((1u32 << 21) - 1)) as u64
                } else {
                    0
                }
            });
            (0..21).fold(0u64, |acc, b| {
                acc | ((c[0] >> b & 1) << (3 * b))
                    | ((c[1] >> b & 1) << (3 * b + 1))
                    | ((c[2] >> b & 1) << (3 * b + 2))
            })
        };
        let keys: Vec<u64> = self.position.iter().map(key).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| keys[i]);
        order
    }

    /// Centre of mass.
    pub fn centre_of_mass(&self) -> Vec3 {
        let m = self.total_mass();
        self.mass
            .iter()
            .zip(&self.position)
            .map(|(mi, x)| x * *mi)
            .sum::<Vec3>()
            / m
    }
}
