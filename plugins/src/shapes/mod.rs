//! Body shapes for limit analysis: the sphere and the triaxial ellipsoid.

pub mod ellipsoid;
pub mod sphere;

pub use ellipsoid::Ellipsoid;
pub use sphere::Sphere;
