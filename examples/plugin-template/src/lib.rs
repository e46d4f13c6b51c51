//! Four plugins written outside talus, one file each, registered with typetag and inventory:
//!
//! - [`lade_duncan`]: the Lade-Duncan yield criterion (yield function only; talus finds the
//!   cohesion at yield by root finding);
//! - [`effective_radius`]: a contact cohesion F_c = 4π R*² σ_yy (the `cohesion` slot), whose
//!   `tensile_strength` an experiment fills from each layout region;
//! - [`linear_profile`]: a body layout of N equal-thickness layers whose cohesion falls
//!   linearly from the centre to the surface;
//! - [`hemispheres`]: a layout that is not concentric (two hemispheres of different
//!   materials), placing its regions by position.
//!
//! A binary that names this crate (`use talus_plugin_template as _;`) has them in its registry.

pub mod effective_radius;
pub mod hemispheres;
pub mod lade_duncan;
pub mod linear_profile;
