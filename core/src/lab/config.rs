//! A lab config from TOML: the sample, its contact law (its own `[contact]` slot tables, or an
//! experiment's material), the tests and the criteria fitted to the peaks.
//!
//! ```toml
//! name = "lab"
//! material = "examples/paper/quick.toml"   # or: [sample] radius/density and [contact.*]
//! region = "shell"                         # the layout region whose material is measured
//! criteria = [{ model = "mohr-coulomb" }, { model = "drucker-prager", fit = "inscribed" }]
//! [sample]
//! grains = 2000
//! seed = 1
//! preparation_friction = 0.0
//! target_porosity = 0.37                  # optional; or "aggregate" (the built aggregate's)
//! [[test]]
//! kind = "triaxial-compression"  # | "triaxial-extension" | "true-triaxial" (with b) | "tension"
//! confining = [0.05, 0.2, 0.6]
//! axial_strain = 0.15
//! inertial_number = 1.0e-3
//! ```

use crate::config::{read_toml_file, reject_unknown_keys};
use crate::dem::config::PairTable;
use crate::error::{ConfigError, join_key};
use crate::experiment::config::{ExperimentConfig, apply_overrides};
use crate::experiment::contact_spec::{AutoInputs, Strengths};
use crate::registry::quote_list;
use crate::yield_criterion::YieldCriterion;
use std::path::{Path, PathBuf};

/// The kinds of element test, by their TOML names.
pub const TEST_KINDS: [&str; 4] = [
    "triaxial-compression",
    "triaxial-extension",
    "true-triaxial",
    "tension",
];

/// One kind of stress path, in compressive magnitudes s1 ≥ s2 ≥ s3 with b = (s2 − s3)/(s1 − s3).
/// Compression paths: s3 held at the confining pressure, s1 driven up (the axial axis),
/// s2 = s3 + b (s1 − s3). `tension`: the two lateral stresses held at the confining pressure,
/// the axial one driven down through zero into tension until the cell breaks (b = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestKind {
    /// Its TOML name.
    pub name: &'static str,
    /// b in [0, 1] (0: triaxial compression, 1: triaxial extension and tension).
    pub b: f64,
}

impl TestKind {
    /// Whether the axial axis is stretched (`tension`) rather than compressed.
    pub fn stretches(&self) -> bool {
        self.name == "tension"
    }
}

/// One `[[test]]` table: a kind at several confining pressures.
#[derive(Debug, Clone, PartialEq)]
pub struct TestSpec {
    /// The stress path.
    pub kind: TestKind,
    /// Confining pressures (compressive magnitudes, stress), each > 0.
    pub confining: Vec<f64>,
    /// Axial (major) compressive strain budget.
    pub axial_strain: f64,
    /// Inertial number I = ε̇ d sqrt(ρ/p) of the axial drive.
    pub inertial_number: f64,
}

/// The sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSpec {
    /// Number of grains.
    pub grains: usize,
    /// Mean grain radius (length).
    pub radius: f64,
    /// Smallest / largest radius (uniform distribution).
    pub radius_ratio: f64,
    /// Grain density (mass / length³).
    pub density: f64,
    /// Random seed of the gas.
    pub seed: u64,
    /// Sliding and rolling friction during the isotropic compression (0: dense). With a
    /// `target_porosity`, the friction the compression starts from (default
    /// [`LOOSE_PREPARATION_FRICTION`]), lowered step by step until the cell is that dense.
    pub preparation_friction: f64,
    /// Porosity the preparation brings each cell to at its confining pressure (by lowering
    /// the preparation friction from its start value), if any; within
    /// [`POROSITY_TOLERANCE`].
    pub target_porosity: Option<f64>,
}

/// The preparation friction a `target_porosity` starts from unless `preparation_friction`
/// is given: a loose packing, densified from there.
pub const LOOSE_PREPARATION_FRICTION: f64 = 1.0;

/// How close (absolute porosity) a prepared cell comes to `target_porosity`.
pub const POROSITY_TOLERANCE: f64 = 0.005;

/// Where the material came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MaterialSource {
    /// The experiment config (or output directory) named by `material`, if any.
    pub experiment: Option<PathBuf>,
    /// The region measured.
    pub region: String,
    /// Its tensile strength σ_yy (stress), if its law has cohesion from the region.
    pub tensile_strength: Option<f64>,
    /// Its nominal bulk cohesion in the experiment's layout (normalised).
    pub nominal_cohesion: Option<f64>,
    /// How σ_yy was obtained.
    pub strength_source: String,
}

