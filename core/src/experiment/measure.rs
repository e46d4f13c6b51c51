//! Measurements on an aggregate: which grains form the body, its spin, shape and porosity, and
//! the average stress of a region from its contacts.

use crate::dem::particles::{Particles, Vec3};
use crate::dem::simulation::Contact;
use crate::stress::StressTensor;
use nalgebra::Matrix3;
use std::f64::consts::PI;

/// Grains connected to the largest cluster of touching grains (`true` = in the main body).
/// Grains with no contact path to it are lofted (or escaped).
pub fn main_body(n: usize, contacts: &[Contact]) -> Vec<bool> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for c in contacts {
        let (a, b) = (find(&mut parent, c.i), find(&mut parent, c.j));
        if a != b {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            parent[hi as usize] = lo;
        }
    }
    let mut size = vec![0u32; n];
    let roots: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    for &r in &roots {
        size[r as usize] += 1;
    }
    let big = (0..n)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
        .unwrap_or(0) as u32;
    roots.iter().map(|&r| r == big).collect()
}

/// Mass properties and rotation of a set of grains.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BodyState {
    /// Number of grains.
    pub grains: usize,
    /// Mass.
    pub mass: f64,
    /// Centre of mass.
    pub centre: Vec3,
    /// Velocity of the centre of mass.
    pub velocity: Vec3,
    /// Angular momentum about the centre of mass (orbital + grain spins).
    pub angular_momentum: Vec3,
    /// Inertia tensor about the centre of mass, grain self-inertia included.
    pub inertia: Matrix3<f64>,
    /// Angular velocity ω = I⁻¹ L.
    pub spin: Vec3,
    /// Principal moments I1 ≤ I2 ≤ I3.
    pub principal_moments: [f64; 3],
    /// Semi-axes a ≥ b ≥ c of the dynamically equivalent ellipsoid (DEEVE): the uniform
    /// ellipsoid with the same mass and moments.
    pub deeve_axes: [f64; 3],
    /// Bulk density: mass / DEEVE volume.
    pub bulk_density: f64,
    /// Mass-weighted grain density.
    pub grain_density: f64,
    /// Porosity 1 − ρ_bulk / ρ_grain.
    pub porosity: f64,
    /// Rotational kinetic energy about the centre plus translational energy relative to it.
    pub kinetic_energy: f64,
}

/// Measure the grains flagged in `members`.
pub fn body_state(p: &Particles, members: &[bool]) -> BodyState {
    let idx: Vec<usize> = (0..p.len()).filter(|&i| members[i]).collect();
    let mass: f64 = idx.iter().map(|&i| p.mass[i]).sum();
    let centre = idx.iter().map(|&i| p.position[i] * p.mass[i]).sum::<Vec3>() / mass;
    let velocity = idx.iter().map(|&i| p.velocity[i] * p.mass[i]).sum::<Vec3>() / mass;
    let (mut l, mut inertia, mut ke, mut vol) = (Vec3::zeros(), Matrix3::zeros(), 0.0, 0.0);
    for &i in &idx {
        let (d, v) = (p.position[i] - centre, p.velocity[i] - velocity);
        let ii = p.inertia(i);
        l += d.cross(&v) * p.mass[i] + p.spin[i] * ii;
        inertia += (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass[i]
            + Matrix3::identity() * ii;
        ke += 0.5 * p.mass[i] * v.norm_squared() + 0.5 * ii * p.spin[i].norm_squared();
        vol += 4.0 / 3.0 * PI * p.radius[i].powi(3);
    }
    let spin = inertia
        .try_inverse()
        .map(|m| m * l)
        .unwrap_or_else(Vec3::zeros);
    let mut pm: Vec<f64> = inertia.symmetric_eigenvalues().iter().copied().collect();
    pm.sort_by(f64::total_cmp);
    let (i1, i2, i3) = (pm[0], pm[1], pm[2]);
    let axis = |x: f64| (2.5 * x.max(0.0) / mass).sqrt();
    let deeve = [axis(i2 + i3 - i1), axis(i1 + i3 - i2), axis(i1 + i2 - i3)];
    let bulk_density = mass / (4.0 / 3.0 * PI * deeve[0] * deeve[1] * deeve[2]);
    let grain_density = mass / vol;
    BodyState {
        grains: idx.len(),
        mass,
        centre,
        velocity,
        angular_momentum: l,
        inertia,
        spin,
        principal_moments: [i1, i2, i3],
        deeve_axes: deeve,
        bulk_density,
        grain_density,
        porosity: 1.0 - bulk_density / grain_density,
        kinetic_energy: ke,
    }
}

impl BodyState {
    /// Mean DEEVE radius (abc)^{1/3}.
    pub fn radius(&self) -> f64 {
        (self.deeve_axes[0] * self.deeve_axes[1] * self.deeve_axes[2]).cbrt()
    }

    /// |ω| normalised by sqrt(π G ρ_bulk).
    pub fn normalised_spin(&self, g: f64) -> f64 {
        self.spin.norm() / (PI * g * self.bulk_density).sqrt()
    }
}

/// Volume (length³) of the intersection of a ball of radius `big` and a grain of radius
/// `small` whose centres are `d` apart: the grain whole when inside, nothing when apart, the
/// lens π (R + r − d)² (d² + 2dr − 3r² + 2dR + 6rR − 3R²) / (12 d) between.
pub fn ball_grain_overlap_volume(big: f64, small: f64, d: f64) -> f64 {
    let (r_big, r) = (big.max(small), big.min(small));
    if d >= r_big + r {
        return 0.0;
    }
    if d <= r_big - r {
        return 4.0 / 3.0 * PI * r.powi(3);
    }
    PI * (r_big + r - d).powi(2)
        * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * r_big + 6.0 * r * r_big
            - 3.0 * r_big * r_big)
        / (12.0 * d)
}

