//! A homogeneous body given as a closed triangle mesh (Wavefront OBJ): its volume, centroid
//! and inertia (parry3d's mass properties), its self-gravity (Werner & Scheeres' closed form,
//! [`super::polyhedron`]) and its volume-averaged stress, the stress of the upper bound.
//!
//! Normalisation (as for every shape): the mesh is centred on its centroid and scaled to the
//! radius R of the sphere of equal volume; stresses by π ρ² G R², spins by sqrt(π G ρ). The
//! spin is about the mesh's own +z axis through the centroid.
//!
//! **Averaged stress.** With a traction-free surface, ∫ σᵢₖ dV = ∫ xₖ fᵢ dV for any material
//! (Holsapple 2001), f = ρ g + ρ Ω² (x, y, 0). Normalised,
//! σ̄ᵢₖ = (1/πV) ∫ xₖ gᵢ dV + (Ω²/V) ∫ xₖ x⊥ᵢ dV with Gρ = 1 and V = 4π/3. The centrifugal
//! moments come from the inertia tensor (S = tr(I)/2 − I); the gravity moments by quadrature
//! over the cones from the centroid to the faces (5 Gauss-Legendre points along the radius,
//! the 3-point rule on the face), g from the closed form. The body spins steadily about z only
//! if z is a principal axis of inertia: a mesh tilted by more than [`MAX_TILT_DEG`] is refused
//! (rotate it into its principal frame); below that the tensor is symmetrised.

use super::obj::read_obj;
use super::polyhedron::{Polyhedron, V3};
use nalgebra::{Matrix3, SymmetricEigen};
use parry3d_f64::mass_properties::MassProperties;
use parry3d_f64::math::Vector;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};
use talus_core::shape::Shape;

/// Largest angle between +z and the nearest principal axis of inertia, degrees.
pub const MAX_TILT_DEG: f64 = 5.0;

/// A body given by a closed, outward-oriented triangle mesh in an OBJ file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// The OBJ file, relative to the study file's directory.
    pub file: PathBuf,
    /// Length of one mesh unit in the user's length unit (km, say): only the reported
    /// equal-volume radius depends on it; normalised results do not.
    #[serde(default = "one")]
    pub scale: f64,
    #[serde(skip)]
    body: Option<Arc<MeshBody>>,
}

fn one() -> f64 {
    1.0
}

/// A mesh's body, normalised: centroid at the origin, equal-volume radius 1.
#[derive(Debug)]
pub struct MeshBody {
    /// The normalised polyhedron.
    pub polyhedron: Polyhedron,
    /// The equal-volume radius in the user's unit (file units × scale).
    pub radius: f64,
    /// Angle between +z and the nearest principal axis of inertia, degrees.
    pub tilt_deg: f64,
    /// Semi-axes along x, y, z of the ellipsoid with the body's second moments
    /// (aₖ² = 5 ∫ xₖ² dV / V), normalised: the finite-element mesh's warp.
    pub moment_axes: [f64; 3],
    /// (1/πV) ∫ x gᵀ dV (row k = xₖ), normalised.
    gravity_moment: Matrix3<f64>,
    /// (1/V) ∫ x x⊥ᵀ dV.
    spin_moment: Matrix3<f64>,
    /// The normalised surface, for ray casts from the centroid.
    surface: TriMesh,
    /// `Err` (the first face that faces the centroid) if the body is not star-shaped about it.
    star_shaped: Result<(), String>,
}

