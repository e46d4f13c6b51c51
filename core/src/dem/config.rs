//! Contact-law configuration: slot tables, per-material overrides, the material-pair table.
//!
//! ```toml
//! [contact.normal]            # the default law, used by every pair
//! model = "hertz"
//! stiffness = 1.0e5
//! [contact.damping]
//! model = "linear-dashpot"
//! coefficient = 5.0
//!
//! [materials.core.contact.cohesion]      # core-core pairs override one slot
//! model = "sanchez-scheeres"
//! tensile_strength = 5.0
//!
//! [interfaces.core-shell.cohesion]       # core-shell pairs override a slot
//! model = "sanchez-scheeres"
//! tensile_strength = 1.5
//! ```
//!
//! An override replaces a whole slot; `model = "none"` switches a slot off. Missing slots mean
//! "none" (the normal slot is required).

use super::contact::{
    CohesionModel, ContactLaw, DampingModel, NormalModel, RollingModel, Slots, TangentialModel,
};
use crate::config::{build_plugin, reject_unknown_keys};
use crate::error::{ConfigError, join_key};
use crate::registry::Category;

/// The slot names, in evaluation order.
pub const SLOTS: [&str; 5] = ["normal", "damping", "cohesion", "tangential", "rolling"];

fn slot_category(slot: &str) -> Category {
    match slot {
        "normal" => Category::ContactNormal,
        "damping" => Category::ContactDamping,
        "cohesion" => Category::ContactCohesion,
        "tangential" => Category::ContactTangential,
        _ => Category::ContactRolling,
    }
}

/// Merge slot tables: `over`'s slots replace `base`'s.
pub fn merge_slots(base: &toml::Table, over: &toml::Table) -> toml::Table {
    let mut out = base.clone();
    for (k, v) in over {
        out.insert(k.clone(), v.clone());
    }
    out
}

/// Build the plugin of an optional slot (`None` when the slot is absent or `model = "none"`).
fn optional_slot<T: ?Sized + crate::registry::PluginChecks>(
    value: Option<&toml::Value>,
    slot: &str,
    key: &str,
) -> Result<Option<Box<T>>, ConfigError>
where
    Box<T>: serde::de::DeserializeOwned,
{
    value
        .map(|v| build_plugin::<T>(slot_category(slot), v, &join_key(key, slot)))
        .transpose()
}

/// Build a contact law from a table of slot tables at `key` (e.g. `contact`).
pub fn build_contact_law(slots: &toml::Table, key: &str) -> Result<ContactLaw, ConfigError> {
    reject_unknown_keys(slots, key, &SLOTS)?;
    let get = |slot: &str| -> Option<&toml::Value> {
        slots
            .get(slot)
            .filter(|v| v.get("model").and_then(|m| m.as_str()) != Some("none"))
    };
    let path = |slot: &str| join_key(key, slot);
    let normal_v = get("normal").ok_or_else(|| {
        ConfigError::new(
            path("normal"),
            format!(
                "missing; a contact law needs a normal model: {}",
                crate::registry::quote_list(&crate::registry::names(Category::ContactNormal))
            ),
        )
    })?;
    let normal =
        build_plugin::<dyn NormalModel>(slot_category("normal"), normal_v, &path("normal"))?;
    let damping: Option<Box<dyn DampingModel>> = optional_slot(get("damping"), "damping", key)?;
    let cohesion = optional_slot::<dyn CohesionModel>(get("cohesion"), "cohesion", key)?;
    let tangential = optional_slot::<dyn TangentialModel>(get("tangential"), "tangential", key)?;
    let rolling = optional_slot::<dyn RollingModel>(get("rolling"), "rolling", key)?;
    ContactLaw::new(Slots {
        normal,
        damping,
        cohesion,
        tangential,
        rolling,
    })
    .map_err(|m| law_error(&m, key))
}

/// The error of [`ContactLaw::new`] at the key of the slot it names (`damping: ...`,
/// `cohesion: ...`), or at the law's own key when it names none (the memory budget).
fn law_error(message: &str, key: &str) -> ConfigError {
    for slot in ["damping", "cohesion"] {
        if let Some(rest) = message.strip_prefix(&format!("{slot}: ")) {
            return ConfigError::new(join_key(key, slot), rest.to_string());
        }
    }
    ConfigError::new(key.to_string(), message.to_string())
}

