//! An experiment from TOML. See `examples/paper/hirabayashi2015.toml` for every key.
//!
//! Plugin tables (`layout`, `spinup`, `gravity`) are validated against the registry; the other
//! tables are plain serde structs that reject unknown keys. `--set a.b=value` overrides any key
//! before validation (the value is read as TOML, else as a string).

use super::protocol::SpinProtocol;
use super::sections::{self, section};
use crate::config::{build_plugin, read_toml_file};
use crate::dem::field::Field;
use crate::error::ConfigError;
use crate::layout::BodyLayout;
use crate::registry::Category;
use crate::yield_criterion::YieldCriterion;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

fn d_ratio() -> f64 {
    25.0 / 35.0
}
fn d_overlap() -> f64 {
    0.003
}
fn d_porosity() -> f64 {
    0.36
}
fn d_coord() -> f64 {
    6.0
}
fn d_cloud() -> f64 {
    2.0
}
fn d_compaction() -> f64 {
    4.0
}
fn d_settle() -> f64 {
    6.0
}
fn d_e_build() -> f64 {
    0.2
}
fn d_interface() -> f64 {
    1.5
}
fn d_steps() -> f64 {
    25.0
}
fn d_vref() -> f64 {
    1.633
}
fn d_series() -> f64 {
    0.25
}
fn d_ckpt() -> f64 {
    300.0
}
fn d_phi() -> f64 {
    35.0
}
fn d_nu() -> f64 {
    0.25
}
fn d_true() -> bool {
    true
}
fn d_mapping() -> CohesionMapping {
    CohesionMapping::Rumpf
}

/// How the aggregate is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AggregateSpec {
    /// Number of grains.
    pub particles: usize,
    /// Smallest / largest grain radius (uniform distribution; HSS15 25:35).
    #[serde(default = "d_ratio")]
    pub radius_ratio: f64,
    /// Random seed.
    #[serde(default)]
    pub seed: u64,
    /// Static overlap at the centre, as a fraction of the mean radius, that sets k_n.
    #[serde(default = "d_overlap")]
    pub overlap_target: f64,
    /// Porosity assumed before the build, for the grain size and k_n.
    #[serde(default = "d_porosity")]
    pub porosity_guess: f64,
    /// Coordination number assumed for k_n.
    #[serde(default = "d_coord")]
    pub coordination_guess: f64,
    /// Radius of the initial random cloud (body radii).
    #[serde(default = "d_cloud")]
    pub cloud_radius: f64,
    /// Time the wall takes to shrink from the cloud to the body radius.
    #[serde(default = "d_compaction")]
    pub compaction_time: f64,
    /// Settling time after compaction (half with the wall, half without).
    #[serde(default = "d_settle")]
    pub settle_time: f64,
    /// Restitution during the build (frictionless, cohesionless grains).
    #[serde(default = "d_e_build")]
    pub restitution: f64,
    /// Reuse a packing (CSV written by a previous build) instead of building.
    #[serde(default)]
    pub packing: Option<PathBuf>,
}

pub use super::contact_spec::ContactSpec;

/// The name under which a run keeps a copy of its calibration in its output directory.
pub const CALIBRATION_COPY: &str = "calibration.json";

/// How a material's `cohesion` becomes an interparticle tensile strength.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CohesionMapping {
    /// `cohesion` is bulk cohesion (π ρ² G R²); σ_yy from the Rumpf estimate with the measured
    /// porosity and coordination.
    Rumpf,
    /// `cohesion` is σ_yy itself.
    Direct,
    /// `cohesion` is bulk cohesion; σ_yy such that the lab-measured cohesion of the material
    /// (`[cohesion] calibration`, under the experiment's first criterion) equals it.
    Calibrated,
}