/// The interior ball's radius over the body's mean radius.
pub const INTERIOR_BALL_FRACTION: f64 = 0.5;

/// Porosity of the ball of radius [`INTERIOR_BALL_FRACTION`] × `body_radius` about `centre`:
/// one minus the grain volume inside it (grains cut by its surface counted by their part
/// inside, overlaps between grains counted twice, as everywhere in talus) over its volume.
/// Away from the surface this is the packing's own porosity, free of the surface roughness
/// that the DEEVE porosity includes.
pub fn interior_porosity(p: &Particles, centre: Vec3, body_radius: f64) -> f64 {
    let radius = INTERIOR_BALL_FRACTION * body_radius;
    let inside: f64 = (0..p.len())
        .map(|i| ball_grain_overlap_volume(radius, p.radius[i], (p.position[i] - centre).norm()))
        .sum();
    1.0 - inside / (4.0 / 3.0 * PI * radius.powi(3))
}

/// Mean number of contacts per grain among `members` (contacts with both grains members).
pub fn coordination_number(contacts: &[Contact], members: &[bool]) -> f64 {
    let n = members.iter().filter(|&&m| m).count().max(1);
    let c = contacts
        .iter()
        .filter(|c| members[c.i as usize] && members[c.j as usize])
        .count();
    2.0 * c as f64 / n as f64
}

/// Grains outside the body with positive two-body energy relative to it (escaping).
pub fn escaped(p: &Particles, members: &[bool], body: &BodyState, g: f64) -> Vec<usize> {
    (0..p.len())
        .filter(|&i| !members[i])
        .filter(|&i| {
            let d = (p.position[i] - body.centre).norm();
            0.5 * (p.velocity[i] - body.velocity).norm_squared() - g * body.mass / d > 0.0
        })
        .collect()
}

/// Love-Weber average stress of the spherical shell `inner ≤ r < outer` (radii about `centre`,
/// in length units): σ̄ = (1/V) Σ sym(f ⊗ l) over the contacts whose midpoint lies in the shell,
/// f the force on i from j and l = x_j − x_i. **Tension positive.** `V` is the shell's volume.
pub fn love_weber_stress(
    contacts: &[Contact],
    p: &Particles,
    centre: &Vec3,
    inner: f64,
    outer: f64,
) -> StressTensor {
    let mut s = Matrix3::zeros();
    for c in contacts {
        let i = c.i as usize;
        let dist = c.lever_i + c.lever_j;
        let mid = p.position[i] + c.normal * c.lever_i;
        let r = (mid - centre).norm();
        if r < inner || r >= outer {
            continue;
        }
        let f = c.force;
        let l = c.normal * dist;
        s += f * l.transpose();
    }
    let vol = 4.0 / 3.0 * PI * (outer.powi(3) - inner.powi(3));
    (s + s.transpose()) * (0.5 / vol)
}