/// The contact law of one material state, with the law of its preparation.
#[derive(Debug, Clone, PartialEq)]
pub struct LabLaw {
    /// The interparticle tensile strength σ_yy the law's cohesion slot has (stress), if any.
    pub tensile_strength: Option<f64>,
    /// The law of the tests (one material), as the engine's config table.
    pub law: toml::Table,
    /// The law of the preparation (the same with `preparation_friction`).
    pub preparation: toml::Table,
}

/// A whole lab config.
#[derive(Debug)]
pub struct LabConfig {
    /// Name.
    pub name: String,
    /// The sample.
    pub sample: SampleSpec,
    /// The contact laws of the tests: one, or one per swept tensile strength
    /// (`[calibration] tensile_strengths`).
    pub laws: Vec<LabLaw>,
    /// Whether the laws are a σ_yy sweep (a calibration) rather than the material's own law.
    pub calibration: bool,
    /// The one material's name.
    pub materials: Vec<String>,
    /// Exponent p of the normal law F = k ξ^p (for the servo's stiffness estimate).
    pub power: f64,
    /// Steps per linearised contact period at the largest confining pressure.
    pub steps_per_contact: f64,
    /// The tests.
    pub tests: Vec<TestSpec>,
    /// Criteria fitted to the peaks.
    pub criteria: Vec<Box<dyn YieldCriterion>>,
    /// The material's provenance.
    pub material: MaterialSource,
    /// The validated TOML (overrides applied).
    pub table_toml: toml::Table,
    /// The experiment named by `material`, whose layouts the measured strength is judged in.
    pub experiment: Option<ExperimentConfig>,
}

const TOP: &[&str] = &[
    "name",
    "material",
    "region",
    "sample",
    "contact",
    "materials",
    "interfaces",
    "criteria",
    "time",
    "test",
    "calibration",
];

fn number(
    t: &toml::Table,
    key: &str,
    parent: &str,
    default: Option<f64>,
) -> Result<f64, ConfigError> {
    let path = join_key(parent, key);
    match t.get(key) {
        None => default.ok_or_else(|| ConfigError::new(&path, "missing")),
        Some(toml::Value::Float(x)) if x.is_finite() => Ok(*x),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(ConfigError::new(
            path,
            format!("got `{v}`; expected a finite number"),
        )),
    }
}

/// `sample.seed`: a whole number in [0, 2^64), given as a TOML integer (default 1).
fn seed(t: &toml::Table) -> Result<u64, ConfigError> {
    match t.get("seed") {
        None => Ok(1),
        Some(toml::Value::Integer(i)) if *i >= 0 => Ok(*i as u64),
        Some(v) => Err(ConfigError::new(
            "sample.seed",
            format!(
                "got `{}`; expected a whole number >= 0 (an integer, e.g. 1)",
                crate::config::show_value(v)
            ),
        )),
    }
}

fn positive(x: f64, key: &str) -> Result<f64, ConfigError> {
    if x > 0.0 {
        Ok(x)
    } else {
        Err(ConfigError::new(key, format!("got {x}; must be > 0")))
    }
}

impl LabConfig {
    /// The engine's law table of the tests with law `variant` (`preparation`: of the
    /// isotropic compression).
    pub fn pair_table(&self, variant: usize, preparation: bool) -> PairTable {
        let v = &self.laws[variant];
        let t = if preparation { &v.preparation } else { &v.law };
        PairTable::from_config(t, &self.materials).expect("validated at load")
    }

    /// The preparation law of `variant` with its sliding and rolling friction set to
    /// `friction` (every material and interface table), for a `target_porosity` schedule.
    pub fn preparation_table_at(&self, variant: usize, friction: f64) -> PairTable {
        let t = engine_with_friction(&self.laws[variant].preparation, friction);
        PairTable::from_config(&t, &self.materials).expect("validated at load")
    }

    /// Read a file, apply overrides, validate.
    pub fn load(path: &Path, sets: &[String]) -> Result<Self, ConfigError> {
        let mut t = read_toml_file(path)?;
        apply_overrides(&mut t, sets).map_err(|e| e.in_file(path))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_table(t, base).map_err(|e| if e.file.is_some() { e } else { e.in_file(path) })
    }