/// Cohesion settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohesionSpec {
    /// The mapping.
    #[serde(default = "d_mapping")]
    pub mapping: CohesionMapping,
    /// σ_interface / σ_shell (HSS15 1.5).
    #[serde(default = "d_interface")]
    pub interface_factor: f64,
    /// A `talus lab` calibration (its output directory or `summary.json`): needed by the
    /// `calibrated` mapping; with the others it adds the measured strength to the judgement.
    /// Relative paths: from the working directory, else from the config's directory.
    #[serde(default)]
    pub calibration: Option<PathBuf>,
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Steps per contact duration (the shorter of the static half period at the target overlap
    /// and a Hertz impact at `impact_speed`, for the smallest grains).
    #[serde(default = "d_steps")]
    pub steps_per_contact: f64,
    /// Impact speed for the time step (default the escape speed sqrt(8/3)).
    #[serde(default = "d_vref")]
    pub impact_speed: f64,
}

/// Outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Time between rows of the series.
    #[serde(default = "d_series")]
    pub series_every: f64,
    /// Write VTU snapshots (start, peak, end).
    #[serde(default = "d_true")]
    pub snapshots: bool,
    /// Wall seconds between checkpoints.
    #[serde(default = "d_ckpt")]
    pub checkpoint_seconds: f64,
    /// Also checkpoint every this many steps (for tests).
    #[serde(default)]
    pub checkpoint_steps: Option<u64>,
    /// Stop (as if killed) after this many spin-up steps, leaving a checkpoint (for tests).
    #[serde(default)]
    pub halt_after_steps: Option<u64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            series_every: d_series(),
            snapshots: true,
            checkpoint_seconds: d_ckpt(),
            checkpoint_steps: None,
            halt_after_steps: None,
        }
    }
}

/// A whole experiment.
#[derive(Debug)]
pub struct ExperimentConfig {
    /// Name.
    pub name: String,
    /// Friction angle for the yield judgements and the cohesion mapping, degrees.
    pub friction_angle_deg: f64,
    /// Poisson's ratio for the analytic bounds.
    pub poisson_ratio: f64,
    /// Aggregate.
    pub aggregate: AggregateSpec,
    /// The contact law of the spin-up: slot tables (or the shorthand's expansion), completed
    /// per run with "auto" stiffnesses and region strengths.
    pub contact: ContactSpec,
    /// The yield criteria judged side by side (analytic bounds, Love-Weber demands, plots),
    /// in config order; the first is the headline one (`analytic`, `core_intact`).
    pub criteria: Vec<Box<dyn YieldCriterion>>,
    /// Cohesion.
    pub cohesion: CohesionSpec,
    /// The measured c(σ_yy), φ(σ_yy) named by `[cohesion] calibration`, if any.
    pub calibration: Option<super::calibration::Calibration>,
    /// Time step.
    pub time: TimeSpec,
    /// Outputs.
    pub output: OutputSpec,
    /// Spin-up protocol.
    pub spinup: Box<dyn SpinProtocol>,
    /// Self-gravity (one instance; [`ExperimentConfig::make_gravity`] builds more).
    pub gravity: Box<dyn Field>,
    /// The validated gravity table.
    pub gravity_table: toml::Value,
    /// The runs: one layout each.
    pub cases: Vec<Box<dyn BodyLayout>>,
    /// The validated TOML (with overrides applied), stored with the results.
    pub table: toml::Table,
}

const TOP: &[&str] = &[
    "name",
    "friction_angle_deg",
    "poisson_ratio",
    "aggregate",
    "contact",
    "cohesion",
    "time",
    "output",
    "spinup",
    "gravity",
    "criteria",
    "materials",
    "interfaces",
    "layout",
    "sweep",
    "case",
];