/// Love-Weber average stress of the grains of region `region` (`region_of[i]` the region of
/// grain i), for a layout that is not concentric: σ̄ = (1/V) Σ ½ sym(f ⊗ l) summed once for
/// each end of a contact that lies in the region (a contact inside it counts whole, one across
/// its boundary half), f the force on i from j and l = x_j − x_i. **Tension positive.** `volume`
/// is the region's volume (length³).
pub fn love_weber_stress_of_region(
    contacts: &[Contact],
    region_of: &[u16],
    region: u16,
    volume: f64,
) -> StressTensor {
    let mut s = Matrix3::zeros();
    for c in contacts {
        let ends = [c.i, c.j]
            .iter()
            .filter(|&&g| region_of.get(g as usize) == Some(&region))
            .count();
        if ends == 0 {
            continue;
        }
        let l = c.normal * (c.lever_i + c.lever_j);
        s += (c.force * l.transpose()) * (0.5 * ends as f64);
    }
    (s + s.transpose()) * (0.5 / volume)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lens volume is continuous where a grain enters and leaves the ball, and equals a
    /// numerical quadrature of the grain's slices inside the ball in between.
    #[test]
    fn lens_volume_matches_its_limits_and_a_quadrature() {
        let (big, r) = (1.0f64, 0.3f64);
        let whole = 4.0 / 3.0 * PI * r.powi(3);
        assert!((ball_grain_overlap_volume(big, r, big - r + 1e-12) - whole).abs() < 1e-9);
        assert!(ball_grain_overlap_volume(big, r, big + r - 1e-12).abs() < 1e-9);
        for d in [0.8, 0.95, 1.1, 1.25] {
            // slices of the grain along the axis, each a disc cut by the ball: an annulus
            // area π (min(ρ_g², ρ_b²)) where both exist
            let n = 200_000;
            let mut vol = 0.0;
            for k in 0..n {
                let x = d - r + (k as f64 + 0.5) * 2.0 * r / n as f64;
                let grain2 = r * r - (x - d).powi(2);
                let ball2 = big * big - x * x;
                vol += PI * grain2.min(ball2).max(0.0) * 2.0 * r / n as f64;
            }
            let got = ball_grain_overlap_volume(big, r, d);
            assert!((got - vol).abs() < 1e-6, "d {d}: {got} vs {vol}");
        }
    }

    #[test]
    fn deeve_of_a_uniform_ball_of_grains_is_its_radius() {
        // grains on a fine lattice inside radius 1: DEEVE radius ≈ 1, porosity = 1 − packing
        let mut p = Particles::default();
        let h = 0.05;
        let n = (1.0 / h) as i32;
        for a in -n..=n {
            for b in -n..=n {
                for c in -n..=n {
                    let x = Vec3::new(a as f64, b as f64, c as f64) * h;
                    if x.norm() <= 1.0 {
                        p.push(x, 0.5 * h, 1.0, 0);
                    }
                }
            }
        }
        let s = body_state(&p, &vec![true; p.len()]);
        assert!((s.radius() - 1.0).abs() < 0.02, "{}", s.radius());
        // simple cubic packing fraction π/6
        assert!(
            (s.porosity - (1.0 - PI / 6.0)).abs() < 0.02,
            "{}",
            s.porosity
        );
        // the interior ball sees the same packing fraction, free of the surface
        let inner = interior_porosity(&p, Vec3::zeros(), 1.0);
        assert!((inner - (1.0 - PI / 6.0)).abs() < 0.01, "{inner}");
        // a rigid rotation is measured exactly
        let w = Vec3::new(0.0, 0.0, 0.7);
        for i in 0..p.len() {
            p.velocity[i] = w.cross(&p.position[i]);
            p.spin[i] = w;
        }
        let s = body_state(&p, &vec![true; p.len()]);
        assert!((s.spin - w).norm() < 1e-12);
    }
}
