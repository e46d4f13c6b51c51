//! Contact laws composed from sub-model slots, each a trait object from the registry
//! (the LAMMPS `pair_style granular` idea, done as Rust plugins):
//!
//! | slot | trait | computes |
//! |---|---|---|
//! | `normal` | [`NormalModel`] | elastic repulsion F_e(ξ) ≥ 0 and its stiffness dF_e/dξ |
//! | `damping` | [`DampingModel`] | dashpot force, positive (repulsive) while approaching |
//! | `cohesion` | [`CohesionModel`] | attractive magnitude ≥ 0 while in contact (or within its reach) |
//! | `tangential` | [`TangentialModel`] | sliding friction force on i, with per-contact history |
//! | `rolling` | [`RollingModel`] | rolling-resistance torque on i, with per-contact history |
//!
//! The repulsive part F_r = max(F_e + F_d, 0) is clamped at zero by the engine: a dashpot never
//! pulls grains together. (HSS15 print f_d = −γ_n ξ̇ n̂ beside f_e = +k_n ξ^{3/2} n̂; read
//! with ξ̇ = dξ/dt that dashpot would be attractive during compression. talus's dashpot opposes
//! the overlap rate.) Cohesion then acts toward the partner. The signed total normal force is
//! F_n = F_r − F_c (positive = repulsive); on grain i it is −F_n n̂.
//!
//! **Contacts with room to grow.** A contact forms when the grains touch. A cohesion slot may
//! give it a *reach* ([`CohesionModel::reach`]): the contact then lives on after the grains
//! part, with a neck, until their gap exceeds the reach (JKR adhesion breaks at a gap of
//! 3 a_c²/R*), so loading and unloading follow different paths. For such *neck* contacts
//! (ξ ≤ 0) the normal and damping slots are not called (their outputs are zero); the cohesion,
//! tangential and rolling slots are. The normal and cohesion slots may keep a few numbers of
//! their own per contact ([`NormalModel::memory_len`], [`CohesionModel::memory_len`]; at most
//! [`MEMORY_CAPACITY`] in all, laid out by [`ContactLaw::new`]), zero when the contact forms;
//! the tangential and rolling slots keep their spring vectors. The contact radius a is
//! available to every slot after the normal one ([`ContactWork::contact_radius`]) when a slot
//! asks for it.
//!
//! **Performance.** Slots are called once per [`ContactChunk`] of up to [`LANES`] touching
//! contacts, stored as struct-of-arrays (one array per quantity), not once per contact. A plugin
//! only has to write the per-contact method (`elastic`, `force` or `update` on a
//! [`ContactWork`]); the default `apply` loops over the lanes calling it, statically and
//! inline. A plugin may override `apply` with a loop over the lane arrays, which the compiler
//! can vectorise (the shipped models do; each must give the same numbers as its per-contact
//! method, and their tests check that).

use super::particles::Vec3;
use std::fmt::Debug;

/// One candidate contact: geometry filled in by the engine, forces filled in by the slots.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactWork {
    /// First grain.
    pub i: u32,
    /// Second grain (for walls: `u32::MAX`).
    pub j: u32,
    /// Whether the grains overlap this step (slots skip inactive contacts).
    pub active: bool,
    /// Unit normal from i to j.
    pub normal: Vec3,
    /// Overlap ξ = a_i + a_j − |x_j − x_i| (> 0 in contact).
    pub overlap: f64,
    /// dξ/dt, positive while approaching.
    pub overlap_rate: f64,
    /// Radius of i.
    pub radius_i: f64,
    /// Radius of j (infinite for a plane wall).
    pub radius_j: f64,
    /// R* = a_i a_j / (a_i + a_j) (a_i for a wall).
    pub effective_radius: f64,
    /// m* = m_i m_j / (m_i + m_j) (m_i for a wall).
    pub effective_mass: f64,
    /// Rolling inertia I_r = [1/(I_i + m_i a_i²) + 1/(I_j + m_j a_j²)]⁻¹ (Ai et al. 2011).
    pub rolling_inertia: f64,
    /// Contact radius a (length): the normal slot's [`NormalModel::contact_radius`] (√(R* ξ)
    /// unless the model says otherwise), which the cohesion slot may replace (JKR); filled
    /// only when a slot asks for it ([`ContactLaw::uses_contact_radius`]), else zero.
    pub contact_radius: f64,
    /// Lever arm of i, ℓ_i = a_i − ξ/2.
    pub lever_i: f64,
    /// Lever arm of j, ℓ_j = a_j − ξ/2.
    pub lever_j: f64,
    /// Tangential velocity of i relative to j at the contact point.
    pub tangential_velocity: Vec3,
    /// Relative spin ω_i − ω_j.
    pub relative_spin: Vec3,
    /// Elastic repulsion F_e ≥ 0 (normal slot).
    pub elastic: f64,
    /// dF_e/dξ at the current overlap (normal slot).
    pub stiffness: f64,
    /// Dashpot force, positive while approaching (damping slot).
    pub damping: f64,
    /// Repulsive magnitude max(F_e + F_d, 0) (engine).
    pub repulsive: f64,
    /// Cohesive (attractive) magnitude ≥ 0 (cohesion slot).
    pub cohesion: f64,
    /// Tangential force on i (tangential slot); on j it is the opposite.
    pub tangential: Vec3,
    /// Rolling torque on i (rolling slot); on j it is the opposite.
    pub rolling: Vec3,
}