/// Apply `key=value` overrides (dotted keys) to a table.
pub fn apply_overrides(t: &mut toml::Table, sets: &[String]) -> Result<(), ConfigError> {
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| ConfigError::new("--set", format!("`{s}` is not key=value")))?;
        if v.contains('\n') || v.contains('\r') {
            return Err(ConfigError::new(
                "--set",
                format!("`{s}`: a value must be on one line"),
            ));
        }
        let value: toml::Value = format!("x = {v}")
            .parse::<toml::Table>()
            .ok()
            .filter(|t| t.len() == 1)
            .and_then(|mut t| t.remove("x"))
            .unwrap_or_else(|| toml::Value::String(v.to_string()));
        let parts = key_path(k).ok_or_else(|| {
            ConfigError::new(
                "--set",
                format!(
                    "`{s}`: the key before `=` must be a dotted TOML key such as time.steps_per_contact (quote parts with dots or spaces: materials.\"my core\".cohesion; an entry of an array of tables by its index: test.0.inertial_number)"
                ),
            )
        })?;
        set_path(t, &parts, value)
            .map_err(|why| ConfigError::new("--set", format!("`{k}`: {why}")))?;
    }
    Ok(())
}

/// The parts of a dotted TOML key (bare or quoted parts, as TOML spells them); `None` if it
/// is not one.
fn key_path(k: &str) -> Option<Vec<String>> {
    let mut t: toml::Table = format!("{} = 0", k.trim()).parse().ok()?;
    let mut parts = Vec::new();
    loop {
        if t.len() != 1 {
            return None;
        }
        let (key, v) = t.into_iter().next()?;
        parts.push(key);
        match v {
            toml::Value::Table(inner) => t = inner,
            toml::Value::Integer(0) => return Some(parts),
            _ => return None,
        }
    }
}

/// Set `value` at `parts` in `t`, creating tables on the way; a part that meets an array (an
/// array of tables such as the lab's `[[test]]`) must be an index into it.
fn set_path(t: &mut toml::Table, parts: &[String], value: toml::Value) -> Result<(), String> {
    let (last, path) = parts.split_last().expect("a key has a part");
    let mut cur = toml::Value::Table(std::mem::take(t));
    let result = (|| {
        let mut node = &mut cur;
        let not_a_table = |k: usize, v: &toml::Value| {
            format!(
                "`{}` holds {} {}, not a table: it has no key `{}`",
                parts[k - 1],
                if v.is_array() || v.is_integer() {
                    "an"
                } else {
                    "a"
                },
                v.type_str(),
                parts[k]
            )
        };
        for (k, p) in path.iter().enumerate() {
            node = match node {
                toml::Value::Table(tab) => tab
                    .entry(p.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new())),
                toml::Value::Array(items) => {
                    let n = items.len();
                    let i: usize = p.parse().ok().filter(|&i| i < n).ok_or_else(|| {
                        format!(
                            "`{p}` is not an index of an array of {n} entries (0 to {})",
                            n.saturating_sub(1)
                        )
                    })?;
                    &mut items[i]
                }
                other => return Err(not_a_table(k, other)),
            };
        }
        match node {
            toml::Value::Table(tab) => {
                tab.insert(last.clone(), value);
                Ok(())
            }
            toml::Value::Array(items) => {
                let n = items.len();
                let i: usize = last.parse().ok().filter(|&i| i < n).ok_or_else(|| {
                    format!("`{last}` is not an index of an array of {n} entries")
                })?;
                items[i] = value;
                Ok(())
            }
            other => Err(not_a_table(parts.len() - 1, other)),
        }
    })();
    if let toml::Value::Table(back) = cur {
        *t = back;
    }
    result
}

impl ExperimentConfig {
    /// Read a file, apply overrides, validate.
    pub fn load(path: &Path, sets: &[String]) -> Result<Self, ConfigError> {
        let mut t = read_toml_file(path)?;
        apply_overrides(&mut t, sets).map_err(|e| e.in_file(path))?;
        let mut cfg = Self::from_table(t).map_err(|e| e.in_file(path))?;
        cfg.load_calibration(path.parent().unwrap_or(Path::new(".")))
            .map_err(|e| e.in_file(path))?;
        Ok(cfg)
    }

