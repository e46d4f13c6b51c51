//! `talus analytic bounds` and `talus analytic critical-spin`: resolve a study from a config
//! file and flags, evaluate it, print text or JSON.

use crate::cli::CommonArgs;
use serde_json::{Value, json};
use talus_core::analytic::bounds::RegionBounds;
use talus_core::analytic::critical_spin::RegionCriticalSpins;
use talus_core::analytic::study::{
    AnalyticFile, COHESION_RANGE, CORE_RADIUS_RANGE, FRICTION_ANGLE_RANGE, LimitStudy,
    POISSON_RANGE, SPIN_RANGE,
};
use talus_core::config::build_plugin_by_name;
use talus_core::error::ConfigError;
use talus_core::layout::{BodyLayout, Material, Region};
use talus_core::registry::{Category, ParamKind};
use talus_core::units::PhysicalScale;
use talus_core::yield_criterion::YieldCriterion;
use talus_plugins::layouts::CoreShell;

/// Default friction angle, degrees (HSS15's).
pub const DEFAULT_FRICTION_ANGLE_DEG: f64 = 35.0;
/// Default Poisson's ratio (HSS15's).
pub const DEFAULT_POISSON: f64 = 0.25;
/// Default criterion.
pub const DEFAULT_CRITERION: &str = "mohr-coulomb";

/// A study resolved from file and flags.
#[derive(Debug)]
pub struct Resolved {
    /// The study.
    pub study: LimitStudy,
    /// SI scale, if asked for.
    pub units: Option<PhysicalScale>,
    /// What the file held (spin, figures…).
    pub file: AnalyticFile,
    /// The criterion's registered name.
    pub criterion_name: String,
}

fn check(option: &str, x: Option<f64>, kind: ParamKind) -> Result<Option<f64>, ConfigError> {
    match x {
        Some(v) if !kind.admits(v) => Err(ConfigError::new(
            option,
            format!("got {v}; expected {kind}"),
        )),
        other => Ok(other),
    }
}

/// Build the study: file values first, then flags on top, then defaults.
pub fn resolve(args: &CommonArgs) -> Result<Resolved, ConfigError> {
    let mut file = match &args.config {
        Some(p) => AnalyticFile::load(p)?,
        None => AnalyticFile::default(),
    };
    let phi = check(
        "--friction-angle",
        args.friction_angle,
        FRICTION_ANGLE_RANGE,
    )?
    .or(file.friction_angle_deg)
    .unwrap_or(DEFAULT_FRICTION_ANGLE_DEG);
    let nu = check("--poisson", args.poisson, POISSON_RANGE)?
        .or(file.poisson_ratio)
        .unwrap_or(DEFAULT_POISSON);
    let core_radius = check("--core-radius", args.core_radius, CORE_RADIUS_RANGE)?;
    let criterion: Box<dyn YieldCriterion> = match (&args.criterion, file.criterion.take()) {
        (Some(text), _) => talus_core::config::build_plugin_from_option::<dyn YieldCriterion>(
            Category::YieldCriterion,
            text,
            "--criterion",
        )?,
        (None, Some(c)) => c,
        (None, None) => build_plugin_by_name::<dyn YieldCriterion>(
            Category::YieldCriterion,
            DEFAULT_CRITERION,
            "--criterion",
        )?,
    };
    let criterion_name = serde_json::to_value(&criterion)
        .ok()
        .and_then(|v| v.get("model").and_then(|m| m.as_str()).map(String::from))
        .unwrap_or_default();
    let layout: Box<dyn BodyLayout> = match (core_radius, file.layout.take()) {
        (Some(r), Some(mut l)) => {
            l.set_core_radius(r).map_err(|m| {
                let names: Vec<String> = l.regions().into_iter().map(|g| g.name).collect();
                ConfigError::new(
                    "--core-radius",
                    format!(
                        "the study's [layout] (regions {}) takes no core radius {r}: {m}; \
                         drop --core-radius or change [layout]",
                        names.join(", ")
                    ),
                )
            })?;
            l
        }
        (Some(r), None) => Box::new(CoreShell::new(r)),
        (None, Some(l)) => l,
        (None, None) if file.shape.is_some() => Box::new(CoreShell::new(0.0)),
        (None, None) => {
            return Err(ConfigError::new(
                "--core-radius",
                "missing; give a core radius in [0, 1) or a --config file with a [layout] table",
            ));
        }
    };
    let units = match (
        check("--density", args.density, ParamKind::positive())?,
        check("--radius", args.radius, ParamKind::positive())?,
    ) {
        (Some(density), Some(radius)) => Some(PhysicalScale { density, radius }),
        (None, None) => file.units,
        (Some(_), None) => {
            return Err(ConfigError::new(
                "--radius",
                "missing; --density needs --radius (m)",
            ));
        }
        (None, Some(_)) => {
            return Err(ConfigError::new(
                "--density",
                "missing; --radius needs --density (kg/m^3)",
            ));
        }
    };
    if let Some(u) = &units {
        let (spin, stress) = (u.spin_unit(), u.stress_unit());
        if !(spin.is_finite() && stress.is_finite() && spin > 0.0 && stress > 0.0) {
            return Err(ConfigError::new(
                "--density",
                format!(
                    "density {:e} kg/m^3 and radius {:e} m give a spin unit of {spin:e} rad/s and a \
                     stress unit of {stress:e} Pa: not finite; give a physical body",
                    u.density, u.radius
                ),
            ));
        }
    }
    Ok(Resolved {
        study: LimitStudy {
            friction_angle: phi.to_radians(),
            poisson_ratio: nu,
            criterion,
            layout,
        },
        units,
        file,
        criterion_name,
    })
}

