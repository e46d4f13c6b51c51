//! The integrator: kick-drift-kick leapfrog (velocity Verlet) for positions, velocities and
//! grain spins, with contact forces, walls and fields; watchdogs on overlaps and NaNs.

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::{ContactHistory, ContactWork};
use super::field::Field;
use super::neighbor::NeighborList;
use super::particles::{Particles, Vec3};
use rayon::prelude::*;

/// Contacts per parallel work chunk.
const CHUNK: usize = 64;

/// Overlap watchdog thresholds, as fractions of the smaller radius of a pair.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Watchdog {
    /// Warn (once per run, counted after) when an overlap exceeds this fraction. Default 0.03.
    #[serde(default = "default_warn")]
    pub warn_overlap: f64,
    /// Stop with a diagnosis beyond this fraction. Default 0.2.
    #[serde(default = "default_stop")]
    pub stop_overlap: f64,
}

fn default_warn() -> f64 {
    0.03
}
fn default_stop() -> f64 {
    0.2
}

impl Default for Watchdog {
    fn default() -> Self {
        Self {
            warn_overlap: default_warn(),
            stop_overlap: default_stop(),
        }
    }
}

fn pair_label(i: u32, j: u32) -> String {
    if j == u32::MAX {
        format!("grain {i} with a wall")
    } else {
        format!("grains {i} and {j}")
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// An overlap passed the stop threshold.
    #[error(
        "overlap of {} reached {:.1} % of the smaller radius (limit {:.1} %) at step {step}, time {time:.6e}; \
         the contact is not resolved: try a time step of at most {suggested_dt:.3e} (now {dt:.3e}) or a stiffer normal model"
    , pair_label(*i, *j), 100.0 * ratio, 100.0 * limit)]
    Overlap {
        /// First grain.
        i: u32,
        /// Second grain (`u32::MAX` for a wall).
        j: u32,
        /// Overlap / smaller radius.
        ratio: f64,
        /// The stop threshold.
        limit: f64,
        /// Step number.
        step: u64,
        /// Time.
        time: f64,
        /// Current time step.
        dt: f64,
        /// A time step resolving this impact with 50 steps.
        suggested_dt: f64,
    },
    /// A position, velocity or spin became NaN or infinite.
    #[error(
        "grain {i} has a non-finite state at step {step}, time {time:.6e}; the run diverged: try a smaller time step (now {dt:.3e})"
    )]
    NonFinite {
        /// The grain.
        i: usize,
        /// Step number.
        step: u64,
        /// Time.
        time: f64,
        /// Current time step.
        dt: f64,
    },
}

/// Per-step contact statistics.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepStats {
    /// Grain-grain contacts in overlap.
    pub contacts: usize,
    /// Largest overlap / smaller radius.
    pub max_overlap_ratio: f64,
    /// Steps on which an overlap exceeded the warning threshold (the first one is also
    /// reported on stderr).
    pub overlap_warnings: u64,
}

/// Everything that evolves in a [`Simulation`] (the models are rebuilt from the config).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimulationState {
    /// Grains.
    pub particles: Particles,
    /// Time.
    pub time: f64,
    /// Step count.
    pub step: u64,
    /// Time step.
    pub dt: f64,
    /// The Verlet list as it stands.
    pub neighbors: NeighborList,
    /// Contact records of the last force evaluation.
    pub works: Vec<ContactWork>,
    /// Per-pair forces of the last evaluation.
    pub pair_forces: Vec<PairForce>,
    /// Contact histories aligned with the pairs.
    pub history: Vec<ContactHistory>,
    /// Forces of the last evaluation.
    pub force: Vec<Vec3>,
    /// Torques of the last evaluation.
    pub torque: Vec<Vec3>,
    /// Statistics of the last evaluation.
    pub stats: StepStats,
    /// Whether the forces match the state (false before the first evaluation).
    pub forces_current: bool,
}

/// A DEM simulation: state, models and scratch buffers.
#[derive(Debug)]
pub struct Simulation {
    /// Grain state.
    pub particles: Particles,
    /// Contact laws per material pair.
    pub table: PairTable,
    /// Fields (self-gravity, uniform gravity…).
    pub fields: Vec<Box<dyn Field>>,
    /// Domain.
    pub boundary: Boundary,
    /// Time step.
    pub dt: f64,
    /// Simulated time.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Overlap watchdog.
    pub watchdog: Watchdog,
    /// Verlet list.
    pub neighbors: NeighborList,
    /// Statistics of the last force evaluation.
    pub stats: StepStats,
    works: Vec<ContactWork>,
    pair_forces: Vec<PairForce>,
    history: Vec<ContactHistory>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    /// scratch: the accelerations of each field at its last evaluation
    field_acc: Vec<Vec<Vec3>>,
    forces_current: bool,
}