impl ContactWork {
    /// Zero every slot output (before a new evaluation).
    #[inline]
    pub fn clear_outputs(&mut self) {
        self.elastic = 0.0;
        self.stiffness = 0.0;
        self.damping = 0.0;
        self.repulsive = 0.0;
        self.cohesion = 0.0;
        self.tangential = Vec3::zeros();
        self.rolling = Vec3::zeros();
    }

    /// Signed total normal force F_n = F_r − F_c (positive = repulsive).
    #[inline]
    pub fn normal_force(&self) -> f64 {
        self.repulsive - self.cohesion
    }
}

/// Number of lanes (contacts) of a [`ContactChunk`].
pub const LANES: usize = 64;

/// One value per lane.
pub type Lanes = [f64; LANES];
/// One vector per lane, by component: `v[axis][lane]`.
pub type Lanes3 = [[f64; LANES]; 3];

/// Up to [`LANES`] touching contacts as struct-of-arrays: the engine fills the geometry and
/// the springs, the slots fill the forces. Lanes `len..` are unused. Field meanings, units and
/// signs are those of the same-named fields of [`ContactWork`] and [`ContactHistory`].
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub struct ContactChunk {
    /// Number of contacts in use.
    pub len: usize,
    /// The last `necks` lanes in use are necks (ξ ≤ 0) of a law with a reach; the lanes
    /// before them overlap (ξ > 0).
    pub necks: usize,
    /// Rows of [`ContactChunk::memory`] that belong to the slot being applied (set by the law
    /// before each slot's `apply`; see [`ContactChunk::own_memory`]).
    pub memory_rows: (usize, usize),
    pub i: [u32; LANES],
    pub j: [u32; LANES],
    pub normal: Lanes3,
    pub overlap: Lanes,
    pub overlap_rate: Lanes,
    pub radius_i: Lanes,
    pub radius_j: Lanes,
    pub effective_radius: Lanes,
    pub effective_mass: Lanes,
    pub rolling_inertia: Lanes,
    pub contact_radius: Lanes,
    pub lever_i: Lanes,
    pub lever_j: Lanes,
    pub tangential_velocity: Lanes3,
    pub relative_spin: Lanes3,
    pub elastic: Lanes,
    pub stiffness: Lanes,
    pub damping: Lanes,
    pub repulsive: Lanes,
    pub cohesion: Lanes,
    pub tangential: Lanes3,
    pub rolling: Lanes3,
    /// History: tangential spring elongation u_t.
    pub spring: Lanes3,
    /// History: rolling spring torque M_k.
    pub rolling_spring: Lanes3,
    /// History: the slots' own numbers, `memory[row][lane]`.
    pub memory: [Lanes; MEMORY_CAPACITY],
}

/// Vector `k` of lane arrays.
#[inline(always)]
pub fn lane3(v: &Lanes3, k: usize) -> Vec3 {
    Vec3::new(v[0][k], v[1][k], v[2][k])
}

/// Store vector `x` in lane `k`.
#[inline(always)]
pub fn set_lane3(v: &mut Lanes3, k: usize, x: &Vec3) {
    v[0][k] = x[0];
    v[1][k] = x[1];
    v[2][k] = x[2];
}

