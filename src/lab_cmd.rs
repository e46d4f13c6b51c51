//! `talus lab CONFIG`: element tests on the material of a config, their curves, the fitted
//! criteria, `summary.json` and the plots (stress-strain, volumetric, π plane).

use crate::experiment_cmd::CmdError;
use crate::plot::{Panel, Series, Stroke, write_figure};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::Path;
use talus_core::io::write_atomic;
use talus_core::lab::config::LabConfig;
use talus_core::lab::fit::fit;
use talus_core::lab::run::{TestResult, run_test};
use talus_core::stress::PrincipalStresses;

/// `talus lab CONFIG [--out DIR] [--set k=v] [--json]`.
pub fn run(
    config: &Path,
    out: Option<&Path>,
    sets: &[String],
    json_out: bool,
) -> Result<String, CmdError> {
    let cfg = LabConfig::load(config, sets)?;
    let out = crate::experiment_cmd::claim_output(out, &cfg.name, &cfg.table_toml, |dir| {
        format!(
            "{dir} already holds a lab run with a different config; use a new --out or delete it"
        )
    })?;
    let jobs: Vec<(usize, f64)> = cfg
        .tests
        .iter()
        .enumerate()
        .flat_map(|(k, t)| t.confining.iter().map(move |&p| (k, p)))
        .collect();
    let results = run_jobs(&cfg, &jobs);
    let mut done = Vec::new();
    let mut errors = Vec::new();
    for (r, &(k, p)) in results.into_iter().zip(&jobs) {
        match r {
            Ok(r) => {
                write_curve(&out.join(curve_name(&r)), &r)?;
                done.push(r);
            }
            Err(e) => errors.push(format!("test[{k}] at p = {p}: {e}")),
        }
    }
    let summary = summary_json(&cfg, &done);
    let sp = out.join("summary.json");
    write_atomic(
        &sp,
        serde_json::to_string_pretty(&summary)
            .expect("json")
            .as_bytes(),
    )
    .map_err(|e| CmdError::Run(e.to_string()))?;
    plots(&out, &cfg, &done, &summary).map_err(CmdError::Run)?;
    let mut text = if json_out {
        serde_json::to_string_pretty(&summary).expect("json")
    } else {
        report(&summary, &sp)
    };
    if !errors.is_empty() {
        text += &format!("\n{}", errors.join("\n"));
        return Err(CmdError::Run(text));
    }
    Ok(text)
}

fn style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>22} [{bar:30}] {percent:>3}% (eta {eta})")
        .expect("template")
        .progress_chars("=> ")
}

/// Every (test, pressure) job, as many at once as there are cores.
fn run_jobs(cfg: &LabConfig, jobs: &[(usize, f64)]) -> Vec<Result<TestResult, String>> {
    let bars = MultiProgress::new();
    let job_bars: Vec<ProgressBar> = jobs
        .iter()
        .map(|(k, p)| {
            bars.add(
                ProgressBar::new(1000)
                    .with_style(style())
                    .with_prefix(format!("{} {p}", cfg.tests[*k].kind.name)),
            )
        })
        .collect();
    crate::jobs::run_side_by_side(jobs.len(), |j| {
        let (k, p) = jobs[j];
        let bar = &job_bars[j];
        let r = run_test(cfg, &cfg.tests[k], p, &|f| {
            bar.set_position((f * 1000.0) as u64)
        });
        bar.finish();
        r
    })
}

fn curve_name(r: &TestResult) -> String {
    format!("{}_p{}.csv", r.kind, r.confining)
}

fn write_curve(path: &Path, r: &TestResult) -> Result<(), CmdError> {
    let mut s = String::from("axial_strain,volumetric_strain,s1,s2,s3,porosity,coordination\n");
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
    write_atomic(path, s.as_bytes()).map_err(|e| CmdError::Run(format!("{}: {e}", path.display())))
}

/// The summary contract: material, tests (tension positive), fits by criterion.
fn summary_json(cfg: &LabConfig, done: &[TestResult]) -> serde_json::Value {
    let peaks: Vec<PrincipalStresses> = done
        .iter()
        .map(|r| PrincipalStresses(r.peak.sigma))
        .collect();
    let critical: Vec<PrincipalStresses> = done
        .iter()
        .map(|r| PrincipalStresses(r.critical.sigma))
        .collect();
    let mut fits = serde_json::Map::new();
    let mut fits_critical = serde_json::Map::new();
    for c in &cfg.criteria {
        fits.insert(c.label(), json!(fit(c.as_ref(), &peaks)));
        fits_critical.insert(c.label(), json!(fit(c.as_ref(), &critical)));
    }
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
            "law": cfg.law,
        },
        "tests": done,
        "fit": fits,
        "fit_critical": fits_critical,
        "analytic": analytic_json(cfg, &fits),
    })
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
            s += &format!("{label:<30} no fit (fewer than two peaks)\n");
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

