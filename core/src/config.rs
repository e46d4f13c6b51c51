//! Config plumbing: read TOML, validate plugin tables against their registry descriptors, then
//! build trait objects with `typetag`.
//!
//! Validation happens on the raw TOML value *before* deserialisation, because `typetag` buffers
//! internally tagged tables and loses the key spans; walking the value ourselves keeps the full
//! dotted key path for every message.

use crate::error::{ConfigError, join_key};
use crate::registry::{self, Category, ParamKind, ParamSpec, PluginDescriptor, quote_list};
use serde::de::DeserializeOwned;
use std::path::Path;

/// Read and parse a TOML file. Errors name the file.
pub fn read_toml_file(path: &Path) -> Result<toml::Table, ConfigError> {
    let text = read_text_file(path, MAX_CONFIG_BYTES)
        .map_err(|e| ConfigError::new("", e).in_file(path))?;
    text.parse::<toml::Table>()
        .map_err(|e| ConfigError::new("", format!("malformed TOML: {e}")).in_file(path))
}

/// Largest config file read (bytes): a config is a few kilobytes; anything beyond this is
/// not one (e.g. `/dev/zero`).
pub const MAX_CONFIG_BYTES: u64 = 1 << 22;

/// Read a text file of at most `limit` bytes; the error says what is wrong with it (not a
/// regular file, too large, unreadable, not UTF-8).
pub fn read_text_file(path: &Path, limit: u64) -> Result<String, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read the file: {e}"))?;
    if !meta.is_file() {
        return Err("not a regular file".to_string());
    }
    let mut text = String::new();
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read the file: {e}"))?;
    file.take(limit + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("cannot read the file: {e}"))?;
    if text.len() as u64 > limit {
        return Err(format!("larger than {limit} bytes: not a config file"));
    }
    Ok(text)
}

/// Check a plugin table (`{ model = "...", ... }`) at `key` against the registry: the model
/// must exist in `category`, every other key must be one of its parameters, numbers must be
/// finite and in range, choices must be allowed, required keys must be present.
pub fn validate_plugin_table(
    category: Category,
    value: &toml::Value,
    key: &str,
) -> Result<&'static PluginDescriptor, ConfigError> {
    let table = value.as_table().ok_or_else(|| {
        ConfigError::new(
            key,
            format!(
                "expected a table with a `model` key naming a {category}; registered: {}",
                quote_list(&registry::names(category))
            ),
        )
    })?;
    let model_key = join_key(key, "model");
    let model = match table.get("model") {
        Some(toml::Value::String(s)) => s.as_str(),
        Some(other) => {
            return Err(ConfigError::new(
                model_key,
                format!("expected a string, found `{other}`"),
            ));
        }
        None => {
            return Err(ConfigError::new(
                model_key,
                format!(
                    "missing; name a {category}: {}",
                    quote_list(&registry::names(category))
                ),
            ));
        }
    };
    let descriptor = registry::find(category, model).ok_or_else(|| {
        let hint = if crate::registry_check::typetag_knows(category, model) {
            format!(
                " (its type is registered with typetag, but no PluginDescriptor names it: \
                 add `inventory::submit! {{ PluginDescriptor {{ category: Category::{category:?}, name: \"{model}\", .. }} }}`)"
            )
        } else {
            unknown_model_hint(category, model)
        };
        ConfigError::new(
            model_key.clone(),
            format!(
                "unknown {category} \"{model}\"{hint}; registered: {}",
                quote_list(&registry::names(category))
            ),
        )
    })?;
    validate_params(descriptor.params, table, key, &["model"], model)?;
    Ok(descriptor)
}

/// What an unknown model name probably meant: a model of another category (` ("jkr" is a
/// contact-cohesion model, not a contact-rolling one)`), or the nearest registered name.
fn unknown_model_hint(category: Category, model: &str) -> String {
    let elsewhere = registry::other_categories(category, model);
    if let Some(other) = elsewhere.first() {
        return format!(" (\"{model}\" is a {other} model, not a {category} one)");
    }
    registry::did_you_mean(model, &registry::names(category))
}

/// Check the keys of `table` at `key` against `params` (keys in `skip` are not checked).
pub fn validate_params(
    params: &[ParamSpec],
    table: &toml::Table,
    key: &str,
    skip: &[&str],
    owner: &str,
) -> Result<(), ConfigError> {
    for (k, v) in table {
        if skip.contains(&k.as_str()) {
            continue;
        }
        let path = join_key(key, k);
        let spec = params.iter().find(|p| p.name == k).ok_or_else(|| {
            let names: Vec<&str> = params.iter().map(|p| p.name).collect();
            ConfigError::new(
                path.clone(),
                format!(
                    "unknown key for \"{owner}\"{}; allowed: {}",
                    registry::did_you_mean(k, &names),
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        quote_list(&names)
                    }
                ),
            )
        })?;
        validate_value(spec, v, &path)?;
    }
    for p in params {
        if p.default.is_none() && !table.contains_key(p.name) {
            return Err(ConfigError::new(
                join_key(key, p.name),
                format!("missing; \"{owner}\" needs it ({})", p.kind),
            ));
        }
    }
    Ok(())
}

/// A TOML value as an error message shows it: floats in Rust's shortest round-trip form
/// (`1e300`, `NaN`), so that a huge number is not printed with three hundred digits.
pub fn show_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => format!("{x:?}"),
        other => other.to_string(),
    }
}

fn validate_value(spec: &ParamSpec, v: &toml::Value, path: &str) -> Result<(), ConfigError> {
    validate_kind(&spec.kind, spec.name, v, path)
}