impl Simulation {
    /// A new simulation. `skin` is the Verlet skin (length).
    pub fn new(
        particles: Particles,
        table: PairTable,
        fields: Vec<Box<dyn Field>>,
        boundary: Boundary,
        dt: f64,
        skin: f64,
    ) -> Self {
        let n = particles.len();
        let nf = fields.len();
        Self {
            particles,
            table,
            fields,
            boundary,
            dt,
            time: 0.0,
            step: 0,
            watchdog: Watchdog::default(),
            neighbors: NeighborList::new(skin),
            stats: StepStats::default(),
            works: Vec::new(),
            pair_forces: Vec::new(),
            history: Vec::new(),
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
            field_acc: vec![Vec::new(); nf],
            forces_current: false,
        }
    }

    /// Forces on the grains from the last evaluation.
    pub fn forces(&self) -> &[Vec3] {
        &self.force
    }

    /// Torques on the grains from the last evaluation.
    pub fn torques(&self) -> &[Vec3] {
        &self.torque
    }

    /// The contact records of the last evaluation (active and inactive candidates).
    pub fn contacts(&self) -> &[ContactWork] {
        &self.works
    }

    /// The contact histories, aligned with [`Simulation::contacts`].
    pub fn histories(&self) -> &[ContactHistory] {
        &self.history
    }

    /// The dynamic state, for checkpoints: with the same models, [`Simulation::import_state`]
    /// continues bit-identically. It includes the last force evaluation and the contact springs
    /// as that evaluation left them: recomputing forces on resume would advance the springs a
    /// second time.
    pub fn export_state(&self) -> SimulationState {
        SimulationState {
            particles: self.particles.clone(),
            time: self.time,
            step: self.step,
            dt: self.dt,
            neighbors: self.neighbors.clone(),
            works: self.works.clone(),
            pair_forces: self.pair_forces.clone(),
            history: self.history.clone(),
            force: self.force.clone(),
            torque: self.torque.clone(),
            stats: self.stats,
            forces_current: self.forces_current,
        }
    }

    /// Restore a state written by [`Simulation::export_state`].
    pub fn import_state(&mut self, s: SimulationState) {
        self.particles = s.particles;
        self.time = s.time;
        self.step = s.step;
        self.dt = s.dt;
        self.neighbors = s.neighbors;
        self.works = s.works;
        self.pair_forces = s.pair_forces;
        self.history = s.history;
        self.force = s.force;
        self.torque = s.torque;
        self.stats = s.stats;
        self.forces_current = s.forces_current;
    }

