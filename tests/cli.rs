//! The `talus` command line: the JSON contracts, overrides, SI output, figures, and clear
//! errors (non-zero exit, the option or key named, what is allowed) on bad input.

use serde_json::Value;
mod common;
use common::{assert_fails_with, talus};

fn json(args: &[&str]) -> Value {
    let (code, out, err) = talus(args);
    assert_eq!(code, 0, "talus {args:?} failed: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn bounds_json_contract() {
    let v = json(&[
        "analytic",
        "bounds",
        "--spin",
        "1.3",
        "--core-radius",
        "0",
        "--json",
    ]);
    assert!(v["core"].is_null());
    // two independent implementations: 0.13792 and 0.30090
    assert!((num(&v["shell"]["lowest_cohesion"]) - 0.13792).abs() < 1e-5);
    assert!((num(&v["shell"]["highest_cohesion"]) - 0.30090).abs() < 1e-5);
    assert!(
        num(&v["shell"]["highest_cohesion_global"]) >= num(&v["shell"]["highest_cohesion"]) - 1e-12
    );
    assert!(v["shell"]["highest_cohesion_global_location"]["radius"].is_number());

    let v = json(&[
        "analytic",
        "bounds",
        "--spin",
        "1.3",
        "--core-radius",
        "0.5",
        "--json",
    ]);
    for region in ["shell", "core"] {
        for k in [
            "lowest_cohesion",
            "highest_cohesion",
            "highest_cohesion_global",
        ] {
            assert!(v[region][k].is_number(), "{region}.{k} in {v}");
        }
    }
    assert!(num(&v["core"]["lowest_cohesion"]) > num(&v["shell"]["lowest_cohesion"]));
}

#[test]
fn criterion_option_changes_the_point_bound_not_the_averaged_one() {
    let a = json(&[
        "analytic",
        "bounds",
        "--spin",
        "1.3",
        "--core-radius",
        "0.7",
        "--json",
    ]);
    let b = json(&[
        "analytic",
        "bounds",
        "--spin",
        "1.3",
        "--core-radius",
        "0.7",
        "--criterion",
        "drucker-prager",
        "--json",
    ]);
    assert_eq!(b["criterion"], "drucker-prager");
    assert!(
        (num(&a["shell"]["lowest_cohesion"]) - num(&b["shell"]["lowest_cohesion"])).abs() < 1e-12
    );
    assert!(
        (num(&a["shell"]["highest_cohesion"]) - num(&b["shell"]["highest_cohesion"])).abs() > 1e-3
    );
}

#[test]
fn critical_spin_json_contract_and_si() {
    let v = json(&[
        "analytic",
        "critical-spin",
        "--cohesion",
        "0.1",
        "--core-radius",
        "0.5",
        "--core-cohesion",
        "0.5",
        "--density",
        "2000",
        "--radius",
        "1000",
        "--json",
    ]);
    let (lo, up) = (
        num(&v["shell"]["lower_bound_spin"]),
        num(&v["shell"]["upper_bound_spin"]),
    );
    assert!(
        lo < 1.16 && 1.16 < up,
        "seed SSDEM peak 1.16 must be enclosed: {lo} {up}"
    );
    assert!(
        num(&v["core"]["lower_bound_spin"]) > up,
        "the core must outlast the shell"
    );
    // SI: period = 2π / (Ω sqrt(π G ρ)) in hours
    let unit = (std::f64::consts::PI * 6.6743e-11 * 2000.0f64).sqrt();
    let expect = 2.0 * std::f64::consts::PI / (up * unit) / 3600.0;
    assert!((num(&v["shell"]["upper_bound_period_hours"]) - expect).abs() < 1e-9);
    assert!((num(&v["si"]["stress_unit_pa"]) - 838.7).abs() < 0.1);

    let v = json(&[
        "analytic",
        "critical-spin",
        "--cohesion",
        "0.1",
        "--core-radius",
        "0",
        "--json",
    ]);
    assert!(v["core"].is_null());
}

#[test]
fn config_file_is_read_and_flags_override_it() {
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper/analytic.toml");
    let v = json(&["analytic", "bounds", "--config", cfg, "--json"]);
    assert_eq!(num(&v["spin"]), 1.3);
    assert_eq!(num(&v["layout"]["core_radius"]), 0.5);
    assert!(v["si"]["period_hours"].is_number());
    let w = json(&[
        "analytic",
        "bounds",
        "--config",
        cfg,
        "--core-radius",
        "0.7",
        "--spin",
        "1.2",
        "--json",
    ]);
    assert_eq!(num(&w["layout"]["core_radius"]), 0.7);
    assert_eq!(num(&w["spin"]), 1.2);
    // critical-spin takes the materials from the file (shell 0.1, core 0.5)
    let c = json(&["analytic", "critical-spin", "--config", cfg, "--json"]);
    assert_eq!(num(&c["shell"]["cohesion"]), 0.1);
    assert_eq!(num(&c["core"]["cohesion"]), 0.5);
}

#[test]
fn bad_input_is_a_clear_error() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["analytic", "bounds", "--spin", "1", "--core-radius", "1.0"],
            &["--core-radius", "[0, 1)"],
        ),
        (
            &["analytic", "bounds", "--spin", "1", "--core-radius", "-0.1"],
            &["--core-radius", "[0, 1)"],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--core-radius",
                "0.5",
                "--poisson",
                "0.5",
            ],
            &["--poisson", "(-1, 0.5)"],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "nan",
                "--core-radius",
                "0.5",
            ],
            &["--spin", "not finite"],
        ),
        (
            &["analytic", "bounds", "--spin", "1", "--core-radius", "inf"],
            &["--core-radius", "not finite"],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--core-radius",
                "0.5",
                "--criterion",
                "tresca",
            ],
            &[
                "--criterion",
                "tresca",
                "\"mohr-coulomb\"",
                "\"drucker-prager\"",
            ],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--core-radius",
                "0.5",
                "--friction-angle",
                "95",
            ],
            &["--friction-angle", "(0, 90)"],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--core-radius",
                "0.5",
                "--density",
                "2000",
            ],
            &["--radius"],
        ),
        (
            &["analytic", "bounds", "--spin", "1"],
            &["--core-radius", "missing"],
        ),
        (
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--config",
                "/nonexistent/study.toml",
            ],
            &["/nonexistent/study.toml", "cannot read"],
        ),
        (
            &["analytic", "critical-spin", "--core-radius", "0.5"],
            &["--cohesion", "missing"],
        ),
    ];
    for (args, needles) in cases {
        let (code, _out, err) = talus(args);
        assert_ne!(code, 0, "{args:?} should fail");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        for n in *needles {
            assert!(err.contains(n), "{args:?}: `{err}` lacks `{n}`");
        }
    }
}

