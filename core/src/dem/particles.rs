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
