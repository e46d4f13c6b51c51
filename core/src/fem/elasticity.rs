//! Linear isotropic elasticity on a [`BodyMesh`] under two body-force cases: the body's
//! self-gravity g(x) and the centrifugal force per unit Ω², (x, y, 0). The surface is free of
//! traction; the six rigid modes are removed by making each load orthogonal to them and
//! pinning six displacement components (the centre fully, the node on +x in y and z, the
//! node on +y in z), which then carry no reaction. The stiffness is assembled sparse and
//! factored once by faer's sparse Cholesky; both cases are solved with the one factor.
//!
//! Units: stress normalised by π ρ² G R², body force per unit volume by π ρ² G R, Young's
//! modulus 1 (the stress of a traction-free body under body forces does not depend on it;
//! displacements are then in units of R · π ρ² G R² / E).

use super::body_mesh::BodyMesh;
use super::quadrature::TetRule;
use super::tet10::{shape, shape_gradients};
use faer::sparse::{SparseColMat, SparseColMatRef, Triplet};
use faer::{Mat, Side};
use rayon::prelude::*;

/// Lamé's constants (λ, μ) for Young's modulus 1 and Poisson's ratio `nu`.
pub fn lame(nu: f64) -> (f64, f64) {
    (nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), 0.5 / (1.0 + nu))
}

/// Physical shape-function gradients and the Jacobian determinant of element `e` at
/// reference point `p`.
pub fn element_gradients(mesh: &BodyMesh, e: usize, p: [f64; 3]) -> ([[f64; 3]; 10], f64) {
    let reference = shape_gradients(p);
    let nodes = &mesh.elements[e];
    // J[i][j] = ∂xᵢ/∂ξⱼ
    let mut j = [[0.0; 3]; 3];
    for (a, g) in reference.iter().enumerate() {
        let x = mesh.nodes[nodes[a] as usize];
        for r in 0..3 {
            for c in 0..3 {
                j[r][c] += x[r] * g[c];
            }
        }
    }
    let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
        - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
    // inverse transpose: ∇ₓN = J⁻ᵀ ∇_ξ N, with J⁻¹ = adj(J)/det
    let cof = |r: usize, c: usize| {
        let (r1, r2, c1, c2) = ((r + 1) % 3, (r + 2) % 3, (c + 1) % 3, (c + 2) % 3);
        j[r1][c1] * j[r2][c2] - j[r1][c2] * j[r2][c1]
    };
    let inv_t = [0, 1, 2].map(|r| [0, 1, 2].map(|c| cof(r, c) / det));
    let mut out = [[0.0; 3]; 10];
    for (a, g) in reference.iter().enumerate() {
        out[a] = [0, 1, 2].map(|r| inv_t[r][0] * g[0] + inv_t[r][1] * g[1] + inv_t[r][2] * g[2]);
    }
    (out, det)
}

/// The 30 × 30 stiffness of element `e` (row 3a + i: node a, component i), or `Err` if
/// the element is inverted or flat at a quadrature point.
fn element_stiffness(mesh: &BodyMesh, e: usize, lambda: f64, mu: f64) -> Result<Vec<f64>, String> {
    let rule = TetRule::degree_two();
    let mut k = vec![0.0; 900];
    for (p, w) in rule.points.iter().zip(&rule.weights) {
        let (g, det) = element_gradients(mesh, e, *p);
        if det.is_nan() || det <= 0.0 {
            return Err(format!(
                "element {e} is inverted or flat (Jacobian {det:.3e})"
            ));
        }
        let wd = w * det;
        for a in 0..10 {
            for b in 0..10 {
                let dot = g[a][0] * g[b][0] + g[a][1] * g[b][1] + g[a][2] * g[b][2];
                for i in 0..3 {
                    for j in 0..3 {
                        let mut v = lambda * g[a][i] * g[b][j] + mu * g[a][j] * g[b][i];
                        if i == j {
                            v += mu * dot;
                        }
                        k[(3 * a + i) * 30 + 3 * b + j] += wd * v;
                    }
                }
            }
        }
    }
    Ok(k)
}

