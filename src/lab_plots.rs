//! The lab's figures: stress-strain and volumetric curves, the π plane with the fitted
//! criteria, and a calibration's c(σ_yy) and φ(σ_yy) beside the Rumpf estimate.

use crate::plot::{Panel, Series, Stroke, write_figure};
use std::path::Path;
use talus_core::lab::run::{CurveRow, TestResult};
use talus_core::stress::PrincipalStresses;
use talus_core::yield_criterion::YieldCriterion;

/// What the lab's figures show of one test: its name, its peak state and its curve.
pub(crate) struct PlottedTest {
    /// Test kind (`triaxial-compression`, ...).
    pub kind: String,
    /// Confining pressure (compressive magnitude, stress).
    pub confining: f64,
    /// The peak state σ1 ≥ σ2 ≥ σ3, tension positive (stress).
    pub peak: [f64; 3],
    /// The stress-strain curve.
    pub curve: Vec<CurveRow>,
}

impl PlottedTest {
    /// The figures' view of a finished test.
    pub(crate) fn of(r: &TestResult) -> Self {
        PlottedTest {
            kind: r.kind.clone(),
            confining: r.confining,
            peak: r.peak.sigma,
            curve: r.curve.clone(),
        }
    }
}

/// c(σ_yy) of every fitted criterion (markers) with the Rumpf estimate (dashed), and φ(σ_yy),
/// from a calibration summary.
pub(crate) fn calibration_plot(path: &Path, top: &serde_json::Value) -> Result<(), String> {
    let points = top["calibration"]["points"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let labels: Vec<String> = points
        .first()
        .and_then(|p| p["fit"].as_object())
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    let curve = |y: &dyn Fn(&serde_json::Value) -> Option<f64>| -> Vec<(f64, f64)> {
        points
            .iter()
            .filter_map(|p| Some((p["tensile_strength"].as_f64()?, y(p)?)))
            .collect()
    };
    // one marker series per fitted criterion of the fit's `key`
    let per_criterion = |key: &str| -> Vec<Series> {
        labels
            .iter()
            .enumerate()
            .map(|(k, l)| Series {
                label: l.clone(),
                points: curve(&|p| p["fit"][l][key].as_f64()),
                stroke: Stroke::Markers,
                color: k,
            })
            .collect()
    };
    let mut cohesion = per_criterion("cohesion");
    cohesion.push(Series {
        label: "Rumpf estimate".into(),
        points: curve(&|p| p["rumpf_cohesion"].as_f64()),
        stroke: Stroke::Dashed,
        color: labels.len(),
    });
    let angle = per_criterion("friction_angle_deg");
    write_figure(
        path,
        &[
            Panel {
                title: "Measured bulk cohesion".into(),
                x_label: "interparticle tensile strength sigma_yy".into(),
                y_label: "cohesion c".into(),
                x_range: None,
                y_range: None,
                series: cohesion,
            },
            Panel {
                title: "Measured friction angle".into(),
                x_label: "interparticle tensile strength sigma_yy".into(),
                y_label: "friction angle (deg)".into(),
                x_range: None,
                y_range: None,
                series: angle,
            },
        ],
    )
}

/// The stress-strain, volumetric and π-plane figures of one material's tests.
pub(crate) fn plots(
    out: &Path,
    criteria: &[Box<dyn YieldCriterion>],
    done: &[PlottedTest],
    summary: &serde_json::Value,
) -> Result<(), String> {
    let series = |y: &dyn Fn(&CurveRow) -> f64| -> Vec<Series> {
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
    pi_plane(out, criteria, done, summary)
}

/// The deviatoric (π) plane: the measured peaks and, per fitted criterion, its yield curve at
/// the mean pressure of the peaks (found along each direction by bisection on the radius).
fn pi_plane(
    out: &Path,
    criteria: &[Box<dyn YieldCriterion>],
    done: &[PlottedTest],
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
        points: done.iter().map(|r| to_pi(r.peak)).collect(),
        stroke: Stroke::Markers,
        color: 0,
    }];
    let p_mean = done
        .iter()
        .map(|r| -(r.peak.iter().sum::<f64>()) / 3.0)
        .sum::<f64>()
        / done.len().max(1) as f64;
    let mut fitted = Vec::new();
    for (k, c) in criteria.iter().enumerate() {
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
        fitted.push(Series {
            label: c.label(),
            points: pts,
            stroke: Stroke::Thin,
            color: k + 1,
        });
    }
    series.extend(merge_coinciding(fitted));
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

/// The fitted yield curves (each labelled by its criterion) as series, those that coincide (every point within 1e-6, as
/// when all peaks lie on one meridian and every fit passes through them) drawn once under
/// one label naming them all, so that no curve hides another unsaid.
fn merge_coinciding(fitted: Vec<Series>) -> Vec<Series> {
    let same = |a: &[(f64, f64)], b: &[(f64, f64)]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| (p.0 - q.0).abs() < 1e-6 && (p.1 - q.1).abs() < 1e-6)
    };
    // each drawn curve with the criteria it stands for
    let mut groups: Vec<(Vec<String>, Series)> = Vec::new();
    for s in fitted {
        match groups.iter_mut().find(|g| same(&g.1.points, &s.points)) {
            Some(g) => g.0.push(s.label),
            None => groups.push((vec![s.label.clone()], s)),
        }
    }
    groups
        .into_iter()
        .map(|(labels, s)| Series {
            label: merged_label(&labels),
            ..s
        })
        .collect()
}

/// "X fit" for one label; for several with a common stem before " (", e.g.
/// "Drucker-Prager (compression, extension) fits: one curve"; else the labels joined.
fn merged_label(labels: &[String]) -> String {
    if let [one] = labels {
        return format!("{one} fit");
    }
    let split: Vec<Option<(&str, &str)>> = labels
        .iter()
        .map(|l| {
            l.split_once(" (")
                .map(|(a, b)| (a, b.trim_end_matches(')')))
        })
        .collect();
    let stem = split[0].map(|s| s.0);
    if stem.is_some() && split.iter().all(|s| s.map(|s| s.0) == stem) {
        let kinds: Vec<&str> = split.iter().flatten().map(|s| s.1).collect();
        return format!(
            "{} ({}) fits: one curve",
            stem.unwrap_or_default(),
            kinds.join(", ")
        );
    }
    format!("{} fits: one curve", labels.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Curves that coincide are drawn once under one label; a distinct one keeps its own.
    #[test]
    fn coinciding_fits_are_merged_and_named() {
        let circle = vec![(1.0, 0.0), (0.0, 1.0)];
        let curve = |label: &str, points: Vec<(f64, f64)>, color| Series {
            label: label.into(),
            points,
            stroke: Stroke::Thin,
            color,
        };
        let fitted = vec![
            curve("Mohr-Coulomb", vec![(2.0, 0.0), (0.0, 2.0)], 1),
            curve("Drucker-Prager (compression)", circle.clone(), 2),
            curve("Drucker-Prager (extension)", circle.clone(), 3),
        ];
        let series = merge_coinciding(fitted);
        let labels: Vec<&str> = series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "Mohr-Coulomb fit",
                "Drucker-Prager (compression, extension) fits: one curve"
            ]
        );
        assert_eq!(series[1].color, 2);
    }
}
