//! A limit-analysis study assembled from TOML (`examples/paper/analytic.toml`) and/or options.
//!
//! Recognised top-level keys (all optional; command-line flags override them):
//!
//! | key | meaning | allowed |
//! |---|---|---|
//! | `friction_angle_deg` | friction angle φ, degrees | (0, 90) |
//! | `poisson_ratio` | Poisson's ratio ν | (−1, 0.5) |
//! | `spin` | normalised spin for `bounds` | [0, 4] |
//! | `criterion` | the yield criterion, a plugin table | registered criteria |
//! | `criteria` | criteria compared side by side in figures, array of plugin tables | registered criteria |
//! | `layout` | the body layout, a plugin table | registered layouts |
//! | `units` | `{ density = kg/m³, radius = m }` for SI output | both > 0 |
//! | `figures` | `{ spins = [...], shell_cohesion = ..., samples = ... }` | see [`FigureSpec`] |

use super::bounds::{RegionBounds, region_bounds};
use super::critical_spin::{MAX_SPIN, RegionCriticalSpins, region_critical_spins};
use super::elastic::ElasticField;
use crate::config::{self, optional_number, reject_unknown_keys};
use crate::error::{ConfigError, join_key};
use crate::layout::BodyLayout;
use crate::registry::{Category, ParamKind};
use crate::units::PhysicalScale;
use crate::yield_criterion::YieldCriterion;
use std::path::Path;

/// Allowed friction angles, degrees.
pub const FRICTION_ANGLE_RANGE: ParamKind = ParamKind::open(0.0, 90.0);
/// Allowed Poisson's ratios (the elastic field is singular at −1 and 1/2... and undefined beyond).
pub const POISSON_RANGE: ParamKind = ParamKind::open(-1.0, 0.5);
/// Allowed normalised spins.
pub const SPIN_RANGE: ParamKind = ParamKind::closed(0.0, MAX_SPIN);
/// Allowed core radii (fraction of the body radius).
pub const CORE_RADIUS_RANGE: ParamKind = ParamKind::closed_open(0.0, 1.0);
/// Allowed normalised cohesions.
pub const COHESION_RANGE: ParamKind = ParamKind::closed_open(0.0, f64::INFINITY);

/// Everything a limit-analysis evaluation needs.
#[derive(Debug)]
pub struct LimitStudy {
    /// Friction angle φ, radians.
    pub friction_angle: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// The yield criterion.
    pub criterion: Box<dyn YieldCriterion>,
    /// The body layout.
    pub layout: Box<dyn BodyLayout>,
}

impl LimitStudy {
    /// Bounds of every region at normalised spin `spin`, innermost region first.
    pub fn bounds(&self, spin: f64) -> Vec<RegionBounds> {
        let field = ElasticField::new(spin, self.poisson_ratio);
        self.layout
            .regions()
            .iter()
            .map(|r| region_bounds(&field, r, self.criterion.as_ref(), self.friction_angle))
            .collect()
    }

    /// Critical spins of every region; `cohesion_of` gives each region's cohesion
    /// (by default its material's).
    pub fn critical_spins(
        &self,
        cohesion_of: impl Fn(&crate::layout::Region) -> f64,
    ) -> Vec<RegionCriticalSpins> {
        self.layout
            .regions()
            .iter()
            .map(|r| {
                region_critical_spins(
                    r,
                    cohesion_of(r),
                    self.criterion.as_ref(),
                    self.friction_angle,
                    self.poisson_ratio,
                )
            })
            .collect()
    }
}

/// What the figures command draws.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureSpec {
    /// Spins of the constant-spin curves of Figures 2a and 2b.
    pub spins: Vec<f64>,
    /// Shell cohesion of the critical-spin curves of Figure 4.
    pub shell_cohesion: f64,
    /// Number of core radii sampled in [0, 1).
    pub samples: usize,
}

