//! The elastic stress field of a spinning, self-gravitating body of any star-shaped
//! [`Shape`], by finite elements ([`crate::fem`]); its regions are scaled copies of the
//! surface at the layout's radius fractions.
//!
//! The field is linear in the loads, so it is solved once for self-gravity and once for the
//! centrifugal force per unit Ω²: σ(Ω) = σ_g + Ω² σ_c at every spin.

use crate::fem::body_mesh::{BodyMesh, build, level_radii};
use crate::fem::elasticity::solve;
use crate::fem::recovery::{RegionStress, Voigt, region_stresses};
use crate::layout::Region;
use crate::shape::Shape;
use crate::stress::PrincipalStresses;
use nalgebra::Matrix3;

/// Allowed finite-element resolutions (levels from the centre to the surface).
pub const RESOLUTION_RANGE: crate::registry::ParamKind =
    crate::registry::ParamKind::closed(2.0, 24.0);
/// The default resolution: 8 levels, about 1.1 × 10⁵ unknowns.
pub const DEFAULT_RESOLUTION: usize = 8;

/// A point of the body: its position, the scaled copy of the surface it lies on, its
/// latitude.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ShapePoint {
    /// Position (normalised by the equal-volume radius; spin about +z).
    pub position: [f64; 3],
    /// The radius fraction t: the point lies on the surface scaled by t (0 = the centre,
    /// 1 = the surface); the layout's region radii are such fractions.
    pub radius_fraction: f64,
    /// Latitude in degrees (0 at the equator, 90 at the +z pole).
    pub latitude_deg: f64,
}

/// The solved field: the mesh, per region the nodal and averaged stresses of both cases.
#[derive(Debug, Clone)]
pub struct ShapeField {
    /// The mesh.
    pub mesh: BodyMesh,
    /// The layout's regions (radius fractions of the surface), innermost first.
    pub regions: Vec<Region>,
    /// Per region: stresses under self-gravity.
    pub gravity: Vec<RegionStress>,
    /// Per region: stresses under the centrifugal force per unit Ω².
    pub spin: Vec<RegionStress>,
    /// Number of unknowns solved for.
    pub unknowns: usize,
    /// Relative net force and torque removed from the discrete gravity and spin loads.
    pub imbalance: [f64; 2],
}

impl ShapeField {
    /// Mesh `shape` with about `resolution` levels (region boundaries of `regions` on
    /// levels), solve with Poisson's ratio `poisson_ratio`. `Err` is a message for the user.
    pub fn solve(
        shape: &dyn Shape,
        regions: &[Region],
        poisson_ratio: f64,
        resolution: usize,
    ) -> Result<Self, String> {
        shape
            .radial_surface_check()
            .map_err(|m| format!("{}: {m}", shape.label()))?;
        let boundaries: Vec<f64> = regions.iter().map(|r| r.outer_radius).collect();
        let (levels, region_of_level) = level_radii(&boundaries, resolution);
        let mesh = build(&levels, &region_of_level, &|u| shape.surface_radius(u))
            .map_err(|m| format!("{}: {m}", shape.label()))?;
        let node_gravity = node_gravity(shape, &mesh)?;
        let u = solve(&mesh, poisson_ratio, &node_gravity).map_err(|m| {
            format!(
                "{m}: the mesh at resolution {resolution} does not resolve {}; raise the \
                 resolution, or the body is too elongated for a mesh stretched along rays \
                 (ellipsoids with an axis ratio below about 0.3 fold it at any resolution)",
                shape.label()
            )
        })?;
        if u.imbalance.iter().any(|i| i.is_nan() || i.abs() >= 0.05) {
            return Err(format!(
                "the discrete loads of {} are out of balance by {:.1e} (gravity) and {:.1e} \
                 (spin) of their size: is the spin axis through the centroid? raise the \
                 resolution",
                shape.label(),
                u.imbalance[0],
                u.imbalance[1]
            ));
        }
        let gravity = region_stresses(&mesh, &u.gravity, poisson_ratio, regions.len());
        let spin = region_stresses(&mesh, &u.spin, poisson_ratio, regions.len());
        Ok(Self {
            unknowns: 3 * mesh.nodes.len() - 6,
            mesh,
            regions: regions.to_vec(),
            gravity,
            spin,
            imbalance: u.imbalance,
        })
    }

    /// The stress tensor (Voigt) at the `k`-th node of region `region`, at spin `spin`.
    pub fn nodal_voigt(&self, region: usize, k: usize, spin: f64) -> Voigt {
        combine(
            &self.gravity[region].nodal[k],
            &self.spin[region].nodal[k],
            spin,
        )
    }

    /// Principal stresses at the `k`-th node of region `region`, at spin `spin`.
    pub fn nodal_principal(&self, region: usize, k: usize, spin: f64) -> PrincipalStresses {
        principal(&self.nodal_voigt(region, k, spin))
    }

    /// The volume-averaged stress tensor of region `region` at spin `spin`.
    pub fn average_voigt(&self, region: usize, spin: f64) -> Voigt {
        combine(
            &self.gravity[region].average,
            &self.spin[region].average,
            spin,
        )
    }

    /// Where the `k`-th node of region `region` is.
    pub fn location(&self, region: usize, k: usize) -> ShapePoint {
        let node = self.gravity[region].nodes[k] as usize;
        let x = self.mesh.nodes[node];
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        ShapePoint {
            position: x,
            radius_fraction: self.mesh.node_fraction[node],
            latitude_deg: if r > 0.0 {
                (x[2] / r).asin().to_degrees()
            } else {
                0.0
            },
        }
    }

    /// The index (into region `region`'s nodes) of the seed's point of the region: the
    /// node on its inner boundary on the +x axis (the inner equatorial point), or the
    /// centre of a solid region.
    pub fn seed_node(&self, region: usize) -> usize {
        let inner = self.regions[region].inner_radius;
        let nodes = &self.gravity[region].nodes;
        (0..nodes.len())
            .min_by(|&a, &b| {
                let score = |k: usize| {
                    let n = nodes[k] as usize;
                    let x = self.mesh.nodes[n];
                    let off_axis = x[1].abs() + x[2].abs() + (x[0].min(0.0)).abs();
                    (self.mesh.node_fraction[n] - inner).abs() * 10.0 + off_axis
                };
                score(a).total_cmp(&score(b))
            })
            .expect("a region has nodes")
    }
}

fn combine(gravity: &Voigt, spin: &Voigt, w: f64) -> Voigt {
    [0, 1, 2, 3, 4, 5].map(|c| gravity[c] + w * w * spin[c])
}

/// The principal values of a Voigt stress.
pub fn principal(s: &Voigt) -> PrincipalStresses {
    PrincipalStresses::of(&Matrix3::new(
        s[0], s[5], s[4], s[5], s[1], s[3], s[4], s[3], s[2],
    ))
}

/// The shape's self-gravity at every node, or the reason it cannot be had.
fn node_gravity(shape: &dyn Shape, mesh: &BodyMesh) -> Result<Vec<[f64; 3]>, String> {
    use rayon::prelude::*;
    mesh.nodes
        .par_iter()
        .map(|&x| {
            let g = shape
                .gravity(x)
                .ok_or_else(|| format!("{} cannot compute its self-gravity", shape.label()))?;
            if g.iter().all(|c| c.is_finite()) {
                Ok(g)
            } else {
                Err(format!(
                    "the self-gravity of {} is not finite at ({:.4}, {:.4}, {:.4})",
                    shape.label(),
                    x[0],
                    x[1],
                    x[2]
                ))
            }
        })
        .collect()
}
