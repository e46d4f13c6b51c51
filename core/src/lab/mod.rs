//! The virtual laboratory: element tests on a triply periodic cell of grains with exactly the
//! contact law of an experiment's material, to measure the strength (φ, c) the simulated
//! material really has.
//!
//! - [`config`]: a lab config (sample, law or `material = "<experiment>"`, tests, criteria);
//! - [`cell`]: the deforming periodic cell, its Love-Weber stress and the stress servo;
//! - [`run`]: preparation (gas → isotropic compression) and the stress-path tests;
//! - [`fit`]: the friction angle and cohesion of every criterion fitted to the peaks.

pub mod cell;
pub mod config;
pub mod fit;
pub mod run;
