//! # talus-core
//!
//! The physics and plumbing of talus: the plugin traits and their registry, config validation,
//! the limit analysis of a spinning, self-gravitating layered sphere and of other shapes
//! (Hirabayashi, Sánchez & Scheeres 2015, HSS15, §2 and appendix; elastic field after
//! Dobrovolskis 1982), the soft-sphere DEM engine, the spin-up experiment and the virtual
//! laboratory. Plugin authors start from [`prelude`].
//!
//! Conventions used throughout the crate:
//! - **Stress sign:** tension positive. Principal stresses are ordered σ1 ≥ σ2 ≥ σ3, so σ3 is
//!   the most compressive one.
//! - **Analytic normalisation** (HSS15's): lengths by the body radius R, spin by
//!   sqrt(π ρ G), body force per unit mass by π ρ G R, stress and cohesion by π ρ² G R², with ρ
//!   the bulk density.
//! - **Angles:** radians in the API; the CLI and config files take degrees and say so in the key
//!   name (`friction_angle_deg`).
#![warn(missing_docs)]

pub mod analytic;
pub mod config;
pub mod dem;
pub mod error;
pub mod experiment;
pub mod fem;
pub mod io;
pub mod lab;
pub mod layout;
pub mod prelude;
pub mod registry;
pub mod registry_check;
pub mod shape;
pub mod simd;
pub mod stress;
pub mod units;
pub mod yield_criterion;

pub use inventory;
