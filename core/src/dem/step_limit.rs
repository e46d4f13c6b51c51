//! Whether a time step resolves a contact law: the longest step the law allows for a given
//! pair of grains, from its own slots, so that any registered model is judged the same way.
//!
//! The engine integrates with velocity Verlet (kick-drift-kick), explicit in the contact
//! forces. For a spring of stiffness k on a mass m with a dashpot of damping ratio ζ the scheme
//! is stable only for ω dt < 2 (√(1 + ζ²) − ζ), ω = √(k/m) (the standard bound for the
//! central-difference method; e.g. Belytschko, Liu & Moran 2000, §6.3); accuracy asks for many
//! steps per contact. Four limits are taken, each from what the slots compute, never from
//! their names:
//!
//! - **contact**: the normal model's contact duration at the impact speed,
//!   / [`MIN_STEPS_PER_CONTACT`];
//! - **normal**: the stability bound of the normal spring (dF_e/dξ at the representative
//!   overlap, deepened where cohesion pulls the grains together) with the dashpot's damping
//!   ratio, × [`STABILITY_FRACTION`];
//! - **tangential**: the same bound for the tangential spring k_t = −F_t/u_t, with the
//!   tangential effective mass (2/7) m* of two rolling solid spheres;
//! - **rolling**: the same bound for the rolling spring k_r = −ΔM/Δθ on the rolling
//!   inertia I_r.
//!
//! A limit a law does not have (no dashpot, no tangential spring) is infinite.

use super::contact::{ContactHistory, ContactLaw, ContactWork};
use super::particles::Vec3;

/// Fewest steps a contact must last at the impact speed.
pub const MIN_STEPS_PER_CONTACT: f64 = 5.0;

/// Fraction of the stability bound a step may use.
pub const STABILITY_FRACTION: f64 = 0.5;

/// The pair a step is judged for (usually the two smallest grains of a run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairScale {
    /// Effective mass m* = m_i m_j / (m_i + m_j).
    pub mass: f64,
    /// Effective radius R* = a_i a_j / (a_i + a_j).
    pub radius: f64,
    /// Radius of each grain (length).
    pub grain_radius: f64,
    /// Rolling inertia I_r (mass × length²).
    pub rolling_inertia: f64,
    /// Impact speed the contact time is taken at (length / time).
    pub speed: f64,
    /// Representative static overlap (length, > 0).
    pub overlap: f64,
}

impl PairScale {
    /// Two equal solid spheres of radius `a` and density `rho`, meeting at `speed`, with a
    /// static overlap `overlap`.
    pub fn equal_spheres(a: f64, rho: f64, speed: f64, overlap: f64) -> Self {
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * a.powi(3);
        // I_r = [2 / (I + m a²)]⁻¹ with I = (2/5) m a²
        let rolling_inertia = 0.5 * (0.4 + 1.0) * m * a * a;
        Self {
            mass: 0.5 * m,
            radius: 0.5 * a,
            grain_radius: a,
            rolling_inertia,
            speed,
            overlap,
        }
    }
}

/// The longest steps a law allows for a pair, one per limit (time; infinite where the law
/// has no such part).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepLimits {
    /// Contact duration at the impact speed / [`MIN_STEPS_PER_CONTACT`].
    pub contact: f64,
    /// Normal spring-dashpot stability × [`STABILITY_FRACTION`].
    pub normal: f64,
    /// Tangential spring-dashpot stability × [`STABILITY_FRACTION`].
    pub tangential: f64,
    /// Rolling spring-dashpot stability × [`STABILITY_FRACTION`].
    pub rolling: f64,
}

impl StepLimits {
    /// The limits of `law` for `pair`.
    pub fn of(law: &ContactLaw, pair: &PairScale) -> Self {
        let contact =
            law.normal.contact_time(pair.mass, pair.radius, pair.speed) / MIN_STEPS_PER_CONTACT;
        let work = static_contact(law, pair);
        let normal = stable_step(work.stiffness, normal_damping(law, &work), pair.mass);
        let (k_t, c_t) = tangential_spring(law, &work);
        let tangential = stable_step(k_t, c_t, 2.0 / 7.0 * pair.mass);
        let (k_r, c_r) = rolling_spring(law, &work);
        let rolling = stable_step(k_r, c_r, pair.rolling_inertia);
        Self {
            contact,
            normal,
            tangential,
            rolling,
        }
    }

    /// The binding limit and its name.
    pub fn binding(&self) -> (f64, &'static str) {
        [
            (self.contact, "the contact duration"),
            (self.normal, "the normal spring-dashpot's stability"),
            (self.tangential, "the tangential spring's stability"),
            (self.rolling, "the rolling spring's stability"),
        ]
        .into_iter()
        .fold(
            (f64::INFINITY, "none"),
            |a, b| if b.0 < a.0 { b } else { a },
        )
    }

