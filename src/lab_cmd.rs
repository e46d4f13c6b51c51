//! `talus lab CONFIG`: element tests on the material of a config, their curves, the fitted
//! criteria, `summary.json` and the plots (stress-strain, volumetric, π plane).

use crate::experiment_cmd::CmdError;
use crate::lab_plots::PlottedTest;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::Path;
use talus_core::io::write_atomic;
use talus_core::lab::config::LabConfig;
use talus_core::lab::fit::fit;
use talus_core::lab::run::{CurveRow, TestResult, run_test};
use talus_core::stress::PrincipalStresses;
use talus_core::yield_criterion::YieldCriterion;

/// `talus lab CONFIG [--out DIR] [--set k=v] [--json]`.
pub fn run(
    config: &Path,
    out: Option<&Path>,
    sets: &[String],
    json_out: bool,
) -> Result<String, CmdError> {
    crate::ranks::Ranks::refuse_many("talus lab").map_err(CmdError::Run)?;
    let cfg = LabConfig::load(config, sets)?;
    let (out, _lock) = crate::experiment_cmd::claim_output(
        out,
        &cfg.name,
        &cfg.table_toml,
        |dir| {
            format!(
                "{dir} already holds a lab run with a different config; use a new --out or delete it"
            )
        },
    )?;
    let jobs: Vec<Job> = (0..cfg.laws.len())
        .flat_map(|v| {
            cfg.tests.iter().enumerate().flat_map(move |(k, t)| {
                t.confining.iter().map(move |&p| Job {
                    variant: v,
                    test: k,
                    pressure: p,
                })
            })
        })
        .collect();
    let results = run_jobs(&cfg, &jobs);
    let mut done: Vec<Vec<TestResult>> = vec![Vec::new(); cfg.laws.len()];
    let mut errors = Vec::new();
    for (r, job) in results.into_iter().zip(&jobs) {
        match r {
            Ok(r) => done[job.variant].push(r),
            Err(e) => errors.push(format!(
                "{}test[{}] at p = {}: {e}",
                sigma_prefix(&cfg, job.variant),
                job.test,
                job.pressure
            )),
        }
    }
    let mut summaries = Vec::new();
    for (v, done) in done.iter().enumerate() {
        let dir = variant_dir(&out, &cfg, v);
        std::fs::create_dir_all(&dir)
            .map_err(|e| CmdError::Run(format!("{}: {e}", dir.display())))?;
        for r in done {
            write_curve(&dir.join(curve_name(&r.kind, r.b, r.confining)), r)?;
        }
        let summary = summary_json(&cfg, v, done);
        write_json(&dir.join("summary.json"), &summary)?;
        let (failed, warned) = fit_failures(&summary, &sigma_prefix(&cfg, v));
        errors.extend(failed);
        for w in warned {
            eprintln!("warning: {w}");
        }
        let plotted: Vec<_> = done.iter().map(PlottedTest::of).collect();
        crate::lab_plots::plots(&dir, &cfg.criteria, &plotted, &summary).map_err(CmdError::Run)?;
        summaries.push(summary);
    }
    let (summary, text) = if cfg.calibration {
        let top = calibration_json(&cfg, &summaries);
        crate::lab_plots::calibration_plot(&out.join("calibration"), &top)
            .map_err(CmdError::Run)?;
        let text = calibration_report(&top);
        (top, text)
    } else {
        let text = report(&summaries[0], &out.join("summary.json"));
        (summaries.remove(0), text)
    };
    let sp = out.join("summary.json");
    write_json(&sp, &summary)?;
    let mut text = if json_out {
        serde_json::to_string_pretty(&summary).expect("json")
    } else {
        text
    };
    if !errors.is_empty() {
        text += &format!("\n{}", errors.join("\n"));
        return Err(CmdError::Run(text));
    }
    Ok(text)
}

/// One cell to run: a law of the config, a test and a confining pressure.
struct Job {
    variant: usize,
    test: usize,
    pressure: f64,
}

fn sigma_prefix(cfg: &LabConfig, variant: usize) -> String {
    match (cfg.calibration, cfg.laws[variant].tensile_strength) {
        (true, Some(s)) => format!("sigma_yy {s}: "),
        _ => String::new(),
    }
}