impl ContactChunk {
    /// An empty chunk, on the heap (it is about 18 kB).
    pub fn boxed() -> Box<Self> {
        let z = [0.0; LANES];
        let z3 = [z; 3];
        Box::new(Self {
            len: 0,
            necks: 0,
            memory_rows: (0, 0),
            i: [0; LANES],
            j: [0; LANES],
            normal: z3,
            overlap: z,
            overlap_rate: z,
            radius_i: z,
            radius_j: z,
            effective_radius: z,
            effective_mass: z,
            rolling_inertia: z,
            contact_radius: z,
            lever_i: z,
            lever_j: z,
            tangential_velocity: z3,
            relative_spin: z3,
            elastic: z,
            stiffness: z,
            damping: z,
            repulsive: z,
            cohesion: z,
            tangential: z3,
            rolling: z3,
            spring: z3,
            rolling_spring: z3,
            memory: [z; MEMORY_CAPACITY],
        })
    }

    /// The memory rows of the slot being applied, `[row][lane]` (empty for a slot that keeps
    /// none).
    #[inline]
    pub fn own_memory(&mut self) -> &mut [Lanes] {
        let (first, len) = self.memory_rows;
        &mut self.memory[first..first + len]
    }

    /// The memory of the slot being applied in lane `k` (its first `len` numbers).
    #[inline]
    pub fn lane_memory(&self, k: usize) -> [f64; MEMORY_CAPACITY] {
        let (first, len) = self.memory_rows;
        let mut m = [0.0; MEMORY_CAPACITY];
        for (r, x) in m.iter_mut().enumerate().take(len) {
            *x = self.memory[first + r][k];
        }
        m
    }

    /// Store the memory `m` of the slot being applied in lane `k`.
    #[inline]
    pub fn set_lane_memory(&mut self, k: usize, m: &[f64; MEMORY_CAPACITY]) {
        let (first, len) = self.memory_rows;
        for (r, x) in m.iter().enumerate().take(len) {
            self.memory[first + r][k] = *x;
        }
    }

    /// Lane `k` as a per-contact record (active, with every input and output).
    #[inline]
    pub fn work(&self, k: usize) -> ContactWork {
        ContactWork {
            i: self.i[k],
            j: self.j[k],
            active: true,
            normal: lane3(&self.normal, k),
            overlap: self.overlap[k],
            overlap_rate: self.overlap_rate[k],
            radius_i: self.radius_i[k],
            radius_j: self.radius_j[k],
            effective_radius: self.effective_radius[k],
            effective_mass: self.effective_mass[k],
            rolling_inertia: self.rolling_inertia[k],
            contact_radius: self.contact_radius[k],
            lever_i: self.lever_i[k],
            lever_j: self.lever_j[k],
            tangential_velocity: lane3(&self.tangential_velocity, k),
            relative_spin: lane3(&self.relative_spin, k),
            elastic: self.elastic[k],
            stiffness: self.stiffness[k],
            damping: self.damping[k],
            repulsive: self.repulsive[k],
            cohesion: self.cohesion[k],
            tangential: lane3(&self.tangential, k),
            rolling: lane3(&self.rolling, k),
        }
    }

    /// The history of lane `k`.
    #[inline]
    pub fn history(&self, k: usize) -> ContactHistory {
        ContactHistory {
            tangential: lane3(&self.spring, k),
            rolling: lane3(&self.rolling_spring, k),
            memory: std::array::from_fn(|r| self.memory[r][k]),
            formed: true,
        }
    }

    /// Store the geometry (inputs) of `w` in lane `k`.
    #[inline]
    pub fn set_geometry(&mut self, k: usize, w: &ContactWork) {
        self.i[k] = w.i;
        self.j[k] = w.j;
        set_lane3(&mut self.normal, k, &w.normal);
        self.overlap[k] = w.overlap;
        self.overlap_rate[k] = w.overlap_rate;
        self.radius_i[k] = w.radius_i;
        self.radius_j[k] = w.radius_j;
        self.effective_radius[k] = w.effective_radius;
        self.effective_mass[k] = w.effective_mass;
        self.rolling_inertia[k] = w.rolling_inertia;
        self.lever_i[k] = w.lever_i;
        self.lever_j[k] = w.lever_j;
        set_lane3(&mut self.tangential_velocity, k, &w.tangential_velocity);
        set_lane3(&mut self.relative_spin, k, &w.relative_spin);
    }

