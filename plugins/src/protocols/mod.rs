//! Spin-up protocols.

pub mod step_increments;