/// Where the curves of law `variant` go: the output directory, or with a calibration sweep
/// one `sigma_yy_<value>` directory per tensile strength.
fn variant_dir(out: &Path, cfg: &LabConfig, variant: usize) -> std::path::PathBuf {
    match (cfg.calibration, cfg.laws[variant].tensile_strength) {
        (true, Some(s)) => out.join(format!("sigma_yy_{s}")),
        _ => out.to_path_buf(),
    }
}

fn write_json(path: &Path, v: &serde_json::Value) -> Result<(), CmdError> {
    write_atomic(
        path,
        serde_json::to_string_pretty(v).expect("json").as_bytes(),
    )
    .map_err(|e| CmdError::Run(e.to_string()))
}

/// The calibration's summary: per σ_yy the fits of every criterion, the cells' porosity and
/// coordination, and the Rumpf estimate of the cohesion with the fitted friction angle.
fn calibration_json(cfg: &LabConfig, summaries: &[serde_json::Value]) -> serde_json::Value {
    let first = cfg.criteria[0].label();
    let points: Vec<serde_json::Value> = summaries
        .iter()
        .zip(&cfg.laws)
        .map(|(s, law)| {
            let tests = s["tests"].as_array().cloned().unwrap_or_default();
            let mean = |key: &str| {
                tests.iter().filter_map(|t| t[key].as_f64()).sum::<f64>()
                    / tests.len().max(1) as f64
            };
            let (porosity, coordination) = (mean("porosity"), mean("coordination"));
            let sigma = law.tensile_strength.unwrap_or(0.0);
            let rumpf = s["fit"][&first]["friction_angle_deg"].as_f64().map(|phi| {
                talus_core::experiment::scaling::cohesion_for_tensile_strength(
                    sigma,
                    porosity,
                    coordination,
                    phi.to_radians(),
                )
            });
            json!({
                "tensile_strength": sigma,
                "fit": s["fit"],
                "fit_critical": s["fit_critical"],
                "porosity": porosity,
                "coordination": coordination,
                "rumpf_cohesion": rumpf,
                "tests": tests.len(),
            })
        })
        .collect();
    json!({
        "name": cfg.name,
        "stress_sign": "tension positive",
        "material": summaries.first().map(|s| s["material"]["source"].clone()),
        "calibration": {
            "criterion": first,
            "points": points,
            "rumpf": "c = sigma_yy (1 - porosity) Z (1 + sin phi) / (8 cos phi), with the cells' porosity and coordination and the fitted phi",
            "directories": cfg.laws.iter().map(|l| format!("sigma_yy_{}", l.tensile_strength.unwrap_or(0.0))).collect::<Vec<_>>(),
        },
    })
}

fn calibration_report(top: &serde_json::Value) -> String {
    let cal = &top["calibration"];
    let label = cal["criterion"].as_str().unwrap_or("");
    let mut s = format!("calibration ({label}):\n sigma_yy      c       +-       phi   Rumpf c\n");
    for p in cal["points"].as_array().into_iter().flatten() {
        let f = &p["fit"][label];
        let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        s += &format!(
            " {:<9} {:>8.4} {:>8.4} {:>7.2} {:>8.4}\n",
            num(&p["tensile_strength"]),
            num(&f["cohesion"]),
            num(&f["cohesion_error"]),
            num(&f["friction_angle_deg"]),
            num(&p["rumpf_cohesion"]),
        );
    }
    s
}

fn style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>22} [{bar:30}] {percent:>3}% (eta {eta})")
        .expect("template")
        .progress_chars("=> ")
}

/// Every (law, test, pressure) job, as many at once as there are cores.
fn run_jobs(cfg: &LabConfig, jobs: &[Job]) -> Vec<Result<TestResult, String>> {
    let bars = MultiProgress::new();
    let job_bars: Vec<ProgressBar> = jobs
        .iter()
        .map(|j| {
            bars.add(
                ProgressBar::new(1000)
                    .with_style(style())
                    .with_prefix(format!(
                        "{}{} {}",
                        sigma_prefix(cfg, j.variant),
                        cfg.tests[j.test].kind.name,
                        j.pressure
                    )),
            )
        })
        .collect();
    crate::jobs::run_side_by_side(jobs.len(), |j| {
        let job = &jobs[j];
        let (k, p) = (job.test, job.pressure);
        let bar = &job_bars[j];
        let r = run_test(cfg, job.variant, &cfg.tests[k], p, &|f| {
            bar.set_position((f * 1000.0) as u64)
        });
        bar.finish();
        r
    })
}

