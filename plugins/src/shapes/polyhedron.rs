//! The exterior and interior gravity of a homogeneous polyhedron in closed form (Werner &
//! Scheeres 1997, Celest. Mech. Dyn. Astron. 65:313, eqs. 10-17), and the closed triangle
//! meshes it needs.
//!
//! With r_i the vectors from the field point to the vertices, the potential (positive,
//! U = G ∫ ρ / |x − x'| dV) and the attraction g = ∇U are
//!
//! U = (Gρ/2) Σ_edges r_e·E_e·r_e L_e − (Gρ/2) Σ_faces r_f·F_f·r_f ω_f,
//! g = −Gρ Σ_edges E_e·r_e L_e + Gρ Σ_faces F_f·r_f ω_f,
//!
//! with F_f = n_f n_fᵀ (n_f the outward face normal), E_e = n_A n_A,eᵀ + n_B n_B,eᵀ over the two
//! faces A, B sharing edge e (n_A,e the outward normal of edge e in the plane of face A),
//! L_e = ln((r₁ + r₂ + e)/(r₁ + r₂ − e)) over the edge's ends at distances r₁, r₂ and its
//! length e, and ω_f the signed solid angle the face subtends,
//! tan(ω_f/2) = r₁·(r₂×r₃) / (r₁r₂r₃ + r₁ r₂·r₃ + r₂ r₃·r₁ + r₃ r₁·r₂). The solid angles sum
//! to 4π inside and 0 outside, so ∇²U = −Gρ Σ ω_f = −4πGρ inside: Poisson's equation, checked
//! in the tests with the sphere's and the ellipsoid's closed forms.

use std::collections::HashMap;

/// A 3-vector.
pub type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: V3, s: f64) -> V3 {
    a.map(|x| x * s)
}
fn unit(a: V3) -> V3 {
    scale(a, 1.0 / norm(a))
}
/// M·v for a 3×3 matrix stored by rows.
fn apply(m: &[[f64; 3]; 3], v: V3) -> V3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}
/// a bᵀ.
fn outer(a: V3, b: V3) -> [[f64; 3]; 3] {
    [scale(b, a[0]), scale(b, a[1]), scale(b, a[2])]
}
fn add_to(m: &mut [[f64; 3]; 3], n: &[[f64; 3]; 3]) {
    for (r, s) in m.iter_mut().zip(n) {
        for (a, b) in r.iter_mut().zip(s) {
            *a += b;
        }
    }
}

/// Why a triangle list is not a closed, consistently oriented surface.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshError {
    /// A face names a vertex that does not exist.
    BadIndex {
        /// the face, from 0
        face: usize,
        /// the index it names
        index: u32,
    },
    /// A face has two equal vertices or no area.
    Degenerate {
        /// the face, from 0
        face: usize,
    },
    /// An edge is used by one face only (a hole) or by more than two (not a manifold), or
    /// twice in the same direction (two faces of opposite orientation).
    Edge {
        /// the two vertices of the edge
        edge: [u32; 2],
        /// how many faces run along it from the first vertex to the second
        forward: usize,
        /// and from the second to the first
        backward: usize,
    },
    /// The enclosed volume is not positive.
    Volume(f64),
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshError::BadIndex { face, index } => {
                write!(
                    f,
                    "face {} names vertex {} that does not exist",
                    face + 1,
                    index + 1
                )
            }
            MeshError::Degenerate { face } => write!(f, "face {} has no area", face + 1),
            MeshError::Edge {
                edge,
                forward,
                backward,
            } => write!(
                f,
                "the edge between vertices {} and {} is used {forward} time(s) one way and \
                 {backward} the other; a closed, consistently oriented surface uses every edge \
                 once each way",
                edge[0] + 1,
                edge[1] + 1
            ),
            MeshError::Volume(v) => write!(
                f,
                "the enclosed volume is {v:.6e}, not positive (faces turned inwards? their \
                 vertices should run counter-clockwise seen from outside)"
            ),
        }
    }
}

/// A closed, consistently oriented triangle mesh of a homogeneous body, with the edge and
/// face dyads of Werner & Scheeres precomputed.
#[derive(Debug, Clone)]
pub struct Polyhedron {
    vertices: Vec<V3>,
    faces: Vec<[u32; 3]>,
    /// per face: F_f = n nᵀ
    face_dyads: Vec<[[f64; 3]; 3]>,
    /// per edge: one end, the other end, E_e
    edges: Vec<(u32, u32, [[f64; 3]; 3])>,
}