    /// Store the history `h` in lane `k`.
    #[inline]
    pub fn set_history(&mut self, k: usize, h: &ContactHistory) {
        set_lane3(&mut self.spring, k, &h.tangential);
        set_lane3(&mut self.rolling_spring, k, &h.rolling);
        for (row, x) in self.memory.iter_mut().zip(&h.memory) {
            row[k] = *x;
        }
    }

    /// Copy the slot outputs of lane `k` into `w`.
    #[inline]
    pub fn outputs_into(&self, k: usize, w: &mut ContactWork) {
        w.elastic = self.elastic[k];
        w.stiffness = self.stiffness[k];
        w.damping = self.damping[k];
        w.repulsive = self.repulsive[k];
        w.cohesion = self.cohesion[k];
        w.contact_radius = self.contact_radius[k];
        w.tangential = lane3(&self.tangential, k);
        w.rolling = lane3(&self.rolling, k);
    }
}

/// Most numbers the normal and cohesion slots of a law may keep per contact, together
/// (LAMMPS's `size_history`, with a fixed capacity so that histories stay plain arrays; four
/// made the benchmark bed 6 % slower, two cost nothing measurable).
pub const MEMORY_CAPACITY: usize = 2;

/// Per-contact memory that lives as long as the contact.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactHistory {
    /// Tangential spring elongation u_t.
    pub tangential: Vec3,
    /// Rolling spring torque M_k.
    pub rolling: Vec3,
    /// The normal and cohesion slots' own numbers (rows laid out by [`ContactLaw::new`]),
    /// zero when the contact forms.
    #[serde(default)]
    pub memory: [f64; MEMORY_CAPACITY],
    /// The contact formed by touching and has not broken since: a law with a reach keeps it
    /// while the gap stays within that reach.
    #[serde(default)]
    pub formed: bool,
}

/// Rotate a history vector into the current tangent plane (normal `n`), keeping its length:
/// the spring turns rigidly with the contact.
#[inline]
pub fn project_to_tangent_plane(v: Vec3, n: &Vec3) -> Vec3 {
    let r = tangent_projection([v[0], v[1], v[2]], [n[0], n[1], n[2]]);
    Vec3::new(r[0], r[1], r[2])
}

/// [`project_to_tangent_plane`] on components, written without branches (selects) so that a
/// loop over chunk lanes can be vectorised.
#[inline(always)]
pub fn tangent_projection(v: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let along = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
    let p = [
        v[0] - n[0] * along,
        v[1] - n[1] * along,
        v[2] - n[2] * along,
    ];
    let plen2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    // a history (nearly) parallel to the new normal has no tangential direction left
    let keep = plen2 > 1e-30 * len2;
    let scale = (len2 / plen2).sqrt();
    let untouched = len2 == 0.0;
    let pick = |v: f64, p: f64| {
        if untouched {
            v
        } else if keep {
            p * scale
        } else {
            0.0
        }
    };
    [pick(v[0], p[0]), pick(v[1], p[1]), pick(v[2], p[2])]
}

/// The `normal` slot: elastic repulsion.
#[typetag::serde(tag = "model")]
pub trait NormalModel: Send + Sync + Debug {
    /// Elastic repulsion F_e ≥ 0 and stiffness dF_e/dξ at overlap ξ > 0.
    fn elastic(&self, overlap: f64, work: &ContactWork) -> (f64, f64);

    /// Duration of an undamped head-on impact at closing speed `speed` between grains of
    /// effective mass `m_eff` and radius `r_eff` (for time-step choices).
    fn contact_time(&self, m_eff: f64, r_eff: f64, speed: f64) -> f64;

    /// The exponent p if F_e = k ξ^p (1 for Hooke, 3/2 for Hertz); used to calibrate
    /// restitution-based damping. `None` for other laws.
    fn power_law_exponent(&self) -> Option<f64> {
        None
    }

    /// k_n if the model is Hertz's F_e = k_n ξ^{3/2} with one k_n for every pair, i.e. an
    /// effective modulus E* = 3 k_n / (4 √R*) (what adhesion models such as JKR build on).
    fn hertz_stiffness(&self) -> Option<f64> {
        None
    }

