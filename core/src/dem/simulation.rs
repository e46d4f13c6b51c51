//! The integrator: kick-drift-kick leapfrog (velocity Verlet) for positions, velocities and
//! grain spins, with contact forces, walls and fields; watchdogs on overlaps and NaNs.

use super::block_schedule::{BlockSchedule, GatherClaim, gather_part};
use super::boundary::{Boundary, WallNow};
use super::config::PairTable;
use super::contact::{ContactHistory, ContactLaw, ContactWork};
use super::contact_pass::{
    BlockSums, ChunkScratch, ChunkState, ChunkTally, PairOutputs, PairRecords, Worst,
};
pub use super::contact_pass::{GrainView, PairForce, contact_geometry};
use super::field::Field;
use super::lanes_update::{self, Axes, Drive, Next, Now, flat};
use super::neighbor::{NeighborList, block_grains};
use super::particles::{Particles, Vec3};
use super::stage_times::{StageTimes, since};
use super::team::{Disjoint, Member, Team, WorkRuns};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// Smallest system that is split over a thread team; smaller ones run on the calling thread.
const TEAM_MIN_GRAINS: usize = 256;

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
    /// The time step cannot resolve the contact law, or a result shows it did not (energy
    /// created, grains passing through each other); the text says which and what to try.
    #[error("unresolved: {0}")]
    Unresolved(String),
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

impl SimulationState {
    /// Whether the state fits a simulation of `grains` grains and `materials` materials:
    /// every per-grain array of that length, every pair's grains and every per-pair array
    /// consistent with the list, every grain's material known, every number finite. The
    /// error says what does not fit (a checkpoint of another run, or a damaged one).
    pub fn check(&self, grains: usize, materials: usize) -> Result<(), String> {
        let p = &self.particles;
        let lengths = [
            ("positions", p.position.len()),
            ("velocities", p.velocity.len()),
            ("spins", p.spin.len()),
            ("radii", p.radius.len()),
            ("masses", p.mass.len()),
            ("materials", p.material.len()),
            ("forces", self.force.len()),
            ("torques", self.torque.len()),
        ];
        if let Some((what, n)) = lengths.iter().find(|(_, n)| *n != grains) {
            return Err(format!("it holds {n} {what} for a run of {grains} grains"));
        }
        let pairs = self.neighbors.pairs.len();
        if self.history.len() != pairs || self.pair_forces.len() != pairs {
            return Err(format!(
                "its pair list has {pairs} pairs but {} histories and {} pair forces",
                self.history.len(),
                self.pair_forces.len()
            ));
        }
        if let Some(&(i, j)) = self
            .neighbors
            .pairs
            .iter()
            .find(|&&(i, j)| i as usize >= grains || j as usize >= grains)
        {
            return Err(format!(
                "its pair list names grains {i} and {j} of {grains}"
            ));
        }
        if let Some(m) = p.material.iter().find(|&&m| m as usize >= materials) {
            return Err(format!("a grain has material {m} of {materials}"));
        }
        let finite = |v: &Vec3| v.iter().all(|x| x.is_finite());
        let all_finite = p
            .position
            .iter()
            .chain(&p.velocity)
            .chain(&p.spin)
            .all(finite)
            && p.radius
                .iter()
                .chain(&p.mass)
                .all(|x| x.is_finite() && *x > 0.0)
            && self.time.is_finite()
            && self.dt.is_finite()
            && self.dt > 0.0;
        if !all_finite {
            return Err("it holds a non-finite or non-positive number".to_string());
        }
        Ok(())
    }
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
    /// Wall time per stage since the simulation was made (not part of the state: a resumed
    /// run starts a fresh tally).
    pub timers: StageTimes,
    /// per pair: (force on i, torque on i, torque on j) at the last evaluation of the last
    /// `run`/`advance`/`compute_forces` call (the force on j is the opposite); the evaluations
    /// in between leave it alone (nothing reads it there), valid where `touching` is set
    pair_out: Vec<[Vec3; 3]>,
    /// per slot of the cross lists: (force on i, torque on j) of the pair at the last
    /// evaluation, zero out of contact; read by the gather in grain order
    cross_out: Vec<[Vec3; 2]>,
    /// per pair: signed normal force at the last evaluation of the last call, valid where
    /// `touching` is set
    normal_force: Vec<f64>,
    /// per pair: whether it touched at the last evaluation of the last call
    touching: Vec<bool>,
    history: Vec<ContactHistory>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    /// scratch: the accelerations of each field at its last evaluation
    field_acc: Vec<Vec<Vec3>>,
    forces_current: bool,
    /// the thread team of the step (`None`: the calling thread alone)
    team: Option<Team>,
    /// per team member: scratch of the contact pass
    scratch: Vec<Mutex<ChunkScratch>>,
    /// per work chunk of the schedule: which pairs touched at the last evaluation
    chunk_state: Vec<ChunkState>,
    /// whether the schedule's chunks and `chunk_state` describe the current pair list and
    /// records (false after an import or a list set from outside)
    chunk_state_known: bool,
    /// the chunks of each grain block, which blocks wait for which, and who does what
    schedule: BlockSchedule,
    /// force evaluations so far (stamps the blocks done in the schedule)
    evaluations: u64,
    /// scratch: the grains' next positions, velocities and spins, written by the gather
    /// while the contact pass may still read the current ones
    next_state: [Vec<Vec3>; 3],
    /// scratch: h/m and h/I of the current step's kicks, per component (each grain's value
    /// three times, for the lane loops)
    kick_factors: [Vec<f64>; 2],
}