impl Polyhedron {
    /// Check that the triangles close a surface with every edge used once in each direction,
    /// that no face is degenerate and that the volume is positive (outward orientation: the
    /// vertices of each face counter-clockwise seen from outside), and precompute the dyads.
    pub fn new(vertices: Vec<V3>, faces: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        let normals = face_normals(&vertices, &faces)?;
        let mut directed: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                directed.entry((t[k], t[(k + 1) % 3])).or_default().push(f);
            }
        }
        let mut edges = Vec::with_capacity(directed.len() / 2);
        let mut keys: Vec<(u32, u32)> = directed.keys().copied().collect();
        keys.sort_unstable();
        for (a, b) in keys {
            let forward = &directed[&(a, b)];
            let backward = directed.get(&(b, a)).map_or(0, Vec::len);
            if forward.len() != 1 || backward != 1 {
                let (lo, hi) = (a.min(b), a.max(b));
                let count = |x, y| directed.get(&(x, y)).map_or(0, Vec::len);
                return Err(MeshError::Edge {
                    edge: [lo, hi],
                    forward: count(lo, hi),
                    backward: count(hi, lo),
                });
            }
            if a > b {
                continue; // each undirected edge once
            }
            let (fa, fb) = (forward[0], directed[&(b, a)][0]);
            let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
            let along = sub(pb, pa);
            // the edge runs a → b in face A and b → a in face B; its outward normal in a face
            // is (direction in that face) × (face normal)
            let edge_normal_a = unit(cross(along, normals[fa]));
            let edge_normal_b = unit(cross(scale(along, -1.0), normals[fb]));
            let mut e = outer(normals[fa], edge_normal_a);
            add_to(&mut e, &outer(normals[fb], edge_normal_b));
            edges.push((a, b, e));
        }
        let p = Polyhedron {
            face_dyads: normals.iter().map(|&n| outer(n, n)).collect(),
            vertices,
            faces,
            edges,
        };
        let volume = p.volume();
        if volume.is_nan() || volume <= 0.0 {
            return Err(MeshError::Volume(volume));
        }
        Ok(p)
    }

    /// The same body moved by −`origin` and scaled by `scale` > 0 about the new origin: the
    /// normals, and so the dyads, do not change.
    pub fn moved(mut self, origin: V3, scale: f64) -> Self {
        for v in &mut self.vertices {
            *v = [0, 1, 2].map(|k| (v[k] - origin[k]) * scale);
        }
        self
    }

    /// The vertices.
    pub fn vertices(&self) -> &[V3] {
        &self.vertices
    }

    /// The triangles (vertex indices, counter-clockwise seen from outside).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// The enclosed volume (sum of the signed tetrahedra from the origin).
    pub fn volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                dot(a, cross(b, c)) / 6.0
            })
            .sum()
    }

    /// The potential U (positive) and the attraction g = ∇U at `x`, for Gρ = 1.
    pub fn field(&self, x: V3) -> (f64, V3) {
        let r: Vec<V3> = self.vertices.iter().map(|&v| sub(v, x)).collect();
        let dist: Vec<f64> = r.iter().map(|&v| norm(v)).collect();
        let (mut u, mut g) = (0.0, [0.0; 3]);
        for (a, b, e) in &self.edges {
            let (a, b) = (*a as usize, *b as usize);
            let length = norm(sub(r[b], r[a]));
            let sum = dist[a] + dist[b];
            if sum - length <= 1e-14 * length {
                // x on the edge (a mesh node on the surface): E·r vanishes as the distance d
                // to the edge while the logarithm grows as ln(1/d²), so the term's limit is 0
                continue;
            }
            let l = ((sum + length) / (sum - length)).ln();
            let er = apply(e, r[a]);
            u += 0.5 * dot(r[a], er) * l;
            for k in 0..3 {
                g[k] -= er[k] * l;
            }
        }
        for (t, f) in self.faces.iter().zip(&self.face_dyads) {
            let [i, j, k] = t.map(|v| v as usize);
            let omega = solid_angle(r[i], r[j], r[k], dist[i], dist[j], dist[k]);
            let fr = apply(f, r[i]);
            u -= 0.5 * dot(r[i], fr) * omega;
            for c in 0..3 {
                g[c] += fr[c] * omega;
            }
        }
        (u, g)
    }

    /// Σ_f ω_f: 4π at a point inside, 0 outside (2π on a face).
    pub fn solid_angle_sum(&self, x: V3) -> f64 {
        self.faces
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| sub(self.vertices[i as usize], x));
                solid_angle(a, b, c, norm(a), norm(b), norm(c))
            })
            .sum()
    }
}