    /// Validate a table; relative `material` paths are taken from `base` first, then from the
    /// working directory.
    pub fn from_table(t: toml::Table, base: &Path) -> Result<Self, ConfigError> {
        reject_unknown_keys(&t, "", TOP)?;
        let empty = toml::Table::new();
        let sample_t = match t.get("sample") {
            None => &empty,
            Some(v) => v
                .as_table()
                .ok_or_else(|| ConfigError::new("sample", "expected a table"))?,
        };
        let tests = tests_of(&t)?;
        let criteria = criteria_of(&t)?;
        let time = match t.get("time") {
            None => toml::Table::new(),
            Some(v) => v
                .as_table()
                .cloned()
                .ok_or_else(|| ConfigError::new("time", "expected a table"))?,
        };
        reject_unknown_keys(&time, "time", &["steps_per_contact"])?;
        let steps_per_contact = positive(
            number(&time, "steps_per_contact", "time", Some(25.0))?,
            "time.steps_per_contact",
        )?;
        let sweep = sweep_of(&t)?;
        let (sample, law) = match t.get("material") {
            Some(m) => {
                let m = m.as_str().ok_or_else(|| {
                    ConfigError::new(
                        "material",
                        "expected a path to an experiment config or output directory",
                    )
                })?;
                material_law(&t, sample_t, Path::new(m), base, sweep.as_deref())?
            }
            None => own_law(&t, sample_t, sweep.as_deref())?,
        };
        let name = crate::experiment::config::output_name(&t, "lab")?;
        let cfg = Self {
            name,
            sample,
            laws: law.laws,
            calibration: sweep.is_some(),
            materials: law.names,
            power: law.power,
            steps_per_contact,
            tests,
            criteria,
            material: law.source,
            table_toml: t,
            experiment: law.experiment,
        };
        check_distinct_tests(&cfg.tests)?;
        super::run::check_budget(&cfg)?;
        Ok(cfg)
    }
}

/// Refuse two tests of one kind and b at one confining pressure: they would write one curve
/// file and put one peak twice into the fits.
fn check_distinct_tests(tests: &[TestSpec]) -> Result<(), ConfigError> {
    let mut seen: Vec<(&str, f64, f64, usize)> = Vec::new();
    for (k, t) in tests.iter().enumerate() {
        for (i, &p) in t.confining.iter().enumerate() {
            if let Some(&(_, _, _, first)) = seen
                .iter()
                .find(|s| s.0 == t.kind.name && s.1 == t.kind.b && s.2 == p)
            {
                return Err(ConfigError::new(
                    format!("test[{k}].confining[{i}]"),
                    format!(
                        "{} at confining {p} is already test[{first}]'s: each kind, b and \
                         pressure once (a repeat adds no information to the fit and would \
                         overwrite its curve)",
                        t.kind.name
                    ),
                ));
            }
            seen.push((t.kind.name, t.kind.b, p, k));
        }
    }
    Ok(())
}

struct Law {
    experiment: Option<ExperimentConfig>,
    laws: Vec<LabLaw>,
    names: Vec<String>,
    power: f64,
    source: MaterialSource,
}

const SAMPLE_KEYS: [&str; 7] = [
    "grains",
    "radius",
    "radius_ratio",
    "density",
    "seed",
    "preparation_friction",
    "target_porosity",
];

/// The `[sample]` table; `radius`, `ratio`, `density` are the material's where it sets
/// them, `aggregate_porosity` the built aggregate's interior porosity where it is known
/// (`target_porosity = "aggregate"`).
fn sample_of(
    t: &toml::Table,
    radius: Option<f64>,
    ratio: Option<f64>,
    density: Option<f64>,
    aggregate_porosity: Option<f64>,
) -> Result<SampleSpec, ConfigError> {
    reject_unknown_keys(t, "sample", &SAMPLE_KEYS)?;
    let grains = number(t, "grains", "sample", Some(2000.0))?;
    if !((8.0..=1.0e6).contains(&grains) && grains.fract() == 0.0) {
        return Err(ConfigError::new(
            "sample.grains",
            format!("got {grains}; a whole number in [8, 1000000]"),
        ));
    }
    let ratio = number(t, "radius_ratio", "sample", ratio.or(Some(1.0)))?;
    if !(ratio > 0.0 && ratio <= 1.0) {
        return Err(ConfigError::new(
            "sample.radius_ratio",
            format!("got {ratio}; must lie in (0, 1]"),
        ));
    }
    let target = match t.get("target_porosity") {
        None => None,
        Some(toml::Value::String(word)) if word == "aggregate" => Some(aggregate_porosity.ok_or_else(|| {
            ConfigError::new(
                "sample.target_porosity",
                "\"aggregate\" needs `material` to name a run's output directory whose aggregate.json reports build.interior_porosity; or give a number in (0, 1)",
            )
        })?),
        Some(_) => {
            let n = number(t, "target_porosity", "sample", None)?;
            if !(n > 0.0 && n < 1.0) {
                return Err(ConfigError::new(
                    "sample.target_porosity",
                    format!("got {n}; a porosity in (0, 1)"),
                ));
            }
            Some(n)
        }
    };
    let start = if target.is_some() {
        LOOSE_PREPARATION_FRICTION
    } else {
        0.0
    };
    let friction = number(t, "preparation_friction", "sample", Some(start))?;
    if friction < 0.0 {
        return Err(ConfigError::new(
            "sample.preparation_friction",
            "must be >= 0",
        ));
    }
    if target.is_some() && friction == 0.0 {
        return Err(ConfigError::new(
            "sample.preparation_friction",
            "is 0 with a target_porosity: the preparation densifies by lowering this friction, so it must start above 0 (default 1.0)",
        ));
    }
    Ok(SampleSpec {
        grains: grains as usize,
        radius: positive(
            number(t, "radius", "sample", radius.or(Some(0.5)))?,
            "sample.radius",
        )?,
        radius_ratio: ratio,
        density: positive(
            number(t, "density", "sample", density.or(Some(1.0)))?,
            "sample.density",
        )?,
        seed: seed(t)?,
        preparation_friction: friction,
        target_porosity: target,
    })
}