fn validate_kind(
    kind: &ParamKind,
    name: &str,
    v: &toml::Value,
    path: &str,
) -> Result<(), ConfigError> {
    let bad = |found: &dyn std::fmt::Display| {
        ConfigError::new(path, format!("got `{found}`; expected {kind}"))
    };
    match *kind {
        ParamKind::Number { .. } => {
            let x = match v {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                other => return Err(bad(other)),
            };
            if !kind.admits(x) {
                return Err(bad(&x));
            }
        }
        ParamKind::Integer { min, max } => match v {
            toml::Value::Integer(i) if (min..=max).contains(i) => {}
            other => return Err(bad(&show_value(other))),
        },
        ParamKind::Choice { allowed } => match v {
            toml::Value::String(s) if allowed.contains(&s.as_str()) => {}
            other => return Err(bad(other)),
        },
        ParamKind::Text => {
            if !v.is_str() {
                return Err(bad(v));
            }
        }
        ParamKind::Bool => {
            if !v.is_bool() {
                return Err(bad(v));
            }
        }
        ParamKind::Vector3 => {
            let ok = v.as_array().is_some_and(|a| {
                a.len() == 3
                    && a.iter().all(|x| {
                        x.as_float()
                            .or_else(|| x.as_integer().map(|i| i as f64))
                            .is_some_and(f64::is_finite)
                    })
            });
            if !ok {
                return Err(bad(v));
            }
        }
        ParamKind::Table { params } => {
            let t = v.as_table().ok_or_else(|| bad(v))?;
            validate_params(params, t, path, &[], name)?;
        }
        ParamKind::List { item, min_len } => {
            let items = v.as_array().filter(|a| a.len() >= min_len);
            let items = items.ok_or_else(|| bad(v))?;
            for (i, x) in items.iter().enumerate() {
                validate_kind(item, name, x, &format!("{path}[{i}]"))?;
            }
        }
    }
    Ok(())
}

/// Validate a plugin table, then deserialise it into a trait object `Box<T>`
/// (`T = dyn YieldCriterion`, `dyn BodyLayout`, ...).
pub fn build_plugin<T: ?Sized + registry::PluginChecks>(
    category: Category,
    value: &toml::Value,
    key: &str,
) -> Result<Box<T>, ConfigError>
where
    Box<T>: DeserializeOwned,
{
    validate_plugin_table(category, value, key)?;
    let plugin = value
        .clone()
        .try_into::<Box<T>>()
        .map_err(|e| ConfigError::new(key, e.message().to_string()))?;
    plugin
        .plugin_checks()
        .map_err(|m| ConfigError::new(key, m))?;
    Ok(plugin)
}

/// Build a plugin from its name alone, all parameters at their defaults
/// (used by command-line options such as `--criterion drucker-prager`).
pub fn build_plugin_by_name<T: ?Sized + registry::PluginChecks>(
    category: Category,
    name: &str,
    option: &str,
) -> Result<Box<T>, ConfigError>
where
    Box<T>: DeserializeOwned,
{
    let mut t = toml::Table::new();
    t.insert("model".into(), toml::Value::String(name.into()));
    build_plugin(category, &toml::Value::Table(t), "").map_err(|e| {
        ConfigError::new(
            option,
            if registry::find(category, name).is_none() {
                format!(
                    "unknown {category} \"{name}\"{}; registered: {}",
                    unknown_model_hint(category, name),
                    quote_list(&registry::names(category))
                )
            } else {
                e.message
            },
        )
    })
}

/// Build a plugin from a command-line option: a registered name (all parameters at their
/// defaults, `drucker-prager`) or an inline TOML table (`{ model = "drucker-prager", fit =
/// "extension" }`). Errors name the option.
pub fn build_plugin_from_option<T: ?Sized + registry::PluginChecks>(
    category: Category,
    text: &str,
    option: &str,
) -> Result<Box<T>, ConfigError>
where
    Box<T>: DeserializeOwned,
{
    let text = text.trim();
    if !text.starts_with('{') {
        return build_plugin_by_name(category, text, option);
    }
    let value = format!("x = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("x"))
        .ok_or_else(|| {
            ConfigError::new(
                option,
                format!(
                    "`{text}` is not an inline TOML table such as {{ model = \"mohr-coulomb\" }}"
                ),
            )
        })?;
    build_plugin(category, &value, "").map_err(|e| {
        let key = if e.key.is_empty() {
            option.to_string()
        } else {
            format!("{option} {}", e.key)
        };
        ConfigError::new(key, e.message)
    })
}

/// A number at `key` of `table`, checked against `kind`; `None` when absent.
pub fn optional_number(
    table: &toml::Table,
    key: &str,
    parent: &str,
    kind: ParamKind,
) -> Result<Option<f64>, ConfigError> {
    let path = join_key(parent, key);
    match table.get(key) {
        None => Ok(None),
        Some(v) => {
            let x = match v {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    return Err(ConfigError::new(
                        path,
                        format!("got `{other}`; expected {kind}"),
                    ));
                }
            };
            if kind.admits(x) {
                Ok(Some(x))
            } else {
                Err(ConfigError::new(
                    path,
                    format!("got `{x}`; expected {kind}"),
                ))
            }
        }
    }
}

/// Reject top-level keys of a config table that are not in `allowed`.
pub fn reject_unknown_keys(
    table: &toml::Table,
    parent: &str,
    allowed: &[&str],
) -> Result<(), ConfigError> {
    for k in table.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(ConfigError::new(
                join_key(parent, k),
                format!(
                    "unknown key{}; allowed: {}",
                    registry::did_you_mean(k, allowed),
                    quote_list(allowed)
                ),
            ));
        }
    }
    Ok(())
}