/// What a drift needs to tell whether the Verlet list went stale.
struct DriftCheck<'a> {
    /// Positions at the last build.
    reference: &'a [Vec3],
    /// (skin/2)².
    limit: f64,
    /// The list is stale whatever the grains do (it was built for another grain count).
    stale: bool,
}

impl<'a> DriftCheck<'a> {
    fn of(list: &'a NeighborList, n: usize) -> Self {
        let reference = list.reference();
        Self {
            reference,
            limit: list.rebuild_distance2(),
            stale: reference.len() != n,
        }
    }

    /// The flat reference positions of a run of grains and the limit, or `None` when already
    /// stale.
    fn of_run(&self, r: std::ops::Range<usize>) -> Option<(&'a [f64], f64)> {
        (!self.stale).then(|| (flat(&self.reference[r]), self.limit))
    }
}

/// Per-pair values `v` put in a new pair order (new k was old `order[k]`); defaults when `v`
/// is not aligned with the old list.
fn reordered<T: Copy + Default>(v: &[T], order: &[usize]) -> Vec<T> {
    if v.len() == order.len() {
        order.iter().map(|&k| v[k]).collect()
    } else {
        vec![T::default(); order.len()]
    }
}

/// Run `job` on every member of `team`, or on the calling thread alone.
fn on_team(team: &Option<Team>, job: impl Fn(Member<'_>) + Sync) {
    match team {
        Some(t) => t.run(job),
        None => job(Member::alone()),
    }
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
            timers: StageTimes::default(),
            pair_out: Vec::new(),
            cross_out: Vec::new(),
            normal_force: Vec::new(),
            touching: Vec::new(),
            history: Vec::new(),
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
            field_acc: vec![Vec::new(); nf],
            forces_current: false,
            team: None,
            scratch: Vec::new(),
            chunk_state: Vec::new(),
            chunk_state_known: false,
            schedule: BlockSchedule::default(),
            evaluations: 0,
            next_state: [Vec::new(), Vec::new(), Vec::new()],
            kick_factors: [Vec::new(), Vec::new()],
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

    /// The grain-grain contacts of the last force evaluation (grains in overlap), in pair-list
    /// order. Geometry is recomputed from the current positions, which are those of that
    /// evaluation; forces are the ones it applied.
    pub fn contacts(&self) -> Vec<Contact> {
        let (p, b) = (&self.particles, &self.boundary);
        self.neighbors
            .pairs
            .iter()
            .enumerate()
            .filter(|&(k, _)| self.touching[k])
            .map(|(k, &(i, j))| {
                let f = self.pair_force(k);
                let mut w = ContactWork {
                    i,
                    j,
                    ..Default::default()
                };
                contact_geometry(&mut w, &GrainView::of(p), b);
                Contact {
                    i,
                    j,
                    normal: w.normal,
                    overlap: w.overlap,
                    lever_i: w.lever_i,
                    lever_j: w.lever_j,
                    normal_force: f.normal_force,
                    force: f.force,
                }
            })
            .collect()
    }

    /// The force record of pair `k` of the Verlet list at the last evaluation.
    pub fn pair_force(&self, k: usize) -> PairForce {
        if !self.touching[k] {
            return PairForce::default();
        }
        let [force, torque_i, torque_j] = self.pair_out[k];
        PairForce {
            active: true,
            normal_force: self.normal_force[k],
            force,
            torque_i,
            torque_j,
        }
    }

    /// The contact histories, aligned with the candidate pairs of the Verlet list
    /// ([`NeighborList::pairs`]); zero for pairs not in contact.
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
            pair_forces: (0..self.neighbors.pairs.len())
                .map(|k| self.pair_force(k))
                .collect(),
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
        // a list in order (any list this version wrote) comes back unchanged
        let order = self.neighbors.canonicalize(&self.particles, &self.table);
        let history = reordered(&s.history, &order);
        let records = reordered(&s.pair_forces, &order);
        self.clear_pair_records();
        for (k, f) in records.iter().enumerate() {
            self.pair_out[k] = [f.force, f.torque_i, f.torque_j];
            self.normal_force[k] = f.normal_force;
            self.touching[k] = f.active;
        }
        self.history = history;
        self.force = s.force;
        self.torque = s.torque;
        self.stats = s.stats;
        self.forces_current = s.forces_current;
        self.chunk_state_known = false;
    }

    /// Advance `n` steps: the same arithmetic as `n` calls of [`Simulation::advance`], with
    /// each step's closing kick and the next step's opening kick and drift done in one pass.
    /// If a watchdog stops the run, the state is that of the failing step's force evaluation,
    /// possibly already drifted by the next step.
    pub fn run(&mut self, n: u64) -> Result<(), EngineError> {
        if n == 0 {
            return Ok(());
        }
        if !self.forces_current {
            self.evaluate(false, None, false)?;
        }
        let mut moved = self.drift();
        for s in 0..n {
            self.time += self.dt;
            self.step += 1;
            moved = self.evaluate(true, Some(moved), s + 1 < n)?;
        }
        // the caller's own work comes next: the helpers need not poll for it
        if let Some(team) = &self.team {
            team.rest();
        }
        Ok(())
    }

    /// One kick-drift-kick step. The opening half kick, the drift and the Verlet-list check
    /// share one pass over the grains; the closing half kick is applied in the force gather.
    pub fn advance(&mut self) -> Result<(), EngineError> {
        if !self.forces_current {
            self.evaluate(false, None, false)?;
        }
        let moved = self.drift();
        self.time += self.dt;
        self.step += 1;
        self.evaluate(true, Some(moved), false).map(|_| ())
    }

    /// The opening half kick and the drift of a step; returns whether the Verlet list is stale.
    fn drift(&mut self) -> bool {
        let started = Instant::now();
        let moved = self.drift_all();
        self.timers.drift += since(started);
        moved
    }

    fn drift_all(&mut self) -> bool {
        self.ensure_team();
        let (h, dt) = (0.5 * self.dt, self.dt);
        let n = self.particles.len();
        let axes = Axes::of(&self.boundary);
        let (f, t) = (&self.force, &self.torque);
        let p = &self.particles;
        let (m, r) = (&p.mass, &p.radius);
        let drift_check = DriftCheck::of(&self.neighbors, n);
        let moved = AtomicBool::new(drift_check.stale);
        let [kv, kw] = &mut self.kick_factors;
        kv.resize(3 * n, 0.0);
        kw.resize(3 * n, 0.0);
        let (kvs, kws) = (Disjoint::new(kv), Disjoint::new(kw));
        // the drifted state goes into the next-state buffers, swapped in afterwards
        for next in &mut self.next_state {
            next.resize(n, Vec3::zeros());
        }
        let [xn, vn, wn] = &mut self.next_state;
        let (xs, vs, ws) = (Disjoint::new(xn), Disjoint::new(vn), Disjoint::new(wn));
        on_team(&self.team, |member| {
            let part = member.share(n);
            let comps = 3 * part.start..3 * part.end;
            // SAFETY: the members' shares are disjoint and nothing else touches these arrays
            let (x, v, w, kv, kw) = unsafe {
                (
                    xs.part(part.clone()),
                    vs.part(part.clone()),
                    ws.part(part.clone()),
                    kvs.part(comps.clone()),
                    kws.part(comps),
                )
            };
            for (k, i) in part.clone().enumerate() {
                // h/m and h/I, kept for the closing kick of this step
                kv[3 * k..3 * k + 3].fill(h / m[i]);
                kw[3 * k..3 * k + 3].fill(h / (0.4 * m[i] * r[i] * r[i]));
            }
            let r = part.clone();
            let found = lanes_update::update(
                Now::of(&p.position[r.clone()], &p.velocity[r.clone()], &p.spin[r]),
                Next::of(x, v, w),
                &Drive {
                    f: flat(&f[part.clone()]),
                    t: flat(&t[part.clone()]),
                    kv,
                    kw,
                    dt,
                },
                (false, true),
                &axes,
                drift_check.of_run(part),
            );
            if found.far {
                moved.store(true, Ordering::Relaxed);
            }
        });
        let p = &mut self.particles;
        std::mem::swap(&mut p.position, &mut self.next_state[0]);
        std::mem::swap(&mut p.velocity, &mut self.next_state[1]);
        std::mem::swap(&mut p.spin, &mut self.next_state[2]);
        moved.into_inner()
    }

    /// Evaluate every force and torque at the current state.
    pub fn compute_forces(&mut self) -> Result<(), EngineError> {
        self.evaluate(false, None, false).map(|_| ())
    }

    /// Force records sized to the current pair list, no pair touching. Only the flags are
    /// cleared: a pair's force, torques and normal force are read only where it touches, and
    /// the first evaluation after a list change writes every cross slot (its chunks' contact
    /// masks start unknown, so the pairs out of contact get zero).
    fn clear_pair_records(&mut self) {
        let np = self.neighbors.pairs.len();
        self.pair_out.resize(np, [Vec3::zeros(); 3]);
        self.cross_out
            .resize(self.neighbors.cross.len(), [Vec3::zeros(); 2]);
        self.normal_force.resize(np, 0.0);
        self.touching.clear();
        self.touching.resize(np, false);
    }

    /// Create (or resize) the thread team to the current rayon pool's size; systems too small
    /// to gain run on the calling thread alone.
    fn ensure_team(&mut self) {
        let want = if self.particles.len() >= TEAM_MIN_GRAINS {
            rayon::current_num_threads()
        } else {
            1
        };
        let have = self.team.as_ref().map_or(1, Team::size);
        if want != have {
            self.team = (want > 1).then(|| Team::new(want));
        }
        if self.scratch.len() < want {
            self.scratch
                .resize_with(want, || Mutex::new(ChunkScratch::new()));
        }
    }

    /// Phase 1 of an evaluation, the pair list's upkeep: put a list set from outside in order
    /// with its springs, and rebuild the list when it is stale (`rebuild`; `None`: check
    /// here). Returns whether it was rebuilt.
    fn upkeep_list(&mut self, rebuild: Option<bool>) -> bool {
        let n = self.particles.len();
        let rebuild = rebuild.unwrap_or_else(|| {
            self.neighbors
                .needs_rebuild(&self.particles, &self.boundary)
        });
        let np = self.neighbors.pairs.len();
        let foreign = self.pair_out.len() != np
            || self.cross_out.len() != self.neighbors.cross.len()
            || !self.neighbors.is_indexed(n);
        if foreign && self.neighbors.reference().len() == n {
            // a list set from outside (for these grains): put it in order with its springs, and
            // start its records afresh
            let order = self.neighbors.canonicalize(&self.particles, &self.table);
            self.history = reordered(&self.history, &order);
            self.clear_pair_records();
            self.chunk_state_known = false;
        }
        if rebuild {
            let started = Instant::now();
            self.history = self.neighbors.build_on(
                &self.particles,
                &self.boundary,
                &self.table,
                &self.history,
                self.team.as_ref(),
            );
            self.clear_pair_records();
            self.timers.list_builds += since(started);
            self.timers.list_build_count += 1;
        }
        rebuild
    }

    /// Phase 2, the fields due at this step, by impulse multiple time stepping. Returns, per
    /// field due, (its index, its acceleration if the same for every grain, its impulse
    /// multiple); the others' accelerations are in `field_acc`.
    fn evaluate_fields(&mut self) -> Vec<(usize, Option<Vec3>, f64)> {
        let n = self.particles.len();
        // fields first (they may use the rayon pool themselves): a field with refresh interval
        // n acts as n times its force on every n-th step and not in between (Tuckerman, Berne
        // & Martyna 1992), so momenta stay exactly conserved for pairwise fields
        let mut due: Vec<(usize, Option<Vec3>, f64)> = Vec::with_capacity(self.fields.len());
        for (k, field) in self.fields.iter().enumerate() {
            let every = field.refresh_interval().max(1);
            if self.step.is_multiple_of(every) {
                let same = field.same_everywhere();
                if same.is_none() {
                    // the field may keep the rayon pool busy for a while: the team's idle
                    // helpers sleep meanwhile instead of taking a core from it
                    if let Some(team) = &self.team {
                        team.rest();
                    }
                    let started = Instant::now();
                    self.field_acc[k].resize(n, Vec3::zeros());
                    field.accelerations(self.time, &self.particles, &mut self.field_acc[k]);
                    self.timers.fields += since(started);
                    self.timers.field_evaluations += 1;
                }
                due.push((k, same, every as f64));
            }
        }
        due
    }

    /// Phase 3, the work chunks of the contact pass, laid out again by the schedule only when
    /// the pair list changed (`rebuild`) or its records are unknown.
    fn lay_out_chunks(&mut self, rebuild: bool) {
        let laid_out = self.schedule.pairs_laid_out();
        if rebuild || !self.chunk_state_known || laid_out != self.neighbors.pairs.len() {
            self.schedule.lay_out_list(&self.neighbors);
            self.chunk_state.clear();
            self.chunk_state.extend(
                self.schedule
                    .chunks()
                    .iter()
                    .map(|c| ChunkState::unknown(c.end - c.start)),
            );
            self.chunk_state_known = true;
        }
    }

    /// Phase 4, who computes what: the schedule's plan for the team's members.
    fn plan_blocks(&mut self) {
        let members = self.team.as_ref().map_or(1, Team::size);
        self.schedule
            .plan(members, self.particles.len(), &self.chunk_state);
    }

    /// Evaluate every force and torque; with `kick`, also give velocities and spins the closing
    /// half kick of the step (factors h/m and h/I from the drift) in the same pass. `rebuild`:
    /// whether the Verlet list is known to be stale (`None`: check here).
    ///
    /// With `drift_next`, the same pass also gives the next step's opening kick and drift
    /// (positions advance; the return value says whether the Verlet list went stale).
    fn evaluate(
        &mut self,
        kick: bool,
        rebuild: Option<bool>,
        drift_next: bool,
    ) -> Result<bool, EngineError> {
        self.ensure_team();
        let rebuild = self.upkeep_list(rebuild);
        let due = self.evaluate_fields();
        self.lay_out_chunks(rebuild);
        self.plan_blocks();
        self.size_outputs();
        let members = self.team.as_ref().map_or(1, Team::size);
        self.evaluations += 1;
        let pass = Pass {
            n: self.particles.len(),
            dt: self.dt,
            epoch: self.evaluations,
            kick,
            drift_next,
            particles: &self.particles,
            boundary: &self.boundary,
            table: &self.table,
            neighbors: &self.neighbors,
            schedule: &self.schedule,
            runs: WorkRuns::new(self.schedule.split()),
            scratch: &self.scratch,
            chunk_states: Disjoint::new(&mut self.chunk_state),
            history: Disjoint::new(&mut self.history),
            touching: Disjoint::new(&mut self.touching),
            normal_force: Disjoint::new(&mut self.normal_force),
            pair_out: Disjoint::new(&mut self.pair_out),
            cross_out: Disjoint::new(&mut self.cross_out),
            force: Disjoint::new(&mut self.force),
            torque: Disjoint::new(&mut self.torque),
            next: self.next_state.each_mut().map(|v| Disjoint::new(v)),
            walls: self
                .boundary
                .walls
                .iter()
                .map(|w| w.at(self.time))
                .collect(),
            axes: Axes::of(&self.boundary),
            due: &due,
            field_acc: &self.field_acc,
            kick_factors: &self.kick_factors,
            drift_check: DriftCheck::of(&self.neighbors, self.particles.len()),
        };
        let totals = Totals::new(pass.drift_check.stale);
        on_team(&self.team, |member| {
            let started = Instant::now();
            let contacts = pass.contacts(member.index);
            let contacts_done = started.elapsed();
            let (grains, far) = pass.gather(member);
            totals.add(contacts, grains, far, contacts_done, started.elapsed());
        });
        let (tally, grains, moved) = totals.into_parts(&mut self.timers, members);
        self.timers.evaluations += 1;
        let p = &mut self.particles;
        std::mem::swap(&mut p.position, &mut self.next_state[0]);
        std::mem::swap(&mut p.velocity, &mut self.next_state[1]);
        std::mem::swap(&mut p.spin, &mut self.next_state[2]);
        if grains.non_finite != usize::MAX {
            return Err(EngineError::NonFinite {
                i: grains.non_finite,
                step: self.step,
                time: self.time,
                dt: self.dt,
            });
        }
        self.forces_current = true;
        self.check(tally, grains.wall)?;
        Ok(moved)
    }

    /// Phase 5, the outputs of the pass sized to the grains (the pair records are sized with
    /// the list, `clear_pair_records`).
    fn size_outputs(&mut self) {
        let n = self.particles.len();
        self.force.resize(n, Vec3::zeros());
        self.torque.resize(n, Vec3::zeros());
        for next in &mut self.next_state {
            next.resize(n, Vec3::zeros());
        }
        // (set by the drift; only sized here for an evaluation without kicks, which reads none)
        for k in &mut self.kick_factors {
            k.resize(3 * n, 0.0);
        }
    }

    fn check(&mut self, tally: ChunkTally, wall: Worst) -> Result<(), EngineError> {
        let contacts = tally.contacts;
        let mut ratio = tally.worst.ratio;
        let mut pair = if tally.worst.index == usize::MAX {
            (0, 0)
        } else {
            self.neighbors.pairs[tally.worst.index]
        };
        if wall.ratio > ratio {
            ratio = wall.ratio;
            pair = (wall.index as u32, u32::MAX);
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
        Ok(())
    }
}

/// Repulsive force magnitude (elastic plus damping, clamped at 0) of a wall on a grain
/// (velocity, radius, mass) at overlap `ov` along the wall's outward normal `nrm`;
/// `surface_speed` is the wall's speed along `nrm`.
fn wall_push(
    law: &ContactLaw,
    (velocity, radius, mass): (Vec3, f64, f64),
    ov: f64,
    nrm: &Vec3,
    surface_speed: f64,
) -> f64 {
    let mut w = ContactWork {
        active: true,
        normal: *nrm,
        overlap: ov,
        overlap_rate: velocity.dot(nrm) - surface_speed,
        radius_i: radius,
        radius_j: f64::INFINITY,
        effective_radius: radius,
        effective_mass: mass,
        ..Default::default()
    };
    let (fe, k) = law.normal.elastic(ov, &w);
    w.elastic = fe;
    w.stiffness = k;
    w.damping = law.damping.as_ref().map_or(0.0, |d| d.force(&w));
    (fe + w.damping).max(0.0)
}

/// What the members of one evaluation share: what they read, and the outputs each writes
/// through its own [`Disjoint`] parts. The contact pass and the gather are its two phases; a
/// member goes from one to the other without a barrier (the schedule says when a block's
/// gather may start).
struct Pass<'a> {
    n: usize,
    dt: f64,
    /// this evaluation's number, stamped on the blocks done in the schedule
    epoch: u64,
    /// give the closing half kick of the step
    kick: bool,
    /// give the next step's opening kick and drift too (the pair records are then not kept:
    /// they are kept on the last evaluation of a call, the one the caller can look at)
    drift_next: bool,
    /// the current state, only read during the pass (the gather writes `next`)
    particles: &'a Particles,
    boundary: &'a Boundary,
    table: &'a PairTable,
    neighbors: &'a NeighborList,
    schedule: &'a BlockSchedule,
    runs: WorkRuns,
    scratch: &'a [Mutex<ChunkScratch>],
    chunk_states: Disjoint<'a, ChunkState>,
    history: Disjoint<'a, ContactHistory>,
    touching: Disjoint<'a, bool>,
    normal_force: Disjoint<'a, f64>,
    pair_out: Disjoint<'a, [Vec3; 3]>,
    cross_out: Disjoint<'a, [Vec3; 2]>,
    force: Disjoint<'a, Vec3>,
    torque: Disjoint<'a, Vec3>,
    /// the next positions, velocities and spins
    next: [Disjoint<'a, Vec3>; 3],
    walls: Vec<WallNow>,
    axes: Axes,
    /// the fields due at this step (`evaluate_fields`)
    due: &'a [(usize, Option<Vec3>, f64)],
    field_acc: &'a [Vec<Vec3>],
    kick_factors: &'a [Vec<f64>; 2],
    drift_check: DriftCheck<'a>,
}

impl Pass<'_> {
    /// The contact pass of one member: it works through a contiguous run of grain blocks of
    /// about equal cost (those others wait for first), then helps with what is left of the
    /// others; a block's pairs (those whose i lies in it) are evaluated in list order by the
    /// member that claimed it, which also sums their forces on the block's grains on the spot;
    /// each pair's force and history are written by that one member.
    fn contacts(&self, member: usize) -> ChunkTally {
        let view = GrainView::of(self.particles);
        let mut s = self.scratch[member]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let mut tally = ChunkTally::default();
        while let Some(k) = self.runs.claim(member) {
            let block = self.schedule.block_at(k);
            let grains = block_grains(block, self.n);
            // SAFETY: each block is claimed once, and blocks are disjoint
            let mut sums = unsafe {
                BlockSums {
                    first: grains.start as u32,
                    force: self.force.part(grains.clone()),
                    torque: self.torque.part(grains),
                }
            };
            sums.force.fill(Vec3::zeros());
            sums.torque.fill(Vec3::zeros());
            let own = self.schedule.chunks_of(block);
            // SAFETY: a chunk belongs to one block
            let states = unsafe { self.chunk_states.part(own.clone()) };
            for (chunk, state) in self.schedule.chunks()[own].iter().zip(states) {
                let pairs = chunk.start..chunk.end;
                let law = &self.table.laws[chunk.law as usize];
                let out = self.pair_outputs(pairs.clone(), &mut sums);
                let list = &self.neighbors.pairs[pairs.clone()];
                let done = s.evaluate(
                    law,
                    list,
                    out,
                    state,
                    &view,
                    self.boundary,
                    self.dt,
                    pairs.start,
                );
                tally = tally.merge(done);
            }
            self.schedule.finish(block, self.epoch, member);
        }
        tally
    }

    /// Where the pairs `r` of a claimed block write.
    fn pair_outputs<'s, 'b>(
        &'s self,
        r: std::ops::Range<usize>,
        sums: &'s mut BlockSums<'b>,
    ) -> PairOutputs<'s, 'b> {
        // SAFETY: the pairs belong to a block claimed once (the caller's), so nobody else
        // touches their slots in this pass
        unsafe {
            PairOutputs {
                history: self.history.part(r.clone()),
                records: (!self.drift_next).then(|| PairRecords {
                    active: self.touching.part(r.clone()),
                    normal_force: self.normal_force.part(r.clone()),
                    forces: self.pair_out.part(r.clone()),
                }),
                cross_slot: &self.neighbors.cross_slot[r],
                cross_out: self.cross_out,
                sums,
            }
        }
    }

    /// The gather of one member: per grain, the block's own sum, then the forces of the pairs
    /// from earlier blocks in list order (a fixed order: identical results for any team
    /// size), then walls, then fields; the finiteness watchdog; and the closing half kick into
    /// the next state. A block goes once the contact pass is done for it and for every block
    /// whose pairs reach it, preferably to the member that did its contact pass, in parts (the
    /// module notes of `block_schedule`). Returns the member's tally and whether a grain
    /// drifted far enough to stale the list.
    fn gather(&self, member: Member<'_>) -> (GrainTally, bool) {
        let mut tally = GrainTally::default();
        let mut far = false;
        loop {
            let part = match self.schedule.claim_gather(member.index, self.epoch) {
                GatherClaim::Part(b, k) => gather_part(b, k, self.n),
                GatherClaim::Wait => {
                    member.wait_until(|| self.schedule.gather_may_proceed(self.epoch));
                    continue;
                }
                GatherClaim::Done => break,
            };
            // SAFETY: each part is claimed once, and parts are disjoint; the contact pass is
            // done with this block's sums
            let (f, t) = unsafe {
                (
                    self.force.part(part.clone()),
                    self.torque.part(part.clone()),
                )
            };
            for (k, g) in part.clone().enumerate() {
                let worst = self.total_force(g, &mut f[k], &mut t[k]);
                // grains come in increasing order within a block; ties between blocks and
                // members go to the lower index (Worst::merge)
                if worst > 0.0 {
                    tally.wall = tally.wall.merge(Worst {
                        ratio: worst,
                        index: g,
                    });
                }
            }
            let found = self.integrate(part.clone(), f, t);
            far |= found.far;
            if let Some(k) = found.non_finite {
                tally.non_finite = tally.non_finite.min(part.start + k);
            }
        }
        (tally, far)
    }

    /// Complete grain `g`'s force `f` and torque `t` (its block's own sums) with the pairs of
    /// earlier blocks, the walls and the fields due; returns the deepest wall overlap as a
    /// fraction of its radius (0 if none).
    fn total_force(&self, g: usize, f: &mut Vec3, t: &mut Vec3) -> f64 {
        let nb = self.neighbors;
        let p = self.particles;
        // this grain is j of these pairs, in list order; their blocks are done
        for q in nb.cross_start[g] as usize..nb.cross_start[g + 1] as usize {
            // SAFETY: nobody writes a done block's cross slots
            let [fq, tq] = unsafe { self.cross_out.read(q) };
            *f -= fq;
            *t += tq;
        }
        let mut worst = 0.0f64;
        let (a, m) = (p.radius[g], p.mass[g]);
        for wall in &self.walls {
            let (ov, nrm) = wall.contact(&p.position[g], a);
            if ov <= 0.0 {
                continue;
            }
            let law = &self.table.laws[self.table.law_of(p.material[g], p.material[g]) as usize];
            let grain = (p.velocity[g], a, m);
            *f -= nrm * wall_push(law, grain, ov, &nrm, wall.surface_speed());
            worst = worst.max(ov / a);
        }
        for &(q, same, scale) in self.due {
            *f += same.unwrap_or_else(|| self.field_acc[q][g]) * (m * scale);
        }
        worst
    }

    /// The kicks, the drift and the list check of the grains `part` (forces `f`, torques `t`),
    /// as lane loops over their components.
    fn integrate(
        &self,
        part: std::ops::Range<usize>,
        f: &[Vec3],
        t: &[Vec3],
    ) -> lanes_update::Found {
        let p = self.particles;
        let comps = 3 * part.start..3 * part.end;
        let r = part.clone();
        // SAFETY: the part is this member's (claimed once)
        let [x, v, w] = self.next.map(|d| unsafe { d.part(part.clone()) });
        lanes_update::update(
            Now::of(&p.position[r.clone()], &p.velocity[r.clone()], &p.spin[r]),
            Next::of(x, v, w),
            &Drive {
                f: flat(f),
                t: flat(t),
                kv: &self.kick_factors[0][comps.clone()],
                kw: &self.kick_factors[1][comps],
                dt: self.dt,
            },
            (self.kick, self.drift_next),
            &self.axes,
            self.drift_check.of_run(part),
        )
    }
}

