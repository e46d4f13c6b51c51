//! The elastic stress field of a spinning, self-gravitating body of any star-shaped
//! [`Shape`], by finite elements ([`crate::fem`]). Its regions are bounded by the layout's
//! radius fractions b: an interior boundary is the core shape (a second [`Shape`], e.g. a
//! sphere, or by default the body's own surface) scaled by b, the last the body's surface.
//!
//! The field is linear in the loads, so it is solved once for self-gravity and once for the
//! centrifugal force per unit Ω²: σ(Ω) = σ_g + Ω² σ_c at every spin.

use crate::fem::body_mesh::{BodyMesh, RayMap, build, level_radii};
use crate::fem::elasticity::solve;
use crate::fem::recovery::{RegionStress, Voigt, region_stresses};
use crate::layout::{BodyLayout, Region};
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
    /// The level fraction t (0 = the centre, 1 = the surface): a region boundary at radius
    /// fraction b is the level t = b, and with no core shape the point lies on the surface
    /// scaled by t.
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
    /// Whether the regions were assigned element by element from a layout that is not
    /// concentric ([`ShapeField::solve_by_element`]): such a region has no HSS15 point, and
    /// its lower bound is the largest demand over its nodes.
    pub by_element: bool,
    /// Number of unknowns solved for.
    pub unknowns: usize,
    /// Relative net force and torque removed from the discrete gravity and spin loads.
    pub imbalance: [f64; 2],
}

impl ShapeField {
    /// Mesh `shape` with about `resolution` levels (region boundaries of `regions` on
    /// levels, interior ones on `core` scaled by their radius fraction, or on scaled copies
    /// of the surface without one), solve with Poisson's ratio `poisson_ratio`. `Err` is a
    /// message for the user.
    pub fn solve(
        shape: &dyn Shape,
        core: Option<&dyn Shape>,
        regions: &[Region],
        poisson_ratio: f64,
        resolution: usize,
    ) -> Result<Self, String> {
        Self::solve_reporting(shape, core, regions, poisson_ratio, resolution, &|_, _| {})
    }

