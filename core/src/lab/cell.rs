//! A triply periodic cell of grains that deforms homogeneously: its Love-Weber stress, its
//! stiffness, and a stress servo on its strain rate (after YADE's periodic triaxial
//! controller: strain increments proportional to the stress error over the cell's stiffness).
//!
//! The cell is the box [lo, lo + L) on each axis. A strain rate ε̇ (diagonal, positive in
//! extension) stretches it: the engine adds the mean relative velocity ε̇ ⊙ d to every contact
//! ([`Boundary::strain_rate`]), and after each segment of steps the box and the grains are
//! mapped affinely, x ← lo + (x − lo)(1 + ε̇ Δt). Grain velocities stay fluctuations about the
//! mean field.

use crate::dem::boundary::Boundary;
use crate::dem::particles::Vec3;
use crate::dem::simulation::{EngineError, Simulation};
use nalgebra::Matrix3;

/// A periodic cell and its simulation.
#[derive(Debug)]
pub struct Cell {
    /// The engine (its boundary is the cell).
    pub sim: Simulation,
    /// Lower corner of the box (length).
    pub lo: [f64; 3],
    /// Box lengths (length).
    pub len: [f64; 3],
}

/// The measured state of a cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellState {
    /// Love-Weber stress (contacts and grain momentum), tension positive.
    pub stress: Matrix3<f64>,
    /// The cell's stiffness per axis, dσ_aa/dε_aa ≈ (1/V) Σ_c k_c (n_a ℓ_a)² (stress).
    pub stiffness: [f64; 3],
    /// Porosity: 1 − grain volume / cell volume.
    pub porosity: f64,
    /// Mean contacts per grain.
    pub coordination: f64,
}

/// The periodic boundary of a box.
pub fn periodic_box(lo: [f64; 3], len: [f64; 3]) -> Boundary {
    Boundary {
        periodic: [0, 1, 2].map(|a| Some([lo[a], lo[a] + len[a]])),
        walls: Vec::new(),
        strain_rate: None,
    }
}

impl Cell {
    /// Cell volume (length³).
    pub fn volume(&self) -> f64 {
        self.len.iter().product()
    }

    /// Stress, stiffness, porosity and coordination at the last force evaluation.
    pub fn measure(&self) -> CellState {
        let p = &self.sim.particles;
        let contacts = self.sim.contacts();
        let v = self.volume();
        let mut s = Matrix3::zeros();
        let mut stiffness = [0.0; 3];
        for c in &contacts {
            // force on i times the branch from i to j: negative (compressive) for a push
            let l = c.normal * (c.lever_i + c.lever_j);
            s += c.force * l.transpose();
            if c.overlap > 0.0 {
                let k = self.normal_stiffness(c);
                for (a, st) in stiffness.iter_mut().enumerate() {
                    *st += k * (c.normal[a] * l[a]).powi(2) / v;
                }
            }
        }
        let mut kinetic = Matrix3::zeros();
        for i in 0..p.len() {
            kinetic += p.velocity[i] * p.velocity[i].transpose() * p.mass[i];
        }
        let stress = (s + s.transpose()) * (0.5 / v) - kinetic / v;
        let solid: f64 = p
            .radius
            .iter()
            .map(|a| 4.0 / 3.0 * std::f64::consts::PI * a.powi(3))
            .sum();
        CellState {
            stress,
            stiffness,
            porosity: 1.0 - solid / v,
            coordination: 2.0 * contacts.len() as f64 / p.len().max(1) as f64,
        }
    }

    /// dF_e/dξ of a contact's normal model at its overlap (the elastic part only: cohesion and
    /// damping do not stiffen the cell).
    fn normal_stiffness(&self, c: &crate::dem::simulation::Contact) -> f64 {
        let p = &self.sim.particles;
        let (i, j) = (c.i as usize, c.j as usize);
        let table = &self.sim.table;
        let law = &table.laws[table.law_of(p.material[i], p.material[j]) as usize];
        let (a, b) = (p.radius[i], p.radius[j]);
        let work = crate::dem::contact::ContactWork {
            i: c.i,
            j: c.j,
            active: true,
            normal: c.normal,
            overlap: c.overlap,
            radius_i: a,
            radius_j: b,
            effective_radius: a * b / (a + b),
            ..Default::default()
        };
        law.normal.elastic(c.overlap, &work).1
    }

    /// Run `steps` steps at strain rate `rate`, then stretch the box and the grains by
    /// (1 + rate · steps · dt) per axis.
    pub fn deform(&mut self, rate: [f64; 3], steps: u64) -> Result<(), EngineError> {
        self.sim.boundary.strain_rate = Some(rate);
        self.sim.run(steps)?;
        let dt = steps as f64 * self.sim.dt;
        let factor = rate.map(|r| 1.0 + r * dt);
        for x in self.sim.particles.position.iter_mut() {
            for a in 0..3 {
                x[a] = self.lo[a] + (x[a] - self.lo[a]) * factor[a];
            }
        }
        for (l, f) in self.len.iter_mut().zip(factor) {
            *l *= f;
        }
        for (a, axis) in self.sim.boundary.periodic.iter_mut().enumerate() {
            *axis = Some([self.lo[a], self.lo[a] + self.len[a]]);
        }
        Ok(())
    }

    /// Grain centres as they lie, for tests.
    pub fn positions(&self) -> &[Vec3] {
        &self.sim.particles.position
    }
}

/// Which axes are held at a stress and which are driven at a strain rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisControl {
    /// Held at this normal stress (tension positive).
    Stress(f64),
    /// Driven at this strain rate (1/time, positive in extension).
    Rate(f64),
}

/// The servo, proportional-integral on the stress error: per stress-controlled axis a strain
/// increment −(g e + g_i Σ e) / M_a per segment, e = σ_aa − σ* the error, Σ e its running sum
/// and M_a the cell's (Voigt) stiffness; capped by `max_rate` × the segment's duration (the
/// full cap while the cell has no stiffness yet, e.g. a gas being compressed). The integral
/// removes the lag a purely proportional servo keeps while the driven axis loads the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Fraction of the stress error corrected per segment.
    pub gain: f64,
    /// Fraction of the summed stress error corrected per segment.
    pub integral_gain: f64,
    /// Largest strain rate magnitude the servo may ask for (1/time).
    pub max_rate: f64,
    /// The running sums of the stress errors (stress).
    pub integral: [f64; 3],
}

impl Servo {
    /// A servo with no history.
    pub fn new(gain: f64, integral_gain: f64, max_rate: f64) -> Self {
        Self {
            gain,
            integral_gain,
            max_rate,
            integral: [0.0; 3],
        }
    }

    /// The strain rate of each axis for the next segment of duration `duration`.
    pub fn rates(
        &mut self,
        control: &[AxisControl; 3],
        state: &CellState,
        duration: f64,
    ) -> [f64; 3] {
        [0, 1, 2].map(|a| match control[a] {
            AxisControl::Rate(r) => r,
            AxisControl::Stress(target) => {
                let error = state.stress[(a, a)] - target;
                let m = state.stiffness[a];
                if m <= 0.0 {
                    self.integral[a] = 0.0;
                    return -error.signum() * self.max_rate;
                }
                self.integral[a] += error;
                let wanted =
                    -(self.gain * error + self.integral_gain * self.integral[a]) / m / duration;
                if wanted.abs() > self.max_rate {
                    // saturated: do not wind the integral up
                    self.integral[a] -= error;
                }
                wanted.clamp(-self.max_rate, self.max_rate)
            }
        })
    }
}