impl MeshBody {
    /// Validate and normalise a triangle list (`scale` as in [`Mesh::scale`]).
    pub fn new(vertices: Vec<V3>, faces: Vec<[u32; 3]>, scale: f64) -> Result<Self, String> {
        let points: Vec<Vector> = vertices
            .iter()
            .map(|v| Vector::new(v[0], v[1], v[2]))
            .collect();
        let merged = TriMesh::with_flags(points, faces, TriMeshFlags::MERGE_DUPLICATE_VERTICES)
            .map_err(|e| format!("not a usable triangle mesh: {e}"))?;
        let (vertices, faces) = (merged.vertices().to_vec(), merged.indices().to_vec());
        let raw: Vec<V3> = vertices.iter().map(|v| [v.x, v.y, v.z]).collect();
        // orientation and closure first: parry's mass properties assume both
        let checked = Polyhedron::new(raw, faces.clone()).map_err(|e| e.to_string())?;
        let mass = MassProperties::from_trimesh(1.0, &vertices, &faces);
        let volume = mass.mass();
        let s = (4.0 * std::f64::consts::PI / 3.0 / volume).cbrt();
        let c = mass.local_com;
        let polyhedron = checked.moved([c.x, c.y, c.z], s);
        let inertia = mass.reconstruct_inertia_matrix();
        let i = Matrix3::from_fn(|r, k| inertia.col(k)[r]) * s.powi(5);
        let second = Matrix3::identity() * (i.trace() / 2.0) - i;
        let tilt_deg = tilt_from_z(&i);
        if tilt_deg > MAX_TILT_DEG {
            return Err(format!(
                "+z is {tilt_deg:.1} degrees from the nearest principal axis of inertia (at most \
                 {MAX_TILT_DEG}): the body would not spin steadily about z; rotate the mesh into \
                 its principal frame, spin axis along z"
            ));
        }
        let v = 4.0 * std::f64::consts::PI / 3.0;
        let spin_moment = Matrix3::from_fn(|k, a| if a < 2 { second[(k, a)] / v } else { 0.0 });
        let gravity_moment = gravity_moment(&polyhedron) / (std::f64::consts::PI * v);
        let points = polyhedron
            .vertices()
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]));
        let surface = TriMesh::new(points.collect(), polyhedron.faces().to_vec())
            .map_err(|e| format!("not a usable triangle mesh: {e}"))?;
        let star_shaped = star_shaped_about_origin(&polyhedron);
        let moment_axes = [0, 1, 2].map(|k| (5.0 * second[(k, k)] / v).sqrt());
        Ok(MeshBody {
            moment_axes,
            surface,
            star_shaped,
            polyhedron,
            radius: scale * (3.0 * volume / (4.0 * std::f64::consts::PI)).cbrt(),
            tilt_deg,
            gravity_moment,
            spin_moment,
        })
    }

    /// The volume-averaged stress tensor at `spin` (normalised), symmetrised.
    pub fn averaged_stress_tensor(&self, spin: f64) -> Matrix3<f64> {
        let m = self.gravity_moment + self.spin_moment * (spin * spin);
        (m + m.transpose()) * 0.5
    }
}

/// `Ok` if every face's plane has the origin strictly on its inner side (the origin is in
/// the kernel of the polyhedron: each ray from it leaves the body through one face); else
/// the first face that does not, as a message.
fn star_shaped_about_origin(p: &Polyhedron) -> Result<(), String> {
    for (f, t) in p.faces().iter().enumerate() {
        let [a, b, c] = t.map(|i| nalgebra::Vector3::from(p.vertices()[i as usize]));
        let n = (b - a).cross(&(c - a));
        // height of the origin below the face plane, relative to the face's size
        let height = a.dot(&n) / n.norm();
        if height <= 1e-9 * (b - a).norm().max((c - a).norm()) {
            return Err(format!(
                "the mesh is not star-shaped about its centroid: face {} (vertices {} {} {}, \
                 1-based) faces the centroid, so a ray from it crosses the surface more than \
                 once; the finite-element field needs a star-shaped body",
                f + 1,
                t[0] + 1,
                t[1] + 1,
                t[2] + 1
            ));
        }
    }
    Ok(())
}

/// Angle between +z and the principal axis of `inertia` nearest to it, degrees.
fn tilt_from_z(inertia: &Matrix3<f64>) -> f64 {
    let eig = SymmetricEigen::new(*inertia);
    let cos = (0..3)
        .map(|k| eig.eigenvectors.column(k)[2].abs())
        .fold(0.0, f64::max)
        .min(1.0);
    cos.acos().to_degrees()
}