/// An engine table without its cohesion slots (default, per material, per interface): the
/// preparation is cohesionless, as an experiment's aggregate is built, and the grains get
/// their cohesion once packed.
fn without_cohesion(engine: &toml::Table) -> toml::Table {
    let mut out = engine.clone();
    let strip = |v: Option<&mut toml::Value>| {
        if let Some(t) = v.and_then(|v| v.as_table_mut()) {
            t.remove("cohesion");
        }
    };
    strip(out.get_mut("contact"));
    for group in ["materials", "interfaces"] {
        if let Some(g) = out.get_mut(group).and_then(|v| v.as_table_mut()) {
            for (_, entry) in g.iter_mut() {
                if group == "materials" {
                    strip(entry.get_mut("contact"));
                } else {
                    strip(Some(entry));
                }
            }
        }
    }
    out
}

/// A law with its sliding and rolling friction replaced (for the preparation).
fn with_friction(slots: &toml::Table, friction: f64) -> toml::Table {
    let mut out = slots.clone();
    for slot in ["tangential", "rolling"] {
        if let Some(s) = out.get_mut(slot).and_then(|v| v.as_table_mut())
            && s.contains_key("friction")
        {
            s.insert("friction".into(), toml::Value::Float(friction));
        }
    }
    out
}

/// An engine table (`contact`, `materials.NAME.contact`, `interfaces.A-B`) with the friction
/// of every tangential and rolling slot in it set to `friction`.
fn engine_with_friction(engine: &toml::Table, friction: f64) -> toml::Table {
    let mut out = engine.clone();
    let set = |v: &mut toml::Value| {
        if let Some(t) = v.as_table_mut() {
            *t = with_friction(t, friction);
        }
    };
    if let Some(c) = out.get_mut("contact") {
        set(c);
    }
    for group in ["materials", "interfaces"] {
        let Some(tables) = out.get_mut(group).and_then(|v| v.as_table_mut()) else {
            continue;
        };
        for (_, v) in tables.iter_mut() {
            if group == "interfaces" {
                set(v);
            } else if let Some(c) = v.get_mut("contact") {
                set(c);
            }
        }
    }
    out
}

fn power_of(table: &PairTable, key: &str) -> Result<f64, ConfigError> {
    table.laws[0].normal.power_law_exponent().ok_or_else(|| {
        ConfigError::new(
            key,
            "the lab's stress servo needs a power-law normal model (F = k xi^p)",
        )
    })
}

/// `[calibration] tensile_strengths = [...]`: the σ_yy values of a calibration sweep.
fn sweep_of(t: &toml::Table) -> Result<Option<Vec<f64>>, ConfigError> {
    let Some(v) = t.get("calibration") else {
        return Ok(None);
    };
    let c = v
        .as_table()
        .ok_or_else(|| ConfigError::new("calibration", "expected a table"))?;
    reject_unknown_keys(c, "calibration", &["tensile_strengths"])?;
    let key = "calibration.tensile_strengths";
    const WANT: &str = "an array of two or more sigma_yy values >= 0";
    let list = match c.get("tensile_strengths") {
        None => return Err(ConfigError::new(key, format!("missing; {WANT}"))),
        Some(toml::Value::Array(a)) if a.len() >= 2 => a,
        Some(v) => {
            return Err(ConfigError::new(
                key,
                format!("got `{}`; expected {WANT}", crate::config::show_value(v)),
            ));
        }
    };
    let values = list
        .iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_float()
                .or_else(|| x.as_integer().map(|i| i as f64))
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| ConfigError::new(format!("{key}[{i}]"), "expected a number >= 0"))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    if values.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ConfigError::new(key, "must be strictly increasing"));
    }
    Ok(Some(values))
}

