//! The body-shape extension point, and the closed forms of a homogeneous triaxial ellipsoid.
//!
//! Normalisation: lengths by R, the radius of the sphere of equal volume; stresses by
//! π ρ² G R²; spins by sqrt(π G ρ) (as for the sphere). Axes: semi-axes a ≥ 0 along x, y, z;
//! spin about +z. Tension positive.
//!
//! **Self-gravity of an ellipsoid** (Chandrasekhar 1969, *Ellipsoidal Figures of
//! Equilibrium*, ch. 3): inside a homogeneous ellipsoid the potential is
//! Φ = −π G ρ (A₀ − Σ Aᵢ xᵢ²) with Aᵢ = a b c ∫₀^∞ du / ((aᵢ² + u) Δ(u)),
//! Δ = √((a² + u)(b² + u)(c² + u)); ΣAᵢ = 2. In Carlson's symmetric form
//! R_D(x, y, z) = (3/2) ∫₀^∞ dt / ((t + z) √((t + x)(t + y)(t + z))) this is
//! Aᵢ = (2/3) a b c R_D(aⱼ², aₖ², aᵢ²).
//!
//! **Volume-averaged stress** (the upper bound's stress; Holsapple 2001, Icarus 154:432):
//! with a traction-free surface, equilibrium ∂ⱼσᵢⱼ + fᵢ = 0 gives ∫ σᵢₖ dV = ∫ xₖ fᵢ dV,
//! whatever the constitutive law. The body force is fᵢ = −2π G ρ² Aᵢ xᵢ + ρ ω² xᵢ (i = x, y),
//! and ∫ xᵢ² dV = V aᵢ²/5, so, normalised,
//! σ̄ᵢ = aᵢ² (Ω² [i ≠ z] − 2 Aᵢ) / 5, the off-diagonal averages vanishing by symmetry.
//! For the sphere (Aᵢ = 2/3) this is the average of the elastic field of
//! [`crate::analytic::elastic`], which `tests/shapes.rs` checks.

use crate::stress::PrincipalStresses;
use std::fmt::Debug;

/// A body shape for limit analysis.
#[typetag::serde(tag = "model")]
pub trait Shape: Send + Sync + Debug {
    /// A short label for tables and plots, e.g. `ellipsoid 1.000:0.800:0.700`.
    fn label(&self) -> String;

    /// Semi-axes along x, y, z in units of the equal-volume radius (a b c = 1), for shapes
    /// that are ellipsoids; `None` otherwise.
    fn ellipsoid_axes(&self) -> Option<[f64; 3]>;

    /// The volume-averaged stress of the homogeneous body spinning at `spin` about z, as its
    /// three principal values (along x, y, z for an ellipsoid; normalised, tension positive);
    /// `None` if the shape cannot compute it.
    fn averaged_stress(&self, spin: f64) -> Option<[f64; 3]> {
        let axes = self.ellipsoid_axes()?;
        Some(ellipsoid_averaged_stress(axes, spin))
    }

    /// The self-gravity of the homogeneous body at the normalised point `x` inside it, per
    /// unit mass and normalised by π G ρ R (it points inward); `None` if the shape cannot
    /// compute it. For an ellipsoid gᵢ = −2 Aᵢ xᵢ (the sphere: −(4/3) x).
    fn gravity(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let coeff = gravity_coefficients(self.ellipsoid_axes()?);
        Some([0, 1, 2].map(|i| -2.0 * coeff[i] * x[i]))
    }

    /// The distance from the centroid to the surface along the unit vector `direction`
    /// (normalised), for shapes that are star-shaped about their centroid; `None` otherwise.
    /// The finite-element mesh of the body is a ball stretched along each ray to this radius.
    fn surface_radius(&self, direction: [f64; 3]) -> Option<f64> {
        let axes = self.ellipsoid_axes()?;
        let q: f64 = (0..3).map(|i| (direction[i] / axes[i]).powi(2)).sum();
        Some(1.0 / q.sqrt())
    }

    /// The body's rough semi-axes along x, y, z (any scale), by which the finite-element
    /// mesh warps the ball's directions before it casts its rays
    /// ([`crate::fem::body_mesh::RayMap`]): an elongated body then gets elements that follow
    /// it, and an ellipsoid an affine map of the ball that never folds. Default: the
    /// ellipsoid's axes, or `[1, 1, 1]`.
    fn mesh_warp(&self) -> [f64; 3] {
        self.ellipsoid_axes().unwrap_or([1.0; 3])
    }

    /// Why the shape cannot give [`Shape::surface_radius`] (e.g. a mesh that is not
    /// star-shaped about its centroid), or `Ok` if it can.
    fn radial_surface_check(&self) -> Result<(), String> {
        match self.surface_radius([0.0, 0.0, 1.0]) {
            Some(_) => Ok(()),
            None => Err(format!("{} has no radial surface function", self.label())),
        }
    }

    /// Extra checks beyond the registry's ranges.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    /// Read the files the shape names, relative paths taken from `base` (the directory of
    /// the study file); called once after the shape is built from its table and before any
    /// other method. `Err` is a message for the user: the file, what is wrong, the fix.
    fn load_files(&mut self, base: &std::path::Path) -> Result<(), String> {
        let _ = base;
        Ok(())
    }

