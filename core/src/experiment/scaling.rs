//! The normalised system and the choices that follow from it.
//!
//! Units: the settled body radius R = 1, the bulk density ρ_b = 1 and π G ρ_b = 1, so
//! G = 1/π, the time unit is 1/sqrt(π G ρ_b), stresses are in π ρ_b² G R² and the central
//! pressure of a uniform sphere is p_c = (2π/3) G ρ_b² R² = 2/3. Spins are reported normalised
//! by sqrt(π G ρ_b) with ρ_b *measured* (DEEVE), so small departures from ρ_b = 1 are absorbed.

use std::f64::consts::PI;

/// G in the normalised system (π G ρ_b = 1 with ρ_b = 1).
pub const G_NORMALISED: f64 = 1.0 / PI;

/// Central pressure of a uniform self-gravitating sphere, normalised: (2π/3) G ρ² R² = 2/3.
pub const CENTRAL_PRESSURE: f64 = 2.0 / 3.0;

/// Rumpf (1958; as in the sptj powder handbook): a random packing of spheres of diameter d with
/// porosity ε and coordination number Z, carrying a mean contact force F, has isotropic stress
/// σ = (1 − ε) Z F / (π d²). Returns F for a given σ.
pub fn rumpf_contact_force(stress: f64, diameter: f64, porosity: f64, coordination: f64) -> f64 {
    stress * PI * diameter * diameter / ((1.0 - porosity) * coordination)
}

/// Hertz stiffness k_n (F = k_n ξ^{3/2}) such that the mean contact at the centre of the settled
/// body overlaps by `overlap_fraction` of the mean radius `a`:
/// F_c = Rumpf force at p_c, k_n = F_c / (δ a)^{3/2}.
pub fn hertz_stiffness_for_overlap(
    a: f64,
    overlap_fraction: f64,
    porosity: f64,
    coordination: f64,
) -> f64 {
    let f = rumpf_contact_force(CENTRAL_PRESSURE, 2.0 * a, porosity, coordination);
    f / (overlap_fraction * a).powf(1.5)
}

/// Interparticle tensile strength σ_yy that gives a bulk Mohr-Coulomb cohesion `c` by the Rumpf
/// estimate: a cohesive contact pulls with F = π a² σ_yy (HSS15 eqs. 21, equal spheres), so the
/// aggregate's isotropic tensile strength is σ_t = (1 − ε) Z σ_yy / 4; the MC uniaxial tensile
/// strength is σ_t = 2 c cos φ / (1 + sin φ). Hence σ_yy = 8 c cos φ / ((1 − ε) Z (1 + sin φ)).
/// A crude, order-unity estimate: the virtual laboratory measures c(σ_yy) itself (`docs/guide/lab.md`;
/// for the quick preset's law it measured c ≈ 0.4 σ_yy where this estimate gives 1.3-1.4 σ_yy,
/// `results/calibration-quick/`).
pub fn tensile_strength_for_cohesion(
    c: f64,
    porosity: f64,
    coordination: f64,
    friction_angle: f64,
) -> f64 {
    8.0 * c * friction_angle.cos()
        / ((1.0 - porosity) * coordination * (1.0 + friction_angle.sin()))
}

/// The inverse of [`tensile_strength_for_cohesion`].
pub fn cohesion_for_tensile_strength(
    sigma_yy: f64,
    porosity: f64,
    coordination: f64,
    friction_angle: f64,
) -> f64 {
    sigma_yy * (1.0 - porosity) * coordination * (1.0 + friction_angle.sin())
        / (8.0 * friction_angle.cos())
}

pub use crate::dem::hertz_closed_form::{HERTZ_TIME_INTEGRAL, hertz_half_period, hertz_impact};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rumpf_mapping_round_trips_and_is_order_unity() {
        let phi = 35f64.to_radians();
        let s = tensile_strength_for_cohesion(0.1, 0.35, 6.0, phi);
        assert!((cohesion_for_tensile_strength(s, 0.35, 6.0, phi) - 0.1).abs() < 1e-15);
        // the estimate itself: c ≈ (1.0–1.5) σ_yy at ε = 0.34, Z = 6
        assert!((0.6..1.6).contains(&(0.1 / s)), "{}", 0.1 / s);
    }

    #[test]
    fn stiffness_gives_the_target_overlap() {
        let (a, d) = (0.06, 3e-3);
        let k = hertz_stiffness_for_overlap(a, d, 0.35, 6.0);
        let f = rumpf_contact_force(CENTRAL_PRESSURE, 2.0 * a, 0.35, 6.0);
        assert!(((f / k).powf(2.0 / 3.0) / a - d).abs() < 1e-12);
    }
}
