//! The ten-node (quadratic) tetrahedron: shape functions and their gradients in reference
//! coordinates. Node order as VTK's `VTK_QUADRATIC_TETRA` (type 24): the vertices 0-3 at
//! (0,0,0), (1,0,0), (0,1,0), (0,0,1), then the mid-edge nodes of the edges
//! (0,1), (1,2), (0,2), (0,3), (1,3), (2,3).
//!
//! With barycentric coordinates L = (1 − ξ − η − ζ, ξ, η, ζ): vertex functions
//! Nᵢ = Lᵢ (2Lᵢ − 1), edge functions N_{ij} = 4 Lᵢ Lⱼ.

/// The vertex pairs of the six edges, in mid-edge node order (nodes 4-9).
pub const EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]];

/// Gradients of the barycentric coordinates with respect to (ξ, η, ζ).
const BARY_GRAD: [[f64; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

fn barycentric(p: [f64; 3]) -> [f64; 4] {
    [1.0 - p[0] - p[1] - p[2], p[0], p[1], p[2]]
}

/// The ten shape functions at reference point `p`.
pub fn shape(p: [f64; 3]) -> [f64; 10] {
    let l = barycentric(p);
    let mut n = [0.0; 10];
    for i in 0..4 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
    }
    for (e, [i, j]) in EDGES.iter().enumerate() {
        n[4 + e] = 4.0 * l[*i] * l[*j];
    }
    n
}

/// The gradients ∂N/∂(ξ, η, ζ) of the ten shape functions at reference point `p`.
pub fn shape_gradients(p: [f64; 3]) -> [[f64; 3]; 10] {
    let l = barycentric(p);
    let mut g = [[0.0; 3]; 10];
    for i in 0..4 {
        g[i] = BARY_GRAD[i].map(|d| (4.0 * l[i] - 1.0) * d);
    }
    for (e, &[i, j]) in EDGES.iter().enumerate() {
        g[4 + e] = [0, 1, 2].map(|k| 4.0 * (l[j] * BARY_GRAD[i][k] + l[i] * BARY_GRAD[j][k]));
    }
    g
}

/// The reference coordinates of the ten nodes.
pub fn node_coordinates() -> [[f64; 3]; 10] {
    let v = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut out = [[0.0; 3]; 10];
    out[..4].copy_from_slice(&v);
    for (e, &[i, j]) in EDGES.iter().enumerate() {
        out[4 + e] = [0, 1, 2].map(|k| 0.5 * (v[i][k] + v[j][k]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_are_nodal_and_a_partition_of_unity() {
        let nodes = node_coordinates();
        for (a, p) in nodes.iter().enumerate() {
            let n = shape(*p);
            for (b, v) in n.iter().enumerate() {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-15, "N{b} at node {a} = {v}");
            }
        }
        let p = [0.21, 0.13, 0.37];
        assert!((shape(p).iter().sum::<f64>() - 1.0).abs() < 1e-15);
        for k in 0..3 {
            let s: f64 = shape_gradients(p).iter().map(|g| g[k]).sum();
            assert!(s.abs() < 1e-14);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let p = [0.21, 0.13, 0.37];
        let g = shape_gradients(p);
        let h = 1e-6;
        for k in 0..3 {
            let (mut a, mut b) = (p, p);
            a[k] += h;
            b[k] -= h;
            let (na, nb) = (shape(a), shape(b));
            for i in 0..10 {
                let fd = (na[i] - nb[i]) / (2.0 * h);
                assert!((fd - g[i][k]).abs() < 1e-8, "node {i} dir {k}");
            }
        }
    }
}
