//! Experiments assembled from plugins: slot tables in `[contact]` (and the shorthand that
//! expands to them), criteria side by side, any registered layout, and the errors of a config
//! that names them wrongly.

use std::path::{Path, PathBuf};
mod common;
use common::talus;

/// A tiny spin-up (80 grains) written in the shorthand.
const SHORTHAND: &str = r#"
name = "tiny"
[aggregate]
particles = 80
seed = 3
overlap_target = 0.01
compaction_time = 3.0
settle_time = 4.0
[contact]
restitution = 0.5
tangential_ratio = 0.5
friction = 0.5
rolling_friction = 0.8
rolling_damping = 0.3
[spinup]
model = "step-increments"
initial_spin = 0.6
ramp_increment = 0.2
increment = 0.05
hold = 0.5
stop_after_peak = 1.0
max_spin = 0.9
[gravity]
model = "direct"
refresh_every = 2
[layout]
model = "core-shell"
core_radius = 0.5
[output]
series_every = 0.1
snapshots = false
checkpoint_seconds = 1.0e9
"#;

/// The same experiment with the slot tables the shorthand stands for, written out.
const SLOTS: &str = r#"
[contact]
tangential_ratio = 0.5
[contact.normal]
model = "hertz"
stiffness = "auto"
[contact.damping]
model = "restitution"
coefficient = 0.5
[contact.cohesion]
model = "sanchez-scheeres"
[contact.tangential]
model = "linear-spring"
stiffness = "auto"
friction = 0.5
[contact.rolling]
model = "spring-limit"
friction = 0.8
damping_ratio = 0.3
"#;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("talus-plug-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// The shorthand with its `[contact]` table replaced by `contact`.
fn with_contact(contact: &str) -> String {
    let start = SHORTHAND.find("[contact]").unwrap();
    let end = SHORTHAND.find("[spinup]").unwrap();
    format!("{}{contact}\n{}", &SHORTHAND[..start], &SHORTHAND[end..])
}

