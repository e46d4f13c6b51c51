//! The virtual laboratory: the cell's stress against a closed form, a small triaxial campaign
//! on a cohesionless material, and bad lab configs.

use talus::core::dem::config::PairTable;
use talus::core::dem::particles::{Particles, Vec3};
use talus::core::dem::simulation::Simulation;
use talus::core::lab::cell::{Cell, periodic_box};
mod common;
use common::{assert_fails_with, talus};

fn hertz(k: f64) -> PairTable {
    let t: toml::Table = format!("[contact.normal]\nmodel = \"hertz\"\nstiffness = {k:e}\n")
        .parse()
        .unwrap();
    PairTable::from_config(&t, &["grain".to_string()]).unwrap()
}

/// A simple cubic lattice of spheres of radius a at spacing s < 2a in a periodic box: every
/// grain has six contacts carrying F = k (2a − s)^{3/2}, so the Love-Weber stress is −F/s² on
/// each axis (tension positive), with no shear, and the stiffness dσ/dε is dF/dξ / s.
#[test]
fn love_weber_stress_of_a_compressed_lattice_is_its_closed_form() {
    let (a, s, n, k) = (0.5, 0.99, 4usize, 1.0e4);
    let mut p = Particles::default();
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                let pos = Vec3::new(x as f64, y as f64, z as f64) * s + Vec3::repeat(0.5 * s);
                p.push(pos, a, 1.0, 0);
            }
        }
    }
    let side = n as f64 * s;
    let sim = Simulation::new(
        p,
        hertz(k),
        Vec::new(),
        periodic_box([0.0; 3], [side; 3]),
        1e-4,
        0.05,
    );
    let mut cell = Cell {
        sim,
        lo: [0.0; 3],
        len: [side; 3],
    };
    cell.sim.compute_forces().unwrap();
    let st = cell.measure();
    let xi: f64 = 2.0 * a - s;
    let f = k * xi.powf(1.5);
    for i in 0..3 {
        assert!(
            (st.stress[(i, i)] + f / (s * s)).abs() < 1e-12 * f / (s * s),
            "{}",
            st.stress
        );
        for j in 0..3 {
            if i != j {
                assert!(st.stress[(i, j)].abs() < 1e-12 * f, "{}", st.stress);
            }
        }
        let stiffness = 1.5 * k * xi.sqrt() / s;
        assert!(
            (st.stiffness[i] - stiffness).abs() < 1e-9 * stiffness,
            "{:?}",
            st.stiffness
        );
    }
    assert!((st.coordination - 6.0).abs() < 1e-12);
    // an affine stretch keeps every grain in the box and scales the box
    cell.deform([1e-3, 0.0, -1e-3], 10).unwrap();
    let factor = 1.0 + 1e-3 * 10.0 * 1e-4;
    assert!((cell.len[0] - side * factor).abs() < 1e-12);
    assert!(
        cell.positions()
            .iter()
            .all(|x| (0..3).all(|m| x[m] >= 0.0 && x[m] < cell.len[m]))
    );
}

const LAB: &str = r#"
name = "small"
[sample]
grains = 300
radius = 0.5
radius_ratio = 0.8
density = 1.0
seed = 1
[contact.normal]
model = "hertz"
stiffness = 1.0e5
[contact.damping]
model = "restitution"
coefficient = 0.3
[contact.tangential]
model = "linear-spring"
stiffness = 2000.0
friction = 0.5
[[test]]
kind = "triaxial-compression"
confining = [1.0, 2.0, 4.0]
axial_strain = 0.12
inertial_number = 1.0e-3
"#;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("talus-lab-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The small cell's law with a Sanchez-Scheeres cohesion slot, swept over σ_yy = 0 and 10
/// (a cohesive pull π r² σ_yy of about the contact forces at these pressures).
fn cohesive_sweep() -> String {
    LAB.replace(
        "[contact.tangential]",
        "[contact.cohesion]\nmodel = \"sanchez-scheeres\"\ntensile_strength = 0.0\n[contact.tangential]",
    ) + "[calibration]\ntensile_strengths = [0.0, 10.0]\n"
}