/// An engine table with the default cohesion slot's `tensile_strength` set to `sigma`.
fn with_tensile_strength(table: &toml::Table, sigma: f64) -> Result<toml::Table, ConfigError> {
    let mut out = table.clone();
    let slot = out
        .get_mut("contact")
        .and_then(|c| c.as_table_mut())
        .and_then(|c| c.get_mut("cohesion"))
        .and_then(|c| c.as_table_mut())
        .ok_or_else(|| {
            ConfigError::new(
                "calibration.tensile_strengths",
                "a calibration sweeps the cohesion slot's tensile_strength: give [contact.cohesion]",
            )
        })?;
    slot.insert(
        crate::experiment::contact_spec::STRENGTH_KEY.into(),
        toml::Value::Float(sigma),
    );
    Ok(out)
}

/// The lab's own `[contact]` slot tables, read as the engine reads them (missing slots: none);
/// with a sweep, one law per σ_yy.
fn own_law(
    t: &toml::Table,
    sample_t: &toml::Table,
    sweep: Option<&[f64]>,
) -> Result<(SampleSpec, Law), ConfigError> {
    if t.contains_key("region") {
        return Err(ConfigError::new("region", "only with `material`"));
    }
    let sample = sample_of(sample_t, None, None, None, None)?;
    let contact = t.get("contact").and_then(|v| v.as_table()).ok_or_else(|| {
        ConfigError::new(
            "contact",
            "missing; give [contact.*] slot tables or `material`",
        )
    })?;
    let names = vec!["grain".to_string()];
    let mut table_t = toml::Table::new();
    table_t.insert("contact".into(), toml::Value::Table(contact.clone()));
    let power = power_of(&PairTable::from_config(&table_t, &names)?, "contact.normal")?;
    let mut prep_t = table_t.clone();
    prep_t.insert(
        "contact".into(),
        toml::Value::Table(with_friction(contact, sample.preparation_friction)),
    );
    PairTable::from_config(&prep_t, &names)?;
    let laws = match sweep {
        None => vec![LabLaw {
            tensile_strength: contact
                .get("cohesion")
                .and_then(|c| c.get(crate::experiment::contact_spec::STRENGTH_KEY))
                .and_then(|x| x.as_float()),
            law: table_t,
            preparation: without_cohesion(&prep_t),
        }],
        Some(list) => list
            .iter()
            .map(|&sigma| {
                let law = with_tensile_strength(&table_t, sigma)?;
                PairTable::from_config(&law, &names)?;
                Ok(LabLaw {
                    tensile_strength: Some(sigma),
                    law,
                    preparation: without_cohesion(&prep_t),
                })
            })
            .collect::<Result<_, ConfigError>>()?,
    };
    let source = MaterialSource {
        experiment: None,
        region: "grain".into(),
        tensile_strength: laws[0].tensile_strength.filter(|_| sweep.is_none()),
        nominal_cohesion: None,
        strength_source: match sweep {
            None => "the lab's own [contact] tables".into(),
            Some(_) => "swept by [calibration] tensile_strengths".into(),
        },
    };
    Ok((
        sample,
        Law {
            experiment: None,
            laws,
            names,
            power,
            source,
        },
    ))
}

/// The experiment a lab's `material` names (a config, or a `talus run` output directory, whose
/// stored config, calibration copy and `aggregate.json` are used), with the aggregate file.
fn load_material(
    path: &Path,
    base: &Path,
) -> Result<(ExperimentConfig, Option<PathBuf>, PathBuf), ConfigError> {
    let candidates = [base.join(path), path.to_path_buf()];
    let found = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
        ConfigError::new(
            "material",
            format!(
                "{} not found (an experiment config, or the output directory of `talus run`)",
                path.display()
            ),
        )
    })?;
    let (config_path, aggregate) = if found.is_dir() {
        let c = found.join("config.toml");
        if !c.exists() {
            return Err(ConfigError::new(
                "material",
                format!(
                    "{} has no config.toml: not an experiment output directory",
                    found.display()
                ),
            ));
        }
        (c, Some(found.join("aggregate.json")))
    } else {
        (found.clone(), None)
    };
    let loaded = if found.is_dir() {
        ExperimentConfig::load_stored(found)
    } else {
        ExperimentConfig::load(&config_path, &[])
    };
    let exp = loaded.map_err(|e| {
        ConfigError::new(
            "material",
            format!(
                "{} is not a valid experiment config: {e}",
                config_path.display()
            ),
        )
    })?;
    Ok((exp, aggregate, found.clone()))
}