/// Contact laws for every pair of materials.
#[derive(Debug)]
pub struct PairTable {
    /// Material names; a grain's `material` indexes this list.
    pub materials: Vec<String>,
    /// The distinct laws.
    pub laws: Vec<ContactLaw>,
    /// `law_index[a * n + b]`: the law of a pair of materials a and b.
    pub law_index: Vec<u16>,
}

impl PairTable {
    /// One law for every pair, one material named `name`.
    pub fn single(name: &str, law: ContactLaw) -> Self {
        Self {
            materials: vec![name.into()],
            laws: vec![law],
            law_index: vec![0],
        }
    }

    /// The largest gap beyond touch at which any law keeps a formed contact, for grains of
    /// radius at most `largest_radius` (zero when no law has a reach).
    pub fn reach_bound(&self, largest_radius: f64) -> f64 {
        self.laws
            .iter()
            .map(|l| l.reach(0.5 * largest_radius))
            .fold(0.0, f64::max)
    }

    /// The law index of a material pair.
    #[inline]
    pub fn law_of(&self, a: u16, b: u16) -> u16 {
        self.law_index[a as usize * self.materials.len() + b as usize]
    }

    /// Build from a config table holding `contact`, optional `materials.NAME.contact` and
    /// `interfaces.A-B` tables. `materials` lists the material names in index order.
    pub fn from_config(t: &toml::Table, materials: &[String]) -> Result<Self, ConfigError> {
        let base = t.get("contact").and_then(|v| v.as_table()).ok_or_else(|| {
            ConfigError::new(
                "contact",
                "missing; a [contact] table with slot tables is needed",
            )
        })?;
        let empty = toml::Table::new();
        let mat_over = |m: &str| -> Result<toml::Table, ConfigError> {
            match t.get("materials").and_then(|v| v.get(m)) {
                None => Ok(empty.clone()),
                Some(v) => {
                    let mt = v.as_table().ok_or_else(|| {
                        ConfigError::new(format!("materials.{m}"), "expected a table")
                    })?;
                    Ok(mt
                        .get("contact")
                        .and_then(|c| c.as_table())
                        .cloned()
                        .unwrap_or_default())
                }
            }
        };
        if let Some(ifs) = t.get("interfaces").and_then(|v| v.as_table()) {
            for k in ifs.keys() {
                let ok = materials
                    .iter()
                    .any(|a| materials.iter().any(|b| &format!("{a}-{b}") == k));
                if !ok {
                    return Err(ConfigError::new(
                        format!("interfaces.{k}"),
                        format!(
                            "unknown material pair; name it \"A-B\" with A, B among {}",
                            crate::registry::quote_list(
                                &materials.iter().map(String::as_str).collect::<Vec<_>>()
                            )
                        ),
                    ));
                }
            }
        }
        let n = materials.len();
        let mut laws = Vec::new();
        let mut law_index = vec![0u16; n * n];
        for a in 0..n {
            for b in a..n {
                let (ma, mb) = (&materials[a], &materials[b]);
                let (slots, key) = if a == b {
                    (
                        merge_slots(base, &mat_over(ma)?),
                        if mat_over(ma)?.is_empty() {
                            "contact".to_string()
                        } else {
                            format!("materials.{ma}.contact")
                        },
                    )
                } else {
                    let over = t
                        .get("interfaces")
                        .and_then(|v| {
                            v.get(format!("{ma}-{mb}"))
                                .or_else(|| v.get(format!("{mb}-{ma}")))
                        })
                        .and_then(|v| v.as_table())
                        .cloned()
                        .unwrap_or_default();
                    (merge_slots(base, &over), format!("interfaces.{ma}-{mb}"))
                };
                let law = build_contact_law(&slots, &key)?;
                law_index[a * n + b] = laws.len() as u16;
                law_index[b * n + a] = laws.len() as u16;
                laws.push(law);
            }
        }
        Ok(Self {
            materials: materials.to_vec(),
            laws,
            law_index,
        })
    }
}
