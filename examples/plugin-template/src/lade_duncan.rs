//! Lade-Duncan (Lade & Duncan 1975): with compression-positive stresses shifted to the cone's
//! apex, p_i = c cot φ − σ_i (σ tension positive), yield is I1³ / I3 = η, where
//! η = (3 − sin φ)³ / ((1 − sin φ)² (1 + sin φ)) makes the cone pass through Mohr-Coulomb on
//! the triaxial-compression meridian (the two least compressive principal stresses equal).
//! Elsewhere the rounded cone lies outside Mohr-Coulomb's pyramid.

use serde::{Deserialize, Serialize};
use talus::core::prelude::*;

/// The Lade-Duncan cone, fitted to Mohr-Coulomb in triaxial compression. No parameters.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LadeDuncan {}

impl LadeDuncan {
    /// η = I1³/I3 at yield for friction angle φ (radians).
    pub fn eta(friction_angle: f64) -> f64 {
        let s = friction_angle.sin();
        (3.0 - s).powi(3) / ((1.0 - s).powi(2) * (1.0 + s))
    }
}

#[typetag::serde(name = "lade-duncan")]
impl YieldCriterion for LadeDuncan {
    fn label(&self) -> String {
        "Lade-Duncan".into()
    }

    /// Dimensionless: (I1³/I3 − η)/η inside the cone, and above zero beyond its apex.
    fn yield_function(&self, stress: &PrincipalStresses, phi: f64, cohesion: f64) -> f64 {
        let shift = cohesion / phi.tan();
        let p = stress.0.map(|x| shift - x);
        if p.iter().any(|&x| x <= 0.0) {
            // beyond the apex in some direction: yielded, more so the further out
            return 1.0 + p.iter().map(|x| (-x).max(0.0)).sum::<f64>();
        }
        let i1 = p[0] + p[1] + p[2];
        let i3 = p[0] * p[1] * p[2];
        let eta = Self::eta(phi);
        (i1.powi(3) / i3 - eta) / eta
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::YieldCriterion,
        name: "lade-duncan",
        summary: "Lade-Duncan cone I1^3/I3 = eta, shifted by c cot(phi), fitted to MC in compression (template)",
        params: &[],
        example: r#"model = "lade-duncan""#,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use talus::core::yield_criterion::YieldCriterion;
    use talus::plugins::yield_criteria::MohrCoulomb;

    #[test]
    fn equals_mohr_coulomb_on_the_compression_meridian() {
        let phi = 35f64.to_radians();
        // tension positive: s1 = s2 > s3 is triaxial compression
        for s in [[-0.1, -0.1, -0.9], [0.05, 0.05, -0.4], [-1.0, -1.0, -3.0]] {
            let st = PrincipalStresses(s);
            let ld = LadeDuncan {}.cohesion_at_yield(&st, phi);
            let mc = MohrCoulomb {}.cohesion_at_yield(&st, phi);
            assert!((ld - mc).abs() < 1e-10 * mc.abs().max(1.0), "{ld} vs {mc}");
        }
    }

    #[test]
    fn needs_less_cohesion_than_mohr_coulomb_off_the_compression_meridian() {
        // the cone lies outside the pyramid there, so a state is judged less demanding
        let phi = 35f64.to_radians();
        let st = PrincipalStresses([-0.2, -0.5, -0.9]);
        let ld = LadeDuncan {}.cohesion_at_yield(&st, phi);
        let mc = MohrCoulomb {}.cohesion_at_yield(&st, phi);
        assert!(ld < mc, "{ld} vs {mc}");
    }
}
