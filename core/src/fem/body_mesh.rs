//! A quadratic tetrahedral mesh of a star-shaped body: a cube grid mapped onto the ball,
//! then stretched along each ray to the surface.
//!
//! The cube [−1, 1]³ is cut into (2L)³ cells and each cell into the six tetrahedra of
//! Freudenthal's (Kuhn's) triangulation, which is conforming across cells; with the mid-edge
//! nodes the nodes are exactly the points of the grid of half-cells, (4L + 1)³ of them.
//! A grid point q with ∞-norm level s has the level fraction t(s) and the direction û of
//! w = (tan(π qᵢ / 4s)) (the equiangular cubed sphere: the cube's shells become spheres of
//! nearly uniform cells). The direction is warped by the body's rough semi-axes W,
//! d = W û / |W û|, and the node placed at x = ρ(t, d) · d, with ρ the distance along d
//! of the level t ([`RayMap`]: for regions that are scaled copies of the surface
//! ρ = t · r(d), r the shape's [`crate::shape::Shape::surface_radius`]). For an ellipsoid
//! with W its semi-axes the map is the affine x = t W û, which never folds an element
//! however elongated the body. Levels t₀ = 0 < … < t_L = 1 are placed so that every region
//! boundary of a layout is a level, and every element lies in one region.

/// How the ball's grid is laid onto the body: the direction warp and the distance along
/// each ray at each level fraction.
pub struct RayMap<'a> {
    /// The body's rough semi-axes along x, y, z (any scale): the cubed sphere's direction û
    /// becomes W û / |W û|. `[1, 1, 1]` leaves the directions as they are.
    pub warp: [f64; 3],
    /// The distance from the centre along the unit direction d at level fraction t ∈ (0, 1]
    /// (normalised), increasing in t; `Err` says why there is none.
    pub radius: &'a (dyn Fn(f64, [f64; 3]) -> Result<f64, String> + Sync),
}

impl RayMap<'_> {
    /// Where grid direction `u` at level fraction `t` lands.
    fn place(&self, t: f64, u: [f64; 3]) -> Result<[f64; 3], String> {
        let w = [0, 1, 2].map(|k| self.warp[k] * u[k]);
        let n = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let d = w.map(|c| c / n);
        let r = (self.radius)(t, d)?;
        if r.is_finite() && r > 0.0 {
            Ok(d.map(|c| c * r))
        } else {
            Err(format!(
                "no surface along the ray ({:.4}, {:.4}, {:.4})",
                d[0], d[1], d[2]
            ))
        }
    }
}

/// The mesh: node positions (normalised), ten-node elements, each element's region.
#[derive(Debug, Clone)]
pub struct BodyMesh {
    /// Node positions (normalised by the equal-volume radius).
    pub nodes: Vec<[f64; 3]>,
    /// The level fraction t of each node (0 at the centre, 1 on the surface; a region
    /// boundary at radius fraction b is the level t = b).
    pub node_fraction: Vec<f64>,
    /// Elements, ten node indices each in [`super::tet10`] order.
    pub elements: Vec<[u32; 10]>,
    /// The region index of each element (into the boundaries the mesh was built with).
    pub element_region: Vec<usize>,
    /// Level radii t₀ = 0 < … < t_L = 1.
    pub levels: Vec<f64>,
}

/// Level radii for regions with outer radius fractions `boundaries` (increasing, the last
/// 1), about `resolution` levels in all, each region at least one; and the region of each
/// level 1..=L.
pub fn level_radii(boundaries: &[f64], resolution: usize) -> (Vec<f64>, Vec<usize>) {
    let mut levels = vec![0.0];
    let mut region_of_level = Vec::new();
    let mut inner = 0.0;
    for (r, &outer) in boundaries.iter().enumerate() {
        let count = ((outer - inner) * resolution as f64).round().max(1.0) as usize;
        for j in 1..=count {
            levels.push(inner + (outer - inner) * j as f64 / count as f64);
            region_of_level.push(r);
        }
        inner = outer;
    }
    (levels, region_of_level)
}

/// Index of doubled-grid point `q` (each coordinate in [−2L, 2L]) in a grid of side `d`.
fn grid_index(q: [i64; 3], half: i64, d: i64) -> u32 {
    ((q[0] + half) + d * ((q[1] + half) + d * (q[2] + half))) as u32
}

/// The radius fraction and unit direction of doubled-grid point `q`.
fn place(q: [i64; 3], levels: &[f64]) -> (f64, [f64; 3]) {
    let h = q.iter().map(|c| c.abs()).max().unwrap_or(0);
    if h == 0 {
        return (0.0, [1.0, 0.0, 0.0]);
    }
    let t = if h % 2 == 0 {
        levels[(h / 2) as usize]
    } else {
        0.5 * (levels[(h / 2) as usize] + levels[(h / 2 + 1) as usize])
    };
    let w = q.map(|c| (std::f64::consts::FRAC_PI_4 * c as f64 / h as f64).tan());
    let n = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    (t, w.map(|c| c / n))
}