/// The output key of a region: its name in the layout (`core` and `shell` for a core-shell
/// body, `body` for a homogeneous one, a plugin's own names for its regions).
pub fn region_key(regions: &[Region], index: usize) -> String {
    regions[index].name.clone()
}

/// The keys every analytic JSON output starts with.
pub fn header(r: &Resolved) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert(
        "friction_angle_deg".into(),
        json!(r.study.friction_angle.to_degrees()),
    );
    m.insert("poisson_ratio".into(), json!(r.study.poisson_ratio));
    m.insert("criterion".into(), json!(r.criterion_name));
    m.insert(
        "layout".into(),
        serde_json::to_value(&r.study.layout).unwrap_or(Value::Null),
    );
    m.insert(
        "regions".into(),
        json!(
            r.study
                .layout
                .regions()
                .iter()
                .map(|g| g.name.clone())
                .collect::<Vec<_>>()
        ),
    );
    m.insert("concentric".into(), json!(r.study.layout.concentric()));
    m.insert("stress_sign".into(), json!("tension positive"));
    m.insert(
        "normalisation".into(),
        json!("spin / sqrt(pi G rho); cohesion / (pi rho^2 G R^2)"),
    );
    m
}

/// `bounds` as JSON: one object per region, keyed by the region's name.
pub fn bounds_json(r: &Resolved, spin: f64, bounds: &[RegionBounds]) -> Value {
    let regions = r.study.layout.regions();
    let mut out = header(r);
    out.insert("spin".into(), json!(spin));
    for (i, b) in bounds.iter().enumerate() {
        let mut v = serde_json::to_value(b).expect("bounds serialise");
        if let (Some(u), Some(obj)) = (r.units, v.as_object_mut()) {
            for k in [
                "lowest_cohesion",
                "highest_cohesion",
                "highest_cohesion_global",
            ] {
                let x = obj[k].as_f64().unwrap_or(f64::NAN);
                obj.insert(format!("{k}_pa"), json!(u.stress_pa(x)));
            }
        }
        out.insert(region_key(&regions, i), v);
    }
    if let Some(u) = r.units {
        out.insert("si".into(), si_json(&u, Some(spin)));
    }
    Value::Object(out)
}

fn si_json(u: &PhysicalScale, spin: Option<f64>) -> Value {
    let mut m = serde_json::Map::new();
    m.insert("density_kg_m3".into(), json!(u.density));
    m.insert("radius_m".into(), json!(u.radius));
    m.insert("spin_unit_rad_s".into(), json!(u.spin_unit()));
    m.insert("stress_unit_pa".into(), json!(u.stress_unit()));
    if let Some(w) = spin {
        m.insert("period_hours".into(), json!(u.period_hours(w)));
    }
    Value::Object(m)
}

