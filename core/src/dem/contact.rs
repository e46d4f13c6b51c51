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
//! **Performance.** Slots are called once per *chunk* of contacts ([`NormalModel::apply`] etc.),
//! not once per contact. The default `apply` bodies loop over the chunk calling the per-contact
//! method; a default method is compiled separately for every implementing type, so inside the
//! loop the calls are static and inline. A plugin gets this for free.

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
    let len2 = v.norm_squared();
    if len2 == 0.0 {
        return v;
    }
    let p = v - n * v.dot(n);
    let plen2 = p.norm_squared();
    // a history (nearly) parallel to the new normal has no tangential direction left
    if plen2 <= 1e-30 * len2 {
        Vec3::zeros()
    } else {
        p * (len2 / plen2).sqrt()
    }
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

    /// Fill `elastic` and `stiffness` of the active contacts of a chunk.
    fn apply(&self, works: &mut [ContactWork]) {
        for w in works.iter_mut().filter(|w| w.active) {
            let (f, k) = self.elastic(w.overlap, w);
            w.elastic = f;
            w.stiffness = k;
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

    /// Fill `damping` of the active contacts of a chunk.
    fn apply(&self, works: &mut [ContactWork]) {
        for w in works.iter_mut().filter(|w| w.active) {
            w.damping = self.force(w);
        }
    }
}

/// The `cohesion` slot: attraction while in contact.
#[typetag::serde(tag = "model")]
pub trait CohesionModel: Send + Sync + Debug {
    /// Attractive magnitude ≥ 0.
    fn force(&self, work: &ContactWork) -> f64;

    /// Fill `cohesion` of the active contacts of a chunk.
    fn apply(&self, works: &mut [ContactWork]) {
        for w in works.iter_mut().filter(|w| w.active) {
            w.cohesion = self.force(w);
        }
    }
}

/// The `tangential` slot: sliding friction with history.
#[typetag::serde(tag = "model")]
pub trait TangentialModel: Send + Sync + Debug {
    /// Update the history of one active contact over a step `dt` and set `work.tangential`.
    fn update(&self, work: &mut ContactWork, history: &mut ContactHistory, dt: f64);

    /// Update every active contact of a chunk.
    fn apply(&self, works: &mut [ContactWork], history: &mut [ContactHistory], dt: f64) {
        for (w, h) in works.iter_mut().zip(history.iter_mut()) {
            if w.active {
                self.update(w, h, dt);
            }
        }
    }
}

/// The `rolling` slot: rolling resistance with history.
#[typetag::serde(tag = "model")]
pub trait RollingModel: Send + Sync + Debug {
    /// Update the history of one active contact over a step `dt` and set `work.rolling`.
    fn update(&self, work: &mut ContactWork, history: &mut ContactHistory, dt: f64);

    /// Update every active contact of a chunk.
    fn apply(&self, works: &mut [ContactWork], history: &mut [ContactHistory], dt: f64) {
        for (w, h) in works.iter_mut().zip(history.iter_mut()) {
            if w.active {
                self.update(w, h, dt);
            }
        }
    }
}

/// A complete contact law: a normal model and optional other slots.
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
}

impl ContactLaw {
    /// Evaluate every slot on a chunk of contacts. Inactive contacts get zero force and their
    /// history is cleared (a contact that opens forgets its springs).
    pub fn evaluate(&self, works: &mut [ContactWork], history: &mut [ContactHistory], dt: f64) {
        for (w, h) in works.iter_mut().zip(history.iter_mut()) {
            if !w.active {
                *h = ContactHistory::default();
            }
            w.elastic = 0.0;
            w.stiffness = 0.0;
            w.damping = 0.0;
            w.cohesion = 0.0;
            w.tangential = Vec3::zeros();
            w.rolling = Vec3::zeros();
        }
        self.normal.apply(works);
        if let Some(d) = &self.damping {
            d.apply(works);
        }
        for w in works.iter_mut() {
            w.repulsive = if w.active {
                (w.elastic + w.damping).max(0.0)
            } else {
                0.0
            };
        }
        if let Some(c) = &self.cohesion {
            c.apply(works);
        }
        if let Some(t) = &self.tangential {
            t.apply(works, history, dt);
        }
        if let Some(r) = &self.rolling {
            r.apply(works, history, dt);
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
