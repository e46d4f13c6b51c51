//! Shapes in the limit analysis: the ellipsoid's closed forms against the classical results
//! they must reproduce, and the sphere shape against the elastic analysis of the sphere.

use serde_json::Value;
use talus::core::shape::{ellipsoid_averaged_stress, gravity_coefficients};
use talus::plugins::shapes::obj::obj_text;
use talus::plugins::shapes::polyhedron::icosphere;
mod common;
use common::{assert_fails_with, talus};

fn json(args: &[&str]) -> Value {
    let (code, out, err) = talus(args);
    assert_eq!(code, 0, "talus {args:?} failed: {err}");
    serde_json::from_str(&out).unwrap()
}

/// `analytic critical-spin --config cfg --cohesion 0.1` fails with every needle in its error.
fn critical_spin_fails_with(cfg: &str, needles: &[&str]) {
    let args = [
        "analytic",
        "critical-spin",
        "--config",
        cfg,
        "--cohesion",
        "0.1",
    ];
    assert_fails_with(&args, needles);
}

fn study(dir: &std::path::Path, name: &str, text: &str) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A Maclaurin spheroid (a = b, c = a √(1 − e²)) is a fluid figure of equilibrium: its
/// averaged stress is isotropic (no deviator), which fixes Ω² = 2 (A_x − A_z c²/a²); the
/// classical closed form is Ω²/(π G ρ) = 2 √(1−e²) (3 − 2e²) asin(e) / e³ − 6 (1 − e²)/e²
/// (Chandrasekhar 1969, §32).
#[test]
fn a_maclaurin_spheroid_is_in_fluid_equilibrium_at_its_classical_spin() {
    for e in [0.3f64, 0.6, 0.8, 0.95] {
        let q = (1.0 - e * e).sqrt();
        let classical =
            2.0 * q * (3.0 - 2.0 * e * e) * e.asin() / e.powi(3) - 6.0 * (1.0 - e * e) / (e * e);
        let axes = [1.0, 1.0, q].map(|x| x / q.cbrt());
        let s = ellipsoid_averaged_stress(axes, classical.sqrt());
        assert!(
            (s[0] - s[2]).abs() < 1e-12 && (s[0] - s[1]).abs() < 1e-12,
            "e {e}: {s:?}"
        );
        let a = gravity_coefficients(axes);
        let w2 = 2.0 * (a[0] - a[2] * axes[2].powi(2) / axes[0].powi(2));
        assert!((w2 - classical).abs() < 1e-12, "e {e}: {w2} vs {classical}");
    }
}