    /// Facts about the shape for the output (volume, vertices, ...), as a JSON object;
    /// `Null` when there is nothing beyond its table.
    fn describe(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

/// Semi-axes scaled to the equal-volume radius: a b c = 1.
pub fn equal_volume_axes(axes: [f64; 3]) -> [f64; 3] {
    let s = (axes[0] * axes[1] * axes[2]).cbrt();
    axes.map(|a| a / s)
}

/// Chandrasekhar's gravity coefficients (A_x, A_y, A_z) of a homogeneous ellipsoid with
/// semi-axes `axes` (any unit; the coefficients are dimensionless and sum to 2).
pub fn gravity_coefficients(axes: [f64; 3]) -> [f64; 3] {
    let [a, b, c] = axes;
    let abc = a * b * c;
    let sq = axes.map(|x| x * x);
    [
        2.0 / 3.0 * abc * carlson_rd(sq[1], sq[2], sq[0]),
        2.0 / 3.0 * abc * carlson_rd(sq[0], sq[2], sq[1]),
        2.0 / 3.0 * abc * carlson_rd(sq[0], sq[1], sq[2]),
    ]
}

/// The volume-averaged stress (σ̄_x, σ̄_y, σ̄_z) of a homogeneous ellipsoid with semi-axes
/// `axes` (units of the equal-volume radius) spinning at `spin` about z; normalised by
/// π ρ² G R², spin by sqrt(π G ρ), tension positive.
pub fn ellipsoid_averaged_stress(axes: [f64; 3], spin: f64) -> [f64; 3] {
    let coeff = gravity_coefficients(axes);
    let w2 = spin * spin;
    [
        axes[0] * axes[0] * (w2 - 2.0 * coeff[0]) / 5.0,
        axes[1] * axes[1] * (w2 - 2.0 * coeff[1]) / 5.0,
        axes[2] * axes[2] * (-2.0 * coeff[2]) / 5.0,
    ]
}

/// The cohesion the averaged stress needs under `criterion` (the upper bound's demand).
pub fn averaged_demand(
    stress: [f64; 3],
    criterion: &dyn crate::yield_criterion::YieldCriterion,
    friction_angle: f64,
) -> f64 {
    criterion.cohesion_at_yield(&PrincipalStresses::from_unsorted(stress), friction_angle)
}

/// Carlson's symmetric elliptic integral of the second kind R_D(x, y, z), x, y ≥ 0 (not
/// both 0), z > 0, by the duplication theorem (Carlson 1995, Numer. Algorithms 10:13,
/// algorithm for R_D), to a relative error near machine precision.
pub fn carlson_rd(x: f64, y: f64, z: f64) -> f64 {
    let (x0, y0) = (x, y);
    let (mut x, mut y, mut z) = (x, y, z);
    let (mut sum, mut fac) = (0.0, 1.0);
    let a0 = (x + y + 3.0 * z) / 5.0;
    let mut a = a0;
    let q =
        (0.25f64 * 1e-16).powf(-1.0 / 6.0) * (a0 - x).abs().max((a0 - y).abs()).max((a0 - z).abs());
    let mut qn = q;
    while qn >= a.abs() {
        let (sx, sy, sz) = (x.sqrt(), y.sqrt(), z.sqrt());
        let lambda = sx * sy + sx * sz + sy * sz;
        sum += fac / (sz * (z + lambda));
        fac *= 0.25;
        x = 0.25 * (x + lambda);
        y = 0.25 * (y + lambda);
        z = 0.25 * (z + lambda);
        a = 0.25 * (a + lambda);
        qn *= 0.25;
    }
    let (dx, dy) = (fac * (a0 - x0) / a, fac * (a0 - y0) / a);
    let dz = -(dx + dy) / 3.0;
    let e2 = dx * dy - 6.0 * dz * dz;
    let e3 = (3.0 * dx * dy - 8.0 * dz * dz) * dz;
    let e4 = 3.0 * (dx * dy - dz * dz) * dz * dz;
    let e5 = dx * dy * dz * dz * dz;
    let series = 1.0 - 3.0 / 14.0 * e2 + e3 / 6.0 + 9.0 / 88.0 * e2 * e2
        - 3.0 / 22.0 * e4
        - 9.0 / 52.0 * e2 * e3
        + 3.0 / 26.0 * e5;
    3.0 * sum + fac * series / (a * a.sqrt())
}

impl crate::registry::PluginChecks for dyn Shape {
    fn plugin_checks(&self) -> Result<(), String> {
        self.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carlson_rd_special_values() {
        // R_D(x, x, x) = x^{-3/2}; R_D(0, 2, 1) = 1.7972103521034 (Carlson 1995, Table 2)
        assert!((carlson_rd(2.0, 2.0, 2.0) - 2f64.powf(-1.5)).abs() < 1e-14);
        assert!((carlson_rd(0.0, 2.0, 1.0) - 1.797_210_352_103_4).abs() < 1e-12);
        assert!((carlson_rd(2.0, 3.0, 4.0) - 0.165_105_272_942_61).abs() < 1e-12);
    }

    #[test]
    fn gravity_coefficients_sum_to_two_and_are_two_thirds_for_a_sphere() {
        for axes in [[1.0, 1.0, 1.0], [1.3, 0.9, 0.6], [2.0, 1.0, 0.2]] {
            let a = gravity_coefficients(axes);
            assert!((a.iter().sum::<f64>() - 2.0).abs() < 1e-12, "{a:?}");
        }
        let s = gravity_coefficients([1.0; 3]);
        assert!(s.iter().all(|a| (a - 2.0 / 3.0).abs() < 1e-14), "{s:?}");
    }
}