/// `bounds` as a text table.
pub fn bounds_text(r: &Resolved, spin: f64, bounds: &[RegionBounds]) -> String {
    let regions = r.study.layout.regions();
    let mut s = format!(
        "spin {spin} (normalised), friction angle {:.1} deg, Poisson {}, {}; tension positive\n",
        r.study.friction_angle.to_degrees(),
        r.study.poisson_ratio,
        r.study.criterion.label()
    );
    if let Some(u) = r.units {
        s += &format!(
            "  period {:.3} h; cohesion unit {:.4e} Pa\n",
            u.period_hours(spin),
            u.stress_unit()
        );
    }
    for (i, b) in bounds.iter().enumerate() {
        let at = &b.highest_cohesion_location;
        let global = &b.highest_cohesion_global_location;
        let rows = [
            (
                "lowest cohesion (averaged stress, upper bound)".to_string(),
                b.lowest_cohesion,
            ),
            (
                format!("highest cohesion (at r={:.3}, equator)", at.radius),
                b.highest_cohesion,
            ),
            (
                format!(
                    "highest over the region (r={:.3}, lat {:.1} deg)",
                    global.radius, global.latitude_deg
                ),
                b.highest_cohesion_global,
            ),
        ];
        for (k, (label, value)) in rows.iter().enumerate() {
            let key = if k == 0 {
                region_key(&regions, i)
            } else {
                String::new()
            };
            s += &format!("{key:<6} {label:<50} {value:>9.5}\n");
        }
    }
    s
}

/// An error at a key of the study file (not a `--flag`) names the file, if the error does not
/// name one yet.
fn in_study_file(e: ConfigError, args: &CommonArgs) -> ConfigError {
    match (&e.file, &args.config) {
        (None, Some(p)) if !e.key.starts_with("--") => e.in_file(p),
        _ => e,
    }
}

/// The sphere whose finite-element field judges a study without a `[shape]` whose layout is
/// not concentric (its regions assigned element by element): the closed forms cannot.
fn sphere_for_layout(
    r: &Resolved,
) -> Result<Option<Box<dyn talus_core::shape::Shape>>, ConfigError> {
    if r.file.shape.is_some() || r.study.layout.concentric() {
        return Ok(None);
    }
    build_plugin_by_name::<dyn talus_core::shape::Shape>(Category::Shape, "sphere", "shape")
        .map(Some)
}

/// Run `bounds`.
pub fn run_bounds(
    spin: Option<f64>,
    outputs: crate::shape_cmd::Outputs<'_>,
    args: &CommonArgs,
) -> Result<String, ConfigError> {
    let r = resolve(args)?;
    let spin = check("--spin", spin, SPIN_RANGE)?
        .or(r.file.spin)
        .ok_or_else(|| {
            ConfigError::new(
                "--spin",
                format!("missing; give a normalised spin, {SPIN_RANGE}"),
            )
        })?;
    let sphere = sphere_for_layout(&r)?;
    if let Some(shape) = r.file.shape.as_deref().or(sphere.as_deref()) {
        return crate::shape_cmd::bounds(&r, shape, spin, outputs, args.json)
            .map_err(|e| in_study_file(e, args));
    }
    if let Some(option) = outputs.option() {
        return Err(ConfigError::new(
            option,
            "draws the finite-element field of a study's [shape]; give a --config file with one",
        ));
    }
    let bounds = r.study.bounds(spin);
    Ok(if args.json {
        serde_json::to_string_pretty(&bounds_json(&r, spin, &bounds)).expect("json")
    } else {
        bounds_text(&r, spin, &bounds)
    })
}

