//! Contact laws composed from sub-model slots, each a trait object from the registry
//! (the LAMMPS `pair_style granular` idea, done as Rust plugins):
//!
//! | slot | trait | computes |
//! |---|---|---|
//! | `normal` | [`NormalModel`] | elastic repulsion F_e(ξ) ≥ 0 and its stiffness dF_e/dξ |
//! | `damping` | [`DampingModel`] | dashpot force, positive (repulsive) while approaching |
//! | `cohesion` | [`CohesionModel`] | attractive magnitude ≥ 0 while in contact |
//! | `tangential` | [`TangentialModel`] | sliding friction force on i, with per-contact history |
//! | `rolling` | [`RollingModel`] | rolling-resistance torque on i, with per-contact history |
//!
//! The repulsive part F_r = max(F_e + F_d, 0) is clamped at zero by the engine: a dashpot never
//! pulls grains together. (The seed prints f_d = −γ_n ξ̇ n̂ beside f_e = +k_n ξ^{3/2} n̂; read
//! with ξ̇ = dξ/dt that dashpot would be attractive during compression. talus's dashpot opposes
//! the overlap rate.) Cohesion then acts toward the partner. The signed total normal force is
//! F_n = F_r − F_c (positive = repulsive); on grain i it is −F_n n̂.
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
        })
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
    }

    /// Copy the slot outputs of lane `k` into `w`.
    #[inline]
    pub fn outputs_into(&self, k: usize, w: &mut ContactWork) {
        w.elastic = self.elastic[k];
        w.stiffness = self.stiffness[k];
        w.damping = self.damping[k];
        w.repulsive = self.repulsive[k];
        w.cohesion = self.cohesion[k];
        w.tangential = lane3(&self.tangential, k);
        w.rolling = lane3(&self.rolling, k);
    }
}

/// Per-contact memory that lives as long as the contact.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactHistory {
    /// Tangential spring elongation u_t.
    pub tangential: Vec3,
    /// Rolling spring torque M_k.
    pub rolling: Vec3,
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

    /// Fill `elastic` and `stiffness` of every lane of a chunk (an override must write every
    /// lane `0..c.len`).
    fn apply(&self, c: &mut ContactChunk) {
        for k in 0..c.len {
            let (f, s) = self.elastic(c.overlap[k], &c.work(k));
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

    /// Fill `damping` of every lane of a chunk (an override must write every lane).
    fn apply(&self, c: &mut ContactChunk) {
        for k in 0..c.len {
            c.damping[k] = self.force(&c.work(k));
        }
    }
}

/// The `cohesion` slot: attraction while in contact.
#[typetag::serde(tag = "model")]
pub trait CohesionModel: Send + Sync + Debug {
    /// Attractive magnitude ≥ 0.
    fn force(&self, work: &ContactWork) -> f64;

    /// Fill `cohesion` of every lane of a chunk (an override must write every lane).
    fn apply(&self, c: &mut ContactChunk) {
        for k in 0..c.len {
            c.cohesion[k] = self.force(&c.work(k));
        }
    }
}

/// The `tangential` slot: sliding friction with history.
#[typetag::serde(tag = "model")]
pub trait TangentialModel: Send + Sync + Debug {
    /// Update the history of one active contact over a step `dt` and set `work.tangential`.
    fn update(&self, work: &mut ContactWork, history: &mut ContactHistory, dt: f64);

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
/// one, is calibrated against the law's normal model there), so no law runs unprepared.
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
    /// Private: a law exists only as [`ContactLaw::new`] made it.
    #[serde(skip)]
    _prepared: Prepared,
}

/// The mark of a law whose slots were prepared.
#[derive(Debug, Clone, Copy, Default)]
struct Prepared;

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
    /// Assemble a law from its slots and prepare each one against the normal model
    /// ([`DampingModel::prepare`]). The error names the slot and the problem.
    pub fn new(slots: Slots) -> Result<Self, String> {
        let Slots {
            normal,
            mut damping,
            cohesion,
            tangential,
            rolling,
        } = slots;
        if let Some(d) = damping.as_mut() {
            d.prepare(normal.as_ref())
                .map_err(|m| format!("damping: {m}"))?;
        }
        Ok(Self {
            normal,
            damping,
            cohesion,
            tangential,
            rolling,
            _prepared: Prepared,
        })
    }

    /// Evaluate every slot on the lanes of a chunk (all touching), in slot order: normal,
    /// damping, the clamp F_r = max(F_e + F_d, 0), cohesion, tangential, rolling.
    pub fn evaluate_chunk(&self, c: &mut ContactChunk, dt: f64) {
        let n = c.len;
        // every slot's `apply` fills its outputs in every lane; absent slots give zero
        if self.damping.is_none() {
            c.damping[..n].fill(0.0);
        }
        if self.cohesion.is_none() {
            c.cohesion[..n].fill(0.0);
        }
        if self.tangential.is_none() {
            c.tangential.iter_mut().for_each(|a| a[..n].fill(0.0));
        }
        if self.rolling.is_none() {
            c.rolling.iter_mut().for_each(|a| a[..n].fill(0.0));
        }
        self.normal.apply(c);
        if let Some(d) = &self.damping {
            d.apply(c);
        }
        for k in 0..n {
            c.repulsive[k] = (c.elastic[k] + c.damping[k]).max(0.0);
        }
        if let Some(m) = &self.cohesion {
            m.apply(c);
        }
        if let Some(t) = &self.tangential {
            t.apply(c, dt);
        }
        if let Some(r) = &self.rolling {
            r.apply(c, dt);
        }
    }

    /// Evaluate every slot on a list of contacts (packed into chunks on the way). Inactive
    /// contacts get zero force and their history is cleared (a contact that opens forgets its
    /// springs).
    pub fn evaluate(&self, works: &mut [ContactWork], history: &mut [ContactHistory], dt: f64) {
        let mut c = ContactChunk::boxed();
        for (ws, hs) in works.chunks_mut(LANES).zip(history.chunks_mut(LANES)) {
            c.len = 0;
            for (w, h) in ws.iter_mut().zip(hs.iter_mut()) {
                w.clear_outputs();
                if w.active {
                    c.set_geometry(c.len, w);
                    c.set_history(c.len, h);
                    c.len += 1;
                } else {
                    *h = ContactHistory::default();
                }
            }
            self.evaluate_chunk(&mut c, dt);
            let mut k = 0;
            for (w, h) in ws.iter_mut().zip(hs.iter_mut()) {
                if w.active {
                    c.outputs_into(k, w);
                    *h = c.history(k);
                    k += 1;
                }
            }
        }
    }

    /// Normal force only (elastic + damping, clamped, minus cohesion) for one contact; used by
    /// walls and by the reference integrator of the probe.
    pub fn normal_force_of(&self, w: &mut ContactWork) -> f64 {
        let (f, k) = self.normal.elastic(w.overlap, w);
        w.elastic = f;
        w.stiffness = k;
        w.damping = self.damping.as_ref().map_or(0.0, |d| d.force(w));
        w.repulsive = (w.elastic + w.damping).max(0.0);
        w.cohesion = self.cohesion.as_ref().map_or(0.0, |c| c.force(w));
        w.normal_force()
    }
}
