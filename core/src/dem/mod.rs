//! Soft-sphere DEM engine.
//!
//! - [`particles`]: particle state as struct-of-arrays.
//! - [`contact`]: the contact-law slots (normal, damping, cohesion, tangential, rolling) as
//!   trait objects, the per-contact work record, and the material-pair table.
//! - [`contact_pass`]: one chunk of candidate pairs through geometry, contact law and write-back.
//! - [`neighbor`]: Verlet pair list with a skin over a cell grid (`cell_grid`); contact
//!   history survives rebuilds.
//! - [`field`]: external fields and self-gravity (trait; plugins implement uniform, direct, tree).
//! - [`boundary`]: open space, periodic box, planar and spherical walls.
//! - [`simulation`]: the kick-drift-kick integrator with watchdogs (its per-grain kicks and
//!   drifts run as lane loops, `lanes_update`).
//! - `team` (crate-private): the persistent thread team that runs each step's parallel pass,
//!   its `Disjoint` output slices and its work-stealing claim protocol (which member does which
//!   grain block, and the work chunks' cost model: `block_schedule`).
//! - [`io`]: LAMMPS data files (`atom_style sphere`) and CSV packings.
//! - [`probe`]: the two-sphere collision probe; [`pull`]: the quasi-static pull probe
//!   (loading and unloading at imposed separation, for adhesive laws).
//! - [`stage_times`]: wall time per engine stage.
//!
//! Units are whatever the user's config uses consistently (SI or normalised); the engine never
//! assumes one. Forces on particle i from a contact with j use n̂ = (x_j − x_i)/|x_j − x_i|.

mod block_schedule;
pub mod boundary;
mod cell_grid;
pub mod config;
pub mod contact;
pub mod contact_pass;
pub mod field;
pub mod hertz_closed_form;
pub mod io;
mod lanes_update;
pub mod neighbor;
pub mod particles;
pub mod probe;
pub mod pull;
pub mod simulation;
pub mod stage_times;
pub mod step_limit;
pub(crate) mod team;
