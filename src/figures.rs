//! `talus analytic figures`: the analytic curves of HSS15's Figures 2a, 2b and 4, for every
//! criterion of the study side by side, as CSV (machines) and PNG + SVG (people).
//!
//! - Fig. 2a: shell cohesion against core radius at constant spins: lowest (averaged stress,
//!   bold) and highest (most sensitive element at HSS15's point, thin).
//! - Fig. 2b: the core's lowest cohesion (bold) and the shell's highest cohesion (thin).
//! - Fig. 4: shell critical spins against core radius at a fixed shell cohesion: lower bound
//!   (HSS15's point; and the maximum over the shell) and upper bound, with HSS15's SSDEM peaks,
//!   the lofting spin sqrt(4/3) and the escape spin sqrt(8/3).

use crate::plot::{Panel, Series, Stroke, write_figure};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use talus_core::analytic::bounds::{averaged_demand, point_demand, seed_point};
use talus_core::analytic::critical_spin::{RegionCriticalSpins, region_critical_spins};
use talus_core::analytic::elastic::ElasticField;
use talus_core::analytic::study::{AnalyticFile, FigureSpec};
use talus_core::analytic::{ESCAPE_SPIN, LOFTING_SPIN, SEED_SSDEM_PEAKS};
use talus_core::config::build_plugin_by_name;
use talus_core::error::ConfigError;
use talus_core::io::{csv_field, write_atomic};
use talus_core::layout::{Material, Region};
use talus_core::registry::Category;
use talus_core::yield_criterion::YieldCriterion;

/// The figures sweep the core radius of HSS15's core-shell body. A study's `[layout]` is
/// checked against that, not ignored: it must be a concentric core under a shell whose core
/// radius can be swept, and its shell cohesion must be the one Fig. 4 is drawn at.
fn check_layout(file: &AnalyticFile) -> Result<(), ConfigError> {
    let Some(layout) = &file.layout else {
        return Ok(());
    };
    let regions = layout.regions();
    let names: Vec<String> = regions.iter().map(|g| g.name.clone()).collect();
    let mut probe: Box<dyn talus_core::layout::BodyLayout> =
        serde_json::from_value(serde_json::to_value(layout).expect("a layout serialises"))
            .expect("a layout reads back");
    let sweepable = layout.concentric() && regions.len() == 2 && probe.set_core_radius(0.5).is_ok();
    if !sweepable {
        return Err(ConfigError::new(
            "layout",
            format!(
                "`analytic figures` sweeps the core radius of a concentric core under a shell; \
                 this layout ({}) cannot be swept so; remove [layout], or judge it with \
                 `analytic bounds` or `analytic critical-spin`",
                names.join(", ")
            ),
        ));
    }
    let shell = regions[1].material.cohesion;
    let drawn = file.figures.shell_cohesion;
    if (shell - drawn).abs() > 1e-12 * shell.abs().max(1.0) {
        return Err(ConfigError::new(
            "figures.shell_cohesion",
            format!(
                "Fig. 4 is drawn at shell cohesion {drawn}, but the [layout]'s {} has {shell}; \
                 set [figures] shell_cohesion = {shell}, or change the layout",
                names[1]
            ),
        ));
    }
    Ok(())
}

/// Largest core radius sampled (the shell vanishes at 1).
const MAX_CORE_RADIUS: f64 = 0.99;

fn shell(core_radius: f64, cohesion: f64) -> Region {
    Region {
        name: "shell".into(),
        inner_radius: core_radius,
        outer_radius: 1.0,
        material: Material { cohesion },
    }
}

fn core(core_radius: f64) -> Region {
    Region {
        name: "core".into(),
        inner_radius: 0.0,
        outer_radius: core_radius,
        material: Material { cohesion: 0.0 },
    }
}

/// What `figures` wrote.
#[derive(Debug)]
pub struct FigureFiles {
    /// Every file written.
    pub files: Vec<PathBuf>,
}