impl Default for FigureSpec {
    fn default() -> Self {
        Self {
            spins: vec![1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6],
            shell_cohesion: 0.1,
            samples: 91,
        }
    }
}

/// The contents of an analytic study file; every field optional.
#[derive(Debug, Default)]
pub struct AnalyticFile {
    /// `friction_angle_deg`.
    pub friction_angle_deg: Option<f64>,
    /// `poisson_ratio`.
    pub poisson_ratio: Option<f64>,
    /// `spin`.
    pub spin: Option<f64>,
    /// `criterion`.
    pub criterion: Option<Box<dyn YieldCriterion>>,
    /// `criteria`.
    pub criteria: Vec<Box<dyn YieldCriterion>>,
    /// `layout`.
    pub layout: Option<Box<dyn BodyLayout>>,
    /// `units`.
    pub units: Option<PhysicalScale>,
    /// `figures`.
    pub figures: FigureSpec,
    /// `shape` (absent: the sphere of the elastic analysis).
    pub shape: Option<Box<dyn crate::shape::Shape>>,
    /// `core_shape`: the shape of every interior region boundary, scaled to the boundary's
    /// radius fraction (absent: scaled copies of `shape`). Needs `shape`.
    pub core_shape: Option<Box<dyn crate::shape::Shape>>,
    /// `fem.resolution`: levels of the finite-element mesh of a shape from the centre to
    /// the surface (absent: [`crate::analytic::shape_field::DEFAULT_RESOLUTION`]).
    pub fem_resolution: Option<usize>,
}

const TOP_KEYS: &[&str] = &[
    "friction_angle_deg",
    "poisson_ratio",
    "spin",
    "criterion",
    "criteria",
    "layout",
    "units",
    "figures",
    "shape",
    "core_shape",
    "fem",
];

impl AnalyticFile {
    /// Read and validate a study file. Errors name the file and the key.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let table = config::read_toml_file(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_table_in(&table, base).map_err(|e| e.in_file(path))
    }

    /// Validate and build from a parsed TOML table, files it names relative to the current
    /// directory.
    pub fn from_table(t: &toml::Table) -> Result<Self, ConfigError> {
        Self::from_table_in(t, Path::new("."))
    }

    /// Validate and build from a parsed TOML table, files it names relative to `base`.
    pub fn from_table_in(t: &toml::Table, base: &Path) -> Result<Self, ConfigError> {
        reject_unknown_keys(t, "", TOP_KEYS)?;
        let mut out = AnalyticFile {
            friction_angle_deg: optional_number(t, "friction_angle_deg", "", FRICTION_ANGLE_RANGE)?,
            poisson_ratio: optional_number(t, "poisson_ratio", "", POISSON_RANGE)?,
            spin: optional_number(t, "spin", "", SPIN_RANGE)?,
            ..Default::default()
        };
        if let Some(v) = t.get("criterion") {
            out.criterion = Some(build_criterion(v, "criterion")?);
        }
        if let Some(v) = t.get("criteria") {
            let arr = v.as_array().ok_or_else(|| {
                ConfigError::new("criteria", "expected an array of criterion tables")
            })?;
            for (i, c) in arr.iter().enumerate() {
                out.criteria
                    .push(build_criterion(c, &format!("criteria[{i}]"))?);
            }
        }
        if let Some(v) = t.get("layout") {
            out.layout = Some(config::build_plugin::<dyn BodyLayout>(
                Category::BodyLayout,
                v,
                "layout",
            )?);
        }
        if let Some(v) = t.get("units") {
            let u = v
                .as_table()
                .ok_or_else(|| ConfigError::new("units", "expected a table { density, radius }"))?;
            reject_unknown_keys(u, "units", &["density", "radius"])?;
            let need = |k: &str| {
                optional_number(u, k, "units", ParamKind::positive())?.ok_or_else(|| {
                    ConfigError::new(join_key("units", k), "missing; a positive number is needed")
                })
            };
            out.units = Some(PhysicalScale {
                density: need("density")?,
                radius: need("radius")?,
            });
        }
        if let Some(v) = t.get("figures") {
            out.figures = parse_figures(v)?;
        }
        if let Some(v) = t.get("shape") {
            out.shape = Some(build_shape(v, "shape", base)?);
        }
        if let Some(v) = t.get("core_shape") {
            if out.shape.is_none() {
                return Err(ConfigError::new(
                    "core_shape",
                    "needs a [shape] table, the body's shape (model = \"sphere\" for a ball)",
                ));
            }
            out.core_shape = Some(build_shape(v, "core_shape", base)?);
        }
        if let Some(v) = t.get("fem") {
            out.fem_resolution = Some(parse_fem(v)?);
        }
        Ok(out)
    }
}