/// ∫ x gᵀ dV over the body (Gρ = 1), by cones from the origin to every face.
fn gravity_moment(p: &Polyhedron) -> Matrix3<f64> {
    // Gauss-Legendre on [0, 1], 5 points
    const GL: [(f64, f64); 5] = [
        (0.046_910_077_030_668, 0.118_463_442_528_094_5),
        (0.230_765_344_947_158_5, 0.239_314_335_249_683_2),
        (0.5, 0.284_444_444_444_444_4),
        (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
        (0.953_089_922_969_332, 0.118_463_442_528_094_5),
    ];
    let per_face: Vec<Matrix3<f64>> = p
        .faces()
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| nalgebra::Vector3::from(p.vertices()[i as usize]));
            let n2 = (b - a).cross(&(c - a)); // twice the area along the normal
            let height_area = a.dot(&n2) / 2.0; // (a·n) × area
            let mut m = Matrix3::zeros();
            // the face's 3-point rule: weight 1/3 at 2/3 of the way to each vertex
            for y in [
                a * (2.0 / 3.0) + (b + c) / 6.0,
                b * (2.0 / 3.0) + (a + c) / 6.0,
                c * (2.0 / 3.0) + (a + b) / 6.0,
            ] {
                for (s, ws) in GL {
                    let x = y * s;
                    let (_, g) = p.field([x.x, x.y, x.z]);
                    let weight = ws * s * s * height_area / 3.0;
                    m += x * nalgebra::RowVector3::new(g[0], g[1], g[2]) * weight;
                }
            }
            m
        })
        .collect();
    per_face.iter().fold(Matrix3::zeros(), |acc, m| acc + m)
}

impl Mesh {
    fn body(&self) -> Option<&MeshBody> {
        self.body.as_deref()
    }
}

#[typetag::serde(name = "mesh")]
impl Shape for Mesh {
    fn label(&self) -> String {
        let name = self
            .file
            .file_name()
            .map_or("?".into(), |n| n.to_string_lossy());
        match self.body() {
            Some(b) => format!("mesh {name} ({} faces)", b.polyhedron.faces().len()),
            None => format!("mesh {name}"),
        }
    }

    fn ellipsoid_axes(&self) -> Option<[f64; 3]> {
        None
    }

    fn averaged_stress(&self, spin: f64) -> Option<[f64; 3]> {
        let m = self.body()?.averaged_stress_tensor(spin);
        let e = SymmetricEigen::new(m).eigenvalues;
        Some([e[0], e[1], e[2]])
    }

    fn gravity(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let (_, g) = self.body()?.polyhedron.field(x);
        Some(g.map(|c| c / std::f64::consts::PI))
    }

    fn surface_radius(&self, direction: [f64; 3]) -> Option<f64> {
        let body = self.body()?;
        body.star_shaped.as_ref().ok()?;
        let d = Vector::new(direction[0], direction[1], direction[2]);
        let cast = |d: Vector| {
            body.surface
                .cast_local_ray(&Ray::new(Vector::ZERO, d), 1e3, false)
        };
        // a ray through an edge or a vertex exactly can slip between the faces that share it
        // (a cube's diagonal planes): the radius of a star-shaped body is continuous, so the
        // same ray tilted by 1e-9 rad gives it to that accuracy
        cast(d).or_else(|| {
            let tilts = [
                Vector::X,
                Vector::Y,
                Vector::Z,
                -Vector::X,
                -Vector::Y,
                -Vector::Z,
            ];
            tilts.iter().find_map(|&e| {
                let tilted = d + e * (1e-9 * d.length());
                cast(tilted * (d.length() / tilted.length()))
            })
        })
    }

    fn mesh_warp(&self) -> [f64; 3] {
        self.body().map_or([1.0; 3], |b| b.moment_axes)
    }

    fn radial_surface_check(&self) -> Result<(), String> {
        match self.body() {
            Some(b) => b.star_shaped.clone(),
            None => Err("the mesh file has not been read".into()),
        }
    }

    fn validate(&self) -> Result<(), String> {
        if !(self.scale > 0.0 && self.scale.is_finite()) {
            return Err(format!(
                "scale = {} must be positive and finite",
                self.scale
            ));
        }
        Ok(())
    }

    fn load_files(&mut self, base: &Path) -> Result<(), String> {
        let path = base.join(&self.file);
        let (vertices, faces) = read_obj(&path)?;
        let body = MeshBody::new(vertices, faces, self.scale)
            .map_err(|m| format!("the mesh {}: {m}", path.display()))?;
        self.body = Some(Arc::new(body));
        Ok(())
    }

