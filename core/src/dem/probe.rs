//! The contact probe: two equal spheres meet with closing speed V, run through the real engine
//! (the same [`Simulation`] step, force loop and contact law as a full run), and the restitution
//! coefficient, contact duration and largest overlap are measured. For head-on impacts an
//! independent reference integrates the same force law as a 1-D ODE (RK4, 20 000 steps per
//! contact) so that the engine's figures can be compared with an exact integration.
//!
//! The default time step is a fraction of the contact's real duration, taken from that
//! reference integration of the whole normal law (elastic, damping and cohesion), and short
//! enough that a pull which switches on at touch (constant-force cohesion) cannot change the
//! momentum by more than 0.1 % in the step that straddles touch or separation. Equal and opposite initial spins about z (`spin`) roll the spheres on each
//! other without sliding, which is what a rolling-resistance slot acts on.

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::{ContactLaw, ContactWork, MEMORY_CAPACITY};
use super::particles::{Particles, Vec3};
use super::simulation::{EngineError, Simulation};
use super::step_limit::{MIN_STEPS_PER_CONTACT, PairScale, StepLimits};

/// Default number of steps per (estimated) contact duration.
pub const DEFAULT_STEPS_PER_CONTACT: f64 = 400.0;

/// The impact to probe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionSetup {
    /// Radius of each sphere.
    pub radius: f64,
    /// Density of each sphere.
    pub density: f64,
    /// Closing speed V (each sphere moves at V/2).
    pub speed: f64,
    /// Angle between the relative velocity and the line of centres at first touch, degrees.
    pub angle_deg: f64,
    /// Time step; `None`: the contact duration of the reference integration (or its
    /// linearised period where the spheres stick) / [`DEFAULT_STEPS_PER_CONTACT`].
    pub dt: Option<f64>,
    /// Initial spin of the first sphere about z (rad / time); the second spins at −`spin`, so
    /// that the two roll on each other without sliding at the contact point.
    pub spin: f64,
    /// Keep a row of the state every step (`CollisionResult::series`).
    pub record: bool,
}

/// One step of the impact's time series.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SeriesRow {
    /// Time since the start (first touch is at t = 0).
    pub time: f64,
    /// Overlap ξ (length; negative once apart).
    pub overlap: f64,
    /// Relative normal velocity, approaching positive.
    pub closing_speed: f64,
    /// Spin of the first and of the second sphere about z.
    pub spin: [f64; 2],
}

/// What the probe measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CollisionResult {
    /// Normal restitution: −(relative normal velocity after) / (before).
    pub restitution: f64,
    /// Duration of overlap (time from first touch to separation); `None` if they stuck.
    pub contact_time: Option<f64>,
    /// Largest overlap (length).
    pub max_overlap: f64,
    /// Whether the spheres separated within 50 estimated contact durations.
    pub separated: bool,
    /// Tangential restitution of the contact-point velocity (oblique impacts), after/before.
    pub tangential_restitution: Option<f64>,
    /// Spin of the first sphere after the impact (about z; oblique impacts).
    pub spin_after: Option<f64>,
    /// Spins of both spheres about z after the impact (rad / time).
    pub spins_after: [f64; 2],
    /// The time series, if asked for.
    #[serde(skip)]
    pub series: Vec<SeriesRow>,
    /// Time step used.
    pub dt: f64,
    /// Steps taken.
    pub steps: u64,
}

/// Reference figures from an exact integration of the normal force law (head-on).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReferenceResult {
    /// Normal restitution.
    pub restitution: f64,
    /// Contact duration (`None` if the spheres stick).
    pub contact_time: Option<f64>,
    /// Largest overlap.
    pub max_overlap: f64,
}