/// The consistent nodal loads of the two cases: self-gravity interpolated from its nodal
/// values `node_gravity`, and the centrifugal force per unit Ω² at the quadrature points.
fn loads(mesh: &BodyMesh, node_gravity: &[[f64; 3]]) -> Result<[Vec<f64>; 2], String> {
    let rule = TetRule::conical(3);
    let n = mesh.nodes.len();
    let per_element: Vec<Result<[[f64; 30]; 2], String>> = (0..mesh.elements.len())
        .into_par_iter()
        .map(|e| {
            let nodes = &mesh.elements[e];
            let mut f = [[0.0; 30]; 2];
            for (p, w) in rule.points.iter().zip(&rule.weights) {
                let (_, det) = element_gradients(mesh, e, *p);
                if det.is_nan() || det <= 0.0 {
                    return Err(format!(
                        "element {e} is inverted or flat (Jacobian {det:.3e})"
                    ));
                }
                let shape = shape(*p);
                let (mut x, mut g) = ([0.0; 3], [0.0; 3]);
                for (a, s) in shape.iter().enumerate() {
                    for c in 0..3 {
                        x[c] += s * mesh.nodes[nodes[a] as usize][c];
                        g[c] += s * node_gravity[nodes[a] as usize][c];
                    }
                }
                let spin = [x[0], x[1], 0.0];
                for (a, s) in shape.iter().enumerate() {
                    for c in 0..3 {
                        f[0][3 * a + c] += w * det * s * g[c];
                        f[1][3 * a + c] += w * det * s * spin[c];
                    }
                }
            }
            Ok(f)
        })
        .collect();
    let mut out = [vec![0.0; 3 * n], vec![0.0; 3 * n]];
    for (e, f) in per_element.into_iter().enumerate() {
        let f = f?;
        for (a, &node) in mesh.elements[e].iter().enumerate() {
            for c in 0..3 {
                out[0][3 * node as usize + c] += f[0][3 * a + c];
                out[1][3 * node as usize + c] += f[1][3 * a + c];
            }
        }
    }
    Ok(out)
}

/// Remove from `load` its components along the six rigid modes (translations and rotations
/// about the origin, as nodal vectors), and return the relative size of what was removed:
/// the net force and torque of the discrete load against its magnitude.
pub fn balance(load: &mut [f64], nodes: &[[f64; 3]]) -> f64 {
    let n = nodes.len();
    let mut modes: Vec<Vec<f64>> = Vec::with_capacity(6);
    for c in 0..3 {
        let mut t = vec![0.0; 3 * n];
        for a in 0..n {
            t[3 * a + c] = 1.0;
        }
        modes.push(t);
    }
    for axis in 0..3 {
        let mut r = vec![0.0; 3 * n];
        for (a, x) in nodes.iter().enumerate() {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            // e_axis × x
            r[3 * a + j] = x[i];
            r[3 * a + i] = -x[j];
        }
        modes.push(r);
    }
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    // Gram-Schmidt, then projection
    for k in 0..6 {
        for m in 0..k {
            let (head, tail) = modes.split_at_mut(k);
            let p = dot(&tail[0], &head[m]);
            for (t, h) in tail[0].iter_mut().zip(&head[m]) {
                *t -= p * h;
            }
        }
        let norm = dot(&modes[k], &modes[k]).sqrt();
        modes[k].iter_mut().for_each(|v| *v /= norm);
    }
    let size = dot(load, load).sqrt();
    let mut removed = 0.0;
    for m in &modes {
        let p = dot(load, m);
        removed += p * p;
        for (l, v) in load.iter_mut().zip(m) {
            *l -= p * v;
        }
    }
    if size > 0.0 {
        removed.sqrt() / size
    } else {
        0.0
    }
}

/// The six pinned degrees of freedom: all of the centre node, y and z of the node on +x,
/// z of the node on +y (the nodes nearest those axes' points at the first level).
fn pinned_dofs(mesh: &BodyMesh) -> Vec<usize> {
    let nearest = |target: [f64; 3]| {
        (0..mesh.nodes.len())
            .min_by(|&a, &b| {
                let d = |i: usize| {
                    (0..3)
                        .map(|c| (mesh.nodes[i][c] - target[c]).powi(2))
                        .sum::<f64>()
                };
                d(a).total_cmp(&d(b))
            })
            .expect("a mesh has nodes")
    };
    let centre = nearest([0.0; 3]);
    let on_x = nearest([mesh.levels[1], 0.0, 0.0]);
    let on_y = nearest([0.0, mesh.levels[1], 0.0]);
    vec![
        3 * centre,
        3 * centre + 1,
        3 * centre + 2,
        3 * on_x + 1,
        3 * on_x + 2,
        3 * on_y + 2,
    ]
}

/// Nodal displacements of the two load cases, 3 per node.
#[derive(Debug, Clone)]
pub struct Displacements {
    /// Under self-gravity.
    pub gravity: Vec<f64>,
    /// Under the centrifugal force per unit Ω².
    pub spin: Vec<f64>,
    /// The relative net force and torque removed from the gravity and spin loads.
    pub imbalance: [f64; 2],
}