/// The file name of a test's curve: `{kind}_p{confining}.csv`, with `_b{b}` before the
/// pressure for `true-triaxial` (whose tests differ by b at one pressure).
fn curve_name(kind: &str, b: f64, confining: f64) -> String {
    if kind == "true-triaxial" {
        format!("{kind}_b{b}_p{confining}.csv")
    } else {
        format!("{kind}_p{confining}.csv")
    }
}

/// The columns of a curve file, in order.
const CURVE_HEADER: &str = "axial_strain,volumetric_strain,s1,s2,s3,porosity,coordination";

fn write_curve(path: &Path, r: &TestResult) -> Result<(), CmdError> {
    let mut s = format!("{CURVE_HEADER}\n");
    for row in &r.curve {
        s += &format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.4}\n",
            row.axial_strain,
            row.volumetric_strain,
            row.s[0],
            row.s[1],
            row.s[2],
            row.porosity,
            row.coordination
        );
    }
    write_atomic(path, s.as_bytes()).map_err(|e| CmdError::Run(e.to_string()))
}

/// The summary contract: material, tests (tension positive), fits by criterion.
fn summary_json(cfg: &LabConfig, variant: usize, done: &[TestResult]) -> serde_json::Value {
    let peaks: Vec<PrincipalStresses> = done
        .iter()
        .map(|r| PrincipalStresses(r.peak.sigma))
        .collect();
    let critical: Vec<PrincipalStresses> = done
        .iter()
        .filter_map(|r| r.critical.map(|c| PrincipalStresses(c.sigma)))
        .collect();
    let (fits, fit_errors) = fits_of(cfg, &peaks);
    let (fits_critical, fit_critical_errors) = fits_of(cfg, &critical);
    json!({
        "name": cfg.name,
        "stress_sign": "tension positive; s1 >= s2 >= s3 in the CSV curves are compressive magnitudes",
        "material": {
            "source": cfg.material,
            "grains": cfg.sample.grains,
            "mean_radius": cfg.sample.radius,
            "radius_ratio": cfg.sample.radius_ratio,
            "density": cfg.sample.density,
            "preparation_friction": cfg.sample.preparation_friction,
            "tensile_strength": cfg.laws[variant].tensile_strength,
            "law": cfg.laws[variant].law,
        },
        "tests": done,
        "fit": fits,
        "fit_errors": fit_errors,
        "fit_critical": fits_critical,
        "fit_critical_errors": fit_critical_errors,
        "analytic": analytic_json(cfg, &fits),
    })
}

/// Every criterion's fit to `states` (null where it failed or there are fewer than two
/// states) and, by criterion label, why a fit of two or more states failed.
fn fits_of(
    cfg: &LabConfig,
    states: &[PrincipalStresses],
) -> (
    serde_json::Map<String, serde_json::Value>,
    serde_json::Map<String, serde_json::Value>,
) {
    let mut fits = serde_json::Map::new();
    let mut errors = serde_json::Map::new();
    for c in &cfg.criteria {
        let f = fit(c.as_ref(), states);
        if let (Err(e), true) = (&f, states.len() >= 2) {
            errors.insert(c.label(), json!(e));
        }
        fits.insert(c.label(), json!(f.ok()));
    }
    (fits, errors)
}

/// The failed fits of a summary as error lines (peak fits) and warning lines (critical-state
/// fits), prefixed with the law's σ_yy in a calibration.
fn fit_failures(summary: &serde_json::Value, prefix: &str) -> (Vec<String>, Vec<String>) {
    let lines = |key: &str, what: &str| -> Vec<String> {
        summary[key]
            .as_object()
            .into_iter()
            .flatten()
            .map(|(label, e)| {
                format!(
                    "{prefix}{label} fit to the {what}: {}",
                    e.as_str().unwrap_or("")
                )
            })
            .collect()
    };
    (
        lines("fit_errors", "peaks"),
        lines("fit_critical_errors", "critical states"),
    )
}

