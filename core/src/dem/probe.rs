//! The contact probe: two equal spheres meet with closing speed V, run through the real engine
//! (the same [`Simulation`] step, force loop and contact law as a full run), and the restitution
//! coefficient, contact duration and largest overlap are measured. For head-on impacts an
//! independent reference integrates the same force law as a 1-D ODE (RK4, 20 000 steps per
//! contact) so that the engine's figures can be compared with an exact integration.

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::{ContactLaw, ContactWork};
use super::particles::{Particles, Vec3};
use super::simulation::{EngineError, Simulation};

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
    /// Time step; `None`: the estimated contact duration / [`DEFAULT_STEPS_PER_CONTACT`].
    pub dt: Option<f64>,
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

/// Run the impact through the engine.
pub fn collide(law: ContactLaw, s: &CollisionSetup) -> Result<CollisionResult, EngineError> {
    let m = sphere_mass(s.radius, s.density);
    let (m_eff, r_eff) = (0.5 * m, 0.5 * s.radius);
    let t_est = law.normal.contact_time(m_eff, r_eff, s.speed);
    let dt = s.dt.unwrap_or(t_est / DEFAULT_STEPS_PER_CONTACT);
    let mut p = Particles::default();
    p.push(Vec3::new(-s.radius, 0.0, 0.0), s.radius, s.density, 0);
    p.push(Vec3::new(s.radius, 0.0, 0.0), s.radius, s.density, 0);
    let th = s.angle_deg.to_radians();
    let v = Vec3::new(th.cos(), th.sin(), 0.0) * (0.5 * s.speed);
    p.velocity[0] = v;
    p.velocity[1] = -v;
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
    let overlap = |sim: &Simulation| {
        2.0 * s.radius - (sim.particles.position[1] - sim.particles.position[0]).norm()
    };
    let (mut prev, mut prev2) = (0.0f64, 0.0f64);
    let mut max_ov = 0.0f64;
    let mut end = None;
    let limit = (50.0 * t_est / dt).ceil() as u64;
    while sim.step < limit {
        sim.advance()?;
        let ov = overlap(&sim);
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
        if ov <= 0.0 && sim.step > 1 {
            let t_prev = sim.time - dt;
            end = Some(t_prev + dt * prev / (prev - ov));
            break;
        }
        prev2 = prev;
        prev = ov;
    }
    let p = &sim.particles;
    let d = p.position[1] - p.position[0];
    let n = d.normalize();
    let vrel = p.velocity[0] - p.velocity[1];
    let vn_after = vrel.dot(&n);
    let vn_before = s.speed * th.cos();
    let oblique = s.angle_deg.abs() > 1e-12;
    let (tangential_restitution, spin_after) = if oblique {
        // contact-point relative velocity, tangential part, before (no spin) and after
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
    Ok(CollisionResult {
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
        dt,
        steps: sim.step,
    })
}

/// Exact (RK4, 20 000 steps per contact) head-on integration of the law's normal force for
/// effective mass `m_eff`, effective radius `r_eff` and closing speed `speed`.
pub fn reference_head_on(law: &ContactLaw, m_eff: f64, r_eff: f64, speed: f64) -> ReferenceResult {
    let h = law.normal.contact_time(m_eff, r_eff, speed) / 20_000.0;
    let acc = |x: f64, v: f64| {
        if x <= 0.0 {
            return 0.0;
        }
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
        -law.normal_force_of(&mut w) / m_eff
    };
    let (mut x, mut v, mut t) = (0.0f64, speed, 0.0f64);
    let mut max_x = 0.0f64;
    for _ in 0..2_000_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let (xn, vn) = (
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        );
        max_x = max_x.max(xn);
        if xn <= 0.0 && t > 0.0 {
            // linear interpolation of the overlap to its zero within the step
            let frac = x / (x - xn);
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