/// A shape plugin from the table at `key`, validated, its files read relative to `base`.
fn build_shape(
    v: &toml::Value,
    key: &str,
    base: &Path,
) -> Result<Box<dyn crate::shape::Shape>, ConfigError> {
    let mut shape = config::build_plugin::<dyn crate::shape::Shape>(Category::Shape, v, key)?;
    shape
        .load_files(base)
        .map_err(|m| ConfigError::new(key, m))?;
    Ok(shape)
}

/// The `[fem]` table: `resolution`, a whole number of levels in
/// [`crate::analytic::shape_field::RESOLUTION_RANGE`].
fn parse_fem(v: &toml::Value) -> Result<usize, ConfigError> {
    use crate::analytic::shape_field::RESOLUTION_RANGE;
    let t = v
        .as_table()
        .ok_or_else(|| ConfigError::new("fem", "expected a table { resolution }"))?;
    reject_unknown_keys(t, "fem", &["resolution"])?;
    let n = optional_number(t, "resolution", "fem", RESOLUTION_RANGE)?.ok_or_else(|| {
        ConfigError::new(
            "fem.resolution",
            format!("missing; expected a whole number in {RESOLUTION_RANGE}"),
        )
    })?;
    if n.fract() != 0.0 {
        return Err(ConfigError::new(
            "fem.resolution",
            format!("got {n}; expected a whole number of levels in {RESOLUTION_RANGE}"),
        ));
    }
    Ok(n as usize)
}

fn build_criterion(v: &toml::Value, key: &str) -> Result<Box<dyn YieldCriterion>, ConfigError> {
    config::build_plugin::<dyn YieldCriterion>(Category::YieldCriterion, v, key)
}

fn parse_figures(v: &toml::Value) -> Result<FigureSpec, ConfigError> {
    let f = v
        .as_table()
        .ok_or_else(|| ConfigError::new("figures", "expected a table"))?;
    reject_unknown_keys(f, "figures", &["spins", "shell_cohesion", "samples"])?;
    let mut spec = FigureSpec::default();
    if let Some(s) = f.get("spins") {
        let arr = s.as_array().ok_or_else(|| {
            ConfigError::new(
                "figures.spins",
                format!("expected an array of numbers, each {SPIN_RANGE}"),
            )
        })?;
        if arr.is_empty() {
            return Err(ConfigError::new(
                "figures.spins",
                format!("empty: the figures need at least one spin, each {SPIN_RANGE}"),
            ));
        }
        spec.spins.clear();
        for (i, x) in arr.iter().enumerate() {
            let x = x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
            match x {
                Some(x) if SPIN_RANGE.admits(x) => spec.spins.push(x),
                _ => {
                    return Err(ConfigError::new(
                        format!("figures.spins[{i}]"),
                        format!("expected {SPIN_RANGE}"),
                    ));
                }
            }
        }
    }
    if let Some(c) = optional_number(f, "shell_cohesion", "figures", COHESION_RANGE)? {
        spec.shell_cohesion = c;
    }
    if let Some(n) = optional_number(f, "samples", "figures", ParamKind::closed(3.0, 10000.0))? {
        spec.samples = n as usize;
    }
    Ok(spec)
}
