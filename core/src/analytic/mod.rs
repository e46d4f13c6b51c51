//! Limit analysis of a uniformly rotating, self-gravitating sphere made of concentric regions
//! (Hirabayashi, Sánchez & Scheeres 2015, §2 and appendix A).
//!
//! Normalisation (HSS15's): lengths by R, spin by sqrt(π ρ G), body force per unit mass by
//! π ρ G R, stress and cohesion by π ρ² G R². Tension positive. Spin about +z.
//!
//! - [`elastic`]: the elastic stress field (after Dobrovolskis 1982), *with HSS15's typos
//!   corrected* (see the module docs and the README's notes).
//! - [`bounds`]: per region, the lower bound (elastic yield of the most sensitive element: the
//!   HSS15's "highest cohesion") and the upper bound (yield of the region-averaged stress,
//!   Holsapple 2008: HSS15's "lowest cohesion").
//! - [`critical_spin`]: for a given cohesion, the smallest spin at which each bound is reached.
//! - [`shape_field`], [`shape_bounds`]: the same for a body of any star-shaped
//!   [`crate::shape::Shape`], from a finite-element field ([`crate::fem`]).
//! - [`study`]: a whole limit-analysis study (layout, criterion, parameters) read from TOML.

pub mod bounds;
pub mod critical_spin;
pub mod elastic;
pub mod ellipsoid_elastic;
pub mod shape_bounds;
pub mod shape_field;
pub mod study;

/// Spin at which a loose grain on the equator of a sphere is lofted, sqrt(4/3) (normalised).
pub const LOFTING_SPIN: f64 = 1.154_700_538_379_251_5;
/// Spin at which a grain leaving the equator escapes to infinity, sqrt(8/3) (normalised).
pub const ESCAPE_SPIN: f64 = 1.632_993_161_855_452;

/// HSS15's SSDEM peak spins (Hirabayashi, Sánchez & Scheeres 2015, §4.2 and Fig. 4):
/// (core radius, peak normalised spin) for shell cohesion 0.1 and core cohesion 0.5.
pub const SEED_SSDEM_PEAKS: [(f64, f64); 6] = [
    (0.0, 1.13),
    (0.5, 1.16),
    (0.6, 1.18),
    (0.7, 1.21),
    (0.8, 1.27),
    (0.9, 1.33),
];