    /// `Ok` if `dt` is within every limit, else a diagnosis naming the binding one and the
    /// longest step allowed.
    pub fn check(&self, dt: f64) -> Result<(), String> {
        let (limit, what) = self.binding();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!(
                "the time step {dt:e} is not a positive finite number"
            ));
        }
        if limit.is_nan() {
            return Err(
                "the contact law gives no finite contact time or stiffness (NaN)".to_string(),
            );
        }
        if dt > limit {
            return Err(format!(
                "the time step {dt:.3e} does not resolve {what}: at most {limit:.3e} for the \
                 smallest grains (contact {:.3e}, normal {:.3e}, tangential {:.3e}, rolling \
                 {:.3e})",
                self.contact, self.normal, self.tangential, self.rolling
            ));
        }
        Ok(())
    }
}

/// The stability bound × [`STABILITY_FRACTION`] of a spring `k` with dashpot `c` on `mass`
/// (infinite without a spring).
fn stable_step(k: f64, c: f64, mass: f64) -> f64 {
    if k.is_nan() || c.is_nan() {
        return f64::NAN;
    }
    if k <= 0.0 {
        return f64::INFINITY;
    }
    let omega = (k / mass).sqrt();
    let zeta = c.max(0.0) / (2.0 * (k * mass).sqrt());
    // √(1 + ζ²) − ζ written without cancellation for heavy damping
    STABILITY_FRACTION * 2.0 / omega / ((1.0 + zeta * zeta).sqrt() + zeta)
}

/// The pair in static contact at rest: at the representative overlap, or deeper where the
/// law's cohesion holds the grains at a larger overlap (where the elastic force balances
/// twice the pull at touch), with the normal slot's outputs filled in.
fn static_contact(law: &ContactLaw, pair: &PairScale) -> ContactWork {
    let mut w = ContactWork {
        active: true,
        normal: Vec3::new(0.0, 0.0, 1.0),
        overlap: pair.overlap,
        effective_mass: pair.mass,
        effective_radius: pair.radius,
        radius_i: pair.grain_radius,
        radius_j: pair.grain_radius,
        rolling_inertia: pair.rolling_inertia,
        lever_i: pair.grain_radius,
        lever_j: pair.grain_radius,
        ..Default::default()
    };
    let pull = {
        let mut touch = ContactWork {
            overlap: 1e-12 * pair.radius,
            ..w
        };
        law.normal_force_of(&mut touch);
        touch.cohesion
    };
    if pull > 0.0 {
        let elastic = |x: f64| law.normal.elastic(x, &w).0;
        let mut hi = pair.overlap;
        while elastic(hi) < 2.0 * pull && hi < pair.grain_radius {
            hi *= 2.0;
        }
        w.overlap = hi.min(pair.grain_radius);
    }
    law.normal_force_of(&mut w);
    w
}

/// The dashpot's coefficient dF_d/dξ̇ at the static contact (central difference).
fn normal_damping(law: &ContactLaw, w: &ContactWork) -> f64 {
    let Some(d) = &law.damping else {
        return 0.0;
    };
    let rate = 1e-6 * w.overlap.max(1e-300);
    let at = |v: f64| {
        d.force(&ContactWork {
            overlap_rate: v,
            ..*w
        })
    };
    (at(rate) - at(-rate)) / (2.0 * rate)
}

/// The static contact pressed by a normal force so large that no friction cap binds: the
/// tangential and rolling springs are then measured in their elastic range.
fn uncapped(w: &ContactWork) -> ContactWork {
    ContactWork {
        elastic: 1e300,
        repulsive: 1e300,
        ..*w
    }
}

/// k_t and γ_t of the tangential slot at the static contact: the force of a small stored
/// spring at rest (k_t = −F/u), and of a small slip rate with no stored spring and no time
/// elapsed (γ_t = −F/v). Zero without a tangential slot.
fn tangential_spring(law: &ContactLaw, w: &ContactWork) -> (f64, f64) {
    let Some(t) = &law.tangential else {
        return (0.0, 0.0);
    };
    let u = 1e-9 * w.radius_i;
    let pressed = uncapped(w);
    let force = |spring: f64, velocity: f64, dt: f64| {
        let mut work = ContactWork {
            tangential_velocity: Vec3::new(velocity, 0.0, 0.0),
            ..pressed
        };
        let mut h = ContactHistory {
            tangential: Vec3::new(spring, 0.0, 0.0),
            ..Default::default()
        };
        t.update(&mut work, &mut h, dt);
        work.tangential.x
    };
    (-force(u, 0.0, 0.0) / u, -force(0.0, u, 0.0) / u)
}

/// k_r and C_r of the rolling slot at the static contact: the torque change of a small
/// rolling rotation Δθ = ω dt (k_r = −ΔM/Δθ) and the torque of a rolling rate with no time
/// elapsed (C_r = −M/ω). Zero without a rolling slot.
fn rolling_spring(law: &ContactLaw, w: &ContactWork) -> (f64, f64) {
    let Some(r) = &law.rolling else {
        return (0.0, 0.0);
    };
    let omega = 1e-9;
    let pressed = uncapped(w);
    let torque = |dt: f64| {
        let mut work = ContactWork {
            relative_spin: Vec3::new(omega, 0.0, 0.0),
            ..pressed
        };
        let mut h = ContactHistory::default();
        r.update(&mut work, &mut h, dt);
        work.rolling.x
    };
    let damping = -torque(0.0) / omega;
    let dt = 1.0;
    ((torque(0.0) - torque(dt)) / (omega * dt), damping)
}
