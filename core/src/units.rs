//! Conversion between HSS15's normalised units and SI.
//!
//! Normalised spin Ω = ω / sqrt(π G ρ); normalised stress σ* = σ / (π ρ² G R²), with ρ the bulk
//! density and R the body radius.

use std::f64::consts::PI;

/// Newtonian constant of gravitation, m³ kg⁻¹ s⁻² (CODATA 2018).
pub const GRAVITATIONAL_CONSTANT: f64 = 6.674_30e-11;

/// A physical scale for converting normalised results to SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicalScale {
    /// Bulk density ρ, kg/m³.
    pub density: f64,
    /// Body radius R, m.
    pub radius: f64,
}

impl PhysicalScale {
    /// The spin unit sqrt(π G ρ), rad/s.
    pub fn spin_unit(&self) -> f64 {
        (PI * GRAVITATIONAL_CONSTANT * self.density).sqrt()
    }

    /// The stress unit π ρ² G R², Pa.
    pub fn stress_unit(&self) -> f64 {
        PI * self.density * self.density * GRAVITATIONAL_CONSTANT * self.radius * self.radius
    }

    /// Rotation period in hours of a normalised spin Ω (infinite for Ω = 0).
    pub fn period_hours(&self, normalised_spin: f64) -> f64 {
        2.0 * PI / (normalised_spin * self.spin_unit()) / 3600.0
    }

    /// A normalised stress or cohesion in Pa.
    pub fn stress_pa(&self, normalised_stress: f64) -> f64 {
        normalised_stress * self.stress_unit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spin_unit_matches_the_seed_period_scale() {
        // At ρ = 2000 kg/m³, Ω = 1 is a 2.70 h period (2π / sqrt(πGρ)).
        let s = PhysicalScale {
            density: 2000.0,
            radius: 1000.0,
        };
        assert!((s.period_hours(1.0) - 2.70).abs() < 0.01);
        // Lofting spin sqrt(4/3) -> 2.33 h, the observed spin barrier (Pravec 2007).
        assert!((s.period_hours((4.0f64 / 3.0).sqrt()) - 2.33).abs() < 0.01);
        // Stress unit: π ρ² G R² = π * 4e6 * 6.674e-11 * 1e6 = 838.7 Pa.
        assert!((s.stress_unit() - 838.7).abs() < 0.1);
    }
}
