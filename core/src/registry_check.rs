//! The registry checks itself: every descriptor must agree with the serde form of its plugin.
//!
//! A plugin is declared twice, as a typetag/serde type and as a [`PluginDescriptor`]; nothing
//! in the compiler ties the two. [`problems`] builds every registered plugin from its
//! descriptor's example and finds what would otherwise surface as a puzzling error in a user's
//! config: a descriptor without a typetag registration, an example that does not build, a
//! documented default that the struct does not have (`missing field`), a default that does not
//! deserialise, a struct field that the descriptor does not list (the config check would reject
//! the key). The CLI runs it at start-up; a test runs it over the shipped plugins.

use crate::config::validate_plugin_table;
use crate::dem::contact::{
    CohesionModel, DampingModel, NormalModel, RollingModel, TangentialModel,
};
use crate::dem::field::Field;
use crate::experiment::protocol::SpinProtocol;
use crate::layout::BodyLayout;
use crate::registry::{self, Category, PluginDescriptor};
use crate::yield_criterion::YieldCriterion;
use serde::de::DeserializeOwned;

/// Deserialise a plugin table into the trait object of `category` and serialise it back
/// (the keys the plugin's serde form writes). Errors are serde's message.
pub fn round_trip(category: Category, table: &toml::Value) -> Result<toml::Table, String> {
    match category {
        Category::YieldCriterion => through::<dyn YieldCriterion>(table),
        Category::BodyLayout => through::<dyn BodyLayout>(table),
        Category::ContactNormal => through::<dyn NormalModel>(table),
        Category::ContactDamping => through::<dyn DampingModel>(table),
        Category::ContactCohesion => through::<dyn CohesionModel>(table),
        Category::ContactTangential => through::<dyn TangentialModel>(table),
        Category::ContactRolling => through::<dyn RollingModel>(table),
        Category::Field => through::<dyn Field>(table),
        Category::SpinProtocol => through::<dyn SpinProtocol>(table),
        Category::Shape => through::<dyn crate::shape::Shape>(table),
    }
}

fn through<T: ?Sized>(table: &toml::Value) -> Result<toml::Table, String>
where
    Box<T>: DeserializeOwned + serde::Serialize,
{
    let object: Box<T> = table
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())?;
    toml::Table::try_from(&object).map_err(|e| e.to_string())
}

/// Whether serde (typetag) knows a model name in `category`, whatever its parameters: the
/// error for `{ model = name }` alone is then about a field, not an unknown variant.
pub fn typetag_knows(category: Category, name: &str) -> bool {
    let mut t = toml::Table::new();
    t.insert("model".into(), toml::Value::String(name.into()));
    match round_trip(category, &toml::Value::Table(t)) {
        Ok(_) => true,
        Err(m) => !m.contains("unknown variant"),
    }
}

/// Every disagreement between a registered descriptor and its plugin, one sentence each
/// (empty when the registry is sound).
pub fn problems() -> Vec<String> {
    let mut out: Vec<String> = registry::duplicate_names()
        .into_iter()
        .map(|(c, n)| format!("{c} \"{n}\": registered twice"))
        .collect();
    for d in registry::all() {
        out.extend(descriptor_problems(d));
    }
    out
}

/// The disagreements of one descriptor with its plugin.
pub fn descriptor_problems(d: &PluginDescriptor) -> Vec<String> {
    let who = format!("{} \"{}\"", d.category, d.name);
    let example: toml::Table = match d.example.parse() {
        Ok(t) => t,
        Err(e) => return vec![format!("{who}: its example is not TOML: {e}")],
    };
    if example.get("model").and_then(|m| m.as_str()) != Some(d.name) {
        return vec![format!(
            "{who}: its example does not say model = \"{}\"",
            d.name
        )];
    }
    if !typetag_knows(d.category, d.name) {
        return vec![format!(
            "{who}: has a descriptor but no typetag registration (#[typetag::serde(name = \"{}\")])",
            d.name
        )];
    }
    let mut out = Vec::new();
    let value = toml::Value::Table(example.clone());
    if let Err(e) = validate_plugin_table(d.category, &value, "example") {
        out.push(format!(
            "{who}: its example fails its own descriptor: {}",
            e.message
        ));
    }
    match round_trip(d.category, &value) {
        Err(e) => out.push(format!("{who}: its example does not deserialise: {e}")),
        Ok(written) => {
            for k in written.keys().filter(|k| *k != "model") {
                if !d.params.iter().any(|p| p.name == k) {
                    out.push(format!(
                        "{who}: the struct has a field `{k}` that the descriptor does not list"
                    ));
                }
            }
        }
    }
    for p in d.params.iter().filter(|p| p.default.is_some()) {
        let mut without = example.clone();
        without.remove(p.name);
        if let Err(e) = round_trip(d.category, &toml::Value::Table(without)) {
            out.push(format!(
                "{who}: `{}` is documented with a default, but leaving it out fails: {e}",
                p.name
            ));
        }
        let default = p.default.unwrap_or_default();
        if let Ok(v) = format!("x = {default}").parse::<toml::Table>() {
            let mut with = example.clone();
            with.insert(p.name.into(), v["x"].clone());
            if let Err(e) = round_trip(d.category, &toml::Value::Table(with)) {
                out.push(format!(
                    "{who}: the documented default `{} = {default}` does not deserialise: {e}",
                    p.name
                ));
            }
        }
    }
    out
}
