//! An experiment's contact law: the engine's slot tables, with a shorthand that expands to them.
//!
//! ```toml
//! [contact]                  # shorthand (every key optional; the defaults shown)
//! restitution = 0.5          # -> [contact.damping] model = "restitution", coefficient = 0.5
//! tangential_ratio = 0.5     # k_t = ratio x k_lin for a tangential stiffness = "auto"
//! friction = 0.5             # -> [contact.tangential] model = "linear-spring", friction = 0.5
//! rolling_friction = 0.8     # -> [contact.rolling] model = "spring-limit", friction = 0.8
//! rolling_damping = 0.3      #    damping_ratio = 0.3
//!
//! [contact.normal]           # any registered normal model; replaces the shorthand's slot
//! model = "hertz"
//! stiffness = "auto"         # from aggregate.overlap_target (power-law models)
//! [contact.cohesion]         # a strength-less cohesion slot takes each region's strength
//! model = "sanchez-scheeres"
//! [materials.core.contact.tangential]   # per-region and per-interface overrides, by name
//! model = "linear-spring"
//! stiffness = "auto"
//! friction = 0.6
//! ```
//!
//! The shorthand alone expands to `normal = hertz (stiffness "auto")`, `damping = restitution`,
//! `cohesion = sanchez-scheeres` (strength from the regions), `tangential = linear-spring
//! (stiffness "auto")`, `rolling = spring-limit`. A slot table given under `[contact]` replaces
//! the shorthand's whole slot, as overrides do in the engine; a shorthand key that only fed a
//! replaced slot is an error rather than silently unused.
//!
//! Contracts: in a normal slot, `stiffness = "auto"` is the stiffness k of a power-law model
//! F = k ξ^p ([`crate::dem::contact::NormalModel::power_law_exponent`]) that gives the mean
//! contact at the centre of the body a static overlap of `aggregate.overlap_target` mean radii
//! (Rumpf force at the central pressure); in a tangential slot it is `tangential_ratio` times
//! the law's normal stiffness dF/dξ at that overlap. A cohesion slot whose model has a
//! `tensile_strength` parameter and does not set it gets the strength of its region (same
//! material) or of the interface (`[cohesion] mapping` and `interface_factor`); a region or
//! interface whose strength is zero then gets no cohesion slot.

use crate::config::{reject_unknown_keys, validate_plugin_table};
use crate::dem::config::{PairTable, SLOTS};
use crate::dem::contact::{ContactWork, NormalModel};
use crate::error::{ConfigError, join_key};
use crate::registry::Category;
use std::collections::BTreeMap;

/// The shorthand keys of `[contact]`.
pub const SHORTHAND: [&str; 5] = [
    "restitution",
    "tangential_ratio",
    "friction",
    "rolling_friction",
    "rolling_damping",
];

/// The parameter a cohesion slot leaves out to take its region's strength.
pub const STRENGTH_KEY: &str = "tensile_strength";

/// The value that asks for a derived stiffness.
pub const AUTO: &str = "auto";

/// The contact law of an experiment, as written (before "auto" and region strengths are known).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSpec {
    /// Normal restitution coefficient of the shorthand's damping slot, in (0, 1].
    pub restitution: f64,
    /// k_t / k_lin for tangential slots with `stiffness = "auto"` (k_lin: the normal
    /// stiffness dF/dξ at the target overlap).
    pub tangential_ratio: f64,
    /// Sliding friction μ of the shorthand's tangential slot (HSS15 0.5).
    pub friction: f64,
    /// Rolling friction μ_r of the shorthand's rolling slot (HSS15 0.8).
    pub rolling_friction: f64,
    /// Damping ratio of the shorthand's rolling slot.
    pub rolling_damping: f64,
    /// The default slot tables: the shorthand's expansion with the user's slots in place.
    pub slots: toml::Table,
    /// `[materials.NAME.contact]` slot overrides, by region name.
    pub materials: BTreeMap<String, toml::Table>,
    /// `[interfaces.A-B]` slot overrides, by "A-B".
    pub interfaces: BTreeMap<String, toml::Table>,
}

/// The strengths a law table is completed with: σ_yy per region and per pair of regions.
#[derive(Debug, Clone, PartialEq)]
pub struct Strengths {
    /// σ_yy of each region (same-material pairs), in layout order.
    pub region: Vec<f64>,
    /// σ_yy of the interface between regions a < b, `pair[a][b]`.
    pub pair: Vec<Vec<f64>>,
}