    /// Contact radius a at overlap ξ > 0 (length); Hertz's geometric a = √(R* ξ) unless the
    /// model says otherwise.
    fn contact_radius(&self, overlap: f64, work: &ContactWork) -> f64 {
        (work.effective_radius * overlap).sqrt()
    }

    /// How many numbers of its own the model keeps per contact (zero when the contact forms).
    fn memory_len(&self) -> usize {
        0
    }

    /// [`NormalModel::elastic`] for a model with memory: `memory` holds its
    /// [`NormalModel::memory_len`] numbers, to read and update.
    fn elastic_with_memory(
        &self,
        overlap: f64,
        work: &ContactWork,
        _memory: &mut [f64],
    ) -> (f64, f64) {
        self.elastic(overlap, work)
    }

    /// Fill `elastic` and `stiffness` of every lane of a chunk (an override must write every
    /// lane `0..c.len`, which all overlap).
    fn apply(&self, c: &mut ContactChunk) {
        let kept = self.memory_len();
        for k in 0..c.len {
            let mut m = c.lane_memory(k);
            let (f, s) = self.elastic_with_memory(c.overlap[k], &c.work(k), &mut m[..kept]);
            c.set_lane_memory(k, &m);
            c.elastic[k] = f;
            c.stiffness[k] = s;
        }
    }
}

/// The `damping` slot: normal dashpot.
#[typetag::serde(tag = "model")]
pub trait DampingModel: Send + Sync + Debug {
    /// Dashpot force, positive (repulsive) while approaching (`overlap_rate` > 0).
    fn force(&self, work: &ContactWork) -> f64;

    /// Called once when the law is assembled, with the law's normal model (e.g. to calibrate a
    /// restitution coefficient). Errors name the problem.
    fn prepare(&mut self, _normal: &dyn NormalModel) -> Result<(), String> {
        Ok(())
    }

    /// Whether the model reads [`ContactWork::contact_radius`] (the law then fills it).
    fn uses_contact_radius(&self) -> bool {
        false
    }

    /// Fill `damping` of every lane of a chunk (an override must write every lane).
    fn apply(&self, c: &mut ContactChunk) {
        for k in 0..c.len {
            c.damping[k] = self.force(&c.work(k));
        }
    }
}

/// The `cohesion` slot: attraction while in contact, or within the model's reach.
#[typetag::serde(tag = "model")]
pub trait CohesionModel: Send + Sync + Debug {
    /// Attractive magnitude ≥ 0. With a reach, `work.overlap` may be ≤ 0 (a neck).
    fn force(&self, work: &ContactWork) -> f64;

    /// Called once when the law is assembled, with the law's normal model (e.g. to take its
    /// elastic modulus). Errors name the problem.
    fn prepare(&mut self, _normal: &dyn NormalModel) -> Result<(), String> {
        Ok(())
    }

    /// Whether contacts live beyond touch ([`CohesionModel::reach`] is used only if so).
    fn has_reach(&self) -> bool {
        false
    }

    /// The gap (length ≥ 0) up to which a contact that formed by touching lives on, for a
    /// pair of effective radius `r_eff`; it breaks beyond. Must not exceed the value at the
    /// largest R* of a run for any smaller R* (the pair list is sized by the largest grains).
    fn reach(&self, _r_eff: f64) -> f64 {
        0.0
    }

    /// Whether the model reads [`ContactWork::contact_radius`] (the law then fills it).
    fn uses_contact_radius(&self) -> bool {
        false
    }

    /// How many numbers of its own the model keeps per contact (zero when the contact forms).
    fn memory_len(&self) -> usize {
        0
    }

    /// [`CohesionModel::force`] for a model with memory: `memory` holds its
    /// [`CohesionModel::memory_len`] numbers, to read and update.
    fn force_with_memory(&self, work: &ContactWork, _memory: &mut [f64]) -> f64 {
        self.force(work)
    }

    /// Fill `cohesion` of every lane of a chunk (an override must write every lane; it may
    /// also replace `contact_radius`).
    fn apply(&self, c: &mut ContactChunk) {
        let kept = self.memory_len();
        for k in 0..c.len {
            let mut m = c.lane_memory(k);
            c.cohesion[k] = self.force_with_memory(&c.work(k), &mut m[..kept]);
            c.set_lane_memory(k, &m);
        }
    }
}