    /// Read the config a run stored in its output directory (`DIR/config.toml`), with the
    /// calibration the run copied there (`DIR/calibration.json`, see
    /// [`CALIBRATION_COPY`]) in place of the one its config names, so that a resumed run
    /// uses exactly the calibration it started with, wherever it is resumed from.
    pub fn load_stored(dir: &Path) -> Result<Self, ConfigError> {
        let path = dir.join("config.toml");
        let t = read_toml_file(&path)?;
        let mut cfg = Self::from_table(t).map_err(|e| e.in_file(&path))?;
        let copy = dir.join(CALIBRATION_COPY);
        if cfg.cohesion.calibration.is_some() && copy.exists() {
            let label = cfg.criteria[0].label();
            let cal = super::calibration::Calibration::load(&copy, &label)
                .map_err(|e| ConfigError::new("cohesion.calibration", e).in_file(&path))?;
            cfg.calibration = Some(cal);
            return Ok(cfg);
        }
        cfg.load_calibration(dir).map_err(|e| e.in_file(&path))?;
        Ok(cfg)
    }

    /// Read `[cohesion] calibration` (relative: from the working directory, else from `base`),
    /// for the first criterion; a `calibrated` mapping without one is an error.
    pub fn load_calibration(&mut self, base: &Path) -> Result<(), ConfigError> {
        let key = "cohesion.calibration";
        let Some(p) = &self.cohesion.calibration else {
            if self.cohesion.mapping == CohesionMapping::Calibrated {
                return Err(ConfigError::new(
                    key,
                    "missing; mapping = \"calibrated\" needs the output directory of a `talus lab` run with [calibration] tensile_strengths",
                ));
            }
            return Ok(());
        };
        let path = if p.exists() || p.is_absolute() {
            p.clone()
        } else {
            base.join(p)
        };
        let label = self.criteria[0].label();
        let cal = super::calibration::Calibration::load(&path, &label)
            .map_err(|e| ConfigError::new(key, e))?;
        self.calibration = Some(cal);
        Ok(())
    }