#[test]
fn bad_config_files_name_file_and_key() {
    let dir = std::env::temp_dir().join(format!("talus-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "malformed.toml",
            "spin = = 1",
            vec!["malformed.toml", "malformed TOML"],
        ),
        (
            "unknown.toml",
            "spinn = 1.0",
            vec!["unknown.toml", "`spinn`", "\"spin\""],
        ),
        (
            "crit.toml",
            "criterion = { model = \"drucker-prager\", fit = \"outer\" }",
            vec!["criterion.fit", "\"compression\""],
        ),
        (
            "layout.toml",
            "[layout]\nmodel = \"core-shell\"\ncore_radius = 1.5",
            vec!["layout.core_radius", "[0, 1)"],
        ),
        (
            "nu.toml",
            "poisson_ratio = 0.7\n[layout]\nmodel = \"homogeneous\"",
            vec!["poisson_ratio", "(-1, 0.5)"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        assert_fails_with(
            &[
                "analytic",
                "bounds",
                "--spin",
                "1",
                "--config",
                p.to_str().unwrap(),
            ],
            &needles,
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn figures_writes_csv_png_and_svg() {
    let dir = std::env::temp_dir().join(format!("talus-figs-{}", std::process::id()));
    let cfg = std::env::temp_dir().join(format!("talus-figs-{}.toml", std::process::id()));
    std::fs::write(&cfg, "[figures]\nspins = [1.2, 1.3]\nsamples = 11\n").unwrap();
    let (code, _, err) = talus(&[
        "analytic",
        "figures",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for stem in [
        "fig2a_shell_cohesion",
        "fig2b_core_cohesion",
        "fig4_critical_spin",
    ] {
        for ext in ["csv", "svg", "png"] {
            let p = dir.join(format!("{stem}.{ext}"));
            let meta = std::fs::metadata(&p).unwrap_or_else(|_| panic!("{} missing", p.display()));
            assert!(meta.len() > 100, "{} is empty", p.display());
        }
    }
    let png = std::fs::read(dir.join("fig4_critical_spin.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // both criteria, 11 radii each, in the Fig. 4 data; SSDEM-free analytic curves only
    let csv = std::fs::read_to_string(dir.join("fig4_critical_spin.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 11);
    assert!(csv.contains("Mohr-Coulomb") && csv.contains("Drucker-Prager (compression)"));
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_file(&cfg).unwrap();
}

#[test]
fn plugins_lists_every_registered_plugin() {
    let v = json(&["plugins", "--json"]);
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    for n in [
        "mohr-coulomb",
        "drucker-prager",
        "homogeneous",
        "core-shell",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let cs = v
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == "core-shell")
        .unwrap();
    let p = cs["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "core_radius")
        .unwrap();
    assert_eq!(p["kind"]["type"], "number");
    assert_eq!(p["kind"]["max"], 1.0);
    let (code, text, _) = talus(&["plugins"]);
    assert_eq!(code, 0);
    assert!(text.contains("yield-criterion:") && text.contains("body-layout:"));
}

/// `docs/plugins.md` carries the reference `talus plugins --markdown` writes: it must be the
/// current one, so that the documented parameters, units and ranges are the registry's.
#[test]
fn the_plugin_reference_in_docs_is_current() {
    let (code, text, err) = talus(&["plugins", "--markdown"]);
    assert_eq!(code, 0, "{err}");
    for name in ["`jkr`", "`fmm`", "`core-shell`", "| `work_of_adhesion` |"] {
        assert!(text.contains(name), "{name} missing from the reference");
    }
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/plugins.md")).unwrap();
    let at = doc
        .find("## Reference")
        .expect("docs/plugins.md has a ## Reference section");
    assert!(
        doc[at..].trim_end() == text.trim_end(),
        "docs/plugins.md is out of date: replace its \"## Reference\" section with the output \
         of `cargo run --release -- plugins --markdown`"
    );
}

#[test]
fn probe_collision_contract_and_errors() {
    let hertz = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/contact/hertz_dashpot.toml"
    );
    let v = json(&[
        "probe",
        "collision",
        "--contact",
        hertz,
        "--radius",
        "0.05",
        "--density",
        "1.5",
        "--velocity",
        "1",
        "--json",
    ]);
    for k in ["restitution", "contact_time", "max_overlap"] {
        let rel = num(&v["relative_error"][k]).abs();
        assert!(
            rel < 5e-3,
            "{k}: engine vs exact integration differ by {rel}"
        );
    }
    assert!((0.0..1.0).contains(&num(&v["restitution"])));
    let o = json(&[
        "probe",
        "collision",
        "--contact",
        hertz,
        "--radius",
        "0.05",
        "--density",
        "1.5",
        "--velocity",
        "1",
        "--angle",
        "30",
        "--json",
    ]);
    assert!(
        o["tangential"]["restitution"].is_number() && o["tangential"]["spin_after"].is_number()
    );

    let dir = std::env::temp_dir().join(format!("talus-probe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "unknown.toml",
            "[contact.normal]\nmodel = \"hertzz\"\nstiffness = 1.0",
            vec![
                "unknown.toml",
                "contact.normal.model",
                "\"hertz\"",
                "\"hooke\"",
            ],
        ),
        (
            "negative.toml",
            "[contact.normal]\nmodel = \"hertz\"\nstiffness = -1.0",
            vec!["contact.normal.stiffness", "-1"],
        ),
        (
            "nonfinite.toml",
            "[contact.normal]\nmodel = \"hertz\"\nstiffness = inf",
            vec!["contact.normal.stiffness", "inf"],
        ),
        (
            "slot.toml",
            "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0\n[contact.rolll]\nmodel = \"spring-limit\"",
            vec!["contact.rolll", "\"rolling\""],
        ),
        (
            "nonormal.toml",
            "[contact.damping]\nmodel = \"linear-dashpot\"\ncoefficient = 1.0",
            vec!["contact.normal", "missing"],
        ),
        (
            "restit.toml",
            "[contact.normal]\nmodel = \"hertz\"\nstiffness = 1.0\n[contact.damping]\nmodel = \"restitution\"\ncoefficient = 1.5",
            vec!["contact.damping.coefficient", "(0, 1]"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        assert_fails_with(
            &[
                "probe",
                "collision",
                "--contact",
                p.to_str().unwrap(),
                "--radius",
                "0.05",
                "--density",
                "1.5",
                "--velocity",
                "1",
            ],
            &needles,
        );
    }
    let (code, _, err) = talus(&[
        "probe",
        "collision",
        "--contact",
        hertz,
        "--radius",
        "-1",
        "--density",
        "1.5",
        "--velocity",
        "1",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--radius"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Hostile command lines of the reliability review, each a clear error (or, for the
/// critical-spin JSON, the honest layout) instead of garbage with exit 0.
#[test]
fn hostile_command_lines_give_clear_errors() {
    assert_fails_with(
        &[
            "analytic",
            "bounds",
            "--spin",
            "1.2",
            "--core-radius",
            "0",
            "--density",
            "1e308",
            "--radius",
            "1e308",
        ],
        &["--density", "not finite"],
    );
    assert_fails_with(
        &["check", "/dev/zero"],
        &["/dev/zero", "not a regular file"],
    );
    let dir = std::env::temp_dir().join(format!("talus-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("figures.toml");
    std::fs::write(&f, "[figures]\nspins = []\n").unwrap();
    assert_fails_with(
        &[
            "analytic",
            "figures",
            "--config",
            f.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ],
        &["figures.spins", "at least one spin"],
    );
    assert!(!dir.join("out").join("fig2a.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
    // the probe refuses what it cannot resolve, with exit 1
    let probe = |radius: &str, velocity: &str, extra: &[&str]| {
        let mut args = vec![
            "probe",
            "collision",
            "--contact",
            "examples/contact/hertz_dashpot.toml",
            "--radius",
            radius,
            "--density",
            "1.5",
            "--velocity",
            velocity,
        ];
        args.extend_from_slice(extra);
        talus(&args)
    };
    for (radius, velocity, extra, says) in [
        ("0.05", "1e6", &[][..], "radii"),
        ("1e-6", "1", &[][..], "steps"),
        ("0.05", "0.1", &["--dt", "1e-300"][..], "steps"),
    ] {
        let (code, _, err) = probe(radius, velocity, extra);
        assert_ne!(code, 0, "{radius} {velocity} {extra:?}");
        assert!(err.contains(says) && !err.contains("panicked"), "{err}");
    }
    // flags take negative numbers
    let (code, _, err) = probe("0.05", "0.1", &["--spin", "-1e-5"]);
    assert_eq!(code, 0, "{err}");
    // critical-spin reports the cohesions it used
    let v = json(&[
        "analytic",
        "critical-spin",
        "--cohesion",
        "0.1",
        "--core-radius",
        "0.5",
        "--json",
    ]);
    assert_eq!(
        v["layout"]["core"]["cohesion"], v["core"]["cohesion"],
        "{v}"
    );
}

/// `replot` redraws an experiment directory's figures from its results alone (here a copy
/// of `results/convergence-3000` without its figures): both figures come back as PNG and
/// SVG at the panels' size, the run's displacement slices are kept where its
/// `displacement.csv` was dropped, a directory that is no experiment is a clear error, and a
/// lab calibration's figure is redrawn from its `summary.json`.
#[test]
fn replot_redraws_an_experiment_directory_from_its_results() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/convergence-3000");
    let dir = std::env::temp_dir().join(format!("talus-replot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("run_0")).unwrap();
    for f in [
        "config.toml",
        "aggregate.json",
        "summary.json",
        "run_0/result.json",
        "run_0/series.csv",
    ] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    let (code, text, err) = talus(&["replot", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}\n{err}");
    // PNG width and height: IHDR bytes 16..24; one 560×440 panel per criterion
    let size = |p: &std::path::Path| {
        let b = std::fs::read(p).unwrap_or_else(|_| panic!("{} missing", p.display()));
        assert_eq!(&b[1..4], b"PNG");
        let word = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
        (word(16), word(20))
    };
    assert_eq!(size(&dir.join("spin_vs_time.png")), (560, 440));
    assert_eq!(size(&dir.join("peaks_vs_bounds.png")), (1120, 440));
    assert!(dir.join("peaks_vs_bounds.svg").exists());
    assert!(!dir.join("run_0/displacement_slices.png").exists());
    assert_fails_with(
        &["replot", dir.join("run_0").to_str().unwrap()],
        &["DIR", "config.toml"],
    );
    // a lab calibration is redrawn from its summary alone
    let lab = dir.join("lab");
    std::fs::create_dir_all(&lab).unwrap();
    let cal = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results/calibration-quick/total/summary.json");
    std::fs::copy(cal, lab.join("summary.json")).unwrap();
    let (code, text, err) = talus(&["replot", lab.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}\n{err}");
    assert_eq!(size(&lab.join("calibration.png")), (1120, 440));
    // a lab run is redrawn from its summary, curves and config (its material beside it)
    let quick = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/lab-quick");
    let run = dir.join("lab-run");
    for (from, to) in [
        ("materials", dir.join("materials")),
        ("out-shell-c0", run.clone()),
    ] {
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(quick.join(from)).unwrap() {
            let e = e.unwrap().path();
            if e.extension()
                .is_some_and(|x| x == "toml" || x == "json" || x == "csv")
            {
                std::fs::copy(&e, to.join(e.file_name().unwrap())).unwrap();
            }
        }
    }
    let (code, text, err) = talus(&["replot", run.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}\n{err}");
    assert!(text.contains("5 tests of a lab run"), "{text}");
    assert_eq!(size(&run.join("stress_strain.png")), (1120, 440));
    assert_eq!(size(&run.join("pi_plane.png")), (560, 440));
    // a curve that is not one: an error naming the file and the line
    let curve = run.join("triaxial-compression_p0.1.csv");
    let mut broken = std::fs::read_to_string(&curve).unwrap();
    broken.push_str("1.0,2.0\n");
    std::fs::write(&curve, broken).unwrap();
    assert_fails_with(
        &["replot", run.to_str().unwrap()],
        &["triaxial-compression_p0.1.csv", "2 columns, not 7"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An unknown `TALUS_SIMD` value is refused up front with the allowed values (exit 2), not
/// silently ignored.
#[test]
fn unknown_simd_cap_is_refused() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["plugins"])
        .env("TALUS_SIMD", "avx3")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("TALUS_SIMD=avx3") && err.contains("base, avx2 and avx512"),
        "{err}"
    );
}

/// A binary built without the `mpi` feature, started as several MPI ranks, refuses `run`,
/// `resume` and `lab` (each rank would write the same directory) and says how to build one
/// that shares the work; one rank is a plain run.
#[cfg(not(feature = "mpi"))]
#[test]
fn several_ranks_without_the_mpi_feature_are_refused() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/paper/quick.toml");
    let lab = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/lab/quick-shell.toml");
    let dir = std::env::temp_dir().join(format!("talus-ranks-{}", std::process::id()));
    for args in [
        vec!["run", config, "--out", dir.to_str().unwrap()],
        vec!["resume", dir.to_str().unwrap()],
        vec!["lab", lab, "--out", dir.to_str().unwrap()],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_talus"))
            .args(&args)
            .env("OMPI_COMM_WORLD_SIZE", "2")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("2 MPI ranks"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!dir.exists(), "a refused command wrote its directory");
    // one rank goes on to the command itself: here, to a missing config
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_talus"))
        .args(["run", "/nonexistent/one-rank.toml"])
        .env("OMPI_COMM_WORLD_SIZE", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("one-rank.toml") && !err.contains("MPI"),
        "{err}"
    );
}