/// The region named by `region` in any case of the experiment (default: the first case's
/// outermost region).
fn material_region(
    t: &toml::Table,
    exp: &ExperimentConfig,
) -> Result<crate::layout::Region, ConfigError> {
    let all: Vec<crate::layout::Region> = exp.cases.iter().flat_map(|c| c.regions()).collect();
    let Some(v) = t.get("region") else {
        return Ok(exp.cases[0]
            .regions()
            .last()
            .expect("a layout has regions")
            .clone());
    };
    let name = v.as_str().unwrap_or("");
    all.iter().find(|g| g.name == name).cloned().ok_or_else(|| {
        let mut names: Vec<&str> = Vec::new();
        for g in &all {
            if !names.contains(&g.name.as_str()) {
                names.push(&g.name);
            }
        }
        ConfigError::new(
            "region",
            format!(
                "got `{v}`; the material's layouts have {}",
                quote_list(&names)
            ),
        )
    })
}

/// The built aggregate's packing as the lab uses it.
struct MaterialPacking {
    /// Porosity σ_yy is mapped with.
    porosity: f64,
    /// Coordination σ_yy is mapped with.
    coordination: f64,
    /// A sentence saying where the two came from.
    source: &'static str,
    /// The built aggregate's interior porosity, where the material is an output directory.
    interior_porosity: Option<f64>,
}

/// The porosity and coordination σ_yy is mapped with, as the run maps it: the built
/// aggregate's where the material is an output directory, else the experiment's guesses;
/// with a sentence saying which, and the aggregate's interior porosity where it is known
/// (`build.interior_porosity`, or measured on the `packing.csv` beside an aggregate.json
/// written before that key).
fn material_packing(
    exp: &ExperimentConfig,
    aggregate: Option<&Path>,
) -> Result<MaterialPacking, ConfigError> {
    let text = aggregate.and_then(|p| Some((p, std::fs::read_to_string(p).ok()?)));
    let packing = match text {
        Some((path, text)) => {
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| ConfigError::new("material", format!("aggregate.json: {e}")))?;
            let b = &v["build"];
            MaterialPacking {
                porosity: b["porosity"].as_f64().unwrap_or(f64::NAN),
                coordination: b["coordination"].as_f64().unwrap_or(f64::NAN),
                source: "the run's mapping with the built aggregate's porosity and coordination",
                interior_porosity: b["interior_porosity"]
                    .as_f64()
                    .or_else(|| packing_interior_porosity(path)),
            }
        }
        None => MaterialPacking {
            porosity: exp.aggregate.porosity_guess,
            coordination: exp.aggregate.coordination_guess,
            source: "the run's mapping with the experiment's porosity_guess and coordination_guess (name the output directory for the built aggregate's)",
            interior_porosity: None,
        },
    };
    if !(packing.porosity.is_finite() && packing.coordination.is_finite()) {
        return Err(ConfigError::new(
            "material",
            "aggregate.json lacks build.porosity or build.coordination",
        ));
    }
    Ok(packing)
}

/// The interior porosity measured on the `packing.csv` beside `aggregate` (as the build
/// measures it), if that file can be read.
fn packing_interior_porosity(aggregate: &Path) -> Option<f64> {
    let packing = crate::dem::io::read_csv(&aggregate.with_file_name("packing.csv")).ok()?;
    let body = crate::experiment::measure::body_state(&packing, &vec![true; packing.len()]);
    Some(crate::experiment::measure::interior_porosity(
        &packing,
        body.centre,
        body.radius(),
    ))
}

