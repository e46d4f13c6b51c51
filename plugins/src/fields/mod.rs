//! Fields: `uniform` gravity, `direct` O(N²) self-gravity (the reference), `direct-f32` (the
//! same sum vectorised in single precision, each pair once), `tree`
//! (Barnes-Hut octree with quadrupole moments) and `fmm` (fast multipole, O(N)).

pub mod cartesian;
pub mod direct;
pub mod direct_f32;
pub mod fmm;
mod multi_index;
mod mutual;
mod near;
pub mod tree;
pub mod uniform;

/// The gravitational self-energy W = ½ Σ_i m_i φ_i (mass × length² / time², negative for a
/// bound body) of grains of masses `mass` at potentials `phi` (each pair counted once).
fn self_energy(phi: &[f64], mass: &[f64]) -> f64 {
    0.5 * phi.iter().zip(mass).map(|(f, m)| f * m).sum::<f64>()
}