fn sphere_mass(radius: f64, density: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// The default time step of an impact: the real contact duration (the reference integration
/// of the whole normal law; where the spheres stick, the half period linearised at the
/// deepest overlap), never longer than the elastic estimate, / [`DEFAULT_STEPS_PER_CONTACT`];
/// with a force that jumps on at touch, also short enough that the jump's impulse in one step
/// stays below [`MAX_TOUCH_IMPULSE`] m* V.
pub fn default_step(law: &ContactLaw, m_eff: f64, r_eff: f64, speed: f64) -> f64 {
    let r = reference_head_on(law, m_eff, r_eff, speed);
    let limits = StepLimits::of(law, &impact_pair(m_eff, r_eff, speed, &r));
    step_for(law, (m_eff, r_eff, speed), &r, &limits)
}

/// [`default_step`] from the impact's reference integration `r` and the law's step limits.
fn step_for(
    law: &ContactLaw,
    (m_eff, r_eff, speed): (f64, f64, f64),
    r: &ReferenceResult,
    limits: &StepLimits,
) -> f64 {
    let elastic = law.normal.contact_time(m_eff, r_eff, speed);
    let real = r.contact_time.unwrap_or_else(|| {
        let w = ContactWork::default();
        let k = law.normal.elastic(r.max_overlap, &w).1;
        std::f64::consts::PI * (m_eff / k).sqrt()
    });
    let jump = touch_force_jump(law, m_eff, r_eff);
    // never more than a tenth of the law's stability and contact limits (an overdamped
    // dashpot on a light grain binds before the contact duration does)
    let stable = limits.binding().0 / 10.0;
    let resolved = (real.min(elastic) / DEFAULT_STEPS_PER_CONTACT).min(stable);
    if jump > 0.0 {
        // a force that switches on at touch (a cohesive pull) changes the momentum by up to
        // jump × dt in the step that straddles touch or separation: keep that below
        // MAX_TOUCH_IMPULSE of the impact's momentum m* V
        resolved.min(MAX_TOUCH_IMPULSE * m_eff * speed / jump)
    } else {
        resolved
    }
}

/// The probe's pair (two equal solid spheres of effective mass `m_eff` and radius `r_eff`)
/// as the step limits see it, at the deepest overlap of the reference impact `r`.
fn impact_pair(m_eff: f64, r_eff: f64, speed: f64, r: &ReferenceResult) -> PairScale {
    let a = 2.0 * r_eff;
    PairScale {
        mass: m_eff,
        radius: r_eff,
        grain_radius: a,
        // I_r = (I + m a²) / 2 with I = (2/5) m a², m = 2 m*
        rolling_inertia: 0.7 * 2.0 * m_eff * a * a,
        speed,
        overlap: r.max_overlap.max(1e-12 * a),
    }
}

/// Largest momentum error, as a fraction of m* V, that the default step allows a force
/// switching on at touch to make in one step.
pub const MAX_TOUCH_IMPULSE: f64 = 1.0e-3;

/// The attraction a law switches on at touch: −F_n at a vanishing overlap at rest (zero for
/// laws whose force starts from zero).
fn touch_force_jump(law: &ContactLaw, m_eff: f64, r_eff: f64) -> f64 {
    (-head_on_force(
        law,
        (1e-12 * r_eff, 0.0),
        m_eff,
        r_eff,
        &mut [0.0; MEMORY_CAPACITY],
    ))
    .max(0.0)
}

/// The law's signed normal force (repulsive positive) between two equal spheres of effective
/// mass `m_eff` and radius `r_eff` at overlap `x` closing at rate `v`.
fn head_on_force(
    law: &ContactLaw,
    (x, v): (f64, f64),
    m_eff: f64,
    r_eff: f64,
    memory: &mut [f64; MEMORY_CAPACITY],
) -> f64 {
    let mut w = ContactWork {
        active: true,
        overlap: x,
        overlap_rate: v,
        effective_mass: m_eff,
        effective_radius: r_eff,
        radius_i: 2.0 * r_eff,
        radius_j: 2.0 * r_eff,
        ..Default::default()
    };
    law.normal_force_with_memory(&mut w, memory)
}

/// Run the impact through the engine.
///
/// Refused with [`EngineError::Unresolved`]: a given step beyond the law's
/// [`StepLimits`], an impact that would take more than [`MAX_PROBE_STEPS`], and a result the
/// step did not resolve (see [`check_resolved`]).
pub fn collide(law: ContactLaw, s: &CollisionSetup) -> Result<CollisionResult, EngineError> {
    let m = sphere_mass(s.radius, s.density);
    let (m_eff, r_eff) = (0.5 * m, 0.5 * s.radius);
    let t_est = law.normal.contact_time(m_eff, r_eff, s.speed);
    let reference = reference_head_on(&law, m_eff, r_eff, s.speed);
    if reference.max_overlap > MAX_PROBE_OVERLAP * s.radius {
        return Err(EngineError::Unresolved(format!(
            "at closing speed {:e} the law's exact head-on integration overlaps the spheres by \
             {:.3e} radii: far beyond the few per cent a soft-sphere contact stands for (the \
             probe follows impacts up to {MAX_PROBE_OVERLAP} radii)",
            s.speed,
            reference.max_overlap / s.radius
        )));
    }
    let limits = StepLimits::of(&law, &impact_pair(m_eff, r_eff, s.speed, &reference));
    if let Some(dt) = s.dt {
        limits.check(dt).map_err(EngineError::Unresolved)?;
    }
    let dt =
        s.dt.unwrap_or_else(|| step_for(&law, (m_eff, r_eff, s.speed), &reference, &limits));
    if !(dt.is_finite() && dt > 0.0 && t_est.is_finite() && t_est > 0.0) {
        let shown = |x: f64| {
            if x.is_finite() {
                format!("{x:.3e}")
            } else {
                "undefined".to_string()
            }
        };
        return Err(EngineError::Unresolved(format!(
            "the law gives this impact no usable time scale (elastic contact time {}, time step \
             {}): its parameters are out of range for grains of radius {} and density {} at \
             closing speed {}",
            shown(t_est),
            shown(dt),
            s.radius,
            s.density,
            s.speed
        )));
    }
    let budget = (50.0 * t_est.max(dt * DEFAULT_STEPS_PER_CONTACT) / dt).ceil();
    if budget.is_nan() || budget > MAX_PROBE_STEPS as f64 {
        let advice = if s.dt.is_some() {
            "leave --dt out for the default step".to_string()
        } else {
            let (_, what) = limits.binding();
            format!(
                "the default step is bound by {what}: the law is too stiff or too strongly damped \
                 for these grains to be followed step by step"
            )
        };
        return Err(EngineError::Unresolved(format!(
            "the time step {dt:.3e} would take about {budget:.3e} steps to follow the impact \
             (at most {MAX_PROBE_STEPS}), which lasts about {t_est:.3e}; {advice}"
        )));
    }
    let mut p = Particles::default();
    p.push(Vec3::new(-s.radius, 0.0, 0.0), s.radius, s.density, 0);
    p.push(Vec3::new(s.radius, 0.0, 0.0), s.radius, s.density, 0);
    let th = s.angle_deg.to_radians();
    let v = Vec3::new(th.cos(), th.sin(), 0.0) * (0.5 * s.speed);
    p.velocity[0] = v;
    p.velocity[1] = -v;
    p.spin[0] = Vec3::new(0.0, 0.0, s.spin);
    p.spin[1] = Vec3::new(0.0, 0.0, -s.spin);
    let mut sim = Simulation::new(
        p,
        PairTable::single("probe", law),
        Vec::new(),
        Boundary::default(),
        dt,
        0.1 * s.radius,
    );
    sim.watchdog.stop_overlap = 0.9;
    sim.watchdog.warn_overlap = 1.0;
    let limit = budget as u64;
    let track = follow_impact(&mut sim, s, limit)?;
    let (max_ov, end, series) = (track.max_overlap, track.end, track.series);
    if end.is_none() {
        check_sticking(&reference, s, sim.step)?;
    }
    let p = &sim.particles;
    let d = p.position[1] - p.position[0];
    let n = d.normalize();
    let vrel = p.velocity[0] - p.velocity[1];
    let vn_after = vrel.dot(&n);
    let vn_before = s.speed * th.cos();
    let oblique = s.angle_deg.abs() > 1e-12;
    let (tangential_restitution, spin_after) = if oblique {
        // contact-point relative velocity, tangential part, before (rolling spins leave it
        // zero) and after
        let vc = vrel + (p.spin[0] + p.spin[1]).cross(&n) * s.radius;
        let vt = vc - n * vc.dot(&n);
        let t_hat = Vec3::new(-n.y, n.x, 0.0);
        (
            Some(vt.dot(&t_hat) / (s.speed * th.sin())),
            Some(p.spin[0].z),
        )
    } else {
        (None, None)
    };
    let result = CollisionResult {
        restitution: if end.is_some() {
            -vn_after / vn_before
        } else {
            0.0
        },
        contact_time: end,
        max_overlap: max_ov,
        separated: end.is_some(),
        tangential_restitution,
        spin_after,
        spins_after: [p.spin[0].z, p.spin[1].z],
        series,
        dt,
        steps: sim.step,
    };
    check_resolved(&result, n.x * th.cos() + n.y * th.sin())?;
    Ok(result)
}

/// Spheres that never separated within the probe's budget: a result (restitution 0) where the
/// law's exact head-on integration sticks too (an adhesive or an overdamped law that brings
/// them to rest in contact); refused where the exact integration separates them (a nearly
/// overdamped rebound, slower and smaller than the probe measures), as the probe guide says.
fn check_sticking(
    reference: &ReferenceResult,
    s: &CollisionSetup,
    steps: u64,
) -> Result<(), EngineError> {
    let head_on = s.angle_deg.abs() <= 1e-12;
    match reference.contact_time {
        Some(t) if head_on => Err(EngineError::Unresolved(format!(
            "the spheres had not separated after {steps} steps, while the law's exact head-on \
             integration separates them after {t:.3e} with restitution {:.3e}: a nearly \
             overdamped law, whose rebound is too slow and too small for the probe to measure",
            reference.restitution
        ))),
        _ => Ok(()),
    }
}

/// Deepest overlap, in radii, of an impact the probe follows (the exact integration of the
/// law decides before any step is taken).
pub const MAX_PROBE_OVERLAP: f64 = 0.5;

/// Largest number of steps the probe takes for one impact.
pub const MAX_PROBE_STEPS: u64 = 100_000_000;

/// Largest restitution accepted from laws without an energy source (integration error of a
/// resolved elastic impact is far below this).
pub const MAX_RESTITUTION: f64 = 1.01;

/// Refuse a result that the step did not resolve: a non-finite figure, a contact shorter
/// than [`MIN_STEPS_PER_CONTACT`] steps, a restitution above [`MAX_RESTITUTION`] (energy
/// created), or spheres that passed through each other (`alignment`: the line of centres at
/// the end projected on the approach direction, negative when they swapped sides).
pub fn check_resolved(r: &CollisionResult, alignment: f64) -> Result<(), EngineError> {
    let unresolved = |what: String| {
        Err(EngineError::Unresolved(format!(
            "{what} with the time step {:.3e}; try a smaller --dt or leave it out for the default",
            r.dt
        )))
    };
    if !(r.restitution.is_finite() && r.max_overlap.is_finite())
        || r.contact_time.is_some_and(|t| !t.is_finite())
    {
        return unresolved(format!(
            "the impact gave non-finite figures (restitution {}, contact time {:?})",
            r.restitution, r.contact_time
        ));
    }
    if alignment < 0.0 || r.max_overlap <= 0.0 {
        return unresolved("the spheres passed through each other (tunnelling)".to_string());
    }
    if let Some(t) = r.contact_time
        && t < MIN_STEPS_PER_CONTACT * r.dt
    {
        return unresolved(format!(
            "the contact lasted {:.1} steps (at least {MIN_STEPS_PER_CONTACT} are needed)",
            t / r.dt
        ));
    }
    if r.restitution > MAX_RESTITUTION {
        return unresolved(format!(
            "the restitution {:.4} exceeds 1: the integration created energy",
            r.restitution
        ));
    }
    Ok(())
}

/// What following an impact step by step gives.
struct Track {
    max_overlap: f64,
    end: Option<f64>,
    series: Vec<SeriesRow>,
}

/// Step until the spheres separate (or `limit` steps): the deepest overlap (refined by a
/// parabola through the samples around it), the separation time (interpolated within the
/// step) and, if asked for, the time series.
fn follow_impact(
    sim: &mut Simulation,
    s: &CollisionSetup,
    limit: u64,
) -> Result<Track, EngineError> {
    let dt = sim.dt;
    let overlap = |sim: &Simulation| {
        2.0 * s.radius - (sim.particles.position[1] - sim.particles.position[0]).norm()
    };
    // a contact with a reach breaks only once the gap exceeds it
    let reach = sim.table.laws[0].reach(0.5 * s.radius);
    let (mut prev, mut prev2) = (0.0f64, 0.0f64);
    let mut max_ov = 0.0f64;
    let mut end = None;
    let mut series = Vec::new();
    while sim.step < limit {
        sim.advance()?;
        let ov = overlap(sim);
        if s.record {
            let q = &sim.particles;
            let n = (q.position[1] - q.position[0]).normalize();
            series.push(SeriesRow {
                time: sim.time,
                overlap: ov,
                closing_speed: (q.velocity[0] - q.velocity[1]).dot(&n),
                spin: [q.spin[0].z, q.spin[1].z],
            });
        }
        if ov > max_ov {
            max_ov = ov;
        } else if prev == max_ov && prev > 0.0 {
            // parabola through the three samples around the peak
            let den = prev2 - 2.0 * prev + ov;
            if den < 0.0 {
                let peak = prev - 0.125 * (prev2 - ov).powi(2) / den;
                max_ov = max_ov.max(peak);
            }
        }
        if ov <= -reach && sim.step > 1 {
            let t_prev = sim.time - dt;
            end = Some(t_prev + dt * (prev + reach) / (prev - ov));
            break;
        }
        prev2 = prev;
        prev = ov;
    }
    Ok(Track {
        max_overlap: max_ov,
        end,
        series,
    })
}

/// Exact (RK4, 20 000 steps per contact) head-on integration of the law's normal force for
/// effective mass `m_eff`, effective radius `r_eff` and closing speed `speed`.
/// The step is refined once where the contact turns out much shorter than the elastic
/// estimate (a cohesive pull deepens a slow contact and shortens it).
pub fn reference_head_on(law: &ContactLaw, m_eff: f64, r_eff: f64, speed: f64) -> ReferenceResult {
    let elastic = law.normal.contact_time(m_eff, r_eff, speed);
    let first = integrate_head_on(law, m_eff, r_eff, speed, elastic / 20_000.0);
    match first.contact_time {
        Some(t) if t < 0.5 * elastic => integrate_head_on(law, m_eff, r_eff, speed, t / 20_000.0),
        _ => first,
    }
}

/// RK4 integration of the head-on normal law with step `h`.
fn integrate_head_on(
    law: &ContactLaw,
    m_eff: f64,
    r_eff: f64,
    speed: f64,
    h: f64,
) -> ReferenceResult {
    // the contact forms at touch (t = 0) and lives until the gap exceeds the law's reach
    // a law with memory (a plastic normal law, a bond that weakens): each step's stages read
    // the memory the last step left, and the state the step ends in updates it, as in the
    // engine; the memory starts at zero when the contact forms
    let reach = law.reach(r_eff);
    let mut memory = [0.0; MEMORY_CAPACITY];
    let force = |x: f64, v: f64, memory: &mut [f64; MEMORY_CAPACITY]| {
        if x <= -reach || (x <= 0.0 && reach == 0.0) {
            return 0.0;
        }
        head_on_force(law, (x, v), m_eff, r_eff, memory)
    };
    let (mut x, mut v, mut t) = (0.0f64, speed, 0.0f64);
    let mut max_x = 0.0f64;
    for _ in 0..2_000_000 {
        let start = memory;
        let acc = |x: f64, v: f64| -force(x, v, &mut start.clone()) / m_eff;
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let (xn, vn) = (
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        );
        max_x = max_x.max(xn);
        force(xn, vn, &mut memory);
        if xn <= -reach && t > 0.0 {
            // linear interpolation of the overlap to the break within the step
            let frac = (x + reach) / (x - xn);
            return ReferenceResult {
                restitution: -vn / speed,
                contact_time: Some(t + h * frac),
                max_overlap: max_x,
            };
        }
        x = xn;
        v = vn;
        t += h;
    }
    ReferenceResult {
        restitution: 0.0,
        contact_time: None,
        max_overlap: max_x,
    }
}