/// Dense frictional spheres (μ = 0.5, no rolling resistance, prepared frictionless) peak at
/// friction angles of about 25-40° in DEM triaxial tests and soften towards critical-state
/// angles of about 20-28° (Thornton 2000, Géotechnique 50:43; Goncu & Luding 2013, Acta
/// Geotechnica 8:629): at σ_yy = 0 the fitted Mohr-Coulomb angles at the peak and over the
/// last fifth of a 12 % shearing must fall there, the cohesion must vanish within three
/// standard errors of a 300-grain cell, and the servo must hold the lateral stresses
/// (measured: φ 29.0° and 24.0°, c −0.005 ± 0.022, servo 0.25-0.35 % rms and 2.4 % at worst).
/// With σ_yy = 10 the same cells must show a cohesion beyond three standard errors of both
/// zero and the cohesionless one: c grows with σ_yy.
#[test]
fn cohesion_grows_from_zero_with_the_interparticle_tensile_strength() {
    let d = scratch("mc");
    let cfg = d.join("lab.toml");
    std::fs::write(&cfg, cohesive_sweep()).unwrap();
    let out = d.join("out");
    let (code, text, err) = talus(&["lab", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}\n{err}");
    let read = |p: std::path::PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let s = read(out.join("sigma_yy_0/summary.json"));
    let (c0, err0) = cohesionless_checks(&s);
    let top = read(out.join("summary.json"));
    let points = top["calibration"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2, "{top}");
    let mc = &points[1]["fit"]["Mohr-Coulomb"];
    let (c, err_c) = (
        mc["cohesion"].as_f64().unwrap(),
        mc["cohesion_error"].as_f64().unwrap(),
    );
    assert!(
        c > 3.0 * err_c && c - c0 > 3.0 * (err_c + err0),
        "c {c} +- {err_c} against {c0} +- {err0}"
    );
    assert_eq!(points[1]["tensile_strength"].as_f64(), Some(10.0));
    assert!(points[1]["rumpf_cohesion"].as_f64().unwrap() > 0.0);
    for f in [
        "calibration.png",
        "sigma_yy_10/pi_plane.svg",
        "sigma_yy_10/triaxial-compression_p4.csv",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The checks of a cohesionless cell's summary; returns its cohesion and standard error.
fn cohesionless_checks(s: &serde_json::Value) -> (f64, f64) {
    let mc = &s["fit"]["Mohr-Coulomb"];
    let phi = mc["friction_angle_deg"].as_f64().unwrap();
    assert!((25.0..40.0).contains(&phi), "peak phi {phi}: {mc}");
    let phi_cs = s["fit_critical"]["Mohr-Coulomb"]["friction_angle_deg"]
        .as_f64()
        .unwrap();
    assert!(
        (18.0..30.0).contains(&phi_cs) && phi_cs < phi,
        "critical phi {phi_cs} against peak {phi}"
    );
    // c ≈ 0 within three standard errors
    let (c, err_c) = (
        mc["cohesion"].as_f64().unwrap(),
        mc["cohesion_error"].as_f64().unwrap(),
    );
    assert!(
        err_c.is_finite() && c.abs() <= 3.0 * err_c,
        "c {c} +- {err_c}"
    );
    for t in s["tests"].as_array().unwrap() {
        // the held stresses: within 1 % of the stress scale (rms) to the peak, 5 % at worst
        let (rms, max) = (
            t["servo_error_rms"].as_f64().unwrap(),
            t["servo_error"].as_f64().unwrap(),
        );
        assert!(rms < 0.01 && max < 0.05, "servo error rms {rms}, max {max}");
        let sigma: Vec<f64> = t["peak"]["sigma"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        // tension positive, ordered, all compressive; the least compressive is near -p
        assert!(
            sigma[0] >= sigma[1] && sigma[1] >= sigma[2] && sigma[0] < 0.0,
            "{sigma:?}"
        );
        let p = t["confining"].as_f64().unwrap();
        assert!((sigma[0] + p).abs() < 0.1 * p, "{sigma:?} at p {p}");
        assert!(t["inertial_number"].as_f64().unwrap() <= 1.0e-3 * (1.0 + 1e-9));
        assert!(!t["critical"].is_null(), "{t}");
    }
    (c, err_c)
}

#[test]
fn bad_lab_configs_name_the_key_and_what_is_allowed() {
    let d = scratch("bad");
    let cfg = d.join("lab.toml");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            LAB.replace("kind = \"triaxial-compression\"", "kind = \"shear-box\""),
            vec!["test[0].kind", "\"true-triaxial\""],
        ),
        (
            LAB.replace(
                "kind = \"triaxial-compression\"",
                "kind = \"true-triaxial\"\nb = 1.5",
            ),
            vec!["test[0].b", "[0, 1]"],
        ),
        (
            LAB.replace(
                "kind = \"triaxial-compression\"",
                "kind = \"true-triaxial\"",
            ),
            vec!["test[0].b", "missing"],
        ),
        (
            LAB.replace("confining = [1.0, 2.0, 4.0]", "confining = [1.0, -2.0]"),
            vec!["test[0].confining[1]", "> 0"],
        ),
        (
            format!(
                "material = \"no/such/experiment.toml\"\n{}",
                &LAB[LAB.find("[[test]]").unwrap()..]
            ),
            vec!["material", "not found"],
        ),
        (
            format!(
                "material = \"lab.toml\"\n{}",
                &LAB[LAB.find("[[test]]").unwrap()..]
            ),
            vec!["material", "not a valid experiment"],
        ),
        (
            LAB.replace("[[test]]", "[[tests]]"),
            vec!["tests", "\"test\""],
        ),
        (
            format!("{LAB}[calibration]\ntensile_strengths = [1.0, 0.5]\n"),
            vec!["calibration.tensile_strengths", "increasing"],
        ),
        (
            // a sweep of sigma_yy needs a cohesion slot to sweep
            format!("{LAB}[calibration]\ntensile_strengths = [0.0, 0.5]\n"),
            vec!["calibration.tensile_strengths", "[contact.cohesion]"],
        ),
        (
            LAB.replace(
                "kind = \"triaxial-compression\"",
                "kind = \"tension\"\nb = 0.5",
            ),
            vec!["test[0].b", "\"tension\" fixes b"],
        ),
        (
            LAB.replace("seed = 1\n", "seed = 1\ntarget_porosity = 1.5\n"),
            vec!["sample.target_porosity", "(0, 1)"],
        ),
        (
            LAB.replace(
                "seed = 1\n",
                "seed = 1\ntarget_porosity = 0.4\npreparation_friction = 0.0\n",
            ),
            vec!["sample.preparation_friction", "target_porosity"],
        ),
        (
            // the aggregate's porosity needs a material with a built aggregate
            LAB.replace("seed = 1\n", "seed = 1\ntarget_porosity = \"aggregate\"\n"),
            vec!["sample.target_porosity", "aggregate.json"],
        ),
    ];
    for (text, needles) in cases {
        std::fs::write(&cfg, &text).unwrap();
        let mut needles = needles;
        needles.push("lab.toml");
        assert_fails_with(
            &[
                "lab",
                cfg.to_str().unwrap(),
                "--out",
                d.join("o").to_str().unwrap(),
            ],
            &needles,
        );
    }
    // a tangential spring too stiff for the cell's step: refused before any grain moves
    std::fs::write(&cfg, LAB.replace("stiffness = 2000.0", "stiffness = 1.0e9")).unwrap();
    assert_fails_with(
        &[
            "lab",
            cfg.to_str().unwrap(),
            "--out",
            d.join("stiff").to_str().unwrap(),
        ],
        &["time.steps_per_contact", "tangential spring's stability"],
    );
    // a material's region that its experiment does not have
    let exp = format!("{}/examples/paper/quick.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::write(
        &cfg,
        format!(
            "material = \"{exp}\"\nregion = \"mantle\"\n{}",
            &LAB[LAB.find("[[test]]").unwrap()..]
        ),
    )
    .unwrap();
    assert_fails_with(&["lab", cfg.to_str().unwrap()], &["region", "\"shell\""]);
    let _ = std::fs::remove_dir_all(&d);
}

/// Rolling resistance makes a packing of spheres more frictional (Ai et al. 2011; Estrada,
/// Taboada & Radjaï 2008, PRE 78:021301, report the peak angle rising with the rolling
/// friction): the same 300-grain cells with a spring-limit rolling slot (μ_r = 0.5) must fit
/// a Mohr-Coulomb angle at least 3° above the cells without one (the suite's 29.0°).
/// About 2 minutes on 2 cores: `cargo test --test lab -- --ignored`.
#[test]
#[ignore]
fn rolling_resistance_raises_the_friction_angle() {
    let d = scratch("rolling");
    let fit_of = |name: &str, text: &str| -> f64 {
        let cfg = d.join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out = d.join(name);
        let (code, t, err) = talus(&["lab", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{t}\n{err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        s["fit"]["Mohr-Coulomb"]["friction_angle_deg"]
            .as_f64()
            .unwrap()
    };
    let plain = fit_of("plain", LAB);
    let rolling = fit_of(
        "rolling",
        &LAB.replace(
            "[[test]]",
            "[contact.rolling]\nmodel = \"spring-limit\"\nfriction = 0.5\ndamping_ratio = 0.3\n[[test]]",
        ),
    );
    assert!(
        rolling > plain + 3.0,
        "phi {rolling} with rolling against {plain}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The small cell's sample with its preparation keys replaced by `sample_keys`.
fn lab_with_sample(sample_keys: &str) -> talus::core::lab::config::LabConfig {
    let text = LAB.replace("seed = 1\n", &format!("seed = 1\n{sample_keys}\n"));
    let table: toml::Table = text.parse().unwrap();
    talus::core::lab::config::LabConfig::from_table(table, std::path::Path::new("."))
        .expect("a valid lab config")
}

/// A `target_porosity` between the dense (frictionless) and the loose (friction 1) packings
/// at the same pressure is reached within its tolerance by lowering the preparation friction,
/// which ends strictly between the two; a target below the densest packing is an error that
/// names the key and the porosity the preparation does reach.
#[test]
fn target_porosity_is_reached_by_lowering_the_preparation_friction() {
    use talus::core::lab::config::POROSITY_TOLERANCE;
    use talus::core::lab::run::prepare_cell;
    let p = 1.0;
    let porosity_at = |keys: &str| {
        let (_, state, prep) = prepare_cell(&lab_with_sample(keys), 0, p).unwrap();
        (state.porosity, prep.friction)
    };
    let (dense, _) = porosity_at("preparation_friction = 0.0");
    let (loose, _) = porosity_at("preparation_friction = 1.0");
    assert!(loose > dense + 0.03, "loose {loose} dense {dense}");
    let target = 0.5 * (dense + loose);
    let (reached, friction) = porosity_at(&format!("target_porosity = {target}"));
    assert!(
        (reached - target).abs() <= POROSITY_TOLERANCE,
        "reached {reached} for target {target} (dense {dense}, loose {loose})"
    );
    assert!(friction > 0.0 && friction < 1.0, "friction {friction}");
    let err = prepare_cell(
        &lab_with_sample(&format!("target_porosity = {}", dense - 0.05)),
        0,
        p,
    )
    .unwrap_err();
    assert!(
        err.contains("sample.target_porosity") && err.contains("densest"),
        "{err}"
    );
}