/// The members' results of a pass, merged as they finish (every merge is order-independent).
struct Totals {
    contacts: Mutex<ChunkTally>,
    grains: Mutex<GrainTally>,
    moved: AtomicBool,
    contact_ns: AtomicU64,
    gather_ns: AtomicU64,
}

impl Totals {
    fn new(stale: bool) -> Self {
        Self {
            contacts: Mutex::new(ChunkTally::default()),
            grains: Mutex::new(GrainTally::default()),
            moved: AtomicBool::new(stale),
            contact_ns: AtomicU64::new(0),
            gather_ns: AtomicU64::new(0),
        }
    }

    /// Merge one member's results; `contacts_done` and `all_done` are its times since its
    /// start of the pass.
    fn add(
        &self,
        contacts: ChunkTally,
        grains: GrainTally,
        far: bool,
        contacts_done: std::time::Duration,
        all_done: std::time::Duration,
    ) {
        let mut c = self.contacts.lock().unwrap_or_else(|e| e.into_inner());
        *c = c.merge(contacts);
        let mut g = self.grains.lock().unwrap_or_else(|e| e.into_inner());
        *g = g.merge(grains);
        if far {
            self.moved.store(true, Ordering::Relaxed);
        }
        let gather = all_done.saturating_sub(contacts_done);
        self.contact_ns
            .fetch_add(contacts_done.as_nanos() as u64, Ordering::Relaxed);
        self.gather_ns
            .fetch_add(gather.as_nanos() as u64, Ordering::Relaxed);
    }