/// The material's region judged in every case of its experiment: the analytic critical spins
/// with the nominal φ and cohesion of the experiment (its first criterion), beside those with
/// each criterion's fitted φ and c (normalised units of the experiment: stress unit
/// π ρ_b² G R² = 1). `null` without an experiment.
fn analytic_json(
    cfg: &LabConfig,
    fits: &serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    use talus_core::analytic::critical_spin::region_critical_spins;
    let Some(exp) = &cfg.experiment else {
        return serde_json::Value::Null;
    };
    let name = &cfg.material.region;
    let nominal_phi = exp.friction_angle_deg.to_radians();
    let mut cases = Vec::new();
    for (k, layout) in exp.cases.iter().enumerate() {
        let regions = layout.regions();
        let Some(g) = regions.iter().find(|g| &g.name == name) else {
            continue;
        };
        let spins = |c: &dyn talus_core::yield_criterion::YieldCriterion, phi: f64, coh: f64| {
            let s = region_critical_spins(g, coh, c, phi, exp.poisson_ratio);
            json!({
                "friction_angle_deg": phi.to_degrees(),
                "cohesion": coh,
                "lower_bound_spin": s.lower_bound_spin,
                "lower_bound_spin_global": s.lower_bound_spin_global,
                "upper_bound_spin": s.upper_bound_spin,
            })
        };
        let mut measured = serde_json::Map::new();
        for c in &cfg.criteria {
            let f = &fits[&c.label()];
            if let (Some(phi), Some(coh)) =
                (f["friction_angle_deg"].as_f64(), f["cohesion"].as_f64())
            {
                measured.insert(c.label(), spins(c.as_ref(), phi.to_radians(), coh.max(0.0)));
            }
        }
        cases.push(json!({
            "case": k,
            "core_radius": if regions.len() >= 2 { regions[0].outer_radius } else { 0.0 },
            "region": name,
            "nominal": spins(exp.criteria[0].as_ref(), nominal_phi, g.material.cohesion),
            "nominal_criterion": exp.criteria[0].label(),
            "measured": measured,
        }));
    }
    json!(cases)
}