/// What "auto" stands for, from the aggregate's derived quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoInputs {
    /// Mean grain radius (length).
    pub mean_radius: f64,
    /// Target static overlap at the centre, as a fraction of the mean radius.
    pub overlap_fraction: f64,
    /// Porosity assumed for the Rumpf force.
    pub porosity: f64,
    /// Coordination number assumed for the Rumpf force.
    pub coordination: f64,
}

fn number(t: &toml::Table, key: &str, default: f64) -> Result<f64, ConfigError> {
    match t.get(key) {
        None => Ok(default),
        Some(toml::Value::Float(x)) => Ok(*x),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(other) => Err(ConfigError::new(
            join_key("contact", key),
            format!("got `{other}`; expected a number"),
        )),
    }
}

fn slot_tables(t: &toml::Table, key: &str) -> Result<toml::Table, ConfigError> {
    reject_unknown_keys(t, key, &SLOTS)?;
    for (slot, v) in t {
        if !v.is_table() {
            return Err(ConfigError::new(
                join_key(key, slot),
                "expected a slot table with a `model` key",
            ));
        }
    }
    Ok(t.clone())
}

impl ContactSpec {
    /// Read `[contact]`, `[materials]` and `[interfaces]` of an experiment table.
    pub fn from_experiment(t: &toml::Table) -> Result<Self, ConfigError> {
        let empty = toml::Table::new();
        let contact = match t.get("contact") {
            None => &empty,
            Some(v) => v
                .as_table()
                .ok_or_else(|| ConfigError::new("contact", "expected a table"))?,
        };
        let mut allowed: Vec<&str> = SHORTHAND.to_vec();
        allowed.extend(SLOTS);
        reject_unknown_keys(contact, "contact", &allowed)?;
        let user_slots: toml::Table = contact
            .iter()
            .filter(|(k, _)| SLOTS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let user_slots = slot_tables(&user_slots, "contact")?;
        let spec = Self {
            restitution: number(contact, "restitution", 0.5)?,
            tangential_ratio: number(contact, "tangential_ratio", 0.5)?,
            friction: number(contact, "friction", 0.5)?,
            rolling_friction: number(contact, "rolling_friction", 0.8)?,
            rolling_damping: number(contact, "rolling_damping", 0.3)?,
            slots: toml::Table::new(),
            materials: overrides(t, "materials")?,
            interfaces: overrides(t, "interfaces")?,
        };
        spec.check_shorthand(contact)?;
        let mut slots = spec.shorthand_slots();
        for (k, v) in user_slots {
            slots.insert(k, v);
        }
        Ok(Self { slots, ..spec })
    }

    fn check_shorthand(&self, contact: &toml::Table) -> Result<(), ConfigError> {
        let in_range = |k: &str, ok: bool, allowed: &str| {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::new(
                    join_key("contact", k),
                    format!("must be {allowed}"),
                ))
            }
        };
        in_range(
            "restitution",
            self.restitution > 0.0 && self.restitution <= 1.0,
            "in (0, 1]",
        )?;
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let non_neg = |x: f64| x.is_finite() && x >= 0.0;
        in_range(
            "tangential_ratio",
            pos(self.tangential_ratio),
            "a positive finite number",
        )?;
        in_range("friction", non_neg(self.friction), "a finite number >= 0")?;
        in_range(
            "rolling_friction",
            non_neg(self.rolling_friction),
            "a finite number >= 0",
        )?;
        in_range(
            "rolling_damping",
            non_neg(self.rolling_damping),
            "a finite number >= 0",
        )?;
        for (key, slot) in [
            ("restitution", "damping"),
            ("friction", "tangential"),
            ("rolling_friction", "rolling"),
            ("rolling_damping", "rolling"),
        ] {
            if contact.contains_key(key) && contact.contains_key(slot) {
                return Err(ConfigError::new(
                    join_key("contact", key),
                    format!(
                        "this shorthand feeds the generated {slot} slot, which [contact.{slot}] replaces; \
                         set it inside [contact.{slot}] or drop one of the two"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The slot tables the shorthand stands for (see the module notes).
    pub fn shorthand_slots(&self) -> toml::Table {
        let text = format!(
            "[normal]\nmodel = \"hertz\"\nstiffness = \"auto\"\n\
             [damping]\nmodel = \"restitution\"\ncoefficient = {:?}\n\
             [cohesion]\nmodel = \"sanchez-scheeres\"\n\
             [tangential]\nmodel = \"linear-spring\"\nstiffness = \"auto\"\nfriction = {:?}\n\
             [rolling]\nmodel = \"spring-limit\"\nfriction = {:?}\ndamping_ratio = {:?}\n",
            self.restitution, self.friction, self.rolling_friction, self.rolling_damping
        );
        text.parse().expect("the shorthand's own TOML")
    }

    /// Whether any slot asks for a derived tangential stiffness (so `tangential_ratio` is used).
    fn uses_tangential_auto(&self) -> bool {
        let auto = |slots: &toml::Table| {
            slots
                .get("tangential")
                .and_then(|t| t.get("stiffness"))
                .and_then(|s| s.as_str())
                == Some(AUTO)
        };
        auto(&self.slots) || self.materials.values().any(auto) || self.interfaces.values().any(auto)
    }

    /// Check the spec against the region names of every case, with stand-in values for what is
    /// known only when the aggregate exists. Errors name the key.
    pub fn validate(
        &self,
        region_names: &[Vec<String>],
        explicit_ratio: bool,
    ) -> Result<(), ConfigError> {
        if explicit_ratio && !self.uses_tangential_auto() {
            return Err(ConfigError::new(
                "contact.tangential_ratio",
                "unused: no tangential slot has stiffness = \"auto\"",
            ));
        }
        let mut all: Vec<&str> = Vec::new();
        for name in region_names.iter().flatten() {
            if !all.contains(&name.as_str()) {
                all.push(name);
            }
        }
        let regions = || crate::registry::quote_list(&all);
        if let Some(m) = self.materials.keys().find(|m| !all.contains(&m.as_str())) {
            return Err(ConfigError::new(
                format!("materials.{m}"),
                format!(
                    "no region of the layout is called \"{m}\"; regions: {}",
                    regions()
                ),
            ));
        }
        let known = |k: &str| region_names.iter().any(|n| interface_known(k, n));
        if let Some(k) = self.interfaces.keys().find(|k| !known(k)) {
            return Err(ConfigError::new(
                format!("interfaces.{k}"),
                format!(
                    "unknown pair of regions; name it \"A-B\" with A, B among {}",
                    regions()
                ),
            ));
        }
        let stand_in = AutoInputs {
            mean_radius: 0.05,
            overlap_fraction: 0.01,
            porosity: 0.4,
            coordination: 6.0,
        };
        for names in region_names {
            let n = names.len();
            let ones = Strengths {
                region: vec![1.0; n],
                pair: vec![vec![1.0; n]; n],
            };
            let spec = Self {
                materials: self
                    .materials
                    .iter()
                    .filter(|(k, _)| names.contains(k))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect(),
                interfaces: self
                    .interfaces
                    .iter()
                    .filter(|(k, _)| interface_known(k, names))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect(),
                ..self.clone()
            };
            spec.pair_table(names, &ones, &stand_in)?;
        }
        Ok(())
    }

    /// The engine's material-pair table for regions `names`, with "auto" stiffnesses and
    /// strength-less cohesion slots completed.
    pub fn pair_table(
        &self,
        names: &[String],
        strengths: &Strengths,
        auto: &AutoInputs,
    ) -> Result<PairTable, ConfigError> {
        let t = self.engine_table(names, strengths, auto)?;
        PairTable::from_config(&t, names)
    }

    /// The engine's config table (`contact`, `materials`, `interfaces`) for regions `names`.
    pub fn engine_table(
        &self,
        names: &[String],
        strengths: &Strengths,
        auto: &AutoInputs,
    ) -> Result<toml::Table, ConfigError> {
        let mut base = self.slots.clone();
        // the default law carries no region strength: every pair gets its own cohesion below
        let base_cohesion = base.remove("cohesion");
        let base = self.resolve_auto(&base, "contact", auto)?;
        // the default slots are checked where the user wrote them, before they are copied
        crate::dem::config::build_contact_law(&base, "contact")?;
        complete_cohesion(&mut base.clone(), base_cohesion.as_ref(), 1.0, "contact")?;
        let mut materials = toml::Table::new();
        for (a, name) in names.iter().enumerate() {
            let key = format!("materials.{name}.contact");
            let over = self.materials.get(name).cloned().unwrap_or_default();
            let cohesion = over.get("cohesion").or(base_cohesion.as_ref());
            let mut slots = self.resolve_auto(&merge(&base, &over), &key, auto)?;
            complete_cohesion(&mut slots, cohesion, strengths.region[a], &key)?;
            let mut entry = toml::Table::new();
            entry.insert("contact".into(), toml::Value::Table(slots));
            materials.insert(name.clone(), toml::Value::Table(entry));
        }
        let mut interfaces = toml::Table::new();
        for a in 0..names.len() {
            for b in a + 1..names.len() {
                let pair = format!("{}-{}", names[a], names[b]);
                let key = format!("interfaces.{pair}");
                let over = self
                    .interfaces
                    .get(&pair)
                    .or_else(|| self.interfaces.get(&format!("{}-{}", names[b], names[a])))
                    .cloned()
                    .unwrap_or_default();
                let cohesion = over.get("cohesion").or(base_cohesion.as_ref());
                let mut slots = self.resolve_auto(&merge(&base, &over), &key, auto)?;
                complete_cohesion(&mut slots, cohesion, strengths.pair[a][b], &key)?;
                interfaces.insert(pair, toml::Value::Table(slots));
            }
        }
        for k in self.interfaces.keys() {
            if !interface_known(k, names) {
                return Err(ConfigError::new(
                    format!("interfaces.{k}"),
                    format!(
                        "unknown pair of regions; name it \"A-B\" with A, B among {}",
                        crate::registry::quote_list(
                            &names.iter().map(String::as_str).collect::<Vec<_>>()
                        )
                    ),
                ));
            }
        }
        let mut t = toml::Table::new();
        t.insert("contact".into(), toml::Value::Table(base));
        t.insert("materials".into(), toml::Value::Table(materials));
        t.insert("interfaces".into(), toml::Value::Table(interfaces));
        Ok(t)
    }

    /// Replace `stiffness = "auto"` in the normal and tangential slots of `slots` at `key`.
    fn resolve_auto(
        &self,
        slots: &toml::Table,
        key: &str,
        auto: &AutoInputs,
    ) -> Result<toml::Table, ConfigError> {
        let mut out = slots.clone();
        let normal_key = join_key(key, "normal");
        let normal_v = out.get_mut("normal").ok_or_else(|| {
            ConfigError::new(&normal_key, "missing; a contact law needs a normal model")
        })?;
        if is_auto(normal_v) {
            let p = power_law_exponent(normal_v, &normal_key)?;
            let k = auto.normal_stiffness(p);
            derived_in_range(k, &normal_key, "aggregate.overlap_target")?;
            set_stiffness(normal_v, k);
        }
        let normal = crate::config::build_plugin::<dyn NormalModel>(
            Category::ContactNormal,
            normal_v,
            &normal_key,
        )?;
        if let Some(tangential) = out.get_mut("tangential")
            && is_auto(tangential)
        {
            let k_t = self.tangential_ratio * auto.linear_stiffness(normal.as_ref());
            derived_in_range(
                k_t,
                &join_key(key, "tangential"),
                "contact.tangential_ratio",
            )?;
            set_stiffness(tangential, k_t);
        }
        Ok(out)
    }
}

/// Refuse a derived ("auto") stiffness `k` of the slot at `slot` that no law can use (not
/// finite and positive, or beyond 1e200), at the key the user wrote (`source`).
fn derived_in_range(k: f64, slot: &str, source: &str) -> Result<(), ConfigError> {
    if k.is_finite() && k > 0.0 && k < 1e200 {
        return Ok(());
    }
    Err(ConfigError::new(
        source,
        format!(
            "the stiffness it gives {slot} (stiffness = \"auto\") is {k:.3e}, outside what a \
             contact law can use"
        ),
    ))
}

impl AutoInputs {
    /// The target static overlap ξ = δ a (length).
    pub fn overlap(&self) -> f64 {
        self.overlap_fraction * self.mean_radius
    }

    /// k of F = k ξ^p that carries the Rumpf contact force at the central pressure with the
    /// target overlap (for p = 3/2 the Hertz k_n of
    /// [`super::scaling::hertz_stiffness_for_overlap`]).
    pub fn normal_stiffness(&self, p: f64) -> f64 {
        let f = super::scaling::rumpf_contact_force(
            super::scaling::CENTRAL_PRESSURE,
            2.0 * self.mean_radius,
            self.porosity,
            self.coordination,
        );
        f / (self.overlap_fraction * self.mean_radius).powf(p)
    }

    /// dF/dξ of `normal` at the target overlap.
    pub fn linear_stiffness(&self, normal: &dyn NormalModel) -> f64 {
        normal.elastic(self.overlap(), &ContactWork::default()).1
    }
}

fn is_auto(slot: &toml::Value) -> bool {
    slot.get("stiffness").and_then(|s| s.as_str()) == Some(AUTO)
}

fn set_stiffness(slot: &mut toml::Value, k: f64) {
    if let Some(t) = slot.as_table_mut() {
        t.insert("stiffness".into(), toml::Value::Float(k));
    }
}

/// p of a power-law normal model named in `slot`, built with a stand-in stiffness.
fn power_law_exponent(slot: &toml::Value, key: &str) -> Result<f64, ConfigError> {
    let mut probe = slot.clone();
    set_stiffness(&mut probe, 1.0);
    let model =
        crate::config::build_plugin::<dyn NormalModel>(Category::ContactNormal, &probe, key)?;
    model.power_law_exponent().ok_or_else(|| {
        ConfigError::new(
            join_key(key, "stiffness"),
            "\"auto\" needs a power-law normal model (F = k xi^p); give a number",
        )
    })
}

/// Put the cohesion slot of a pair into `slots`: `cohesion` as written, with the pair's
/// strength where the model takes a [`STRENGTH_KEY`] that the table leaves out (no slot at all
/// when that strength is zero).
fn complete_cohesion(
    slots: &mut toml::Table,
    cohesion: Option<&toml::Value>,
    strength: f64,
    key: &str,
) -> Result<(), ConfigError> {
    slots.remove("cohesion");
    let Some(c) = cohesion else { return Ok(()) };
    let ckey = join_key(key, "cohesion");
    if c.get("model").and_then(|m| m.as_str()) == Some("none") {
        return Ok(());
    }
    let mut c = c.clone();
    let table = c
        .as_table_mut()
        .ok_or_else(|| ConfigError::new(&ckey, "expected a slot table"))?;
    let model = table.get("model").and_then(|m| m.as_str()).unwrap_or("");
    let takes_strength = crate::registry::find(Category::ContactCohesion, model)
        .is_some_and(|d| d.params.iter().any(|p| p.name == STRENGTH_KEY));
    if takes_strength && !table.contains_key(STRENGTH_KEY) {
        if strength <= 0.0 {
            return Ok(());
        }
        table.insert(STRENGTH_KEY.into(), toml::Value::Float(strength));
    }
    validate_plugin_table(Category::ContactCohesion, &c, &ckey)?;
    slots.insert("cohesion".into(), c);
    Ok(())
}

fn merge(base: &toml::Table, over: &toml::Table) -> toml::Table {
    crate::dem::config::merge_slots(base, over)
}

fn interface_known(k: &str, names: &[String]) -> bool {
    names
        .iter()
        .any(|a| names.iter().any(|b| a != b && format!("{a}-{b}") == k))
}

/// `[materials.NAME.contact]` or `[interfaces.A-B]` tables of an experiment, checked to be
/// slot tables.
fn overrides(t: &toml::Table, key: &str) -> Result<BTreeMap<String, toml::Table>, ConfigError> {
    let Some(v) = t.get(key) else {
        return Ok(BTreeMap::new());
    };
    let outer = v
        .as_table()
        .ok_or_else(|| ConfigError::new(key, "expected a table of tables by name"))?;
    let mut out = BTreeMap::new();
    for (name, v) in outer {
        let path = join_key(key, name);
        let table = v
            .as_table()
            .ok_or_else(|| ConfigError::new(&path, "expected a table"))?;
        let slots = if key == "materials" {
            reject_unknown_keys(table, &path, &["contact"])?;
            match table.get("contact") {
                None => toml::Table::new(),
                Some(c) => c.as_table().cloned().ok_or_else(|| {
                    ConfigError::new(join_key(&path, "contact"), "expected slot tables")
                })?,
            }
        } else {
            table.clone()
        };
        let slot_key = if key == "materials" {
            join_key(&path, "contact")
        } else {
            path
        };
        out.insert(name.clone(), slot_tables(&slots, &slot_key)?);
    }
    Ok(out)
}
