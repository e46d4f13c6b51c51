//! `talus analytic bounds|critical-spin` on a study file with a `[shape]` table, with the
//! sphere's JSON keys (`shell`, `core`, ...) plus `shape` and, for shapes other than the
//! sphere, `fem`.
//!
//! - The **sphere** uses the closed-form elastic field, every layout included, as without
//!   a `[shape]`.
//! - **Any other shape** uses the finite-element field ([`ShapeField`]) at the study's
//!   `fem.resolution`: the layout's regions are scaled copies of the surface at its radius
//!   fractions. Lower bounds are the most demanding node of each region. Upper bounds come
//!   from the region-averaged stress: in closed form (`average_source = "closed form"`) for
//!   a region that is the whole body of a shape that has one (ellipsoid, polyhedron) and for
//!   every region of an ellipsoid without a `[core_shape]` (its exact field's average),
//!   otherwise from the finite elements.
//! - `--vtu FILE` writes the finite-element mesh with its stress and demand fields,
//!   `--maps DIR` the demand on the meridian and equatorial slices.

use crate::analytic_cmd::{
    Resolved, bounds_json, bounds_text, critical_json, critical_text, region_key,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};
use std::path::Path;
use std::time::Instant;
use talus_core::analytic::critical_spin::{RegionCriticalSpins, first_crossing};
use talus_core::analytic::shape_bounds::{
    ShapeRegionBounds, shape_region_bounds, shape_region_spins,
};
use talus_core::analytic::shape_field::{DEFAULT_RESOLUTION, ShapeField, principal};
use talus_core::error::ConfigError;
use talus_core::fem::vtu::{NodeField, vtu_string};
use talus_core::layout::Region;
use talus_core::shape::{Shape, averaged_demand};
use talus_core::stress::PrincipalStresses;

/// Whether the shape is the sphere (equal axes), whose elastic field is known.
pub(crate) fn is_sphere(shape: &dyn Shape) -> bool {
    shape
        .ellipsoid_axes()
        .is_some_and(|a| a.iter().all(|x| (x - 1.0).abs() < 1e-12))
}

/// Whether the study is the sphere's closed-form case: a spherical body whose interior
/// boundaries (the core shape's scaled copies) are spheres too.
fn closed_form_case(r: &Resolved, shape: &dyn Shape) -> bool {
    is_sphere(shape)
        && r.file.core_shape.as_deref().is_none_or(is_sphere)
        && r.study.layout.concentric()
}

/// What the interior region boundaries are, for the output.
fn regions_description(r: &Resolved) -> String {
    if !r.study.layout.concentric() {
        return "assigned element by element from the layout (not concentric)".into();
    }
    match r.file.core_shape.as_deref() {
        None => "scaled copies of the surface at the layout's radius fractions".into(),
        Some(c) => format!(
            "interior boundaries: {} scaled to the layout's radius fractions",
            c.label()
        ),
    }
}

/// The solved field and what the output says about it.
struct Solved {
    field: ShapeField,
    resolution: usize,
    seconds: f64,
}

