//! Fields: `uniform` gravity, `direct` O(N²) self-gravity (the reference), `tree`
//! (Barnes-Hut octree with quadrupole moments) and `fmm` (fast multipole, O(N)).

pub mod cartesian;
pub mod direct;
pub mod fmm;
mod multi_index;
mod near;
pub mod tree;
pub mod uniform;