/// The `tangential` slot: sliding friction with history.
#[typetag::serde(tag = "model")]
pub trait TangentialModel: Send + Sync + Debug {
    /// Update the history of one active contact over a step `dt` and set `work.tangential`.
    fn update(&self, work: &mut ContactWork, history: &mut ContactHistory, dt: f64);

    /// Whether the model reads [`ContactWork::contact_radius`] (the law then fills it).
    fn uses_contact_radius(&self) -> bool {
        false
    }

    /// Update every lane of a chunk: `tangential` and the tangential spring (an override must
    /// write every lane).
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        for k in 0..c.len {
            let (mut w, mut h) = (c.work(k), c.history(k));
            self.update(&mut w, &mut h, dt);
            set_lane3(&mut c.tangential, k, &w.tangential);
            set_lane3(&mut c.spring, k, &h.tangential);
        }
    }
}

/// The `rolling` slot: rolling resistance with history.
#[typetag::serde(tag = "model")]
pub trait RollingModel: Send + Sync + Debug {
    /// Update the history of one active contact over a step `dt` and set `work.rolling`.
    fn update(&self, work: &mut ContactWork, history: &mut ContactHistory, dt: f64);

    /// Whether the model reads [`ContactWork::contact_radius`] (the law then fills it).
    fn uses_contact_radius(&self) -> bool {
        false
    }

    /// Update every lane of a chunk: `rolling` and the rolling spring (an override must write
    /// every lane).
    fn apply(&self, c: &mut ContactChunk, dt: f64) {
        for k in 0..c.len {
            let (mut w, mut h) = (c.work(k), c.history(k));
            self.update(&mut w, &mut h, dt);
            set_lane3(&mut c.rolling, k, &w.rolling);
            set_lane3(&mut c.rolling_spring, k, &h.rolling);
        }
    }
}

/// A complete contact law: a normal model and optional other slots.
///
/// Built only by [`ContactLaw::new`], which prepares every slot (a restitution damping, for
/// one, is calibrated against the law's normal model there) and lays out the slots' memory,
/// so no law runs unprepared.
#[derive(Debug, serde::Serialize)]
pub struct ContactLaw {
    /// Elastic repulsion.
    pub normal: Box<dyn NormalModel>,
    /// Normal dashpot.
    pub damping: Option<Box<dyn DampingModel>>,
    /// Cohesion.
    pub cohesion: Option<Box<dyn CohesionModel>>,
    /// Sliding friction.
    pub tangential: Option<Box<dyn TangentialModel>>,
    /// Rolling resistance.
    pub rolling: Option<Box<dyn RollingModel>>,
    /// Private: what [`ContactLaw::new`] worked out (a law exists only as it made it).
    #[serde(skip)]
    derived: Derived,
}

/// What a law's slots declare, gathered once by [`ContactLaw::new`].
#[derive(Debug, Clone, Copy, Default)]
struct Derived {
    /// (first row, rows) of the normal slot's memory.
    normal_memory: (usize, usize),
    /// (first row, rows) of the cohesion slot's memory.
    cohesion_memory: (usize, usize),
    /// Whether the cohesion slot gives contacts a reach beyond touch.
    reaches: bool,
    /// Whether any slot reads the contact radius.
    contact_radius: bool,
}

/// The slots of a law, in evaluation order, before [`ContactLaw::new`] prepares them.
#[derive(Debug)]
pub struct Slots {
    /// Elastic repulsion (required).
    pub normal: Box<dyn NormalModel>,
    /// Normal dashpot.
    pub damping: Option<Box<dyn DampingModel>>,
    /// Cohesion.
    pub cohesion: Option<Box<dyn CohesionModel>>,
    /// Sliding friction.
    pub tangential: Option<Box<dyn TangentialModel>>,
    /// Rolling resistance.
    pub rolling: Option<Box<dyn RollingModel>>,
}

impl Slots {
    /// A normal model alone; add the other slots with struct update syntax or the fields.
    pub fn normal(normal: Box<dyn NormalModel>) -> Self {
        Self {
            normal,
            damping: None,
            cohesion: None,
            tangential: None,
            rolling: None,
        }
    }
}