/// Build the mesh with level radii `levels` (from [`level_radii`]) and `region_of_level`,
/// laid onto the body by `rays`. `Err` if some ray has no distance.
pub fn build(levels: &[f64], region_of_level: &[usize], rays: &RayMap) -> Result<BodyMesh, String> {
    use rayon::prelude::*;
    let l = (levels.len() - 1) as i64;
    let half = 2 * l;
    let d = 4 * l + 1;
    let placed: Vec<Result<([f64; 3], f64), String>> = (0..d * d * d)
        .into_par_iter()
        .map(|i| {
            let q = [i % d - half, (i / d) % d - half, i / (d * d) - half];
            let (t, u) = place(q, levels);
            if t == 0.0 {
                return Ok(([0.0; 3], 0.0));
            }
            Ok((rays.place(t, u)?, t))
        })
        .collect();
    let mut nodes = Vec::with_capacity(placed.len());
    let mut node_fraction = Vec::with_capacity(placed.len());
    for p in placed {
        let (x, t) = p?;
        nodes.push(x);
        node_fraction.push(t);
    }
    let (elements, element_region) = freudenthal_elements(l, region_of_level);
    Ok(BodyMesh {
        nodes,
        node_fraction,
        elements,
        element_region,
        levels: levels.to_vec(),
    })
}

/// The ray map of the unit ball: no warp, ρ = t.
#[cfg(test)]
pub(crate) fn unit_ball() -> RayMap<'static> {
    RayMap {
        warp: [1.0; 3],
        radius: &|t, _| Ok(t),
    }
}

/// The six tetrahedra of every cell, positively oriented in cube coordinates, with their
/// mid-edge nodes, and the region of each (that of its outermost level).
///
/// Each octant uses Freudenthal's triangulation mirrored into it (its paths run from a
/// cell's corner nearest the centre to the farthest), which stays conforming across the
/// coordinate planes. Then every tetrahedron lies within one pyramid |xᵢ| ≥ |xⱼ| of the
/// cubed sphere and within one level band, where the map to the body is smooth: a
/// tetrahedron straddling a pyramid's edge would bend there, and its quadratic map fold.
fn freudenthal_elements(l: i64, region_of_level: &[usize]) -> (Vec<[u32; 10]>, Vec<usize>) {
    const PERMUTATIONS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let (half, d) = (2 * l, 4 * l + 1);
    let cells = 2 * l;
    let mut elements = Vec::with_capacity((cells * cells * cells * 6) as usize);
    let mut regions = Vec::with_capacity(elements.capacity());
    for cz in 0..cells {
        for cy in 0..cells {
            for cx in 0..cells {
                let corner = [cx, cy, cz].map(|c| 2 * c - half);
                // walk from the cell's corner nearest the centre outward
                let outward = corner.map(|c| if c >= 0 { 2 } else { -2 });
                let inner = [0, 1, 2].map(|k| {
                    if outward[k] > 0 {
                        corner[k]
                    } else {
                        corner[k] + 2
                    }
                });
                for perm in PERMUTATIONS {
                    let mut v = [inner; 4];
                    for k in 0..3 {
                        v[k + 1] = v[k];
                        v[k + 1][perm[k]] += outward[perm[k]];
                    }
                    if orientation(&v) < 0 {
                        v.swap(2, 3);
                    }
                    let mut element = [0u32; 10];
                    for (a, q) in v.iter().enumerate() {
                        element[a] = grid_index(*q, half, d);
                    }
                    for (e, [i, j]) in super::tet10::EDGES.iter().enumerate() {
                        let mid = [0, 1, 2].map(|k| (v[*i][k] + v[*j][k]) / 2);
                        element[4 + e] = grid_index(mid, half, d);
                    }
                    let level = v
                        .iter()
                        .map(|q| q.iter().map(|c| c.abs()).max().unwrap_or(0))
                        .max()
                        .unwrap_or(0)
                        / 2;
                    elements.push(element);
                    regions.push(region_of_level[(level.max(1) - 1) as usize]);
                }
            }
        }
    }
    (elements, regions)
}

impl BodyMesh {
    /// The grid's half-width 2L: grid points q have coordinates in [−2L, 2L] (the cells'
    /// corners at even q, the mid-edge nodes at odd ones).
    pub fn grid_half(&self) -> i64 {
        2 * (self.levels.len() as i64 - 1)
    }

    /// The node at grid point `q` (each coordinate in [−2L, 2L]). The grid's coordinate
    /// planes are the body's: the nodes with q_y = 0 lie on y = 0, those with q_z = 0 on z = 0.
    pub fn grid_node(&self, q: [i64; 3]) -> usize {
        let half = self.grid_half();
        grid_index(q, half, 2 * half + 1) as usize
    }

