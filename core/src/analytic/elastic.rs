//! The elastic stress field of a uniformly rotating, self-gravitating, homogeneous elastic
//! sphere (Dobrovolskis 1982, Icarus 52:136; as printed in HSS15, eqs. 2-10).
//!
//! Body force per unit volume, normalised: b = (b_x x, b_x y, b_z z) with b_x = Ω² − 4/3 and
//! b_z = −4/3 (self-gravity of a uniform sphere plus the centrifugal force of spin Ω about z).
//!
//! **Departure from the print.** HSS15 print σ_xx = k1(1−r²) − k13 x² − k14 z² and
//! σ_yy = k5(1−r²) − k13 y² − k15 z². Those violate the traction-free surface (the x-traction
//! at r = 1 would be k13 x (y² − x²) ≠ 0). The field that satisfies equilibrium, the free
//! surface and compatibility (all three are tested) has −k13 **y²** in σ_xx and −k13 **x²** in
//! σ_yy; the coefficients k1, k9, k13, k14 are as printed. Consequently the axial principal
//! stress on the equator at radius r is k9(1−r²) − **k14** r², not the printed k13 r².

use nalgebra::{Matrix3, Vector3};

/// Coefficients of the quadratic elastic field for one spin and Poisson's ratio.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ElasticField {
    /// Normalised spin Ω.
    pub spin: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// In-plane body-force coefficient b_x = b_y = Ω² − 4/3.
    pub bx: f64,
    /// Axial body-force coefficient b_z = −4/3.
    pub bz: f64,
    /// Seed eq. 7.
    pub k1: f64,
    /// Seed eq. 8.
    pub k9: f64,
    /// Seed eq. 9.
    pub k13: f64,
    /// Seed eq. 10 (also k15).
    pub k14: f64,
}

impl ElasticField {
    /// The field at normalised spin `spin` and Poisson's ratio `poisson_ratio` (in (−1, 1/2)).
    pub fn new(spin: f64, poisson_ratio: f64) -> Self {
        let nu = poisson_ratio;
        let bx = spin * spin - 4.0 / 3.0;
        let bz = -4.0 / 3.0;
        let den = (nu - 1.0) * (7.0 + 5.0 * nu);
        let k1 = (2.0 * bx * (-12.0 - nu + 5.0 * nu * nu) + bz * (3.0 - 6.0 * nu - 5.0 * nu * nu))
            / (10.0 * den);
        let k9 = (2.0 * bx * (3.0 - 6.0 * nu - 5.0 * nu * nu)
            + bz * (-27.0 + 4.0 * nu + 15.0 * nu * nu))
            / (10.0 * den);
        let k13 =
            -(2.0 * bx * (-4.0 + 3.0 * nu + 5.0 * nu * nu) + bz * (1.0 + 3.0 * nu)) / (5.0 * den);
        let k14 = -(bx * (-3.0 + 6.0 * nu + 5.0 * nu * nu)
            + bz * (-4.0 + 3.0 * nu + 5.0 * nu * nu))
            / (5.0 * den);
        Self {
            spin,
            poisson_ratio,
            bx,
            bz,
            k1,
            k9,
            k13,
            k14,
        }
    }

    /// Body force per unit volume at `p` (normalised by π ρ² G R).
    pub fn body_force(&self, p: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.bx * p.x, self.bx * p.y, self.bz * p.z)
    }

    /// The stress tensor at `p` (normalised position, |p| ≤ 1), tension positive.
    pub fn stress(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        let (x, y, z) = (p.x, p.y, p.z);
        let q = 1.0 - p.norm_squared();
        let sxx = self.k1 * q - self.k13 * y * y - self.k14 * z * z;
        let syy = self.k1 * q - self.k13 * x * x - self.k14 * z * z;
        let szz = self.k9 * q - self.k14 * (x * x + y * y);
        let sxy = self.k13 * x * y;
        let sxz = self.k14 * x * z;
        let syz = self.k14 * y * z;
        Matrix3::new(sxx, sxy, sxz, sxy, syy, syz, sxz, syz, szz)
    }

    /// Principal stresses at a point of the meridian plane y = 0 given by its radius and
    /// latitude (radians). By axial symmetry this covers every point; closed form (the hoop
    /// stress σ_yy is principal there, the x-z block is a 2×2 problem).
    pub fn principal_on_meridian(&self, r: f64, latitude: f64) -> crate::stress::PrincipalStresses {
        let (x, z) = (r * latitude.cos(), r * latitude.sin());
        let q = 1.0 - r * r;
        let a = self.k1 * q - self.k14 * z * z;
        let hoop = self.k1 * q - self.k13 * x * x - self.k14 * z * z;
        let c = self.k9 * q - self.k14 * x * x;
        let b = self.k14 * x * z;
        let m = 0.5 * (a + c);
        let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        crate::stress::PrincipalStresses::from_unsorted([hoop, m + d, m - d])
    }

    /// The stress averaged over the spherical shell `inner ≤ r ≤ outer` (diagonal; the shear
    /// components average to zero). Closed form: with ⟨r²⟩ = (3/5)(b⁵ − a⁵)/(b³ − a³),
    /// σ̄_xx = k1(1 − ⟨r²⟩) − (k13 + k14)⟨r²⟩/3 and σ̄_zz = k9(1 − ⟨r²⟩) − 2 k14 ⟨r²⟩/3.
    /// For (a, b) = (R_b, 1) and (0, R_b) this reduces to HSS15's eqs. 15-18.
    pub fn region_average(&self, inner: f64, outer: f64) -> Matrix3<f64> {
        let mean_r2 = mean_r_squared(inner, outer);
        let sxx = self.k1 * (1.0 - mean_r2) - (self.k13 + self.k14) * mean_r2 / 3.0;
        let szz = self.k9 * (1.0 - mean_r2) - 2.0 * self.k14 * mean_r2 / 3.0;
        Matrix3::from_diagonal(&Vector3::new(sxx, sxx, szz))
    }
}

/// Volume average of r² over the shell inner ≤ r ≤ outer: (3/5)(b⁵ − a⁵)/(b³ − a³).
pub fn mean_r_squared(inner: f64, outer: f64) -> f64 {
    let (a, b) = (inner, outer);
    if (b - a).abs() < 1e-12 {
        // thin-shell limit
        return b * b;
    }
    0.6 * (b.powi(5) - a.powi(5)) / (b.powi(3) - a.powi(3))
}
