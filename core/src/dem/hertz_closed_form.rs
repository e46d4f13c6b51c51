//! Closed forms of the Hertz contact (F = k_n ξ^{3/2}) that the contact layer and the
//! experiment both use: the impact's largest overlap and duration, and the half period of the
//! contact linearised at an overlap. They belong to the engine, not to any experiment.

use std::f64::consts::PI;

/// ∫₀¹ (1 − u^{5/2})^{-1/2} du = (2/5) Γ(2/5) Γ(1/2) / Γ(9/10): the Hertz contact-time integral.
pub const HERTZ_TIME_INTEGRAL: f64 = 1.471_637_592_162_352;

/// An elastic head-on Hertz impact (F = k_n ξ^{3/2}) of effective mass m* at closing speed v:
/// (largest overlap (5 m* v² / (4 k_n))^{2/5}, duration 2 I ξ_max / v), by energy conservation.
pub fn hertz_impact(k_n: f64, m_eff: f64, speed: f64) -> (f64, f64) {
    let xi = (5.0 * m_eff * speed * speed / (4.0 * k_n)).powf(0.4);
    (xi, 2.0 * HERTZ_TIME_INTEGRAL * xi / speed)
}

/// Half period of a Hertz contact linearised at overlap ξ: π sqrt(m* / (1.5 k_n sqrt(ξ))).
pub fn hertz_half_period(k_n: f64, overlap: f64, m_eff: f64) -> f64 {
    PI * (m_eff / (1.5 * k_n * overlap.sqrt())).sqrt()
}