fn plots(
    out: &Path,
    cfg: &LabConfig,
    done: &[TestResult],
    summary: &serde_json::Value,
) -> Result<(), String> {
    let series = |y: &dyn Fn(&talus_core::lab::run::CurveRow) -> f64| -> Vec<Series> {
        done.iter()
            .enumerate()
            .map(|(k, r)| Series {
                label: format!("{} p {}", r.kind, r.confining),
                points: r
                    .curve
                    .iter()
                    .map(|row| (row.axial_strain, y(row)))
                    .collect(),
                stroke: Stroke::Thin,
                color: k,
            })
            .collect()
    };
    write_figure(
        &out.join("stress_strain"),
        &[
            Panel {
                title: "Deviator (s1 - s3) / s3".into(),
                x_label: "axial strain".into(),
                y_label: "(s1 - s3) / s3".into(),
                x_range: None,
                y_range: None,
                series: series(&|r| (r.s[0] - r.s[2]) / r.s[2]),
            },
            Panel {
                title: "Volumetric strain (compression positive)".into(),
                x_label: "axial strain".into(),
                y_label: "volumetric strain".into(),
                x_range: None,
                y_range: None,
                series: series(&|r| r.volumetric_strain),
            },
        ],
    )?;
    pi_plane(out, cfg, done, summary)
}

/// The deviatoric (π) plane: the measured peaks and, per fitted criterion, its yield curve at
/// the mean pressure of the peaks (found along each direction by bisection on the radius).
fn pi_plane(
    out: &Path,
    cfg: &LabConfig,
    done: &[TestResult],
    summary: &serde_json::Value,
) -> Result<(), String> {
    // π-plane coordinates of a tension-positive state: x = (σ1 − σ3)/√2, y = (2σ2 − σ1 − σ3)/√6,
    // each normalised by the state's mean compressive pressure
    let to_pi = |s: [f64; 3]| {
        let p = -(s[0] + s[1] + s[2]) / 3.0;
        (
            (s[0] - s[2]) / 2f64.sqrt() / p,
            (2.0 * s[1] - s[0] - s[2]) / 6f64.sqrt() / p,
        )
    };
    let mut series = vec![Series {
        label: "peaks".into(),
        points: done.iter().map(|r| to_pi(r.peak.sigma)).collect(),
        stroke: Stroke::Markers,
        color: 0,
    }];
    let p_mean = done
        .iter()
        .map(|r| -(r.peak.sigma.iter().sum::<f64>()) / 3.0)
        .sum::<f64>()
        / done.len().max(1) as f64;
    for (k, c) in cfg.criteria.iter().enumerate() {
        let f = &summary["fit"][c.label()];
        let (Some(phi), Some(coh)) = (f["friction_angle_deg"].as_f64(), f["cohesion"].as_f64())
        else {
            continue;
        };
        let phi = phi.to_radians();
        let mut pts = Vec::new();
        for a in 0..=120 {
            let theta = a as f64 / 120.0 * 2.0 * std::f64::consts::PI;
            // unit deviatoric direction e (trace 0, |e| = 1) at Lode-like angle θ
            let e = [0, 1, 2].map(|i| {
                (2.0f64 / 3.0).sqrt() * (theta - i as f64 * 2.0 * std::f64::consts::PI / 3.0).cos()
            });
            let state = |rho: f64| PrincipalStresses::from_unsorted(e.map(|x| -p_mean + rho * x));
            let (mut lo, mut hi) = (0.0, 10.0 * p_mean);
            if c.yield_function(&state(hi), phi, coh) < 0.0 {
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if c.yield_function(&state(mid), phi, coh) < 0.0 {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            // plot the unsorted direction so that the whole curve appears
            let u = e.map(|x| -p_mean + 0.5 * (lo + hi) * x);
            pts.push((
                (u[0] - u[2]) / 2f64.sqrt() / p_mean,
                (2.0 * u[1] - u[0] - u[2]) / 6f64.sqrt() / p_mean,
            ));
        }
        series.push(Series {
            label: format!("{} fit", c.label()),
            points: pts,
            stroke: Stroke::Thin,
            color: k + 1,
        });
    }
    write_figure(
        &out.join("pi_plane"),
        &[Panel {
            title: "Peaks in the deviatoric plane, over the mean pressure".into(),
            x_label: "(s_a - s_c) / (sqrt 2 p)".into(),
            y_label: "(2 s_b - s_a - s_c) / (sqrt 6 p)".into(),
            x_range: None,
            y_range: None,
            series,
        }],
    )
}