    fn describe(&self) -> serde_json::Value {
        match self.body() {
            Some(b) => serde_json::json!({
                "vertices": b.polyhedron.vertices().len(),
                "faces": b.polyhedron.faces().len(),
                "equal_volume_radius": b.radius,
                "spin_axis_tilt_deg": b.tilt_deg,
            }),
            None => serde_json::Value::Null,
        }
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Shape,
        name: "mesh",
        summary: "homogeneous body from a closed triangle mesh (OBJ), spin about its +z: polyhedron gravity, averaged stress",
        params: &[
            ParamSpec { name: "file", unit: "-", default: None, kind: ParamKind::Text, description: "OBJ file, relative to the study file (closed, faces counter-clockwise seen from outside)" },
            ParamSpec { name: "scale", unit: "length", default: Some("1.0"), kind: ParamKind::positive(), description: "length of one mesh unit (reports the equal-volume radius; normalised results do not depend on it)" },
        ],
        example: "model = \"mesh\"\nfile = \"bilobe.obj\"\nscale = 1.0",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::polyhedron::icosphere;
    use talus_core::shape::{ellipsoid_averaged_stress, equal_volume_axes};

    fn body(
        level: u32,
        axes: V3,
        turn_about_z: f64,
        turn_about_x: f64,
    ) -> Result<MeshBody, String> {
        let (v, f) = icosphere(level);
        let (cz, sz, cx, sx) = (
            turn_about_z.cos(),
            turn_about_z.sin(),
            turn_about_x.cos(),
            turn_about_x.sin(),
        );
        let v = v
            .into_iter()
            .map(|d| {
                let p = [
                    d[0] * axes[0] + 0.3,
                    d[1] * axes[1] - 2.0,
                    d[2] * axes[2] + 7.0,
                ];
                let q = [cz * p[0] - sz * p[1], sz * p[0] + cz * p[1], p[2]];
                [q[0], cx * q[1] - sx * q[2], sx * q[1] + cx * q[2]]
            })
            .collect();
        MeshBody::new(v, f, 1.0)
    }

    fn sorted(mut s: [f64; 3]) -> [f64; 3] {
        s.sort_by(|a, b| a.partial_cmp(b).unwrap());
        s
    }

    /// A mesh of an ellipsoid (off the origin, turned about z) has the ellipsoid's
    /// closed-form principal averaged stresses, to the faceting error, which falls about
    /// four-fold per subdivision; the sphere's are −4/15 + Ω²/5 (x, y) and −4/15 (z).
    #[test]
    fn mesh_averaged_stress_converges_to_the_ellipsoid_closed_form() {
        for (axes, spin) in [([1.0, 1.0, 1.0], 0.7), ([1.3, 1.0, 0.7], 0.5)] {
            let want = sorted(ellipsoid_averaged_stress(equal_volume_axes(axes), spin));
            let error = |level| {
                let b = body(level, axes, 0.5, 0.0).unwrap();
                assert!(b.tilt_deg < 1e-6);
                let e = SymmetricEigen::new(b.averaged_stress_tensor(spin)).eigenvalues;
                let got = sorted([e[0], e[1], e[2]]);
                (0..3).map(|k| (got[k] - want[k]).abs()).fold(0.0, f64::max)
            };
            let (e2, e3) = (error(2), error(3));
            assert!(e3 < 2e-5, "{axes:?}: level 3 error {e3}");
            assert!(e2 / e3 > 3.0, "{axes:?}: {e2} then {e3}");
        }
    }

    #[test]
    fn moment_axes_of_an_ellipsoid_mesh_are_its_semi_axes() {
        let axes = [1.3, 1.0, 0.7];
        let want = equal_volume_axes(axes);
        let b = body(3, axes, 0.0, 0.0).unwrap();
        for k in 0..3 {
            let rel = (b.moment_axes[k] / want[k] - 1.0).abs();
            assert!(rel < 2e-3, "axis {k}: {:?} against {want:?}", b.moment_axes);
        }
    }

    #[test]
    fn a_tilted_mesh_is_refused() {
        let err = body(2, [1.3, 1.0, 0.7], 0.0, 0.3).unwrap_err();
        assert!(err.contains("principal axis"), "{err}");
        assert!(body(2, [1.3, 1.0, 0.7], 0.0, 0.03).is_ok());
    }
}