    /// Advance `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), EngineError> {
        for _ in 0..n {
            self.advance()?;
        }
        Ok(())
    }

    /// One kick-drift-kick step.
    pub fn advance(&mut self) -> Result<(), EngineError> {
        if !self.forces_current {
            self.compute_forces()?;
        }
        let h = 0.5 * self.dt;
        self.kick(h);
        let dt = self.dt;
        let b = &self.boundary;
        let p = &mut self.particles;
        p.position
            .par_iter_mut()
            .zip(p.velocity.par_iter())
            .for_each(|(x, v)| {
                *x += v * dt;
                b.wrap(x);
            });
        self.time += dt;
        self.step += 1;
        self.compute_forces()?;
        self.kick(h);
        Ok(())
    }

    fn kick(&mut self, h: f64) {
        let p = &mut self.particles;
        let (f, t) = (&self.force, &self.torque);
        let (m, r) = (&p.mass, &p.radius);
        p.velocity
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v += f[i] * (h / m[i]));
        p.spin
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, w)| *w += t[i] * (h / (0.4 * m[i] * r[i] * r[i])));
    }

    /// Evaluate every force and torque at the current state.
    pub fn compute_forces(&mut self) -> Result<(), EngineError> {
        let n = self.particles.len();
        if self
            .neighbors
            .needs_rebuild(&self.particles, &self.boundary)
        {
            self.history =
                self.neighbors
                    .build(&self.particles, &self.boundary, &self.table, &self.history);
            self.works = self
                .neighbors
                .pairs
                .iter()
                .map(|&(i, j)| ContactWork {
                    i,
                    j,
                    ..Default::default()
                })
                .collect();
            self.pair_forces = vec![PairForce::default(); self.works.len()];
        }
        let dt = self.dt;
        let (p, b) = (&self.particles, &self.boundary);
        for &(start, end, law) in &self.neighbors.groups {
            let law = &self.table.laws[law as usize];
            self.works[start..end]
                .par_chunks_mut(CHUNK)
                .zip(self.history[start..end].par_chunks_mut(CHUNK))
                .zip(self.pair_forces[start..end].par_chunks_mut(CHUNK))
                .for_each(|((w, h), out)| {
                    for c in w.iter_mut() {
                        contact_geometry(c, p, b);
                    }
                    law.evaluate(w, h, dt);
                    for (o, c) in out.iter_mut().zip(w.iter()) {
                        *o = PairForce::of(c);
                    }
                });
        }
        // gather per grain in a fixed order: identical results for any thread count
        let pf = &self.pair_forces;
        let nb = &self.neighbors;
        self.force.resize(n, Vec3::zeros());
        self.torque.resize(n, Vec3::zeros());
        self.force
            .par_iter_mut()
            .zip(self.torque.par_iter_mut())
            .enumerate()
            .for_each(|(g, (f, t))| {
                let (mut fs, mut ts) = (Vec3::zeros(), Vec3::zeros());
                for &a in &nb.adjacency
                    [nb.adjacency_start[g] as usize..nb.adjacency_start[g + 1] as usize]
                {
                    let c = &pf[(a >> 1) as usize];
                    if a & 1 == 0 {
                        fs += c.force;
                        ts += c.torque_i;
                    } else {
                        fs -= c.force;
                        ts += c.torque_j;
                    }
                }
                *f = fs;
                *t = ts;
            });
        // walls
        let (time, table) = (self.time, &self.table);
        let wall_max = if b.walls.is_empty() {
            (0.0, 0u32)
        } else {
            self.force
                .par_iter_mut()
                .enumerate()
                .map(|(g, f)| {
                    let mut worst = 0.0f64;
                    for wall in &b.walls {
                        let (ov, nrm) = wall.contact(&p.position[g], p.radius[g], time);
                        if ov <= 0.0 {
                            continue;
                        }
                        let law = &table.laws[table.law_of(p.material[g], p.material[g]) as usize];
                        let mut w = ContactWork {
                            active: true,
                            normal: nrm,
                            overlap: ov,
                            overlap_rate: p.velocity[g].dot(&nrm) - wall.surface_speed(time),
                            radius_i: p.radius[g],
                            radius_j: f64::INFINITY,
                            effective_radius: p.radius[g],
                            effective_mass: p.mass[g],
                            ..Default::default()
                        };
                        let (fe, k) = law.normal.elastic(ov, &w);
                        w.elastic = fe;
                        w.stiffness = k;
                        w.damping = law.damping.as_ref().map_or(0.0, |d| d.force(&w));
                        *f -= nrm * (fe + w.damping).max(0.0);
                        worst = worst.max(ov / p.radius[g]);
                    }
                    (worst, g as u32)
                })
                .reduce(
                    || (0.0, 0),
                    |a, c| {
                        if c.0 > a.0 || (c.0 == a.0 && c.1 < a.1) {
                            c
                        } else {
                            a
                        }
                    },
                )
        };
        // fields
        // fields, by impulse multiple time stepping: a field with refresh interval n acts as
        // n times its force on every n-th step and not in between (Tuckerman, Berne & Martyna
        // 1992), so momenta stay exactly conserved for pairwise fields
        for (k, field) in self.fields.iter().enumerate() {
            let every = field.refresh_interval().max(1);
            if !self.step.is_multiple_of(every) {
                continue;
            }
            self.field_acc[k].resize(n, Vec3::zeros());
            field.accelerations(p, &mut self.field_acc[k]);
            let acc = &self.field_acc[k];
            let scale = every as f64;
            self.force
                .par_iter_mut()
                .enumerate()
                .for_each(|(g, f)| *f += acc[g] * (p.mass[g] * scale));
        }
        self.forces_current = true;
        self.check(wall_max)
    }

    fn check(&mut self, wall: (f64, u32)) -> Result<(), EngineError> {
        let (contacts, worst) = self
            .works
            .par_iter()
            .enumerate()
            .filter(|(_, w)| w.active)
            .map(|(k, w)| (1usize, (w.overlap / w.radius_i.min(w.radius_j), k)))
            .reduce(
                || (0, (0.0, usize::MAX)),
                |a, b| {
                    (
                        a.0 + b.0,
                        if b.1.0 > a.1.0 || (b.1.0 == a.1.0 && b.1.1 < a.1.1) {
                            b.1
                        } else {
                            a.1
                        },
                    )
                },
            );
        let mut ratio = worst.0;
        let mut pair = if worst.1 == usize::MAX {
            (0, 0)
        } else {
            (self.works[worst.1].i, self.works[worst.1].j)
        };
        if wall.0 > ratio {
            ratio = wall.0;
            pair = (wall.1, u32::MAX);
        }
        self.stats.contacts = contacts;
        self.stats.max_overlap_ratio = ratio;
        if ratio > self.watchdog.warn_overlap {
            if self.stats.overlap_warnings == 0 {
                eprintln!(
                    "warning: overlap of {} reached {:.1} % of the smaller radius at step {}, time {:.4e} \
                     (warning threshold {:.1} %; later ones are only counted)",
                    pair_label(pair.0, pair.1),
                    100.0 * ratio,
                    self.step,
                    self.time,
                    100.0 * self.watchdog.warn_overlap
                );
            }
            self.stats.overlap_warnings += 1;
        }
        if ratio > self.watchdog.stop_overlap {
            let p = &self.particles;
            let (i, j) = (pair.0 as usize, pair.1);
            let suggested_dt = if j == u32::MAX {
                self.dt * 0.5
            } else {
                let ju = j as usize;
                let law =
                    &self.table.laws[self.table.law_of(p.material[i], p.material[ju]) as usize];
                let m = p.mass[i] * p.mass[ju] / (p.mass[i] + p.mass[ju]);
                let r = p.radius[i] * p.radius[ju] / (p.radius[i] + p.radius[ju]);
                let v = (p.velocity[i] - p.velocity[ju]).norm().max(1e-300);
                law.normal.contact_time(m, r, v) / 50.0
            };
            return Err(EngineError::Overlap {
                i: pair.0,
                j,
                ratio,
                limit: self.watchdog.stop_overlap,
                step: self.step,
                time: self.time,
                dt: self.dt,
                suggested_dt,
            });
        }
        let p = &self.particles;
        if let Some(i) = (0..p.len()).find(|&i| {
            !(p.position[i].iter().all(|x| x.is_finite())
                && p.velocity[i].iter().all(|x| x.is_finite())
                && p.spin[i].iter().all(|x| x.is_finite()))
        }) {
            return Err(EngineError::NonFinite {
                i,
                step: self.step,
                time: self.time,
                dt: self.dt,
            });
        }
        Ok(())
    }
}

