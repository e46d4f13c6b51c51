//! Body layouts: how a body is divided into regions with their own materials (concentric
//! shells, or a core anywhere inside).

pub mod core_shell;
pub mod homogeneous;
pub mod layers;

pub use core_shell::CoreShell;
pub use homogeneous::Homogeneous;
pub use layers::Layers;
pub mod offset_core;
pub use offset_core::OffsetCore;