/// Solve the finite-element field of `shape` for the study's layout, with a spinner on a
/// terminal.
fn solve_field(r: &Resolved, shape: &dyn Shape) -> Result<Solved, ConfigError> {
    let regions = r.study.layout.regions();
    if r.file.core_shape.is_some() && regions.len() < 2 {
        return Err(ConfigError::new(
            "core_shape",
            format!(
                "the layout has one region ({}): there is no interior boundary for [core_shape] \
                 to shape; remove [core_shape] or give a layout with a core",
                regions.first().map_or("none".into(), |g| g.name.clone())
            ),
        ));
    }
    if r.file.core_shape.is_some() && !r.study.layout.concentric() {
        return Err(ConfigError::new(
            "core_shape",
            format!(
                "[core_shape] shapes the interior boundaries of a concentric layout; this one \
                 (regions {}) is not concentric and places its regions itself: remove \
                 [core_shape]",
                regions
                    .iter()
                    .map(|g| g.name.clone())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let resolution = r.file.fem_resolution.unwrap_or(DEFAULT_RESOLUTION);
    let bar = ProgressBar::new_spinner()
        .with_style(ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("template"))
        .with_message(format!(
            "finite elements of {}, {resolution} levels",
            shape.label()
        ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let start = Instant::now();
    let core = r.file.core_shape.as_deref();
    let report = |done: usize, total: usize| {
        bar.set_message(format!(
            "finite elements of {}, {resolution} levels: self-gravity at node {done} of {total}",
            shape.label()
        ));
    };
    let field = if r.study.layout.concentric() {
        ShapeField::solve_reporting(
            shape,
            core,
            &regions,
            r.study.poisson_ratio,
            resolution,
            &report,
        )
    } else {
        ShapeField::solve_by_element(
            shape,
            r.study.layout.as_ref(),
            r.study.poisson_ratio,
            resolution,
            &report,
        )
    };
    bar.finish_and_clear();
    let key = |m: &str| {
        if core.is_some() && m.contains("core shape") {
            "core_shape"
        } else if r.file.fem_resolution.is_some() && m.contains("resolution") {
            "fem.resolution"
        } else {
            "shape"
        }
    };
    Ok(Solved {
        field: field.map_err(|m| ConfigError::new(key(&m), m))?,
        resolution,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The `fem` object of the output.
fn fem_json(r: &Resolved, s: &Solved) -> Value {
    json!({
        "resolution": s.resolution,
        "unknowns": s.field.unknowns,
        "elements": s.field.mesh.elements.len(),
        "load_imbalance": s.field.imbalance,
        "seconds": s.seconds,
        "regions": regions_description(r),
    })
}

/// The closed-form averaged stress (along x, y, z) of `region` at `spin`, where it exists:
/// the region is the whole body of a shape that has one (Holsapple's, the polyhedron's), or
/// any region of an ellipsoid whose regions are scaled copies of its surface (the exact
/// field's average, `analytic::ellipsoid_elastic`).
fn closed_form_average(
    r: &Resolved,
    shape: &dyn Shape,
    region: &Region,
    spin: f64,
) -> Option<[f64; 3]> {
    use talus_core::analytic::ellipsoid_elastic::EllipsoidElasticField;
    // a region of a layout that is not concentric is no scaled shell: finite elements only
    if !r.study.layout.concentric() {
        return None;
    }
    if region.inner_radius == 0.0
        && region.outer_radius == 1.0
        && let Some(a) = shape.averaged_stress(spin)
    {
        return Some(a);
    }
    if r.file.core_shape.is_some() {
        return None;
    }
    let field = EllipsoidElasticField::new(shape.ellipsoid_axes()?, spin, r.study.poisson_ratio)?;
    Some(field.region_average(region.inner_radius, region.outer_radius))
}

fn shape_header(r: &Resolved, shape: &dyn Shape) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("shape".into(), json!(shape.label()));
    let core = r.file.core_shape.as_deref();
    m.insert("core_shape".into(), json!(core.map(|c| c.label())));
    m.insert(
        "shape_table".into(),
        serde_json::to_value(shape).unwrap_or(Value::Null),
    );
    m.insert("axes_equal_volume".into(), json!(shape.ellipsoid_axes()));
    m.insert("shape_facts".into(), shape.describe());
    m
}

/// Merge the shape's keys into a JSON object of the sphere's form.
fn with_shape(r: &Resolved, mut v: Value, shape: &dyn Shape) -> String {
    if let Some(obj) = v.as_object_mut() {
        obj.extend(shape_header(r, shape));
    }
    serde_json::to_string_pretty(&v).expect("json")
}

/// The JSON of a finite-element result: the sphere's header, one object per region (with
/// its `average_source`), `fem` and the shape's keys; `spin` where the result is at one.
fn fem_report<T: serde::Serialize>(
    r: &Resolved,
    shape: &dyn Shape,
    solved: &Solved,
    spin: Option<f64>,
    rows: &[(T, bool)],
    exact: Option<&[ExactBound]>,
) -> String {
    let regions = r.study.layout.regions();
    let mut out = crate::analytic_cmd::header(r);
    if let Some(spin) = spin {
        out.insert("spin".into(), json!(spin));
    }
    out.insert("core".into(), Value::Null);
    for (i, (row, closed)) in rows.iter().enumerate() {
        let mut v = serde_json::to_value(row).expect("region results serialise");
        v["average_source"] = json!(source(*closed));
        if let Some(e) = exact.and_then(|e| e.get(i)) {
            v["exact"] = json!({
                "highest_cohesion_global": e.highest_cohesion,
                "position_first_octant": e.position,
                "field": "exact elastic field of the ellipsoid (analytic::ellipsoid_elastic), sampled on an octant grid",
            });
        }
        out.insert(region_key(&regions, i), v);
    }
    out.insert("fem".into(), fem_json(r, solved));
    with_shape(r, Value::Object(out), shape)
}

/// `analytic bounds` on a shape.
pub fn bounds(
    r: &Resolved,
    shape: &dyn Shape,
    spin: f64,
    outputs: Outputs<'_>,
    as_json: bool,
) -> Result<String, ConfigError> {
    outputs.check_new()?;
    if closed_form_case(r, shape) {
        if outputs.option().is_some() {
            outputs.write(r, shape, &solve_field(r, shape)?.field, spin)?;
        }
        let b = r.study.bounds(spin);
        return Ok(if as_json {
            with_shape(r, bounds_json(r, spin, &b), shape)
        } else {
            format!("{}\n{}", shape.label(), bounds_text(r, spin, &b))
        });
    }
    let solved = solve_field(r, shape)?;
    outputs.write(r, shape, &solved.field, spin)?;
    let regions = r.study.layout.regions();
    let (crit, phi) = (r.study.criterion.as_ref(), r.study.friction_angle);
    let rows: Vec<(ShapeRegionBounds, bool)> = (0..regions.len())
        .map(|i| {
            let mut b = shape_region_bounds(&solved.field, i, spin, crit, phi);
            let closed = closed_form_average(r, shape, &regions[i], spin);
            if let Some(avg) = closed {
                b.average_principal_stress = PrincipalStresses::from_unsorted(avg).0;
                b.lowest_cohesion = averaged_demand(avg, crit, phi);
            }
            (b, closed.is_some())
        })
        .collect();
    let exact = exact_bounds(r, shape, spin);
    if !as_json {
        return Ok(shape_bounds_text(
            r,
            shape,
            spin,
            &solved,
            &rows,
            exact.as_deref(),
        ));
    }
    Ok(fem_report(
        r,
        shape,
        &solved,
        Some(spin),
        &rows,
        exact.as_deref(),
    ))
}

/// A region's lower-bound cohesion from the exact elastic field of an ellipsoid.
struct ExactBound {
    highest_cohesion: f64,
    position: [f64; 3],
}

/// Per region, the exact field's lower bound, for an ellipsoid whose regions are scaled
/// copies of its surface (no `[core_shape]`); `None` otherwise.
fn exact_bounds(r: &Resolved, shape: &dyn Shape, spin: f64) -> Option<Vec<ExactBound>> {
    use talus_core::analytic::ellipsoid_elastic::{EllipsoidElasticField, highest_demand};
    if r.file.core_shape.is_some() || !r.study.layout.concentric() {
        return None;
    }
    let field = EllipsoidElasticField::new(shape.ellipsoid_axes()?, spin, r.study.poisson_ratio)?;
    let (crit, phi) = (r.study.criterion.as_ref(), r.study.friction_angle);
    r.study
        .layout
        .regions()
        .iter()
        .map(|g| {
            let (c, x) = highest_demand(&field, g.inner_radius, g.outer_radius, crit, phi)?;
            Some(ExactBound {
                highest_cohesion: c,
                position: [x.x, x.y, x.z],
            })
        })
        .collect()
}

/// The files `analytic bounds` may write besides its report.
#[derive(Debug, Clone, Copy, Default)]
pub struct Outputs<'a> {
    /// `--vtu`: the mesh with its fields.
    pub vtu: Option<&'a Path>,
    /// `--maps`: a directory for the demand maps.
    pub maps: Option<&'a Path>,
}

impl Outputs<'_> {
    /// The first option given, for errors.
    pub fn option(&self) -> Option<&'static str> {
        if self.vtu.is_some() {
            Some("--vtu")
        } else if self.maps.is_some() {
            Some("--maps")
        } else {
            None
        }
    }

    /// Refuse to overwrite any file these outputs would write.
    fn check_new(&self) -> Result<(), ConfigError> {
        let maps = self
            .maps
            .map(crate::demand_maps::map_files)
            .unwrap_or_default();
        let named = self.vtu.map(|p| ("--vtu", p.to_path_buf()));
        for (option, path) in named
            .into_iter()
            .chain(maps.into_iter().map(|p| ("--maps", p)))
        {
            if path.exists() {
                return Err(ConfigError::new(
                    option,
                    format!("{} exists; remove it or name another file", path.display()),
                ));
            }
        }
        Ok(())
    }

    /// Write what was asked for from `field` at `spin`.
    fn write(
        &self,
        r: &Resolved,
        shape: &dyn Shape,
        field: &ShapeField,
        spin: f64,
    ) -> Result<(), ConfigError> {
        if self.option().is_none() {
            return Ok(());
        }
        let (stress, demand) = node_demand(r, field, spin);
        if let Some(path) = self.vtu {
            write_vtu(path, field, stress, &demand)?;
        }
        if let Some(dir) = self.maps {
            let label = format!(
                "{} at spin {spin}, {}",
                shape.label(),
                r.study.criterion.label()
            );
            crate::demand_maps::write_maps(dir, &field.mesh, &demand, &label)
                .map_err(|m| ConfigError::new("--maps", m))?;
        }
        Ok(())
    }
}

/// At every node of `field`: the stress at `spin` and the cohesion the study's criterion
/// demands there (a node on a region boundary takes the outer region's values).
pub fn node_demand(r: &Resolved, field: &ShapeField, spin: f64) -> (Vec<[f64; 6]>, Vec<f64>) {
    let n = field.mesh.nodes.len();
    let (mut stress, mut demand) = (vec![[0.0; 6]; n], vec![0.0; n]);
    for (i, region) in field.gravity.iter().enumerate() {
        for (k, &node) in region.nodes.iter().enumerate() {
            let s = field.nodal_voigt(i, k, spin);
            stress[node as usize] = s;
            demand[node as usize] = r
                .study
                .criterion
                .cohesion_at_yield(&principal(&s), r.study.friction_angle);
        }
    }
    (stress, demand)
}

/// Write the mesh of `field` with the nodal `stress` and `demand` of [`node_demand`].
fn write_vtu(
    path: &Path,
    field: &ShapeField,
    stress: Vec<[f64; 6]>,
    demand: &[f64],
) -> Result<(), ConfigError> {
    let text = vtu_string(
        &field.mesh,
        &[
            NodeField::Tensor("stress".into(), stress),
            NodeField::Scalar("demand".into(), demand.to_vec()),
            NodeField::Scalar("radius_fraction".into(), field.mesh.node_fraction.clone()),
        ],
    );
    talus_core::io::write_atomic(path, text.as_bytes())
        .map_err(|e| ConfigError::new("--vtu", format!("cannot write {}: {e}", path.display())))
}

fn source(closed: bool) -> &'static str {
    if closed {
        "closed form"
    } else {
        "finite elements"
    }
}

fn shape_bounds_text(
    r: &Resolved,
    shape: &dyn Shape,
    spin: f64,
    solved: &Solved,
    rows: &[(ShapeRegionBounds, bool)],
    exact: Option<&[ExactBound]>,
) -> String {
    let regions = r.study.layout.regions();
    let mut s = format!(
        "{} at spin {spin} (normalised), friction angle {:.1} deg, {}; tension positive\n\
         finite elements: {} levels, {} unknowns, {:.1} s\n",
        shape.label(),
        r.study.friction_angle.to_degrees(),
        r.study.criterion.label(),
        solved.resolution,
        solved.field.unknowns,
        solved.seconds
    );
    for (i, (b, closed)) in rows.iter().enumerate() {
        let at = b.highest_cohesion_global_location;
        s += &format!(
            "{:<6} lowest cohesion (averaged stress, {}) {:.5}\n       \
             highest cohesion over the region {:.5} at ({:.3}, {:.3}, {:.3}), lat {:.1} deg\n",
            region_key(&regions, i),
            source(*closed),
            b.lowest_cohesion,
            b.highest_cohesion_global,
            at.position[0],
            at.position[1],
            at.position[2],
            at.latitude_deg
        );
        if let Some(e) = exact.and_then(|e| e.get(i)) {
            let x = e.position;
            s += &format!(
                "       exact field: highest {:.5} at (±{:.3}, ±{:.3}, ±{:.3})\n",
                e.highest_cohesion, x[0], x[1], x[2]
            );
        }
    }
    s
}

/// `analytic critical-spin` on a shape; `cohesion_of` gives each region's cohesion.
pub fn critical_spin(
    r: &Resolved,
    shape: &dyn Shape,
    cohesion_of: &dyn Fn(&Region) -> f64,
    as_json: bool,
) -> Result<String, ConfigError> {
    if closed_form_case(r, shape) {
        let spins = r.study.critical_spins(cohesion_of);
        return Ok(if as_json {
            with_shape(r, critical_json(r, &spins), shape)
        } else {
            format!("{}\n{}", shape.label(), critical_text(r, &spins))
        });
    }
    let solved = solve_field(r, shape)?;
    let regions = r.study.layout.regions();
    let (crit, phi) = (r.study.criterion.as_ref(), r.study.friction_angle);
    let rows: Vec<(RegionCriticalSpins, bool)> = regions
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let c = cohesion_of(g);
            let mut s = shape_region_spins(&solved.field, i, c, crit, phi);
            let closed = closed_form_average(r, shape, g, 0.0).is_some();
            if closed {
                s.upper_bound_spin = first_crossing(
                    |w| {
                        let avg = closed_form_average(r, shape, g, w).expect("checked at rest");
                        averaged_demand(avg, crit, phi)
                    },
                    c,
                );
            }
            (s, closed)
        })
        .collect();
    if !as_json {
        return Ok(shape_spins_text(r, shape, &rows));
    }
    Ok(fem_report(r, shape, &solved, None, &rows, None))
}

fn shape_spins_text(
    r: &Resolved,
    shape: &dyn Shape,
    rows: &[(RegionCriticalSpins, bool)],
) -> String {
    let regions = r.study.layout.regions();
    let fmt = |w: Option<f64>| w.map_or("not reached".to_string(), |w| format!("{w:.5}"));
    let mut s = format!(
        "{}, friction angle {:.1} deg, {}; spins normalised by sqrt(pi G rho)\n",
        shape.label(),
        r.study.friction_angle.to_degrees(),
        r.study.criterion.label()
    );
    let concentric = r.study.layout.concentric();
    for (i, (c, closed)) in rows.iter().enumerate() {
        let seed = if concentric {
            format!("; at HSS15's point {}", fmt(c.lower_bound_spin))
        } else {
            String::new()
        };
        s += &format!(
            "{:<6} cohesion {:.5}: lower-bound spin {} (over the region{seed}), \
             upper-bound spin {} ({})\n",
            region_key(&regions, i),
            c.cohesion,
            fmt(c.lower_bound_spin_global),
            fmt(c.upper_bound_spin),
            source(*closed)
        );
    }
    s
}