/// Solve both load cases on `mesh` with Poisson's ratio `nu`; `node_gravity` is the
/// self-gravity at every node.
pub fn solve(mesh: &BodyMesh, nu: f64, node_gravity: &[[f64; 3]]) -> Result<Displacements, String> {
    let (lambda, mu) = lame(nu);
    let n = mesh.nodes.len();
    let [mut gravity, mut spin] = loads(mesh, node_gravity)?;
    let imbalance = [
        balance(&mut gravity, &mesh.nodes),
        balance(&mut spin, &mesh.nodes),
    ];
    let mut reduced = vec![usize::MAX; 3 * n];
    let pinned = pinned_dofs(mesh);
    let mut free = 0;
    for node in mesh.nested_dissection() {
        for c in 0..3 {
            let dof = 3 * node as usize + c;
            if !pinned.contains(&dof) {
                reduced[dof] = free;
                free += 1;
            }
        }
    }
    let triplets = stiffness_triplets(mesh, lambda, mu, &reduced)?;
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(free, free, &triplets)
        .map_err(|e| format!("sparse assembly failed: {e:?}"))?;
    drop(triplets);
    let x = factor_and_solve(matrix.as_ref(), rhs_of(&reduced, free, [&gravity, &spin]))?;
    let expand = |col: usize| {
        (0..3 * n)
            .map(|dof| match reduced[dof] {
                usize::MAX => 0.0,
                r => x[(r, col)],
            })
            .collect::<Vec<f64>>()
    };
    Ok(Displacements {
        gravity: expand(0),
        spin: expand(1),
        imbalance,
    })
}

/// The right-hand sides of the reduced system: the loads at the free degrees of freedom.
fn rhs_of(reduced: &[usize], free: usize, loads: [&[f64]; 2]) -> Mat<f64> {
    let mut rhs = Mat::<f64>::zeros(free, 2);
    for (dof, &r) in reduced.iter().enumerate() {
        if r != usize::MAX {
            rhs[(r, 0)] = loads[0][dof];
            rhs[(r, 1)] = loads[1][dof];
        }
    }
    rhs
}

/// Factor the stiffness (lower triangle given, already in nested-dissection order, so
/// faer's own ordering is skipped) by supernodal Cholesky, and solve for `rhs` in place.
fn factor_and_solve(
    matrix: SparseColMatRef<'_, usize, f64>,
    mut rhs: Mat<f64>,
) -> Result<Mat<f64>, String> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::linalg::cholesky::{SymmetricOrdering, factorize_symbolic_cholesky};
    let oom = |e: faer::dyn_stack::mem::AllocError| format!("out of memory for the factor ({e:?})");
    // `Identity` would take the upper triangle as given; an identity `Custom` permutation
    // converts the lower one
    let identity: Vec<usize> = (0..matrix.nrows()).collect();
    let perm = faer::perm::PermRef::new_checked(&identity, &identity, matrix.nrows());
    let symbolic = factorize_symbolic_cholesky(
        matrix.symbolic(),
        Side::Lower,
        SymmetricOrdering::Custom(perm),
        Default::default(),
    )
    .map_err(|e| format!("symbolic factorisation failed ({e:?})"))?;
    let par = faer::get_global_parallelism();
    let mut values = vec![0.0; symbolic.len_val()];
    let scratch = symbolic
        .factorize_numeric_llt_scratch::<f64>(par, Default::default())
        .or(symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par));
    let mut buffer = MemBuffer::try_new(scratch).map_err(oom)?;
    let stack = MemStack::new(&mut buffer);
    let factor = symbolic
        .factorize_numeric_llt(
            &mut values,
            matrix,
            Side::Lower,
            Default::default(),
            par,
            stack,
            Default::default(),
        )
        .map_err(|e| format!("the stiffness is not positive definite ({e:?})"))?;
    factor.solve_in_place_with_conj(faer::Conj::No, rhs.as_mut(), par, stack);
    Ok(rhs)
}

/// One stiffness entry (row, column, value).
type Entry = Triplet<usize, usize, f64>;

/// The lower triangle (row ≥ column) of the reduced stiffness, as triplets; duplicates are
/// summed by the assembly.
fn stiffness_triplets(
    mesh: &BodyMesh,
    lambda: f64,
    mu: f64,
    reduced: &[usize],
) -> Result<Vec<Triplet<usize, usize, f64>>, String> {
    let per_chunk: Vec<Result<Vec<Entry>, String>> = (0..mesh.elements.len())
        .into_par_iter()
        .chunks(256)
        .map(|chunk| {
            let mut out = Vec::with_capacity(chunk.len() * 465);
            for e in chunk {
                let k = element_stiffness(mesh, e, lambda, mu)?;
                let nodes = &mesh.elements[e];
                for r in 0..30 {
                    let row = reduced[3 * nodes[r / 3] as usize + r % 3];
                    if row == usize::MAX {
                        continue;
                    }
                    for c in 0..30 {
                        let col = reduced[3 * nodes[c / 3] as usize + c % 3];
                        if col != usize::MAX && row >= col {
                            out.push(Triplet::new(row, col, k[r * 30 + c]));
                        }
                    }
                }
            }
            Ok(out)
        })
        .collect();
    let mut all = Vec::new();
    for chunk in per_chunk {
        all.extend(chunk?);
    }
    Ok(all)
}
