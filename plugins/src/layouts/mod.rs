//! Body layouts: how a body is divided into concentric regions with their own materials.

pub mod core_shell;
pub mod homogeneous;
pub mod layers;

pub use core_shell::CoreShell;
pub use homogeneous::Homogeneous;
pub use layers::Layers;