/// The sphere as a shape: its closed-form averaged stress and upper bound are those of the
/// elastic analysis of a homogeneous sphere (a check of both: the virial average holds for
/// any constitutive law), and its lower bound is the elastic one.
#[test]
fn the_sphere_shape_reproduces_the_elastic_analysis() {
    let dir = std::env::temp_dir().join(format!("talus-shapes-{}", std::process::id()));
    let cfg = study(
        &dir,
        "sphere.toml",
        "[shape]\nmodel = \"sphere\"\n[layout]\nmodel = \"homogeneous\"\nbody = { cohesion = 0.1 }\n",
    );
    let shape = json(&[
        "analytic", "bounds", "--config", &cfg, "--spin", "1.2", "--json",
    ]);
    let sphere = json(&[
        "analytic",
        "bounds",
        "--core-radius",
        "0",
        "--spin",
        "1.2",
        "--json",
    ]);
    let sorted = |v: &Value| {
        let mut s: Vec<f64> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        s.sort_by(|a, b| b.total_cmp(a));
        s
    };
    let (a, b) = (
        sorted(&shape["body"]["average_principal_stress"]),
        sorted(&sphere["shell"]["average_principal_stress"]),
    );
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-9, "{a:?} vs {b:?}");
    }
    for k in [
        "lowest_cohesion",
        "highest_cohesion",
        "highest_cohesion_global",
    ] {
        let (x, y) = (
            shape["body"][k].as_f64().unwrap(),
            sphere["shell"][k].as_f64().unwrap(),
        );
        assert!((x - y).abs() < 1e-9, "{k}: {x} vs {y}");
    }
    let shape = json(&["analytic", "critical-spin", "--config", &cfg, "--json"]);
    let sphere = json(&[
        "analytic",
        "critical-spin",
        "--core-radius",
        "0",
        "--cohesion",
        "0.1",
        "--json",
    ]);
    for k in ["upper_bound_spin", "lower_bound_spin"] {
        let (x, y) = (
            shape["body"][k].as_f64().unwrap(),
            sphere["shell"][k].as_f64().unwrap(),
        );
        assert!((x - y).abs() < 1e-9, "{k}: {x} vs {y}");
    }
    // an elongated body of the same volume and strength fails earlier by the upper bound
    let cfg = study(
        &dir,
        "ellipsoid.toml",
        "fem = { resolution = 6 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.7, 0.6]\n[layout]\nmodel = \"homogeneous\"\nbody = { cohesion = 0.1 }\n",
    );
    let ell = json(&["analytic", "critical-spin", "--config", &cfg, "--json"]);
    let w = ell["body"]["upper_bound_spin"].as_f64().unwrap();
    assert!(
        w < sphere["shell"]["upper_bound_spin"].as_f64().unwrap(),
        "{ell}"
    );
    let lower = ell["body"]["lower_bound_spin_global"].as_f64().unwrap();
    assert!(
        lower < w && ell["shape"].is_string() && ell["fem"]["unknowns"].as_u64() > Some(10_000),
        "{ell}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_shapes_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("talus-badshapes-{}", std::process::id()));
    for (text, needles) in [
        (
            "[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.0, 0.5]\n",
            vec!["shape", "positive"],
        ),
        (
            "[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 1e-5, 1.0]\n",
            vec!["shape", "degenerate"],
        ),
        (
            "[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.5]\n",
            vec!["shape.axes"],
        ),
        (
            "[shape]\nmodel = \"torus\"\n",
            vec!["shape.model", "\"ellipsoid\""],
        ),
        (
            "fem = { resolution = 1 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n",
            vec!["fem.resolution", "[2, 24]"],
        ),
        (
            "fem = { resolution = 4.5 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n",
            vec!["fem.resolution", "whole number"],
        ),
        (
            "fem = { levels = 4 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n",
            vec!["fem.levels", "resolution"],
        ),
    ] {
        let cfg = study(&dir, "bad.toml", text);
        critical_spin_fails_with(&cfg, &needles);
    }
    let with_core = study(
        &dir,
        "figures.toml",
        "[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n[core_shape]\nmodel = \"sphere\"\n",
    );
    let out = dir.join("figures-out");
    assert_fails_with(
        &[
            "analytic",
            "figures",
            "--config",
            &with_core,
            "--out",
            out.to_str().unwrap(),
        ],
        &["core_shape", "scaled copies", "critical-spin"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `analytic figures` on an ellipsoid sweeps its exact field: at core radius 0 the shell is
/// the whole body, so Fig. 4's upper-bound spin is `critical-spin`'s closed-form one (to
/// 1e-9), and its lower bound over the shell is within 5e-3 of the finite elements' at 6
/// levels.
#[test]
fn figures_of_an_ellipsoid_meet_its_critical_spins() {
    let dir = std::env::temp_dir().join(format!("talus-fig-ellipsoid-{}", std::process::id()));
    let shape = "[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n";
    let fig = study(
        &dir,
        "fig.toml",
        &format!(
            "criteria = [{{ model = \"mohr-coulomb\" }}]\n[figures]\nspins = [1.0]\n\
             shell_cohesion = 0.1\nsamples = 3\n{shape}"
        ),
    );
    let out = dir.join("out");
    let (code, _, err) = talus(&[
        "analytic",
        "figures",
        "--config",
        &fig,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("fig4_critical_spin.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    let (rb, lower_global, upper) = (row[0], row[3], row[4]);
    let crit = study(
        &dir,
        "crit.toml",
        &format!(
            "fem = {{ resolution = 6 }}\n{shape}[layout]\nmodel = \"homogeneous\"\n\
             body = {{ cohesion = 0.1 }}\n"
        ),
    );
    let s = json(&["analytic", "critical-spin", "--config", &crit, "--json"]);
    let body = &s["body"]; // a homogeneous body reports under its region name
    let want_upper = body["upper_bound_spin"].as_f64().unwrap();
    let fem_lower = body["lower_bound_spin_global"].as_f64().unwrap();
    assert!(
        rb == 0.0 && (upper - want_upper).abs() < 1e-9,
        "{upper} vs {want_upper}"
    );
    assert!(
        (lower_global - fem_lower).abs() < 5e-3,
        "exact {lower_global} vs fem {fem_lower}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A level-2 icosphere mesh (320 faces) in an OBJ file beside the study, its vertices
/// mapped by `map`.
fn mesh_file(dir: &std::path::Path, name: &str, map: impl Fn([f64; 3]) -> [f64; 3]) {
    std::fs::create_dir_all(dir).unwrap();
    let (v, f) = icosphere(2);
    let v: Vec<[f64; 3]> = v.into_iter().map(map).collect();
    std::fs::write(dir.join(name), obj_text(&v, &f, "test mesh")).unwrap();
}

/// A mesh of the sphere, named relative to its study file and read from another directory,
/// gives the sphere's averaged stress (−4/15 + Ω²/5 along x and y, −4/15 along z) to its
/// faceting error, its facts in `shape_facts`, and the homogeneous upper-bound spin of the
/// sphere shape.
#[test]
fn a_mesh_study_reads_its_file_beside_it() {
    let dir = std::env::temp_dir().join(format!("talus-mesh-{}", std::process::id()));
    mesh_file(&dir.join("meshes"), "ball.obj", |d| {
        d.map(|x| 3.0 * x + 1.0)
    });
    let body =
        "friction_angle_deg = 35.0\n[layout]\nmodel = \"homogeneous\"\nbody = { cohesion = 0.1 }\n";
    let mesh = study(
        &dir,
        "mesh.toml",
        &format!("{body}[shape]\nmodel = \"mesh\"\nfile = \"meshes/ball.obj\"\nscale = 2.0\n"),
    );
    let sphere = study(
        &dir,
        "sphere.toml",
        &format!("{body}[shape]\nmodel = \"sphere\"\n"),
    );
    let spin = 0.6;
    let b = json(&[
        "analytic", "bounds", "--config", &mesh, "--spin", "0.6", "--json",
    ]);
    let mut got: Vec<f64> = b["body"]["average_principal_stress"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    got.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let z = -4.0 / 15.0;
    let xy = z + spin * spin / 5.0;
    for (g, w) in got.iter().zip([z, xy, xy]) {
        assert!((g - w).abs() < 1e-4, "{got:?}");
    }
    let facts = &b["shape_facts"];
    assert_eq!(facts["faces"], 320);
    // radius 3 mesh units (a little less: the faceted ball is inscribed), scale 2
    let r = facts["equal_volume_radius"].as_f64().unwrap();
    assert!(r < 6.0 && r > 5.9, "{r}");
    let spins = |cfg: &str| {
        json(&["analytic", "critical-spin", "--config", cfg, "--json"])["body"]["upper_bound_spin"]
            .as_f64()
            .unwrap()
    };
    let (from_mesh, from_sphere) = (spins(&mesh), spins(&sphere));
    assert!(
        (from_mesh - from_sphere).abs() < 1e-3,
        "{from_mesh} vs {from_sphere}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_meshes_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("talus-badmesh-{}", std::process::id()));
    mesh_file(&dir, "tilted.obj", |d| {
        let p = [1.4 * d[0], d[1], 0.7 * d[2]];
        [p[0], 0.8 * p[1] - 0.6 * p[2], 0.6 * p[1] + 0.8 * p[2]]
    });
    let (v, f) = icosphere(1);
    std::fs::write(
        dir.join("open.obj"),
        obj_text(&v, &f[1..], "one face missing"),
    )
    .unwrap();
    std::fs::write(dir.join("text.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    // a crescent (both poles bent towards +x): its horns look back at the centroid
    mesh_file(&dir, "crescent.obj", |d| {
        [d[0] + 2.5 * d[2] * d[2], d[1], 1.5 * d[2]]
    });
    for (file, needles) in [
        ("missing.obj", vec!["shape", "missing.obj", "cannot read"]),
        (
            "open.obj",
            vec!["shape", "open.obj", "edge between vertices"],
        ),
        ("tilted.obj", vec!["shape", "tilted.obj", "principal axis"]),
        ("text.obj", vec!["text.obj line 2", "outside 1..=1"]),
        (
            "crescent.obj",
            vec!["shape", "crescent.obj", "not star-shaped", "face"],
        ),
    ] {
        let cfg = study(
            &dir,
            "bad.toml",
            &format!("[shape]\nmodel = \"mesh\"\nfile = \"{file}\"\n"),
        );
        critical_spin_fails_with(&cfg, &needles);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An ellipsoid with a core: the finite-element field gives both regions' bounds and
/// critical spins under the sphere's keys, each lower bound below its upper bound, and the
/// core's averaged stress from the finite elements.
#[test]
fn a_core_on_an_ellipsoid_has_bounds_from_finite_elements() {
    let dir = std::env::temp_dir().join(format!("talus-fem-core-{}", std::process::id()));
    let cfg = study(
        &dir,
        "core.toml",
        "fem = { resolution = 6 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n\
         [layout]\nmodel = \"core-shell\"\ncore_radius = 0.5\ncore = { cohesion = 0.2 }\n\
         shell = { cohesion = 0.05 }\n",
    );
    let b = json(&[
        "analytic", "bounds", "--config", &cfg, "--spin", "0.8", "--json",
    ]);
    for key in ["core", "shell"] {
        let r = &b[key];
        let (lo, hi) = (
            r["lowest_cohesion"].as_f64().unwrap(),
            r["highest_cohesion_global"].as_f64().unwrap(),
        );
        assert!(
            lo <= hi && r["average_source"] == "closed form",
            "{key}: {r}"
        );
        assert!(
            r["highest_cohesion_global_location"]["position"].is_array(),
            "{r}"
        );
        // the exact triaxial field's bound, beside the finite elements' (6 levels)
        let exact = r["exact"]["highest_cohesion_global"].as_f64().unwrap();
        assert!((exact - hi).abs() < 2e-3, "{key}: exact {exact}, fem {hi}");
    }
    assert_eq!(b["fem"]["resolution"], 6);
    let s = json(&["analytic", "critical-spin", "--config", &cfg, "--json"]);
    for (key, c) in [("core", 0.2), ("shell", 0.05)] {
        let r = &s[key];
        let (lo, up) = (
            r["lower_bound_spin_global"].as_f64().unwrap(),
            r["upper_bound_spin"].as_f64().unwrap(),
        );
        assert!(lo <= up && r["cohesion"].as_f64() == Some(c), "{key}: {r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[core_shape]` reaches the solve: a spherical core of radius 0.5 in the ellipsoid
/// 1 : 0.8 : 0.6 is named in the output and averages a different stress from the scaled-copy
/// core of the same radius fraction; a core that reaches the surface, and a core shape
/// without a body shape, are errors naming `core_shape`.
#[test]
fn a_spherical_core_shape_reaches_the_finite_elements() {
    let dir = std::env::temp_dir().join(format!("talus-core-shape-{}", std::process::id()));
    let body = "fem = { resolution = 4 }\n[shape]\nmodel = \"ellipsoid\"\naxes = [1.0, 0.8, 0.6]\n";
    let layout = |rb: f64| {
        format!(
            "[layout]\nmodel = \"core-shell\"\ncore_radius = {rb}\ncore = {{ cohesion = 0.2 }}\n\
             shell = {{ cohesion = 0.05 }}\n"
        )
    };
    let sphere_core = "[core_shape]\nmodel = \"sphere\"\n";
    let with_core = study(
        &dir,
        "a.toml",
        &format!("{body}{sphere_core}{}", layout(0.5)),
    );
    let scaled = study(&dir, "b.toml", &format!("{body}{}", layout(0.5)));
    let bounds = |cfg: &str| {
        json(&[
            "analytic", "bounds", "--config", cfg, "--spin", "0.8", "--json",
        ])
    };
    let (a, b) = (bounds(&with_core), bounds(&scaled));
    assert!(a["core_shape"].as_str().unwrap().contains("sphere"), "{a}");
    assert!(b["core_shape"].is_null(), "{b}");
    let avg = |v: &Value| v["core"]["average_principal_stress"][2].as_f64().unwrap();
    assert!(
        (avg(&a) - avg(&b)).abs() > 1e-3,
        "{} vs {}",
        avg(&a),
        avg(&b)
    );
    let too_big = study(
        &dir,
        "c.toml",
        &format!("{body}{sphere_core}{}", layout(0.9)),
    );
    critical_spin_fails_with(&too_big, &["core_shape", "0.9"]);
    let alone = study(&dir, "d.toml", &format!("{sphere_core}{}", layout(0.5)));
    critical_spin_fails_with(&alone, &["core_shape", "[shape]"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The averaged stress of a region does not depend on how the body sits in the mesh: a
/// faceted ellipsoid and the same one turned 30° about the spin axis give the core's
/// averaged principal stresses (finite elements) to 1e-3; `--vtu` writes the mesh once
/// and refuses to overwrite it; `--maps` writes both slices as PNG and SVG.
#[test]
fn averaged_stress_is_invariant_to_turning_the_body() {
    let dir = std::env::temp_dir().join(format!("talus-fem-turn-{}", std::process::id()));
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    mesh_file(&dir, "straight.obj", |d| [1.3 * d[0], d[1], 0.7 * d[2]]);
    mesh_file(&dir, "turned.obj", |d| {
        let p = [1.3 * d[0], d[1], 0.7 * d[2]];
        [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
    });
    let layout = "fem = { resolution = 5 }\n[layout]\nmodel = \"core-shell\"\ncore_radius = 0.6\n";
    let averages = |file: &str, vtu: Option<&str>| {
        let cfg = study(
            &dir,
            &format!("{file}.toml"),
            &format!("{layout}[shape]\nmodel = \"mesh\"\nfile = \"{file}\"\n"),
        );
        let mut args = vec![
            "analytic", "bounds", "--config", &cfg, "--spin", "0.7", "--json",
        ];
        if let Some(v) = vtu {
            args.extend(["--vtu", v]);
        }
        let b = json(&args);
        b["core"]["average_principal_stress"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<f64>>()
    };
    let vtu = dir.join("turned.vtu");
    let vtu = vtu.to_str().unwrap();
    let (a, b) = (
        averages("straight.obj", None),
        averages("turned.obj", Some(vtu)),
    );
    let maps = dir.join("maps");
    let cfg = dir.join("straight.obj.toml");
    let (code, _, err) = talus(&[
        "analytic",
        "bounds",
        "--config",
        cfg.to_str().unwrap(),
        "--spin",
        "0.7",
        "--maps",
        maps.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for stem in ["demand-meridian", "demand-equator", "demand-surface"] {
        let png = std::fs::read(maps.join(format!("{stem}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{stem}.png");
        assert!(maps.join(format!("{stem}.svg")).exists());
    }
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-3, "{a:?} vs {b:?}");
    }
    let text = std::fs::read_to_string(vtu).unwrap();
    assert!(text.contains("Name=\"demand\"") && text.contains("NumberOfComponents=\"9\""));
    let cfg = dir.join("turned.obj.toml");
    assert_fails_with(
        &[
            "analytic",
            "bounds",
            "--config",
            cfg.to_str().unwrap(),
            "--spin",
            "0.7",
            "--vtu",
            vtu,
        ],
        &["--vtu", "exists"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}
