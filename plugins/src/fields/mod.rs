//! Fields: `uniform` gravity, `direct` O(N²) self-gravity (the reference) and `tree`
//! (Barnes-Hut octree with quadrupole moments).

pub mod direct;
pub mod tree;
pub mod uniform;