    /// Validate a table.
    pub fn from_table(t: toml::Table) -> Result<Self, ConfigError> {
        crate::config::reject_unknown_keys(&t, "", TOP)?;
        let num = |k: &str, d: f64, kind: crate::registry::ParamKind| -> Result<f64, ConfigError> {
            Ok(crate::config::optional_number(&t, k, "", kind)?.unwrap_or(d))
        };
        let friction_angle_deg = num(
            "friction_angle_deg",
            d_phi(),
            crate::analytic::study::FRICTION_ANGLE_RANGE,
        )?;
        let poisson_ratio = num(
            "poisson_ratio",
            d_nu(),
            crate::analytic::study::POISSON_RANGE,
        )?;
        let aggregate: AggregateSpec = t
            .get("aggregate")
            .ok_or_else(|| {
                ConfigError::new(
                    "aggregate",
                    "missing; an [aggregate] table with `particles` is needed",
                )
            })
            .and_then(|_| section(&t, "aggregate", sections::AGGREGATE))?;
        let contact = ContactSpec::from_experiment(&t)?;
        let criteria = criteria_of(&t)?;
        let cohesion: CohesionSpec = section(&t, "cohesion", sections::COHESION)?;
        let time: TimeSpec = section(&t, "time", sections::TIME)?;
        let output: OutputSpec = section(&t, "output", sections::OUTPUT)?;
        let spinup = t.get("spinup").ok_or_else(|| {
            ConfigError::new("spinup", "missing; a [spinup] protocol table is needed")
        })?;
        let spinup = build_plugin::<dyn SpinProtocol>(Category::SpinProtocol, spinup, "spinup")?;
        let mut gravity_t = t
            .get("gravity")
            .cloned()
            .unwrap_or_else(|| toml::Value::Table(toml::toml! { model = "tree" }));
        if let Some(g) = gravity_t.as_table_mut()
            && !g.contains_key("gravitational_constant")
            && takes_gravitational_constant(g)
        {
            g.insert(
                "gravitational_constant".into(),
                toml::Value::Float(super::scaling::G_NORMALISED),
            );
        }
        let gravity = build_plugin::<dyn Field>(Category::Field, &gravity_t, "gravity")?;
        let layout_v = t
            .get("layout")
            .ok_or_else(|| ConfigError::new("layout", "missing; a [layout] table is needed"))?;
        let base = build_plugin::<dyn BodyLayout>(Category::BodyLayout, layout_v, "layout")?;
        let mut cases: Vec<Box<dyn BodyLayout>> = Vec::new();
        if let Some(sw) = t.get("sweep") {
            let sw = sw
                .as_table()
                .ok_or_else(|| ConfigError::new("sweep", "expected a table"))?;
            crate::config::reject_unknown_keys(sw, "sweep", &["core_radius"])?;
            if let Some(radii) = sw.get("core_radius") {
                let arr = radii.as_array().ok_or_else(|| {
                    ConfigError::new(
                        "sweep.core_radius",
                        "expected an array of numbers in [0, 1)",
                    )
                })?;
                if arr.is_empty() && t.get("case").is_none() {
                    return Err(ConfigError::new(
                        "sweep.core_radius",
                        "empty, and no [[case]] either: the experiment would run nothing",
                    ));
                }
                for (i, r) in arr.iter().enumerate() {
                    let r = r
                        .as_float()
                        .or_else(|| r.as_integer().map(|x| x as f64))
                        .filter(|r| (0.0..1.0).contains(r));
                    let r = r.ok_or_else(|| {
                        ConfigError::new(
                            format!("sweep.core_radius[{i}]"),
                            "expected a number in [0, 1)",
                        )
                    })?;
                    let mut v = layout_v.clone();
                    v.as_table_mut()
                        .expect("validated")
                        .insert("core_radius".into(), toml::Value::Float(r));
                    cases.push(build_plugin::<dyn BodyLayout>(
                        Category::BodyLayout,
                        &v,
                        "layout",
                    )?);
                }
            } else {
                // a [sweep] table that sweeps nothing: the [layout] is the one case
                cases.push(base);
            }
        } else {
            cases.push(base);
        }
        if let Some(extra) = t.get("case") {
            let arr = extra.as_array().ok_or_else(|| {
                ConfigError::new("case", "expected [[case]] tables with a `layout`")
            })?;
            for (i, c) in arr.iter().enumerate() {
                let case = c.as_table().ok_or_else(|| {
                    ConfigError::new(format!("case[{i}]"), "expected a table with a `layout`")
                })?;
                crate::config::reject_unknown_keys(case, &format!("case[{i}]"), &["layout"])?;
                let key = format!("case[{i}].layout");
                let l = c
                    .get("layout")
                    .ok_or_else(|| ConfigError::new(key.clone(), "missing"))?;
                cases.push(build_plugin::<dyn BodyLayout>(
                    Category::BodyLayout,
                    l,
                    &key,
                )?);
            }
        }
        if cases.is_empty() {
            return Err(ConfigError::new(
                "case",
                "the experiment runs no case: give [sweep] core_radius values or [[case]] tables",
            ));
        }
        let region_names: Vec<Vec<String>> = cases
            .iter()
            .map(|c| c.regions().into_iter().map(|g| g.name).collect())
            .collect();
        let explicit_ratio = t
            .get("contact")
            .and_then(|c| c.get("tangential_ratio"))
            .is_some();
        contact.validate(&region_names, explicit_ratio)?;
        let name = output_name(&t, "experiment")?;
        Ok(Self {
            name,
            friction_angle_deg,
            poisson_ratio,
            aggregate,
            contact,
            criteria,
            cohesion,
            calibration: None,
            time,
            output,
            spinup,
            gravity,
            gravity_table: gravity_t,
            cases,
            table: t,
        })
    }