impl ContactLaw {
    /// Assemble a law from its slots, prepare each one against the normal model
    /// ([`DampingModel::prepare`], [`CohesionModel::prepare`]) and lay out the slots' memory
    /// (at most [`MEMORY_CAPACITY`] numbers in all). The error names the slot and the problem.
    pub fn new(slots: Slots) -> Result<Self, String> {
        let Slots {
            normal,
            mut damping,
            mut cohesion,
            tangential,
            rolling,
        } = slots;
        if let Some(d) = damping.as_mut() {
            d.prepare(normal.as_ref())
                .map_err(|m| format!("damping: {m}"))?;
        }
        if let Some(c) = cohesion.as_mut() {
            c.prepare(normal.as_ref())
                .map_err(|m| format!("cohesion: {m}"))?;
        }
        let n_rows = normal.memory_len();
        let c_rows = cohesion.as_ref().map_or(0, |c| c.memory_len());
        if n_rows + c_rows > MEMORY_CAPACITY {
            return Err(format!(
                "the normal and cohesion slots keep {n_rows} + {c_rows} numbers per contact; at \
                 most {MEMORY_CAPACITY} in all"
            ));
        }
        let contact_radius = damping.as_ref().is_some_and(|d| d.uses_contact_radius())
            || cohesion.as_ref().is_some_and(|c| c.uses_contact_radius())
            || tangential.as_ref().is_some_and(|t| t.uses_contact_radius())
            || rolling.as_ref().is_some_and(|r| r.uses_contact_radius());
        let derived = Derived {
            normal_memory: (0, n_rows),
            cohesion_memory: (n_rows, c_rows),
            reaches: cohesion.as_ref().is_some_and(|c| c.has_reach()),
            contact_radius,
        };
        Ok(Self {
            normal,
            damping,
            cohesion,
            tangential,
            rolling,
            derived,
        })
    }

    /// Whether contacts of this law live beyond touch (its cohesion slot has a reach).
    pub fn reaches(&self) -> bool {
        self.derived.reaches
    }

    /// The gap (length) up to which a formed contact of effective radius `r_eff` lives on;
    /// zero without a reach.
    pub fn reach(&self, r_eff: f64) -> f64 {
        match &self.cohesion {
            Some(c) if self.derived.reaches => c.reach(r_eff).max(0.0),
            _ => 0.0,
        }
    }

    /// Numbers of memory per contact the slots keep, together.
    pub fn memory_len(&self) -> usize {
        self.derived.normal_memory.1 + self.derived.cohesion_memory.1
    }

    /// Whether some slot reads [`ContactWork::contact_radius`].
    pub fn uses_contact_radius(&self) -> bool {
        self.derived.contact_radius
    }

    /// Evaluate every slot on the lanes of a chunk, in slot order: normal and damping (on the
    /// overlapping lanes, `0..c.len − c.necks`; zero on necks), the clamp F_r = max(F_e + F_d, 0),
    /// the contact radius (if asked for), cohesion, tangential, rolling.
    pub fn evaluate_chunk(&self, c: &mut ContactChunk, dt: f64) {
        evaluate_chunk_lanes(self, c, dt)
    }

    /// Evaluate every slot on a list of contacts (packed into chunks on the way). A contact
    /// is evaluated where `active` is set (with a reach, also at ξ ≤ 0: the caller decides
    /// whether it still lives). Inactive contacts get zero force and their history is cleared
    /// (a contact that opens forgets its springs and memory).
    pub fn evaluate(&self, works: &mut [ContactWork], history: &mut [ContactHistory], dt: f64) {
        let mut c = ContactChunk::boxed();
        let mut lane_of = [usize::MAX; LANES];
        for (ws, hs) in works.chunks_mut(LANES).zip(history.chunks_mut(LANES)) {
            c.len = 0;
            let mut touching = 0;
            // overlapping contacts first, then necks
            for necks in [false, true] {
                for (k, (w, h)) in ws.iter_mut().zip(hs.iter_mut()).enumerate() {
                    if w.active && (w.overlap <= 0.0) == necks {
                        c.set_geometry(c.len, w);
                        c.set_history(c.len, h);
                        lane_of[k] = c.len;
                        c.len += 1;
                    }
                }
                if !necks {
                    touching = c.len;
                }
            }
            c.necks = c.len - touching;
            self.evaluate_chunk(&mut c, dt);
            for (k, (w, h)) in ws.iter_mut().zip(hs.iter_mut()).enumerate() {
                w.clear_outputs();
                if w.active {
                    c.outputs_into(lane_of[k], w);
                    *h = c.history(lane_of[k]);
                } else {
                    *h = ContactHistory::default();
                }
            }
        }
    }

