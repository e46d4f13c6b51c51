//! # talus
//!
//! Granular physics of rubble-pile asteroids: limit analysis of a spinning self-gravitating
//! layered sphere, the soft-sphere DEM spin-up experiment, and the virtual laboratory. This
//! root package holds the `talus` command line ([`cli::main`], also the entry point of a user's
//! binary with its own plugins) and re-exports the crates:
//!
//! - [`core`] (`talus-core`): traits, registry, config plumbing, the analytic model, the DEM
//!   engine, the experiment and the lab;
//! - [`plugins`] (`talus-plugins`): the shipped criteria, layouts, contact slots, fields and
//!   protocols.
#![warn(missing_docs)]

pub use talus_core as core;
pub use talus_plugins as plugins;

pub mod analytic_cmd;
pub mod bed;
pub mod cli;
pub mod demand_maps;
pub mod experiment_cmd;
pub mod figures;
pub mod halo;
pub mod jobs;
pub mod lab_cmd;
pub mod lab_plots;
pub mod plot;
pub mod plugins_cmd;
pub mod probe_cmd;
pub mod ranks;
pub mod shape_cmd;
pub mod spin_limits;