    /// The merged tallies and whether the list went stale; the stage times (per member on
    /// average) go to `timers`.
    fn into_parts(self, timers: &mut StageTimes, members: usize) -> (ChunkTally, GrainTally, bool) {
        timers.contacts += self.contact_ns.into_inner() as f64 * 1e-9 / members as f64;
        timers.gather += self.gather_ns.into_inner() as f64 * 1e-9 / members as f64;
        (
            self.contacts
                .into_inner()
                .unwrap_or_else(|e| e.into_inner()),
            self.grains.into_inner().unwrap_or_else(|e| e.into_inner()),
            self.moved.into_inner(),
        )
    }
}

/// Per-grain watchdog results of a set of grains: the worst wall overlap (index: the grain)
/// and the first grain with a non-finite state (`usize::MAX`: none).
#[derive(Debug, Clone, Copy)]
struct GrainTally {
    wall: Worst,
    non_finite: usize,
}

impl Default for GrainTally {
    fn default() -> Self {
        Self {
            wall: Worst::default(),
            non_finite: usize::MAX,
        }
    }
}

impl GrainTally {
    fn merge(self, o: Self) -> Self {
        Self {
            wall: self.wall.merge(o.wall),
            non_finite: self.non_finite.min(o.non_finite),
        }
    }
}

/// A grain-grain contact of the last force evaluation, as [`Simulation::contacts`] lists it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// First grain.
    pub i: u32,
    /// Second grain (i < j).
    pub j: u32,
    /// Unit normal from i to j.
    pub normal: Vec3,
    /// Overlap ξ = a_i + a_j − |x_j − x_i| (length, > 0).
    pub overlap: f64,
    /// Distance from the centre of i to the contact point, a_i − ξ/2 (length).
    pub lever_i: f64,
    /// Distance from the centre of j to the contact point, a_j − ξ/2 (length).
    pub lever_j: f64,
    /// Signed normal force F_n = F_r − F_c (force units; positive = repulsive).
    pub normal_force: f64,
    /// Total contact force on i from j (normal and tangential); on j it is the opposite.
    pub force: Vec3,
}
