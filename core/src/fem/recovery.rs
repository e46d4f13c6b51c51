//! Stresses from the displacements: at the nodes (each element's own value at its ten nodes,
//! averaged over the elements of one region that share the node) and averaged over each
//! region's volume. Voigt order (xx, yy, zz, yz, xz, xy), tension positive.

use super::body_mesh::BodyMesh;
use super::elasticity::{element_gradients, lame};
use super::quadrature::TetRule;
use super::tet10::node_coordinates;

/// A stress tensor in Voigt order (xx, yy, zz, yz, xz, xy).
pub type Voigt = [f64; 6];

/// The stress of displacement field `u` (3 per node) in element `e` at reference point `p`,
/// with Lamé constants (λ, μ); also the Jacobian determinant there.
pub fn element_stress(
    mesh: &BodyMesh,
    u: &[f64],
    e: usize,
    p: [f64; 3],
    (lambda, mu): (f64, f64),
) -> (Voigt, f64) {
    let (g, det) = element_gradients(mesh, e, p);
    let mut h = [[0.0; 3]; 3]; // ∂uᵢ/∂xⱼ
    for (a, &node) in mesh.elements[e].iter().enumerate() {
        for i in 0..3 {
            let ua = u[3 * node as usize + i];
            for j in 0..3 {
                h[i][j] += ua * g[a][j];
            }
        }
    }
    let trace = h[0][0] + h[1][1] + h[2][2];
    let s = |i: usize, j: usize| mu * (h[i][j] + h[j][i]);
    (
        [
            lambda * trace + s(0, 0),
            lambda * trace + s(1, 1),
            lambda * trace + s(2, 2),
            s(1, 2),
            s(0, 2),
            s(0, 1),
        ],
        det,
    )
}

/// The stresses of one region at its nodes, and its volume average.
#[derive(Debug, Clone)]
pub struct RegionStress {
    /// The nodes of the region's elements.
    pub nodes: Vec<u32>,
    /// The averaged nodal stress at each of `nodes`.
    pub nodal: Vec<Voigt>,
    /// The volume-averaged stress of the region.
    pub average: Voigt,
    /// The region's volume (normalised; the whole body's is 4π/3 up to the meshing error).
    pub volume: f64,
}

/// Nodal and averaged stresses of displacement field `u` in each of `regions` regions.
pub fn region_stresses(mesh: &BodyMesh, u: &[f64], nu: f64, regions: usize) -> Vec<RegionStress> {
    let lame = lame(nu);
    let n = mesh.nodes.len();
    let refs = node_coordinates();
    let rule = TetRule::conical(3);
    let mut sums = vec![[0.0; 6]; regions * n];
    let mut counts = vec![0u32; regions * n];
    let mut integral = vec![[0.0; 6]; regions];
    let mut volume = vec![0.0; regions];
    for (e, nodes) in mesh.elements.iter().enumerate() {
        let r = mesh.element_region[e];
        for (a, &node) in nodes.iter().enumerate() {
            let (s, _) = element_stress(mesh, u, e, refs[a], lame);
            let slot = r * n + node as usize;
            for c in 0..6 {
                sums[slot][c] += s[c];
            }
            counts[slot] += 1;
        }
        for (p, w) in rule.points.iter().zip(&rule.weights) {
            let (s, det) = element_stress(mesh, u, e, *p, lame);
            for c in 0..6 {
                integral[r][c] += w * det * s[c];
            }
            volume[r] += w * det;
        }
    }
    (0..regions)
        .map(|r| {
            let mut out = RegionStress {
                nodes: Vec::new(),
                nodal: Vec::new(),
                average: integral[r].map(|v| v / volume[r]),
                volume: volume[r],
            };
            for node in 0..n {
                let slot = r * n + node;
                if counts[slot] > 0 {
                    out.nodes.push(node as u32);
                    out.nodal
                        .push(sums[slot].map(|v| v / f64::from(counts[slot])));
                }
            }
            out
        })
        .collect()
}