/// The material of a region of an experiment: its contact law completed as a run would
/// complete it, its grain sizes and density.
fn material_law(
    t: &toml::Table,
    sample_t: &toml::Table,
    path: &Path,
    base: &Path,
    sweep: Option<&[f64]>,
) -> Result<(SampleSpec, Law), ConfigError> {
    for k in ["contact", "materials", "interfaces"] {
        if t.contains_key(k) {
            return Err(ConfigError::new(
                k,
                "the material's own tables are used with `material`; drop this table",
            ));
        }
    }
    for k in ["radius", "radius_ratio", "density"] {
        if sample_t.contains_key(k) {
            return Err(ConfigError::new(
                join_key("sample", k),
                "set by the material's experiment; drop it",
            ));
        }
    }
    let (exp, aggregate, found) = load_material(path, base)?;
    let d = crate::experiment::builder::derive(&exp.aggregate, &exp.contact, &exp.time);
    let region = material_region(t, &exp)?;
    let packing = material_packing(&exp, aggregate.as_deref())?;
    let (porosity, coordination, source) = (packing.porosity, packing.coordination, packing.source);
    // the region's own σ_yy, as its run maps it; a sweep replaces it and needs none
    let sigma = match sweep {
        None => Some(material_tensile_strength(
            &exp,
            &region,
            (porosity, coordination),
        )?),
        Some(_) => None,
    };
    let auto = AutoInputs {
        mean_radius: d.mean_radius,
        overlap_fraction: exp.aggregate.overlap_target,
        porosity: exp.aggregate.porosity_guess,
        coordination: exp.aggregate.coordination_guess,
    };
    let names = vec![region.name.clone()];
    let sample = sample_of(
        sample_t,
        Some(d.mean_radius),
        Some(exp.aggregate.radius_ratio),
        Some(d.grain_density),
        packing.interior_porosity,
    )?;
    let strengths: Vec<f64> = match sweep {
        Some(list) => list.to_vec(),
        None => sigma.into_iter().collect(),
    };
    let laws = region_laws(&exp, &names, &auto, sample.preparation_friction, &strengths)?;
    if sweep.is_some() && laws[0].law == laws[laws.len() - 1].law {
        return Err(ConfigError::new(
            "calibration.tensile_strengths",
            format!(
                "the region's law does not take its strength from the sweep: its cohesion slot sets tensile_strength itself, or it has none (region {})",
                region.name
            ),
        ));
    }
    let power = power_of(&PairTable::from_config(&laws[0].law, &names)?, "material")?;
    let source = MaterialSource {
        experiment: Some(found.clone()),
        region: region.name.clone(),
        tensile_strength: sigma,
        nominal_cohesion: Some(region.material.cohesion),
        strength_source: if sweep.is_some() {
            "swept by [calibration] tensile_strengths".into()
        } else {
            source.into()
        },
    };
    Ok((
        sample,
        Law {
            experiment: Some(exp),
            laws,
            names,
            power,
            source,
        },
    ))
}

/// The one region's law at each σ_yy of `strengths`, completed as a run completes it, with its
/// cohesionless preparation law at `preparation_friction`.
fn region_laws(
    exp: &ExperimentConfig,
    names: &[String],
    auto: &AutoInputs,
    preparation_friction: f64,
    strengths: &[f64],
) -> Result<Vec<LabLaw>, ConfigError> {
    let mut prep_spec = exp.contact.clone();
    prep_spec.slots = with_friction(&prep_spec.slots, preparation_friction);
    prep_spec.materials = prep_spec
        .materials
        .iter()
        .map(|(k, v)| (k.clone(), with_friction(v, preparation_friction)))
        .collect();
    strengths
        .iter()
        .map(|&sigma| {
            let strengths = Strengths {
                region: vec![sigma],
                pair: vec![vec![sigma]],
            };
            Ok(LabLaw {
                tensile_strength: Some(sigma),
                law: exp.contact.engine_table(names, &strengths, auto)?,
                preparation: without_cohesion(&prep_spec.engine_table(names, &strengths, auto)?),
            })
        })
        .collect()
}

/// σ_yy of a region as the experiment's run maps its cohesion (normalised units: ρ_bulk = 1,
/// R = 1, π G ρ = 1, so the stress unit is 1).
fn material_tensile_strength(
    exp: &ExperimentConfig,
    region: &crate::layout::Region,
    (porosity, coordination): (f64, f64),
) -> Result<f64, ConfigError> {
    use crate::experiment::config::CohesionMapping;
    let phi = exp.friction_angle_deg.to_radians();
    let c = region.material.cohesion;
    Ok(match exp.cohesion.mapping {
        CohesionMapping::Rumpf => crate::experiment::scaling::tensile_strength_for_cohesion(
            c,
            porosity,
            coordination,
            phi,
        ),
        CohesionMapping::Direct => c,
        CohesionMapping::Calibrated => {
            let cal = exp
                .calibration
                .as_ref()
                .expect("a calibrated mapping has its calibration at load");
            cal.tensile_strength_for(c)
                .map_err(|e| ConfigError::new("material", e))?
        }
    })
}