/// Fill the geometric part of a contact record from the grains' state.
#[inline]
pub fn contact_geometry(c: &mut ContactWork, p: &Particles, b: &Boundary) {
    let (i, j) = (c.i as usize, c.j as usize);
    let d = b.displacement(&p.position[i], &p.position[j]);
    let dist2 = d.norm_squared();
    let (ai, aj) = (p.radius[i], p.radius[j]);
    let reach = ai + aj;
    if dist2 >= reach * reach || dist2 == 0.0 {
        c.active = false;
        c.overlap = 0.0;
        return;
    }
    let dist = dist2.sqrt();
    let n = d / dist;
    let overlap = reach - dist;
    let (li, lj) = (ai - 0.5 * overlap, aj - 0.5 * overlap);
    let dv = p.velocity[i] - p.velocity[j];
    let v_rel = dv + (p.spin[i] * li + p.spin[j] * lj).cross(&n);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    let (ii, ij) = (0.4 * mi * ai * ai, 0.4 * mj * aj * aj);
    c.active = true;
    c.normal = n;
    c.overlap = overlap;
    c.overlap_rate = dv.dot(&n);
    c.radius_i = ai;
    c.radius_j = aj;
    c.effective_radius = ai * aj / reach;
    c.effective_mass = mi * mj / (mi + mj);
    c.rolling_inertia = 1.0 / (1.0 / (ii + mi * ai * ai) + 1.0 / (ij + mj * aj * aj));
    c.lever_i = li;
    c.lever_j = lj;
    c.tangential_velocity = v_rel - n * v_rel.dot(&n);
    c.relative_spin = p.spin[i] - p.spin[j];
    c.clear_outputs();
}

/// The net effect of one contact on its two grains.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairForce {
    /// Force on i (on j: the opposite).
    pub force: Vec3,
    /// Torque on i.
    pub torque_i: Vec3,
    /// Torque on j.
    pub torque_j: Vec3,
}

impl PairForce {
    /// From an evaluated contact (zero if inactive).
    #[inline]
    pub fn of(w: &ContactWork) -> Self {
        if !w.active {
            return Self::default();
        }
        let arm = w.normal.cross(&w.tangential);
        Self {
            force: -w.normal * w.normal_force() + w.tangential,
            torque_i: arm * w.lever_i + w.rolling,
            torque_j: arm * w.lever_j - w.rolling,
        }
    }
}
