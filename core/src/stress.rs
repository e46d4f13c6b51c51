//! Stress tensors and principal stresses. Sign convention: **tension positive**.

use nalgebra::Matrix3;

/// A symmetric Cauchy stress tensor, tension positive, in whatever stress unit the caller uses
/// (the analytic model uses π ρ² G R²).
pub type StressTensor = Matrix3<f64>;

/// Principal stresses ordered σ1 ≥ σ2 ≥ σ3 (tension positive: σ3 is the most compressive).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PrincipalStresses(pub [f64; 3]);

impl PrincipalStresses {
    /// Sort three principal values into σ1 ≥ σ2 ≥ σ3.
    pub fn from_unsorted(mut s: [f64; 3]) -> Self {
        s.sort_by(|a, b| b.total_cmp(a));
        Self(s)
    }

    /// Principal values of a symmetric tensor.
    pub fn of(tensor: &StressTensor) -> Self {
        let sym = (tensor + tensor.transpose()) * 0.5;
        let e = sym.symmetric_eigenvalues();
        Self::from_unsorted([e[0], e[1], e[2]])
    }

    /// The largest (most tensile) principal stress σ1.
    pub fn max(&self) -> f64 {
        self.0[0]
    }

    /// The intermediate principal stress σ2.
    pub fn mid(&self) -> f64 {
        self.0[1]
    }

    /// The smallest (most compressive) principal stress σ3.
    pub fn min(&self) -> f64 {
        self.0[2]
    }

    /// First invariant I1 = σ1 + σ2 + σ3 (positive in tension).
    pub fn i1(&self) -> f64 {
        self.0.iter().sum()
    }

    /// Second invariant of the deviator, J2 = [(σ1−σ2)² + (σ2−σ3)² + (σ3−σ1)²] / 6.
    pub fn j2(&self) -> f64 {
        let [a, b, c] = self.0;
        ((a - b).powi(2) + (b - c).powi(2) + (c - a).powi(2)) / 6.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_values_of_a_rotated_diagonal_tensor() {
        let d = Matrix3::from_diagonal(&nalgebra::Vector3::new(-3.0, 1.0, 0.5));
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1);
        let t = r.matrix() * d * r.matrix().transpose();
        let p = PrincipalStresses::of(&t);
        assert!((p.max() - 1.0).abs() < 1e-12);
        assert!((p.mid() - 0.5).abs() < 1e-12);
        assert!((p.min() + 3.0).abs() < 1e-12);
        assert!((p.i1() + 1.5).abs() < 1e-12);
        // J2 of diag(-3, 1, 0.5): ((4)^2 + 0.5^2 + 3.5^2)/6 = 28.5/6
        assert!((p.j2() - 28.5 / 6.0).abs() < 1e-12);
    }
}