fn report(summary: &serde_json::Value, path: &Path) -> String {
    let mut s = format!("wrote {}\n", path.display());
    for t in summary["tests"].as_array().into_iter().flatten() {
        s += &format!(
            "{:<22} p {:<8} peak sigma {:?} at axial strain {:.4}, porosity {:.3}, I {:.1e}\n",
            t["kind"].as_str().unwrap_or(""),
            t["confining"],
            t["peak"]["sigma"]
                .as_array()
                .map(|a| a
                    .iter()
                    .map(|x| format!("{:.4}", x.as_f64().unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>())
                .unwrap_or_default(),
            t["peak"]["axial_strain"].as_f64().unwrap_or(f64::NAN),
            t["porosity"].as_f64().unwrap_or(f64::NAN),
            t["inertial_number"].as_f64().unwrap_or(f64::NAN),
        );
    }
    for case in summary["analytic"].as_array().into_iter().flatten() {
        let n = &case["nominal"];
        s += &format!(
            "case {} (core {}): {} bounds nominal ({} phi {:.1}, c {:.3}) {:.4}-{:.4}",
            case["case"],
            case["core_radius"],
            case["region"].as_str().unwrap_or(""),
            case["nominal_criterion"].as_str().unwrap_or(""),
            n["friction_angle_deg"].as_f64().unwrap_or(f64::NAN),
            n["cohesion"].as_f64().unwrap_or(f64::NAN),
            n["lower_bound_spin"].as_f64().unwrap_or(f64::NAN),
            n["upper_bound_spin"].as_f64().unwrap_or(f64::NAN),
        );
        if let Some(m) = case["measured"].get("Mohr-Coulomb") {
            s += &format!(
                "; measured (MC phi {:.1}, c {:.3}) {:.4}-{:.4}",
                m["friction_angle_deg"].as_f64().unwrap_or(f64::NAN),
                m["cohesion"].as_f64().unwrap_or(f64::NAN),
                m["lower_bound_spin"].as_f64().unwrap_or(f64::NAN),
                m["upper_bound_spin"].as_f64().unwrap_or(f64::NAN),
            );
        }
        s += "\n";
    }
    for (label, f) in summary["fit"].as_object().into_iter().flatten() {
        if f.is_null() {
            let why = summary["fit_errors"][label]
                .as_str()
                .unwrap_or("fewer than two peaks");
            s += &format!("{label:<30} no fit ({why})\n");
            continue;
        }
        s += &format!(
            "{label:<30} phi {:.2} deg, c {:.4e} +- {:.1e}, rms {:.2e}\n",
            f["friction_angle_deg"].as_f64().unwrap_or(f64::NAN),
            f["cohesion"].as_f64().unwrap_or(f64::NAN),
            f["cohesion_error"].as_f64().unwrap_or(f64::NAN),
            f["rms"].as_f64().unwrap_or(f64::NAN),
        );
    }
    s
}

/// A `talus lab` test directory (its `summary.json` lists `tests` and `fit`, its
/// `config.toml` is the lab config it ran): the stress-strain, volumetric and π-plane figures
/// redrawn from the summary and the curve files. `None` for any other directory.
pub fn replot_tests(dir: &Path) -> Result<Option<String>, CmdError> {
    let path = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let summary: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CmdError::Run(format!("{}: {e}", path.display())))?;
    let (Some(tests), true) = (summary["tests"].as_array(), summary["fit"].is_object()) else {
        return Ok(None);
    };
    let criteria = stored_lab_criteria(dir)?;
    let plotted = tests
        .iter()
        .enumerate()
        .map(|(k, t)| plotted_test(dir, k, t))
        .collect::<Result<Vec<_>, _>>()?;
    crate::lab_plots::plots(dir, &criteria, &plotted, &summary).map_err(CmdError::Run)?;
    Ok(Some(format!(
        "redrew {} and {} ({} tests of a lab run)\n",
        dir.join("stress_strain.png").display(),
        dir.join("pi_plane.png").display(),
        plotted.len()
    )))
}

/// The criteria of the lab config a test directory was written with: its own `config.toml`,
/// or its calibration's (the parent directory's, for a `sigma_yy_X` directory). Only the
/// criteria are read: the material it names is not resolved (its path is relative to where
/// the lab ran, not to the output).
fn stored_lab_criteria(dir: &Path) -> Result<Vec<Box<dyn YieldCriterion>>, CmdError> {
    let path = [dir.join("config.toml"), dir.join("../config.toml")]
        .into_iter()
        .find(|p| p.exists())
        .ok_or_else(|| {
            CmdError::Run(format!(
                "{}: a lab run's summary without the config.toml it ran (here or in the calibration directory above)",
                dir.display()
            ))
        })?;
    let table = talus_core::config::read_toml_file(&path)?;
    talus_core::lab::config::criteria_of(&table).map_err(|e| CmdError::Config(e.in_file(&path)))
}

/// Test `k` of a lab summary, with its curve read back from its file in `dir`.
fn plotted_test(dir: &Path, k: usize, t: &serde_json::Value) -> Result<PlottedTest, CmdError> {
    let bad = |what: &str| {
        CmdError::Run(format!(
            "{}: tests[{k}]: {what}",
            dir.join("summary.json").display()
        ))
    };
    let kind = t["kind"]
        .as_str()
        .ok_or_else(|| bad("no kind"))?
        .to_string();
    let confining = t["confining"].as_f64().ok_or_else(|| bad("no confining"))?;
    let b = t["b"].as_f64().ok_or_else(|| bad("no b"))?;
    let peak: Vec<f64> = t["peak"]["sigma"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
        .unwrap_or_default();
    let peak: [f64; 3] = peak
        .try_into()
        .map_err(|_| bad("peak.sigma is not three numbers"))?;
    let curve = read_curve(&dir.join(curve_name(&kind, b, confining)))?;
    Ok(PlottedTest {
        kind,
        confining,
        peak,
        curve,
    })
}

/// A curve file written by `write_curve`.
fn read_curve(path: &Path) -> Result<Vec<CurveRow>, CmdError> {
    let err = |what: String| CmdError::Run(format!("{}: {what}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let mut lines = text.lines();
    if lines.next() != Some(CURVE_HEADER) {
        return Err(err(format!("the first line is not `{CURVE_HEADER}`")));
    }
    lines
        .enumerate()
        .map(|(k, line)| {
            let v: Vec<f64> = line
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|e| err(format!("line {}: {e}", k + 2)))?;
            let [
                axial_strain,
                volumetric_strain,
                s1,
                s2,
                s3,
                porosity,
                coordination,
            ] = v[..]
            else {
                return Err(err(format!("line {}: {} columns, not 7", k + 2, v.len())));
            };
            Ok(CurveRow {
                axial_strain,
                volumetric_strain,
                s: [s1, s2, s3],
                porosity,
                coordination,
            })
        })
        .collect()
}