fn tests_of(t: &toml::Table) -> Result<Vec<TestSpec>, ConfigError> {
    let arr = t
        .get("test")
        .and_then(|v| v.as_array())
        .filter(|a| !a.is_empty())
        .ok_or_else(|| {
            ConfigError::new(
                "test",
                format!(
                    "missing; one or more [[test]] tables with kind = {}",
                    quote_list(&TEST_KINDS)
                ),
            )
        })?;
    arr.iter()
        .enumerate()
        .map(|(i, v)| test_of(v, &format!("test[{i}]")))
        .collect()
}

fn test_of(v: &toml::Value, key: &str) -> Result<TestSpec, ConfigError> {
    let t = v
        .as_table()
        .ok_or_else(|| ConfigError::new(key, "expected a table"))?;
    reject_unknown_keys(
        t,
        key,
        &["kind", "b", "confining", "axial_strain", "inertial_number"],
    )?;
    let kind_key = join_key(key, "kind");
    let name = t.get("kind").and_then(|k| k.as_str()).ok_or_else(|| {
        ConfigError::new(
            &kind_key,
            format!("missing; one of {}", quote_list(&TEST_KINDS)),
        )
    })?;
    let name: &'static str = TEST_KINDS.iter().find(|k| **k == name).ok_or_else(|| {
        ConfigError::new(
            &kind_key,
            format!(
                "unknown test kind \"{name}\"; allowed: {}",
                quote_list(&TEST_KINDS)
            ),
        )
    })?;
    let b = match (name, t.get("b")) {
        ("true-triaxial", None) => {
            return Err(ConfigError::new(
                join_key(key, "b"),
                "missing; a true-triaxial test needs b in [0, 1]",
            ));
        }
        ("true-triaxial", Some(_)) => number(t, "b", key, None)?,
        (_, Some(_)) => {
            return Err(ConfigError::new(
                join_key(key, "b"),
                format!("only for \"true-triaxial\" (\"{name}\" fixes b)"),
            ));
        }
        ("triaxial-compression", None) => 0.0,
        _ => 1.0, // triaxial-extension, tension
    };
    if !(0.0..=1.0).contains(&b) {
        return Err(ConfigError::new(
            join_key(key, "b"),
            format!("got {b}; b = (s2 - s3)/(s1 - s3) must lie in [0, 1]"),
        ));
    }
    let ckey = join_key(key, "confining");
    let confining = t
        .get("confining")
        .and_then(|c| c.as_array())
        .filter(|a| !a.is_empty())
        .ok_or_else(|| ConfigError::new(&ckey, "missing; an array of confining pressures > 0"))?
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let x = x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
            x.filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| {
                ConfigError::new(
                    format!("{ckey}[{i}]"),
                    "expected a pressure > 0 (compressive magnitude)",
                )
            })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    let axial_strain = number(t, "axial_strain", key, Some(0.15))?;
    if !(axial_strain > 0.0 && axial_strain < 0.5) {
        return Err(ConfigError::new(
            join_key(key, "axial_strain"),
            format!("got {axial_strain}; must lie in (0, 0.5)"),
        ));
    }
    let inertial_number = number(t, "inertial_number", key, Some(1.0e-3))?;
    if !(inertial_number > 0.0 && inertial_number <= 0.1) {
        return Err(ConfigError::new(
            join_key(key, "inertial_number"),
            format!("got {inertial_number}; must lie in (0, 0.1] (quasi-static: <= 1e-3)"),
        ));
    }
    Ok(TestSpec {
        kind: TestKind { name, b },
        confining,
        axial_strain,
        inertial_number,
    })
}

/// The lab's criteria of a lab config's table (`criteria = [...]`, by default Mohr-Coulomb
/// and the three Drucker-Prager fits); `talus replot` reads them from a stored config without
/// resolving its material.
pub fn criteria_of(t: &toml::Table) -> Result<Vec<Box<dyn YieldCriterion>>, ConfigError> {
    if t.contains_key("criteria") {
        return crate::experiment::config::criteria_list(t, &[]);
    }
    let defaults: toml::Table = r#"criteria = [
        { model = "mohr-coulomb" },
        { model = "drucker-prager", fit = "compression" },
        { model = "drucker-prager", fit = "extension" },
        { model = "drucker-prager", fit = "inscribed" },
    ]"#
    .parse()
    .expect("the lab's default criteria are TOML");
    crate::experiment::config::criteria_list(&defaults, &[])
}
