//! Finite elements for the elastic stress field of a star-shaped, spinning, self-gravitating
//! body (the lower bound of limit analysis on shapes other than the sphere).
//!
//! - [`quadrature`]: rules on the reference tetrahedron.
//! - [`tet10`]: the quadratic ten-node tetrahedron.
//! - [`body_mesh`]: a cubed-sphere mesh of the ball stretched along each ray to the surface,
//!   with a level on every region boundary.
//! - [`elasticity`]: assembly and the sparse Cholesky solve (faer) of the two load cases,
//!   self-gravity and spin.
//! - [`recovery`]: nodal and region-averaged stresses.
//! - [`vtu`]: the mesh and its fields for ParaView.
//!
//! Normalisation as in [`crate::analytic`]: lengths by the equal-volume radius R, stress by
//! π ρ² G R², body force per unit volume by π ρ² G R; Young's modulus 1. Tension positive.

pub mod body_mesh;
pub mod elasticity;
pub mod quadrature;
pub mod recovery;
pub mod tet10;
pub mod vtu;
