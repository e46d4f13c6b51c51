//! Yield criteria. Tension positive; friction angle in radians; cohesion in the stress unit of
//! the stress passed in.

pub mod drucker_prager;
pub mod mohr_coulomb;

pub use drucker_prager::{DruckerPrager, DruckerPragerFit};
pub use mohr_coulomb::MohrCoulomb;
