//! Body shapes for limit analysis: the sphere, the triaxial ellipsoid and closed triangle
//! meshes (with the polyhedron gravity and the OBJ reader they use).

pub mod ellipsoid;
pub mod mesh;
pub mod obj;
pub mod polyhedron;
pub mod sphere;

pub use ellipsoid::Ellipsoid;
pub use mesh::Mesh;
pub use sphere::Sphere;