fn run(dir: &Path, config: &str) -> (PathBuf, serde_json::Value) {
    let out = dir.join("out");
    let (code, _, err) = talus(&["run", config, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    (out, serde_json::from_str(&summary).unwrap())
}

#[test]
fn shorthand_and_its_slot_tables_give_the_same_run_to_the_bit() {
    let (a, b) = (scratch("short"), scratch("slots"));
    let (out_a, sa) = run(&a, &write(&a, "c.toml", SHORTHAND));
    let (out_b, sb) = run(&b, &write(&b, "c.toml", &with_contact(SLOTS)));
    let series = |o: &Path| std::fs::read_to_string(o.join("run_0/series.csv")).unwrap();
    assert!(series(&out_a).lines().count() > 20);
    assert_eq!(series(&out_a), series(&out_b), "the series differ");
    assert_eq!(sa["runs"][0]["peak_spin"], sb["runs"][0]["peak_spin"]);
    assert_eq!(
        sa["runs"][0]["tensile_strength"],
        sb["runs"][0]["tensile_strength"]
    );
    // σ_yy per region and for the interface, 1.5 times the weaker (the shell)
    let s = &sa["runs"][0]["tensile_strength"];
    let (core, shell, interface) = (
        s["core"].as_f64().unwrap(),
        s["shell"].as_f64().unwrap(),
        s["core-shell"].as_f64().unwrap(),
    );
    assert!(core > shell && shell > 0.0, "{s}");
    assert!((interface - 1.5 * shell).abs() < 1e-12 * interface, "{s}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn criteria_side_by_side_and_a_layered_body() {
    let d = scratch("layers");
    let text = SHORTHAND
        .replace(
            "[layout]\nmodel = \"core-shell\"\ncore_radius = 0.5",
            "[layout]\nmodel = \"layers\"\nradii = [0.4, 0.7]\n\
             materials = [{ cohesion = 0.5 }, { cohesion = 0.3 }, { cohesion = 0.1 }]\n\
             names = [\"core\", \"mantle\", \"crust\"]",
        )
        .replace(
            "name = \"tiny\"",
            "name = \"tiny\"\ncriteria = [{ model = \"mohr-coulomb\" }, \
             { model = \"drucker-prager\", fit = \"inscribed\" }, \
             { model = \"drucker-prager\", fit = \"extension\" }]",
        );
    let (out, s) = run(&d, &write(&d, "c.toml", &text));
    let r = &s["runs"][0];
    let regions: Vec<&str> = r["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(regions, ["core", "mantle", "crust"]);
    let grains: u64 = r["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["grains"].as_u64().unwrap())
        .sum();
    assert_eq!(grains, r["particles"].as_u64().unwrap());
    let bounds = r["bounds"].as_object().unwrap();
    assert_eq!(bounds.len(), 3, "{bounds:?}");
    for (label, per_region) in bounds {
        for g in &regions {
            let b = &per_region[*g];
            let (lo, hi) = (
                b["lower_bound_spin"].as_f64(),
                b["upper_bound_spin"].as_f64(),
            );
            // where both bounds exist the averaged stress yields later than the worst point
            if let (Some(lo), Some(hi)) = (lo, hi) {
                assert!(lo <= hi + 1e-9, "{label} {g}: {lo} > {hi}");
            }
        }
        assert!(r["demand_at_peak"][label]["crust"].is_number(), "{r}");
    }
    // the weaker crust fails first under every criterion: its upper bound is the lowest
    let mc = &bounds["Mohr-Coulomb"];
    let up = |g: &str| mc[g]["upper_bound_spin"].as_f64().unwrap_or(f64::INFINITY);
    assert!(
        up("crust") < up("mantle") && up("mantle") < up("core"),
        "{mc:?}"
    );
    // interfaces between every pair of layers; σ grows with cohesion inward
    let s = &r["tensile_strength"];
    assert!(
        s["core"].as_f64() > s["mantle"].as_f64() && s["mantle"].as_f64() > s["crust"].as_f64()
    );
    for pair in ["core-mantle", "core-crust", "mantle-crust"] {
        assert!(s[pair].is_number(), "{s}");
    }
    let header = std::fs::read_to_string(out.join("run_0/series.csv")).unwrap();
    let header = header.lines().next().unwrap();
    for col in [
        "crust_demand_mohr_coulomb",
        "crust_demand_drucker_prager_inscribed",
        "crust_demand_drucker_prager_extension",
        "mantle_sigma3",
    ] {
        assert!(header.split(',').any(|c| c == col), "{col} not in {header}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_config_naming_plugins_wrongly_is_refused_with_its_key() {
    let d = scratch("bad");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            with_contact("[contact]\nfriction = 0.4\n[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = 1.0\nfriction = 0.5"),
            vec!["contact.friction", "[contact.tangential]"],
        ),
        (
            with_contact("[contact.normal]\nmodel = \"hertzian\"\nstiffness = \"auto\""),
            vec!["contact.normal.model", "\"hertz\""],
        ),
        (
            with_contact("[contact.tangential]\nmodel = \"linear-spring\"\nstiffness = \"fast\"\nfriction = 0.5"),
            vec!["contact.tangential.stiffness"],
        ),
        (
            format!("{SHORTHAND}\n[materials.mantle.contact.tangential]\nmodel = \"linear-spring\"\nstiffness = \"auto\"\nfriction = 0.6\n"),
            vec!["materials.mantle", "\"core\", \"shell\""],
        ),
        (
            format!("{SHORTHAND}\n[interfaces.core-crust.cohesion]\nmodel = \"none\"\n"),
            vec!["interfaces.core-crust", "\"core\""],
        ),
        (
            SHORTHAND.replace("name = \"tiny\"", "name = \"tiny\"\ncriteria = [{ model = \"mohr-coulomb\" }, { model = \"mohr-coulomb\" }]"),
            vec!["criteria[1]", "labelled"],
        ),
        (
            SHORTHAND.replace("name = \"tiny\"", "name = \"tiny\"\ncriteria = [{ model = \"tresca\" }]"),
            vec!["criteria[0].model", "\"mohr-coulomb\""],
        ),
        (
            SHORTHAND.replace(
                "[layout]\nmodel = \"core-shell\"\ncore_radius = 0.5",
                "[layout]\nmodel = \"layers\"\nradii = [0.7, 0.4]\nmaterials = [{}, {}, {}]",
            ),
            vec!["layout", "increase"],
        ),
    ];
    for (text, needles) in cases {
        let p = write(&d, "c.toml", &text);
        let (code, _, err) = talus(&["check", &p]);
        assert_eq!(code, 2, "{text}\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains("c.toml"), "the file is not named: {err}");
        for n in needles {
            assert!(err.contains(n), "`{err}` lacks `{n}`");
        }
    }
    // per-material overrides by region name are accepted
    let ok = format!(
        "{SHORTHAND}\n[materials.core.contact.tangential]\nmodel = \"linear-spring\"\nstiffness = \"auto\"\nfriction = 0.6\n[interfaces.core-shell.cohesion]\nmodel = \"sanchez-scheeres\"\n"
    );
    let (code, _, err) = talus(&["check", &write(&d, "c.toml", &ok)]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A lab calibration in the form `talus lab` writes (`calibration.points`): c = 0.2 σ_yy and
/// φ = 35° at every point, so that the measured strength is the nominal one.
const CALIBRATION: &str = r#"{"calibration": {"points": [
  {"tensile_strength": 0.0, "fit": {"Mohr-Coulomb": {"cohesion": 0.0, "cohesion_error": 0.001, "friction_angle_deg": 35.0}}},
  {"tensile_strength": 1.0, "fit": {"Mohr-Coulomb": {"cohesion": 0.2, "cohesion_error": 0.001, "friction_angle_deg": 35.0}}},
  {"tensile_strength": 4.0, "fit": {"Mohr-Coulomb": {"cohesion": 0.8, "cohesion_error": 0.001, "friction_angle_deg": 35.0}}}
]}}"#;

/// `mapping = "calibrated"`: σ_yy = c / 0.2 per region (so core / shell = 0.5 / 0.1 = 5), the
/// interface 1.5 times the shell, and the bounds with the measured strength equal the nominal
/// ones when the calibration measures the nominal φ and c.
#[test]
fn a_calibrated_mapping_inverts_the_measured_curve_and_judges_with_it() {
    let d = scratch("calibrated");
    write(&d, "cal.json", CALIBRATION);
    let cfg = SHORTHAND.replace(
        "[spinup]",
        "[cohesion]\nmapping = \"calibrated\"\ncalibration = \"cal.json\"\n[spinup]",
    );
    let (_, s) = run(&d, &write(&d, "c.toml", &cfg));
    let r = &s["runs"][0];
    let t = &r["tensile_strength"];
    let (core, shell) = (t["core"].as_f64().unwrap(), t["shell"].as_f64().unwrap());
    assert!((core / shell - 5.0).abs() < 1e-12, "{t}");
    assert!(
        (t["core-shell"].as_f64().unwrap() - 1.5 * shell).abs() < 1e-12,
        "{t}"
    );
    // the stress unit is the measured π ρ_b² G R², within a few % of 1
    assert!((shell / 0.5 - 1.0).abs() < 0.1, "{t}");
    let (a, m) = (&r["analytic"], &r["analytic"]["measured"]);
    assert!(
        (m["shell_cohesion"].as_f64().unwrap() - 0.1).abs() < 1e-9,
        "{m}"
    );
    assert!(
        (m["core_cohesion"].as_f64().unwrap() - 0.5).abs() < 1e-9,
        "{m}"
    );
    for k in [
        "shell_lower_bound_spin",
        "shell_upper_bound_spin",
        "core_upper_bound_spin",
    ] {
        let (nominal, measured) = (a[k].as_f64().unwrap(), m[k].as_f64().unwrap());
        assert!(
            (nominal - measured).abs() < 1e-9,
            "{k}: {nominal} vs {measured}"
        );
    }
    // without a calibration, or with a cohesion beyond it: refused, naming the key
    let bad = write(
        &d,
        "bad.toml",
        &SHORTHAND.replace("[spinup]", "[cohesion]\nmapping = \"calibrated\"\n[spinup]"),
    );
    common::assert_fails_with(
        &["run", &bad],
        &["cohesion.calibration", "talus lab", "bad.toml"],
    );
    let far = write(
        &d,
        "far.toml",
        &cfg.replace(
            "core_radius = 0.5",
            "core_radius = 0.5\ncore = { cohesion = 2.0 }",
        ),
    );
    common::assert_fails_with(
        &["run", &far, "--out", d.join("far").to_str().unwrap()],
        &["calibrated", "outside the calibration", "0.8000"],
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A layout that is not concentric (a core off the centre) judged by its own regions: the
/// grains of each region are where the layout puts them, `core_radius` and the shell/core
/// headline keys are null, the bounds come from the sphere's finite elements (no HSS15 point),
/// and every region reports its own demand, losses and displacements. `analytic` keys its
/// output by the same region names and agrees with the run's bounds.
#[test]
fn an_off_centre_core_is_judged_by_its_own_regions() {
    let d = scratch("offset");
    let layout = "[layout]\nmodel = \"offset-core\"\ncore_radius = 0.45\n\
                  centre = [0.4, 0.0, 0.0]\ncore = { cohesion = 0.5 }\nshell = { cohesion = 0.1 }";
    let text = SHORTHAND.replace(
        "[layout]\nmodel = \"core-shell\"\ncore_radius = 0.5",
        layout,
    );
    let (out, s) = run(&d, &write(&d, "c.toml", &text));
    let r = &s["runs"][0];
    assert_eq!(r["concentric"], false, "{r}");
    assert!(
        r["core_radius"].is_null() && r["core_intact"].is_null(),
        "{r}"
    );
    let regions = r["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 2);
    let (core, shell) = (&regions[0], &regions[1]);
    assert_eq!(
        (core["name"].as_str(), shell["name"].as_str()),
        (Some("core"), Some("shell"))
    );
    // the core holds about its volume share of the 80 grains (0.45³ = 9 %), all on the +x side
    let n = r["particles"].as_u64().unwrap() as f64;
    let in_core = core["grains"].as_u64().unwrap() as f64;
    assert!((in_core / n - 0.091).abs() < 0.06, "{in_core} of {n}");
    assert!((core["volume_fraction"].as_f64().unwrap() - 0.091125).abs() < 2e-3);
    let csv = std::fs::read_to_string(out.join("run_0/displacement.csv")).unwrap();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[6] == "0" {
            assert!(f[0].parse::<f64>().unwrap() > 0.0, "a core grain at {line}");
        }
    }
    for g in regions {
        for k in ["demand_at_peak", "displacement_mean", "lofted", "escaped"] {
            assert!(g[k].is_number(), "{k} of {g}");
        }
        assert!(g["intact_at_peak"].is_boolean(), "{g}");
    }
    let mc = &r["bounds"]["Mohr-Coulomb"];
    for g in ["core", "shell"] {
        assert!(mc[g]["lower_bound_spin"].is_null(), "no HSS15 point: {mc}");
        let lo = mc[g]["lower_bound_spin_global"].as_f64().unwrap();
        let hi = mc[g]["upper_bound_spin"].as_f64().unwrap();
        assert!(lo < hi, "{g}: {lo} {hi}");
    }
    // the strong core yields later than the weak shell
    assert!(
        mc["core"]["upper_bound_spin"].as_f64() > mc["shell"]["upper_bound_spin"].as_f64(),
        "{mc}"
    );
    // analytic on the same layout: the same names, the same finite-element bounds
    let study = write(
        &d,
        "study.toml",
        &format!("friction_angle_deg = 35.0\n{layout}\n"),
    );
    let (code, text, err) = talus(&["analytic", "critical-spin", "--config", &study, "--json"]);
    assert_eq!(code, 0, "{err}");
    let a: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(a["concentric"], false);
    for g in ["core", "shell"] {
        let (x, y) = (
            a[g]["upper_bound_spin"].as_f64().unwrap(),
            mc[g]["upper_bound_spin"].as_f64().unwrap(),
        );
        assert!((x - y).abs() < 1e-9, "{g}: analytic {x}, run {y}");
    }
    // the sphere's closed forms are not used for it, and flags naming a shell are refused
    let (code, _, err) = talus(&[
        "analytic",
        "critical-spin",
        "--config",
        &study,
        "--cohesion",
        "0.2",
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains("--cohesion") && err.contains("not concentric"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
