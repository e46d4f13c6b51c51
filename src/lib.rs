//! # talus
//!
//! Granular physics of rubble-pile asteroids: limit analysis of a spinning self-gravitating
//! core+shell sphere and (coming) soft-sphere DEM. This root package holds the `talus` command
//! line and re-exports the crates:
//!
//! - [`core`] (`talus-core`): traits, registry, config plumbing, the analytic model;
//! - [`plugins`] (`talus-plugins`): the shipped yield criteria and body layouts.
#![warn(missing_docs)]

pub use talus_core as core;
pub use talus_plugins as plugins;

pub mod analytic_cmd;
pub mod bed;
pub mod cli;
pub mod experiment_cmd;
pub mod figures;
pub mod lab_cmd;
pub mod plot;
pub mod plugins_cmd;
pub mod probe_cmd;
