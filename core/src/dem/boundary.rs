//! Boundaries: open space (the asteroid case), a periodic box, planar and spherical walls.
//!
//! Walls are rigid and frictionless: a grain touching one feels the normal and damping slots
//! of its own material's contact law, with R* = a and m* = m (an infinitely massive, flat or
//! concave partner). Cohesion, friction and rolling resistance do not act on walls.

use super::particles::Vec3;
use serde::{Deserialize, Serialize};

/// A rigid wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Wall {
    /// The plane through `point` with unit `normal` pointing into the domain.
    Plane {
        /// A point of the plane.
        point: [f64; 3],
        /// Normal into the domain (normalised on use).
        normal: [f64; 3],
    },
    /// A sphere holding the grains inside it; its radius moves at `radius_rate` (negative:
    /// shrinking) until it reaches `min_radius`. Used to compact aggregates.
    Sphere {
        /// Centre.
        centre: [f64; 3],
        /// Radius at time 0.
        radius: f64,
        /// dR/dt.
        #[serde(default)]
        radius_rate: f64,
        /// Smallest radius reached when shrinking.
        #[serde(default)]
        min_radius: f64,
    },
}

impl Wall {
    /// For a grain at `x` with radius `a` at time `t`: overlap (> 0 in contact) and the unit
    /// normal pointing from the grain towards the wall.
    #[inline]
    pub fn contact(&self, x: &Vec3, a: f64, t: f64) -> (f64, Vec3) {
        match self {
            Wall::Plane { point, normal } => {
                let n = Vec3::from(*normal).normalize();
                let h = (x - Vec3::from(*point)).dot(&n);
                (a - h, -n)
            }
            Wall::Sphere {
                centre,
                radius,
                radius_rate,
                min_radius,
            } => {
                let r_wall = (radius + radius_rate * t).max(*min_radius);
                let d = x - Vec3::from(*centre);
                let dist = d.norm();
                let n = if dist > 0.0 { d / dist } else { Vec3::z() };
                (dist + a - r_wall, n)
            }
        }
    }

    /// The wall at time `t`, with everything that does not depend on the grain worked out
    /// once ([`WallNow::contact`] gives the same numbers as [`Wall::contact`]).
    pub fn at(&self, t: f64) -> WallNow {
        match self {
            Wall::Plane { point, normal } => WallNow::Plane {
                point: Vec3::from(*point),
                normal: Vec3::from(*normal).normalize(),
            },
            Wall::Sphere {
                centre,
                radius,
                radius_rate,
                min_radius,
            } => WallNow::Sphere {
                centre: Vec3::from(*centre),
                radius: (radius + radius_rate * t).max(*min_radius),
                speed: self.surface_speed(t),
            },
        }
    }

    /// Normal velocity of the wall surface along `n` (towards the grain is negative).
    pub fn surface_speed(&self, t: f64) -> f64 {
        match self {
            Wall::Plane { .. } => 0.0,
            Wall::Sphere {
                radius,
                radius_rate,
                min_radius,
                ..
            } => {
                if radius + radius_rate * t > *min_radius {
                    *radius_rate
                } else {
                    0.0
                }
            }
        }
    }
}

/// A wall frozen at one time ([`Wall::at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallNow {
    /// A plane through `point` with unit `normal` into the domain.
    Plane {
        /// A point of the plane.
        point: Vec3,
        /// Unit normal into the domain.
        normal: Vec3,
    },
    /// A sphere of the current `radius` whose surface moves at `speed` (dR/dt).
    Sphere {
        /// Centre.
        centre: Vec3,
        /// Current radius.
        radius: f64,
        /// Current dR/dt (0 once at its smallest radius).
        speed: f64,
    },
}

impl WallNow {
    /// For a grain at `x` with radius `a`: overlap (> 0 in contact) and the unit normal
    /// pointing from the grain towards the wall.
    #[inline]
    pub fn contact(&self, x: &Vec3, a: f64) -> (f64, Vec3) {
        match self {
            WallNow::Plane { point, normal } => {
                let h = (x - point).dot(normal);
                (a - h, -normal)
            }
            WallNow::Sphere { centre, radius, .. } => {
                let d = x - centre;
                let dist = d.norm();
                let n = if dist > 0.0 { d / dist } else { Vec3::z() };
                (dist + a - radius, n)
            }
        }
    }

    /// Normal velocity of the wall surface (as [`Wall::surface_speed`]).
    #[inline]
    pub fn surface_speed(&self) -> f64 {
        match self {
            WallNow::Plane { .. } => 0.0,
            WallNow::Sphere { speed, .. } => *speed,
        }
    }
}

/// The domain: optional periodic axes and walls.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    /// Per axis, `Some([lo, hi])` for a periodic axis.
    #[serde(default)]
    pub periodic: [Option<[f64; 2]>; 3],
    /// Rigid walls.
    #[serde(default)]
    pub walls: Vec<Wall>,
    /// A homogeneous deformation of the periodic cell: the diagonal velocity gradient
    /// (ε̇_x, ε̇_y, ε̇_z), 1/time, positive in extension. Grain velocities are then fluctuations
    /// about the mean field ε̇ ⊙ x, so every contact adds the mean relative velocity ε̇ ⊙ d of its
    /// branch d = x_j − x_i; the cell and the grains are stretched by whoever drives it (see
    /// `talus_core::lab::cell`). `None`: a fixed domain.
    #[serde(default)]
    pub strain_rate: Option<[f64; 3]>,
}

impl Boundary {
    /// Minimum-image displacement from a to b.
    #[inline]
    pub fn displacement(&self, a: &Vec3, b: &Vec3) -> Vec3 {
        let mut d = b - a;
        for k in 0..3 {
            if let Some([lo, hi]) = self.periodic[k] {
                let l = hi - lo;
                // positions are kept inside the box, so one shift suffices (no libm call)
                if d[k] > 0.5 * l {
                    d[k] -= l;
                } else if d[k] < -0.5 * l {
                    d[k] += l;
                }
            }
        }
        d
    }

    /// Wrap a position into the periodic box.
    #[inline]
    pub fn wrap(&self, x: &mut Vec3) {
        for k in 0..3 {
            if let Some([lo, hi]) = self.periodic[k] {
                let l = hi - lo;
                if x[k] < lo || x[k] >= hi {
                    x[k] = lo + (x[k] - lo).rem_euclid(l);
                }
            }
        }
    }
}