    /// A fresh instance of the configured gravity.
    pub fn make_gravity(&self) -> Box<dyn Field> {
        build_plugin::<dyn Field>(Category::Field, &self.gravity_table, "gravity")
            .expect("validated at load")
    }
}

/// The top-level `name` of an experiment or lab config (`default` where it has none), which
/// names its default output directory `out/NAME`: a string, checked by [`safe_name`].
pub(crate) fn output_name(t: &toml::Table, default: &str) -> Result<String, ConfigError> {
    match t.get("name") {
        None => Ok(default.to_string()),
        Some(toml::Value::String(s)) => safe_name(s),
        Some(other) => Err(ConfigError::new(
            "name",
            format!("got `{other}`; expected a string"),
        )),
    }
}

/// An output name: one path component of letters, digits, `-`, `_` and `.`, not `.` or `..`,
/// so that it cannot point outside `out/`.
fn safe_name(name: &str) -> Result<String, ConfigError> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if ok {
        Ok(name.to_string())
    } else {
        Err(ConfigError::new(
            "name",
            format!(
                "\"{name}\" cannot name an output directory: use letters, digits, '-', '_' and '.' only"
            ),
        ))
    }
}

/// Whether the gravity model a table names declares `gravitational_constant` (the experiment
/// then sets it to the normalised G = 1/π unless the table does).
fn takes_gravitational_constant(g: &toml::Table) -> bool {
    g.get("model")
        .and_then(|m| m.as_str())
        .and_then(|m| crate::registry::find(Category::Field, m))
        .is_some_and(|d| d.params.iter().any(|p| p.name == "gravitational_constant"))
}

/// The criteria judged side by side: `criteria = [{ model = ... }, ...]`, by default
/// Mohr-Coulomb and Drucker-Prager (its default fit). Labels must differ: they key the outputs.
fn criteria_of(t: &toml::Table) -> Result<Vec<Box<dyn YieldCriterion>>, ConfigError> {
    criteria_list(t, &["mohr-coulomb", "drucker-prager"])
}

/// A `criteria` list of a config table (`default`: model names at their default parameters
/// when the key is absent), built and checked: each criterion validates itself and labels
/// differ, since they key the outputs. Errors name `criteria[i]`.
pub fn criteria_list(
    t: &toml::Table,
    default: &[&str],
) -> Result<Vec<Box<dyn YieldCriterion>>, ConfigError> {
    let default = toml::Value::Array(
        default
            .iter()
            .map(|m| {
                let mut table = toml::Table::new();
                table.insert("model".into(), toml::Value::String(m.to_string()));
                toml::Value::Table(table)
            })
            .collect(),
    );
    let list = t.get("criteria").unwrap_or(&default);
    let items = list
        .as_array()
        .filter(|a| !a.is_empty())
        .ok_or_else(|| {
            ConfigError::new(
                "criteria",
                format!(
                    "expected a non-empty array of criterion tables, e.g. [{{ model = \"mohr-coulomb\" }}]; registered: {}",
                    crate::registry::quote_list(&crate::registry::names(Category::YieldCriterion))
                ),
            )
        })?;
    let mut out: Vec<Box<dyn YieldCriterion>> = Vec::new();
    for (i, v) in items.iter().enumerate() {
        let key = format!("criteria[{i}]");
        let c = build_plugin::<dyn YieldCriterion>(Category::YieldCriterion, v, &key)?;
        if out.iter().any(|o| o.label() == c.label()) {
            return Err(ConfigError::new(
                key,
                format!(
                    "a second criterion labelled \"{}\"; labels key the outputs and must differ",
                    c.label()
                ),
            ));
        }
        out.push(c);
    }
    Ok(out)
}