/// The signed solid angle of the triangle r₁ r₂ r₃ seen from the origin (van Oosterom &
/// Strackee 1983), positive when the vertices run counter-clockwise seen from the origin's
/// far side.
fn solid_angle(r1: V3, r2: V3, r3: V3, d1: f64, d2: f64, d3: f64) -> f64 {
    let num = dot(r1, cross(r2, r3));
    let den = d1 * d2 * d3 + d1 * dot(r2, r3) + d2 * dot(r3, r1) + d3 * dot(r1, r2);
    2.0 * num.atan2(den)
}

/// Outward unit normals of the faces, or the first bad face.
fn face_normals(vertices: &[V3], faces: &[[u32; 3]]) -> Result<Vec<V3>, MeshError> {
    faces
        .iter()
        .enumerate()
        .map(|(f, t)| {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(MeshError::BadIndex { face: f, index });
            }
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let size = norm(sub(b, a)).max(norm(sub(c, a)));
            let flat = norm(n).is_nan() || norm(n) <= 1e-14 * size * size;
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || flat {
                return Err(MeshError::Degenerate { face: f });
            }
            Ok(unit(n))
        })
        .collect()
}

/// The unit icosphere subdivided `level` times (20·4^level faces, outward), its vertices on
/// the unit sphere: a test and example mesh; map its vertices to make other star-shaped
/// bodies.
pub fn icosphere(level: u32) -> (Vec<V3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<V3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .into_iter()
    .map(unit)
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut middle: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, v: &mut Vec<V3>| {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = v[a as usize];
                let q = v[b as usize];
                v.push(unit([p[0] + q[0], p[1] + q[1], p[2] + q[2]]));
                (v.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    (v, f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ellipsoid_mesh(level: u32, axes: V3) -> Polyhedron {
        let (v, f) = icosphere(level);
        let v = v
            .into_iter()
            .map(|p| [p[0] * axes[0], p[1] * axes[1], p[2] * axes[2]]);
        Polyhedron::new(v.collect(), f).unwrap()
    }

    /// A cube of side 2 centred at the origin, twelve outward triangles.
    fn cube() -> Polyhedron {
        let v: Vec<V3> = (0..8)
            .map(|k| [k & 1, (k >> 1) & 1, (k >> 2) & 1].map(|b| 2.0 * b as f64 - 1.0))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let f = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        Polyhedron::new(v, f).unwrap()
    }

    #[test]
    fn solid_angles_sum_to_four_pi_inside_and_zero_outside() {
        let c = cube();
        assert!((c.volume() - 8.0).abs() < 1e-12);
        for x in [[0.0, 0.0, 0.0], [0.9, -0.5, 0.3]] {
            assert!((c.solid_angle_sum(x) - 4.0 * PI).abs() < 1e-12);
        }
        for x in [[1.5, 0.0, 0.0], [3.0, 2.0, -7.0]] {
            assert!(c.solid_angle_sum(x).abs() < 1e-12);
        }
    }

    /// g = ∇U, by central differences, inside and outside the cube.
    #[test]
    fn attraction_is_the_gradient_of_the_potential() {
        let c = cube();
        for x in [[0.2, -0.3, 0.5], [1.7, 0.4, -0.2], [4.0, 3.0, 2.0]] {
            let (_, g) = c.field(x);
            for k in 0..3 {
                let h = 1e-5;
                let (mut a, mut b) = (x, x);
                a[k] += h;
                b[k] -= h;
                let d = (c.field(a).0 - c.field(b).0) / (2.0 * h);
                assert!(
                    (d - g[k]).abs() < 1e-7 * (1.0 + g[k].abs()),
                    "{x:?} {k}: {d} vs {}",
                    g[k]
                );
            }
        }
    }

    /// Far away the cube is a point mass, to O((a/r)⁴) (a cube has no quadrupole); at its
    /// centre the potential equals a midpoint-rule volume integral of 1/r and the attraction
    /// vanishes.
    #[test]
    fn the_cube_far_away_and_at_its_centre() {
        let c = cube();
        let far = [30.0, 20.0, -10.0];
        let r = norm(far);
        let (u, g) = c.field(far);
        assert!((u * r / 8.0 - 1.0).abs() < 1e-5, "{}", u * r / 8.0);
        let radial = -dot(g, far) / r * r * r / 8.0;
        assert!((radial - 1.0).abs() < 1e-5);
        // U at the centre by the midpoint rule on a 60³ grid, offset so no cell sits at 0
        let n = 60;
        let h = 2.0 / n as f64;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = [i, j, k].map(|q| -1.0 + (q as f64 + 0.5) * h);
                    sum += h * h * h / norm(p);
                }
            }
        }
        let (u0, g0) = c.field([0.0; 3]);
        assert!((u0 - sum).abs() < 2e-3 * u0, "{u0} vs {sum}");
        assert!(norm(g0) < 1e-12);
    }

    /// A fine icosphere approaches the ball's closed forms inside (U = 2π(1 − r²/3),
    /// g = −(4π/3) x) and outside (U = M/r), with the error falling about four-fold per
    /// subdivision (the faceting error is O(h²)).
    #[test]
    fn an_icosphere_converges_to_the_ball() {
        let points = [
            [0.0, 0.0, 0.0],
            [0.3, -0.2, 0.5],
            [0.0, 0.0, 0.9],
            [1.5, 1.0, -0.5],
        ];
        let error = |level| {
            let p = ellipsoid_mesh(level, [1.0; 3]);
            points
                .iter()
                .map(|&x| {
                    let (u, g) = p.field(x);
                    let r = norm(x);
                    let (u_ball, g_ball) = if r < 1.0 {
                        (2.0 * PI * (1.0 - r * r / 3.0), scale(x, -4.0 * PI / 3.0))
                    } else {
                        (4.0 * PI / 3.0 / r, scale(x, -4.0 * PI / 3.0 / (r * r * r)))
                    };
                    ((u - u_ball) / u_ball)
                        .abs()
                        .max(norm(sub(g, g_ball)) / (4.0 * PI / 3.0))
                })
                .fold(0.0, f64::max)
        };
        let (e3, e4) = (error(3), error(4));
        assert!(e4 < 5e-3, "level 4: {e4}");
        assert!(e3 / e4 > 3.0 && e3 / e4 < 5.0, "ratio {}", e3 / e4);
    }

    /// Inside a homogeneous ellipsoid the attraction is linear, g_i = −2π A_i x_i with
    /// Chandrasekhar's coefficients (`talus_core::shape`); a level-5 mesh (scaled to the
    /// ellipsoid's volume) matches it to 1e-3 of the surface attraction.
    #[test]
    fn an_ellipsoid_mesh_has_the_linear_interior_field() {
        let axes = [1.3, 1.0, 0.7];
        let p = ellipsoid_mesh(5, axes);
        let a = talus_core::shape::gravity_coefficients(axes);
        let surface = 2.0 * PI * 2.0 / 3.0 * 1.3;
        for x in [[0.5, 0.2, -0.1], [-0.9, 0.3, 0.2], [0.1, -0.6, 0.45]] {
            let (_, g) = p.field(x);
            for k in 0..3 {
                let want = -2.0 * PI * a[k] * x[k];
                assert!(
                    (g[k] - want).abs() < 1e-3 * surface,
                    "{x:?} {k}: {} vs {want}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn open_or_inverted_meshes_are_refused() {
        let c = cube();
        let (v, mut f) = (c.vertices().to_vec(), c.faces().to_vec());
        f.pop();
        assert!(matches!(
            Polyhedron::new(v.clone(), f.clone()),
            Err(MeshError::Edge { .. })
        ));
        let inverted: Vec<[u32; 3]> = c.faces().iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert!(matches!(
            Polyhedron::new(v.clone(), inverted),
            Err(MeshError::Volume(_))
        ));
        f.push([0, 0, 1]);
        assert!(matches!(
            Polyhedron::new(v.clone(), f),
            Err(MeshError::Degenerate { .. })
        ));
        assert!(matches!(
            Polyhedron::new(v, vec![[0, 1, 99]]),
            Err(MeshError::BadIndex { .. })
        ));
    }
}
