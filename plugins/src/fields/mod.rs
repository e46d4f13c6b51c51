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