    /// The nodes in a nested-dissection order of the grid (George 1973): the box of grid
    /// points is cut by a plane of nodes on a cell boundary across its longest side, each
    /// half ordered the same way, the plane last. No element joins the two halves, so a
    /// Cholesky factor in this order fills in only within the separators: on a 3-D grid of
    /// n nodes, O(n^{4/3}) entries against the O(n^{5/3}) of a banded order.
    pub fn nested_dissection(&self) -> Vec<u32> {
        let d = 4 * (self.levels.len() - 1) + 1;
        let mut order = Vec::with_capacity(self.nodes.len());
        dissect([0; 3], [d; 3], d, &mut order);
        order
    }
}

/// Append the nodes of the grid box `lo ≤ i < hi` (side `d`) in nested-dissection order.
fn dissect(lo: [usize; 3], hi: [usize; 3], d: usize, order: &mut Vec<u32>) {
    let extent = [0, 1, 2].map(|k| hi[k] - lo[k]);
    let k = (0..3).max_by_key(|&k| extent[k]).unwrap_or(0);
    // an even index (a cell boundary) with nodes on both sides
    let mid = lo[k] + extent[k] / 2;
    let cut = [mid, mid + 1, mid.saturating_sub(1)]
        .into_iter()
        .find(|&s| s % 2 == 0 && s > lo[k] && s + 1 < hi[k]);
    let Some(s) = cut.filter(|_| extent.iter().product::<usize>() > 64) else {
        push_box(lo, hi, d, order);
        return;
    };
    let (mut left_hi, mut right_lo) = (hi, lo);
    left_hi[k] = s;
    right_lo[k] = s + 1;
    dissect(lo, left_hi, d, order);
    dissect(right_lo, hi, d, order);
    let (mut plane_lo, mut plane_hi) = (lo, hi);
    plane_lo[k] = s;
    plane_hi[k] = s + 1;
    push_box(plane_lo, plane_hi, d, order);
}

/// Append the nodes of the grid box `lo ≤ i < hi` in index order.
fn push_box(lo: [usize; 3], hi: [usize; 3], d: usize, order: &mut Vec<u32>) {
    for z in lo[2]..hi[2] {
        for y in lo[1]..hi[1] {
            for x in lo[0]..hi[0] {
                order.push((x + d * (y + d * z)) as u32);
            }
        }
    }
}

/// Sign of the volume of the tetrahedron with vertices `v` (grid coordinates).
fn orientation(v: &[[i64; 3]; 4]) -> i64 {
    let e = [1, 2, 3].map(|k| [0, 1, 2].map(|c| v[k][c] - v[0][c]));
    let det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1])
        - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0])
        + e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    det.signum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_dissection_orders_every_node_once() {
        let (levels, regions) = level_radii(&[1.0], 5);
        let mesh = build(&levels, &regions, &unit_ball()).unwrap();
        let mut order = mesh.nested_dissection();
        assert_eq!(order.len(), mesh.nodes.len());
        order.sort_unstable();
        order.dedup();
        assert_eq!(order.len(), mesh.nodes.len());
    }

    #[test]
    fn levels_hit_every_region_boundary() {
        let (levels, regions) = level_radii(&[0.5, 1.0], 8);
        assert_eq!(levels.len(), 9);
        assert!((levels[4] - 0.5).abs() < 1e-15 && levels[8] == 1.0);
        assert_eq!(regions, vec![0, 0, 0, 0, 1, 1, 1, 1]);
        let (levels, _) = level_radii(&[0.05, 1.0], 4);
        assert_eq!(levels.len(), 6, "a thin core still gets a level");
    }

    #[test]
    fn the_ball_mesh_is_conforming_and_fills_the_ball() {
        let (levels, regions) = level_radii(&[1.0], 3);
        let mesh = build(&levels, &regions, &unit_ball()).unwrap();
        assert_eq!(mesh.nodes.len(), 13usize.pow(3));
        assert_eq!(mesh.elements.len(), 6 * 6usize.pow(3));
        // every face of an element is shared by exactly one other, or lies on the sphere
        let mut faces = std::collections::HashMap::new();
        for e in &mesh.elements {
            for f in [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]] {
                let mut key = f.map(|k| e[k]);
                key.sort_unstable();
                *faces.entry(key).or_insert(0) += 1;
            }
        }
        for (key, count) in faces {
            let on_surface = key.iter().all(|&n| {
                let x = mesh.nodes[n as usize];
                ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() - 1.0).abs() < 1e-12
            });
            assert!(count == 2 || (count == 1 && on_surface), "{key:?}: {count}");
        }
    }
}