/// Run `critical-spin`.
pub fn run_critical_spin(
    cohesion: Option<f64>,
    core_cohesion: Option<f64>,
    args: &CommonArgs,
) -> Result<String, ConfigError> {
    let has_file_layout = args.config.is_some();
    let r = resolve(args)?;
    let cohesion = check("--cohesion", cohesion, COHESION_RANGE)?;
    let core_cohesion = check("--core-cohesion", core_cohesion, COHESION_RANGE)?;
    if cohesion.is_none() && !has_file_layout {
        return Err(ConfigError::new(
            "--cohesion",
            "missing; give the shell cohesion (normalised, >= 0) or a --config file whose layout has materials",
        ));
    }
    if !r.study.layout.concentric() && (cohesion.is_some() || core_cohesion.is_some()) {
        return Err(ConfigError::new(
            if cohesion.is_some() {
                "--cohesion"
            } else {
                "--core-cohesion"
            },
            "the study's [layout] is not concentric, so it has no shell or core for the flag to \
             name; give each region's cohesion in its [layout] table",
        ));
    }
    let mut r = r;
    if let (false, Some(c)) = (has_file_layout, cohesion) {
        // the layout built from flags carries the cohesions used, so that the JSON's
        // `layout` says what was computed
        let core_radius = args.core_radius.unwrap_or(0.0);
        r.study.layout = Box::new(CoreShell {
            core_radius,
            core: Material {
                cohesion: core_cohesion.unwrap_or(c),
            },
            shell: Material { cohesion: c },
        });
    }
    let regions = r.study.layout.regions();
    let n = regions.len();
    let cohesion_of = |g: &Region| {
        let outer = g.outer_radius == 1.0;
        if outer {
            cohesion.unwrap_or(g.material.cohesion)
        } else {
            core_cohesion
                .or(if has_file_layout {
                    Some(g.material.cohesion)
                } else {
                    cohesion
                })
                .unwrap_or(g.material.cohesion)
        }
    };
    let sphere = sphere_for_layout(&r)?;
    if let Some(shape) = r.file.shape.as_deref().or(sphere.as_deref()) {
        return crate::shape_cmd::critical_spin(&r, shape, &cohesion_of, args.json)
            .map_err(|e| in_study_file(e, args));
    }
    let spins = r.study.critical_spins(cohesion_of);
    debug_assert_eq!(spins.len(), n);
    Ok(if args.json {
        serde_json::to_string_pretty(&critical_json(&r, &spins)).expect("json")
    } else {
        critical_text(&r, &spins)
    })
}

/// `critical-spin` as JSON.
pub fn critical_json(r: &Resolved, spins: &[RegionCriticalSpins]) -> Value {
    let regions = r.study.layout.regions();
    let mut out = header(r);
    for (i, c) in spins.iter().enumerate() {
        let mut v = serde_json::to_value(c).expect("serialise");
        if let (Some(u), Some(obj)) = (r.units, v.as_object_mut()) {
            for k in [
                "lower_bound_spin",
                "lower_bound_spin_global",
                "upper_bound_spin",
            ] {
                let p = obj[k].as_f64().map(|w| u.period_hours(w));
                obj.insert(
                    format!("{}_period_hours", k.trim_end_matches("_spin")),
                    json!(p),
                );
            }
            obj.insert("cohesion_pa".into(), json!(u.stress_pa(c.cohesion)));
        }
        out.insert(region_key(&regions, i), v);
    }
    if let Some(u) = r.units {
        out.insert("si".into(), si_json(&u, None));
    }
    Value::Object(out)
}

fn fmt_spin(w: Option<f64>) -> String {
    w.map(|w| format!("{w:.5}"))
        .unwrap_or_else(|| "not reached".into())
}

/// `critical-spin` as text.
pub fn critical_text(r: &Resolved, spins: &[RegionCriticalSpins]) -> String {
    let regions = r.study.layout.regions();
    let mut s = format!(
        "friction angle {:.1} deg, Poisson {}, {}; spins normalised by sqrt(pi G rho)\n",
        r.study.friction_angle.to_degrees(),
        r.study.poisson_ratio,
        r.study.criterion.label()
    );
    for (i, c) in spins.iter().enumerate() {
        s += &format!(
            "{:<6} cohesion {:.5}: lower-bound spin {} (over the region: {}), upper-bound spin {}\n",
            region_key(&regions, i),
            c.cohesion,
            fmt_spin(c.lower_bound_spin),
            fmt_spin(c.lower_bound_spin_global),
            fmt_spin(c.upper_bound_spin)
        );
        if let Some(u) = r.units {
            let p = |w: Option<f64>| {
                w.map(|w| format!("{:.3} h", u.period_hours(w)))
                    .unwrap_or("-".into())
            };
            s += &format!(
                "       periods: lower bound {}, upper bound {}; cohesion {:.4e} Pa\n",
                p(c.lower_bound_spin),
                p(c.upper_bound_spin),
                u.stress_pa(c.cohesion)
            );
        }
    }
    s
}
