//! Everything a plugin author implements or fills in, in one import:
//! `use talus::core::prelude::*;` (or `talus_core::prelude::*`).
//!
//! - the model traits of every category: yield criteria, layouts, contact slots, fields, spin
//!   protocols and shapes;
//! - the registry's descriptor types, for the `inventory::submit!` that names a model and its
//!   parameters;
//! - the values those traits take and return (principal stresses, regions and materials,
//!   the contact work of one pair, particles).
//!
//! A plugin crate still depends on `serde` (derive), `typetag` and `inventory` itself: their
//! macros expand to paths of those crates. `examples/plugin-template` is a complete one.

pub use crate::dem::contact::{
    CohesionModel, ContactWork, DampingModel, NormalModel, RollingModel, TangentialModel,
};
pub use crate::dem::field::Field;
pub use crate::dem::particles::{Particles, Vec3};
pub use crate::experiment::protocol::SpinProtocol;
pub use crate::layout::{BodyLayout, Material, Region};
pub use crate::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};
pub use crate::shape::Shape;
pub use crate::stress::PrincipalStresses;
pub use crate::yield_criterion::YieldCriterion;