fn radii(spec: &FigureSpec, start: f64) -> Vec<f64> {
    let n = spec.samples;
    (0..n)
        .map(|i| start + (MAX_CORE_RADIUS - start) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The body the figures sweep: `None` for the sphere (its closed-form field), the semi-axes
/// (normalised) of an ellipsoid `[shape]` (its exact field,
/// `analytic::ellipsoid_elastic`, regions scaled copies of the surface). A mesh shape or a
/// `[core_shape]` is refused: its field would need one finite-element solve per core radius.
fn figure_axes(file: &AnalyticFile) -> Result<Option<[f64; 3]>, ConfigError> {
    if let Some(c) = file.core_shape.as_deref() {
        return Err(ConfigError::new(
            "core_shape",
            format!(
                "{}: `analytic figures` sweeps cores that are scaled copies of the surface; \
                 for another core shape use `analytic bounds` or `analytic critical-spin` (one \
                 core radius each, by finite elements)",
                c.label()
            ),
        ));
    }
    let Some(shape) = file.shape.as_deref() else {
        return Ok(None);
    };
    match shape.ellipsoid_axes() {
        Some(_) if crate::shape_cmd::is_sphere(shape) => Ok(None),
        Some(a) => Ok(Some(a)),
        None => Err(ConfigError::new(
            "shape",
            format!(
                "{}: `analytic figures` draws HSS15's Figures 2a, 2b and 4 for the sphere and \
                 ellipsoids (exact fields); for this shape use `analytic bounds` or `analytic \
                 critical-spin` (one core radius each, by finite elements)",
                shape.label()
            ),
        )),
    }
}

/// At spin `w` and core radius `rb`: the shell's lowest and highest (HSS15's point)
/// cohesion and the core's lowest and highest, for the sphere (`axes` = `None`) or an
/// ellipsoid.
fn region_demands(
    axes: Option<[f64; 3]>,
    w: f64,
    nu: f64,
    rb: f64,
    criterion: &dyn YieldCriterion,
    phi: f64,
) -> [f64; 4] {
    use talus_core::analytic::ellipsoid_elastic::EllipsoidElasticField;
    use talus_core::stress::PrincipalStresses;
    let Some(a) = axes else {
        let f = ElasticField::new(w, nu);
        let (s, g) = (shell(rb, 0.0), core(rb.max(1e-9)));
        return [
            averaged_demand(&f, &s, criterion, phi),
            point_demand(&f, seed_point(&s), criterion, phi),
            averaged_demand(&f, &g, criterion, phi),
            point_demand(&f, seed_point(&g), criterion, phi),
        ];
    };
    let Some(f) = EllipsoidElasticField::new(a, w, nu) else {
        return [f64::NAN; 4];
    };
    let average = |inner: f64, outer: f64| {
        let p = PrincipalStresses::from_unsorted(f.region_average(inner, outer));
        criterion.cohesion_at_yield(&p, phi)
    };
    let point = |x: nalgebra::Vector3<f64>| {
        criterion.cohesion_at_yield(&PrincipalStresses::of(&f.stress(&x)), phi)
    };
    [
        average(rb, 1.0),
        point(nalgebra::Vector3::new(rb * a[0], 0.0, 0.0)),
        average(0.0, rb.max(1e-9)),
        point(nalgebra::Vector3::zeros()),
    ]
}

/// The shell's critical spins at each core radius of `radii`, for the sphere or an
/// ellipsoid (see [`region_demands`]).
fn body_spin_curves(
    axes: Option<[f64; 3]>,
    criterion: &dyn YieldCriterion,
    y: f64,
    phi: f64,
    nu: f64,
    radii: &[f64],
) -> Vec<(f64, RegionCriticalSpins)> {
    let Some(a) = axes else {
        return shell_spin_curves(criterion, y, phi, nu, radii);
    };
    use talus_core::analytic::ellipsoid_elastic::region_critical_spins as ellipsoid_spins;
    radii
        .iter()
        .filter_map(|&rb| {
            Some((
                rb,
                ellipsoid_spins(a, &shell(rb, y), y, criterion, phi, nu)?,
            ))
        })
        .collect()
}

/// Generate all figures into `out`.
pub fn run(config: Option<&Path>, out: &Path) -> Result<FigureFiles, ConfigError> {
    let mut file = match config {
        Some(p) => AnalyticFile::load(p)?,
        None => AnalyticFile::default(),
    };
    let axes = figure_axes(&file)
        .and_then(|a| check_layout(&file).map(|_| a))
        .map_err(|e| match config {
            Some(p) => e.in_file(p),
            None => e,
        })?;
    // the body, in the x label (the titles have no room)
    let x_label = match axes {
        Some(a) => {
            let m = a.iter().fold(0.0f64, |m, x| m.max(*x));
            format!(
                "core radius R_b / R (ellipsoid {:.2} : {:.2} : {:.2}, exact field)",
                a[0] / m,
                a[1] / m,
                a[2] / m
            )
        }
        None => "core radius R_b / R".to_string(),
    };
    let phi = file
        .friction_angle_deg
        .unwrap_or(crate::analytic_cmd::DEFAULT_FRICTION_ANGLE_DEG)
        .to_radians();
    let nu = file
        .poisson_ratio
        .unwrap_or(crate::analytic_cmd::DEFAULT_POISSON);
    let mut criteria = std::mem::take(&mut file.criteria);
    if criteria.is_empty() {
        for name in ["mohr-coulomb", "drucker-prager"] {
            criteria.push(build_plugin_by_name::<dyn YieldCriterion>(
                Category::YieldCriterion,
                name,
                "criteria",
            )?);
        }
    }
    let spec = file.figures.clone();
    std::fs::create_dir_all(out)
        .map_err(|e| ConfigError::new("--out", format!("cannot create {}: {e}", out.display())))?;
    let io_err = |p: &Path, e: String| {
        ConfigError::new("--out", format!("cannot write {}: {e}", p.display()))
    };
    let mut files = Vec::new();
    let mut put = |name: &str, text: String| -> Result<(), ConfigError> {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes())
            .map_err(|e| ConfigError::new("--out", format!("cannot write {e}")))?;
        files.push(p);
        Ok(())
    };

    // Figures 2a and 2b
    let mut csv_a =
        String::from("criterion,spin,core_radius,shell_lowest_cohesion,shell_highest_cohesion\n");
    let mut csv_b = String::from(
        "criterion,spin,core_radius,core_lowest_cohesion,core_highest_cohesion,shell_highest_cohesion\n",
    );
    let (mut panels_a, mut panels_b) = (Vec::new(), Vec::new());
    for c in &criteria {
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        for (k, &w) in spec.spins.iter().enumerate() {
            let (mut low, mut high, mut core_low) = (Vec::new(), Vec::new(), Vec::new());
            for rb in radii(&spec, 0.0) {
                let [lo, hi, clo, chi] = region_demands(axes, w, nu, rb, c.as_ref(), phi);
                let _ = writeln!(csv_a, "{},{w},{rb},{lo},{hi}", csv_field(&c.label()));
                low.push((rb, lo));
                high.push((rb, hi));
                if rb > 0.0 {
                    let _ = writeln!(csv_b, "{},{w},{rb},{clo},{chi},{hi}", csv_field(&c.label()));
                    core_low.push((rb, clo));
                }
            }
            sa.push(Series {
                label: format!("Ω = {w}"),
                points: low,
                stroke: Stroke::Bold,
                color: k,
            });
            sa.push(Series {
                label: String::new(),
                points: high.clone(),
                stroke: Stroke::Thin,
                color: k,
            });
            sb.push(Series {
                label: format!("Ω = {w}"),
                points: core_low,
                stroke: Stroke::Bold,
                color: k,
            });
            sb.push(Series {
                label: String::new(),
                points: high,
                stroke: Stroke::Thin,
                color: k,
            });
        }
        panels_a.push(Panel {
            title: format!("Shell, {}: lowest (bold), highest (thin)", c.label()),
            x_label: x_label.clone(),
            y_label: "cohesion / (π ρ² G R²)".into(),
            x_range: Some((0.0, 1.0)),
            y_range: Some((0.0, 0.6)),
            series: sa,
        });
        panels_b.push(Panel {
            title: format!("{}: core lowest (bold), shell highest (thin)", c.label()),
            x_label: x_label.clone(),
            y_label: "cohesion / (π ρ² G R²)".into(),
            x_range: Some((0.0, 1.0)),
            y_range: Some((0.0, 0.6)),
            series: sb,
        });
    }
    put("fig2a_shell_cohesion.csv", csv_a)?;
    put("fig2b_core_cohesion.csv", csv_b)?;

    // Figure 4
    let y = spec.shell_cohesion;
    let mut csv4 = String::from(
        "criterion,core_radius,shell_cohesion,lower_bound_spin,lower_bound_spin_global,upper_bound_spin\n",
    );
    let mut panels4 = Vec::new();
    for c in &criteria {
        let curves = body_spin_curves(axes, c.as_ref(), y, phi, nu, &radii(&spec, 0.0));
        for (rb, s) in &curves {
            let v = |w: Option<f64>| w.unwrap_or(f64::NAN);
            let _ = writeln!(
                csv4,
                "{},{rb},{y},{},{},{}",
                csv_field(&c.label()),
                v(s.lower_bound_spin),
                v(s.lower_bound_spin_global),
                v(s.upper_bound_spin)
            );
        }
        let title = format!("{}: shell cohesion {y}", c.label());
        panels4.push(match axes {
            // HSS15's peaks and the sphere's lofting and escape spins belong to the sphere
            None => critical_spin_panel(title, &curves, Vec::new()),
            Some(_) => Panel {
                y_range: None,
                x_label: x_label.clone(),
                ..bounds_panel(title, &curves, Vec::new())
            },
        });
    }
    put("fig4_critical_spin.csv", csv4)?;

    for (stem, panels) in [
        ("fig2a_shell_cohesion", &panels_a),
        ("fig2b_core_cohesion", &panels_b),
        ("fig4_critical_spin", &panels4),
    ] {
        let p = out.join(stem);
        write_figure(&p, panels).map_err(|e| io_err(&p, e))?;
        files.push(p.with_extension("svg"));
        files.push(p.with_extension("png"));
    }
    Ok(FigureFiles { files })
}

/// Shell critical spins (with a shell of cohesion `y`) at each core radius of `radii`.
pub fn shell_spin_curves(
    criterion: &dyn YieldCriterion,
    y: f64,
    phi: f64,
    nu: f64,
    radii: &[f64],
) -> Vec<(
    f64,
    talus_core::analytic::critical_spin::RegionCriticalSpins,
)> {
    radii
        .iter()
        .map(|&rb| {
            (
                rb,
                region_critical_spins(&shell(rb, y), y, criterion, phi, nu),
            )
        })
        .collect()
}

/// One spin of `curves` against core radius (NaN where the bound is never reached).
pub fn curve_of(
    curves: &[(f64, RegionCriticalSpins)],
    f: &dyn Fn(&RegionCriticalSpins) -> Option<f64>,
) -> Vec<(f64, f64)> {
    curves
        .iter()
        .map(|(rb, s)| (*rb, f(s).unwrap_or(f64::NAN)))
        .collect()
}

/// HSS15's Figure 4 panel: upper and lower bounds of the shell against core radius, the
/// HSS15's SSDEM peaks, the lofting and escape spins, plus `extra` series (e.g. talus's peaks).
pub fn critical_spin_panel(
    title: String,
    curves: &[(
        f64,
        talus_core::analytic::critical_spin::RegionCriticalSpins,
    )],
    extra: Vec<Series>,
) -> Panel {
    let flat = |w: f64| vec![(0.0, w), (1.0, w)];
    let mut series = vec![
        Series {
            label: "HSS15 SSDEM peaks".into(),
            points: SEED_SSDEM_PEAKS.to_vec(),
            stroke: Stroke::Markers,
            color: 6,
        },
        Series {
            label: "lofting √(4/3)".into(),
            points: flat(LOFTING_SPIN),
            stroke: Stroke::Dotted,
            color: 3,
        },
        Series {
            label: "escape √(8/3)".into(),
            points: flat(ESCAPE_SPIN),
            stroke: Stroke::Dashed,
            color: 3,
        },
    ];
    series.extend(extra);
    bounds_panel(title, curves, series)
}

/// A panel of the shell's critical spins against core radius (upper bound, lower bound at
/// HSS15's point and over the shell), then `extra` series.
fn bounds_panel(title: String, curves: &[(f64, RegionCriticalSpins)], extra: Vec<Series>) -> Panel {
    let pick = |f: &dyn Fn(&RegionCriticalSpins) -> Option<f64>| curve_of(curves, f);
    let mut series = vec![
        Series {
            label: "upper bound (averaged)".into(),
            points: pick(&|s| s.upper_bound_spin),
            stroke: Stroke::Bold,
            color: 0,
        },
        Series {
            label: "lower bound (HSS15's point)".into(),
            points: pick(&|s| s.lower_bound_spin),
            stroke: Stroke::Bold,
            color: 1,
        },
        Series {
            label: "lower bound (whole shell)".into(),
            points: pick(&|s| s.lower_bound_spin_global),
            stroke: Stroke::Thin,
            color: 2,
        },
    ];
    series.extend(extra);
    Panel {
        title,
        x_label: "core radius R_b / R".into(),
        y_label: "spin / sqrt(π G ρ)".into(),
        x_range: Some((0.0, 1.0)),
        y_range: Some((0.9, 1.8)),
        series,
    }
}