    /// Normal force only (elastic + damping, clamped, minus cohesion) for one contact, with
    /// no memory (as when it forms); used by walls, the step limits and the reference
    /// integrator of the probe. At ξ ≤ 0 only the cohesion acts (a neck).
    pub fn normal_force_of(&self, w: &mut ContactWork) -> f64 {
        self.normal_force_with_memory(w, &mut [0.0; MEMORY_CAPACITY])
    }

    /// [`ContactLaw::normal_force_of`] for a contact whose normal and cohesion slots hold
    /// `memory` (rows laid out as in [`ContactHistory::memory`]), read and updated as the
    /// engine does, so that a law with memory can be followed through a whole contact.
    pub fn normal_force_with_memory(
        &self,
        w: &mut ContactWork,
        memory: &mut [f64; MEMORY_CAPACITY],
    ) -> f64 {
        if w.overlap > 0.0 {
            let (first, rows) = self.derived.normal_memory;
            let (f, k) =
                self.normal
                    .elastic_with_memory(w.overlap, w, &mut memory[first..first + rows]);
            w.elastic = f;
            w.stiffness = k;
            w.damping = self.damping.as_ref().map_or(0.0, |d| d.force(w));
            if self.derived.contact_radius {
                w.contact_radius = self.normal.contact_radius(w.overlap, w);
            }
        } else {
            (w.elastic, w.stiffness, w.damping, w.contact_radius) = (0.0, 0.0, 0.0, 0.0);
        }
        w.repulsive = (w.elastic + w.damping).max(0.0);
        let (first, rows) = self.derived.cohesion_memory;
        w.cohesion = self.cohesion.as_ref().map_or(0.0, |c| {
            c.force_with_memory(w, &mut memory[first..first + rows])
        });
        w.normal_force()
    }
}

crate::lane_kernel! {
    /// The body of [`ContactLaw::evaluate_chunk`], compiled for the CPU's widest SIMD units
    /// (the slots' own loops dispatch themselves).
    fn evaluate_chunk_lanes(this: &ContactLaw, c: &mut ContactChunk, dt: f64) {
        let n = c.len;
        let touching = n - c.necks.min(n);
        // every slot's `apply` fills its outputs in every lane; absent slots give zero
        if this.damping.is_none() {
            c.damping[..n].fill(0.0);
        }
        if this.cohesion.is_none() {
            c.cohesion[..n].fill(0.0);
        }
        if this.tangential.is_none() {
            c.tangential.iter_mut().for_each(|a| a[..n].fill(0.0));
        }
        if this.rolling.is_none() {
            c.rolling.iter_mut().for_each(|a| a[..n].fill(0.0));
        }
        c.len = touching;
        c.memory_rows = this.derived.normal_memory;
        this.normal.apply(c);
        if let Some(d) = &this.damping {
            d.apply(c);
        }
        c.len = n;
        for k in touching..n {
            c.elastic[k] = 0.0;
            c.stiffness[k] = 0.0;
            c.damping[k] = 0.0;
        }
        for k in 0..n {
            c.repulsive[k] = (c.elastic[k] + c.damping[k]).max(0.0);
        }
        if this.derived.contact_radius {
            for k in 0..n {
                c.contact_radius[k] = if k < touching {
                    this.normal.contact_radius(c.overlap[k], &c.work(k))
                } else {
                    0.0
                };
            }
        }
        if let Some(m) = &this.cohesion {
            c.memory_rows = this.derived.cohesion_memory;
            m.apply(c);
        }
        c.memory_rows = (0, 0);
        if let Some(t) = &this.tangential {
            t.apply(c, dt);
        }
        if let Some(r) = &this.rolling {
            r.apply(c, dt);
        }
    }
}

impl crate::registry::PluginChecks for dyn NormalModel {}
impl crate::registry::PluginChecks for dyn DampingModel {}
impl crate::registry::PluginChecks for dyn CohesionModel {}
impl crate::registry::PluginChecks for dyn TangentialModel {}
impl crate::registry::PluginChecks for dyn RollingModel {}
