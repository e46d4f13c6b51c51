//! The rubble-pile spin-up experiment of HSS15 (§3, §4.2), built on the DEM engine:
//!
//! - [`scaling`]: the normalised unit system (R = 1, ρ_bulk = 1, π G ρ_bulk = 1), contact
//!   stiffness from a target static overlap, time step, and the interparticle-to-bulk cohesion
//!   mapping (Rumpf).
//! - [`measure`]: bound aggregate, spin I⁻¹L, inertia, DEEVE, porosity, coordination, lofted
//!   and escaped grains, Love-Weber average stress per region.
//! - [`builder`]: gravitational collapse of a random cloud, compaction by a shrinking spherical
//!   wall, settling.
//! - [`protocol`]: the spin-up protocol extension point.
//! - [`calibration`]: a lab-measured c(σ_yy), φ(σ_yy) for `[cohesion] mapping = "calibrated"`
//!   and for judging runs with the measured strength.
//! - [`judge`]: the configured yield criteria side by side (demands, analytic bounds).
//! - [`preflight`]: the checks `check` and `run` share, before any work starts.
//! - [`config`], [`contact_spec`], [`run`]: an experiment from TOML (its contact law as slot
//!   tables or their shorthand), its runs, checkpoints and outputs.

pub mod builder;
pub mod calibration;
pub mod config;
pub mod contact_spec;
pub mod judge;
pub mod measure;
pub mod preflight;
pub mod protocol;
pub mod run;
pub mod scaling;
pub mod sections;
pub mod timing;
