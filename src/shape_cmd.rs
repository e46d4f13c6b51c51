//! `talus analytic bounds|critical-spin` on a study file with a `[shape]` table: the upper
//! bound of a homogeneous body of that shape from its closed-form volume-averaged stress
//! (`talus_core::shape`), with the sphere's JSON keys plus `shape`. The lower bound needs the
//! body's pointwise stress field, which talus has in closed form only for the sphere: for a
//! sphere it is the elastic field's, for other shapes it is `null` with a `lower_bound_note`.

use crate::analytic_cmd::Resolved;
use serde_json::{Value, json};
use talus_core::analytic::critical_spin::first_crossing;
use talus_core::error::ConfigError;
use talus_core::shape::{Shape, averaged_demand};

/// Why a shape other than the sphere has no lower bound yet.
const NO_LOWER_BOUND: &str =
    "the lower bound needs the pointwise stress field, solved only for the sphere so far";

/// Whether the shape is the sphere (equal axes), whose elastic field is known.
fn is_sphere(shape: &dyn Shape) -> bool {
    shape
        .ellipsoid_axes()
        .is_some_and(|a| a.iter().all(|x| (x - 1.0).abs() < 1e-12))
}

/// Refuse what a shape cannot do yet: layouts with more than one region.
fn homogeneous_only(r: &Resolved) -> Result<(), ConfigError> {
    if r.study.layout.regions().len() > 1 {
        return Err(ConfigError::new(
            "layout",
            "a layout with a core on a [shape] needs the finite-element stress field, not \
             available yet; use a homogeneous layout (or no layout) with a shape",
        ));
    }
    Ok(())
}

/// The averaged stress of `shape` at `spin`, or an error naming the shape.
fn averaged(shape: &dyn Shape, spin: f64) -> Result<[f64; 3], ConfigError> {
    shape.averaged_stress(spin).ok_or_else(|| {
        ConfigError::new(
            "shape",
            format!("{} cannot compute its averaged stress", shape.label()),
        )
    })
}

fn shape_header(r: &Resolved, shape: &dyn Shape) -> serde_json::Map<String, Value> {
    let mut m = crate::analytic_cmd::header(r);
    m.insert("shape".into(), json!(shape.label()));
    m.insert(
        "shape_table".into(),
        serde_json::to_value(shape).unwrap_or(Value::Null),
    );
    m.insert("axes_equal_volume".into(), json!(shape.ellipsoid_axes()));
    m.insert("shape_facts".into(), shape.describe());
    m.insert("core".into(), Value::Null);
    m
}

/// `analytic bounds` on a shape.
pub fn bounds(
    r: &Resolved,
    shape: &dyn Shape,
    spin: f64,
    as_json: bool,
) -> Result<String, ConfigError> {
    homogeneous_only(r)?;
    let stress = averaged(shape, spin)?;
    let phi = r.study.friction_angle;
    let lowest = averaged_demand(stress, r.study.criterion.as_ref(), phi);
    let (highest, global) = if is_sphere(shape) {
        let b = &r.study.bounds(spin)[0];
        (Some(b.highest_cohesion), Some(b.highest_cohesion_global))
    } else {
        (None, None)
    };
    if !as_json {
        return Ok(format!(
            "{} at spin {spin} (normalised), friction angle {:.1} deg, {}; tension positive\n\
             averaged stress (x, y, z) {:.5} {:.5} {:.5}\n\
             lowest cohesion (averaged stress, upper bound) {lowest:.5}\n\
             highest cohesion (pointwise, lower bound) {}\n",
            shape.label(),
            phi.to_degrees(),
            r.study.criterion.label(),
            stress[0],
            stress[1],
            stress[2],
            highest.map_or(format!("not available: {NO_LOWER_BOUND}"), |h| format!(
                "{h:.5}"
            ))
        ));
    }
    let mut out = shape_header(r, shape);
    out.insert("spin".into(), json!(spin));
    out.insert(
        "shell".into(),
        json!({
            "region": "body",
            "average_principal_stress": stress,
            "lowest_cohesion": lowest,
            "highest_cohesion": highest,
            "highest_cohesion_global": global,
            "lower_bound_note": if highest.is_none() { Some(NO_LOWER_BOUND) } else { None },
        }),
    );
    Ok(serde_json::to_string_pretty(&Value::Object(out)).expect("json"))
}

/// `analytic critical-spin` on a shape, for the body's cohesion `cohesion`.
pub fn critical_spin(
    r: &Resolved,
    shape: &dyn Shape,
    cohesion: f64,
    as_json: bool,
) -> Result<String, ConfigError> {
    homogeneous_only(r)?;
    averaged(shape, 0.0)?;
    let phi = r.study.friction_angle;
    let crit = r.study.criterion.as_ref();
    let upper = first_crossing(
        |w| averaged_demand(shape.averaged_stress(w).expect("checked"), crit, phi),
        cohesion,
    );
    let lower = if is_sphere(shape) {
        r.study.critical_spins(|_| cohesion)[0].lower_bound_spin
    } else {
        None
    };
    let fmt = |w: Option<f64>| w.map_or("not reached".to_string(), |w| format!("{w:.5}"));
    if !as_json {
        return Ok(format!(
            "{} with cohesion {cohesion}, friction angle {:.1} deg, {}\n\
             upper-bound spin (averaged stress) {}\nlower-bound spin (pointwise) {}\n",
            shape.label(),
            phi.to_degrees(),
            crit.label(),
            fmt(upper),
            if is_sphere(shape) {
                fmt(lower)
            } else {
                format!("not available: {NO_LOWER_BOUND}")
            }
        ));
    }
    let mut out = shape_header(r, shape);
    out.insert(
        "shell".into(),
        json!({
            "region": "body",
            "cohesion": cohesion,
            "upper_bound_spin": upper,
            "lower_bound_spin": lower,
            "lower_bound_note": if is_sphere(shape) { None } else { Some(NO_LOWER_BOUND) },
        }),
    );
    Ok(serde_json::to_string_pretty(&Value::Object(out)).expect("json"))
}