    /// [`ShapeField::solve`], calling `progress(done, total)` as the self-gravity of the
    /// mesh's nodes is evaluated (the long part for a shape model of many faces: its cost is
    /// nodes × faces), from any thread.
    pub fn solve_reporting(
        shape: &dyn Shape,
        core: Option<&dyn Shape>,
        regions: &[Region],
        poisson_ratio: f64,
        resolution: usize,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self, String> {
        let boundaries: Vec<f64> = regions.iter().map(|r| r.outer_radius).collect();
        let mesh = Self::mesh(shape, core, &boundaries, resolution)?;
        Self::solve_mesh(shape, mesh, regions, poisson_ratio, resolution, progress)
    }

    /// The field of `shape` for a layout that is not concentric: the mesh is laid out for
    /// the body alone and each element takes the region `layout` gives its centroid
    /// (normalised by the equal-volume radius). A region no element falls in is an error.
    pub fn solve_by_element(
        shape: &dyn Shape,
        layout: &dyn BodyLayout,
        poisson_ratio: f64,
        resolution: usize,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self, String> {
        let regions = layout.regions();
        let mut mesh = Self::mesh(shape, None, &[1.0], resolution)?;
        let mut count = vec![0usize; regions.len()];
        for (e, nodes) in mesh.elements.iter().enumerate() {
            let mut c = [0.0; 3];
            for &n in &nodes[..4] {
                for (ck, xk) in c.iter_mut().zip(mesh.nodes[n as usize]) {
                    *ck += 0.25 * xk;
                }
            }
            let k = layout.region_at(c);
            if k >= regions.len() {
                return Err(format!(
                    "the layout put the point {c:?} in region {k} of {}",
                    regions.len()
                ));
            }
            mesh.element_region[e] = k;
            count[k] += 1;
        }
        if let Some(k) = count.iter().position(|&c| c == 0) {
            return Err(format!(
                "region \"{}\" of the layout holds no finite element at resolution \
                 {resolution}: raise the resolution or enlarge the region",
                regions[k].name
            ));
        }
        let mut field =
            Self::solve_mesh(shape, mesh, &regions, poisson_ratio, resolution, progress)?;
        field.by_element = true;
        Ok(field)
    }

    /// The mesh of `shape` with region boundaries at level fractions `boundaries`.
    fn mesh(
        shape: &dyn Shape,
        core: Option<&dyn Shape>,
        boundaries: &[f64],
        resolution: usize,
    ) -> Result<BodyMesh, String> {
        shape
            .radial_surface_check()
            .map_err(|m| format!("{}: {m}", shape.label()))?;
        if let Some(c) = core {
            c.radial_surface_check()
                .map_err(|m| format!("core shape {}: {m}", c.label()))?;
        }
        let (levels, region_of_level) = level_radii(boundaries, resolution);
        let radius = |t: f64, d: [f64; 3]| ray_radius(shape, core, boundaries, t, d);
        let rays = RayMap {
            warp: shape.mesh_warp(),
            radius: &radius,
        };
        build(&levels, &region_of_level, &rays)
    }

    /// Solve both load cases on `mesh` and recover each region's stresses.
    fn solve_mesh(
        shape: &dyn Shape,
        mesh: BodyMesh,
        regions: &[Region],
        poisson_ratio: f64,
        resolution: usize,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Self, String> {
        let node_gravity = node_gravity(shape, &mesh, progress)?;
        let u = solve(&mesh, poisson_ratio, &node_gravity).map_err(|m| {
            format!(
                "{m}: the mesh at resolution {resolution} does not resolve {}; raise the \
                 resolution, or the body is too far from its warp ellipsoid (semi-axes \
                 {:.3?}) for a mesh laid along rays",
                shape.label(),
                shape.mesh_warp()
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
            by_element: false,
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

    /// The index (into region `region`'s nodes) of HSS15's point of the region: the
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

/// The distance along the unit direction `d` at level fraction `t`: linear in t between the
/// region boundaries at fractions `boundaries` (the last 1, on the body's surface; interior
/// ones on `core` or the surface, scaled by their fraction). `Err` if a surface has no
/// distance along `d`, or an interior boundary does not lie strictly inside the next.
fn ray_radius(
    shape: &dyn Shape,
    core: Option<&dyn Shape>,
    boundaries: &[f64],
    t: f64,
    d: [f64; 3],
) -> Result<f64, String> {
    let along = |s: &dyn Shape, what: &str| {
        s.surface_radius(d)
            .filter(|r| r.is_finite() && *r > 0.0)
            .ok_or_else(|| {
                format!(
                    "{what} {} has no surface along the ray ({:.4}, {:.4}, {:.4})",
                    s.label(),
                    d[0],
                    d[1],
                    d[2]
                )
            })
    };
    let surface = along(shape, "the body")?;
    let (mut inner_t, mut inner_r) = (0.0, 0.0);
    for (i, &b) in boundaries.iter().enumerate() {
        let last = i + 1 == boundaries.len();
        let r = match (last, core) {
            (true, _) => surface,
            (false, None) => b * surface,
            (false, Some(c)) => b * along(c, "the core shape")?,
        };
        if r <= inner_r || (!last && r >= surface) {
            return Err(format!(
                "the region boundary at radius fraction {b} of core shape {} does not lie \
                 strictly between its neighbours along the ray ({:.4}, {:.4}, {:.4}): make \
                 the core smaller or the body's surface reach beyond it everywhere",
                core.map_or(shape.label(), |c| c.label()),
                d[0],
                d[1],
                d[2]
            ));
        }
        if t <= b || last {
            return Ok(inner_r + (t - inner_t) / (b - inner_t) * (r - inner_r));
        }
        (inner_t, inner_r) = (b, r);
    }
    Err("a layout has at least one region".into())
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
fn node_gravity(
    shape: &dyn Shape,
    mesh: &BodyMesh,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<[f64; 3]>, String> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let (done, total) = (AtomicUsize::new(0), mesh.nodes.len());
    let every = (total / 200).max(1);
    mesh.nodes
        .par_iter()
        .map(|&x| {
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if k.is_multiple_of(every) || k == total {
                progress(k, total);
            }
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
