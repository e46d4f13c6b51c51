//! The experiment's plain tables (`[aggregate]`, `[cohesion]`, `[time]`, `[output]`) declared
//! as parameter lists, like a plugin's: every key is checked for its kind and range before
//! the table is deserialised, so `check` and `run` refuse the same values with the user's own
//! dotted key, the value and what is allowed. Defaults live in the serde structs of
//! [`super::config`] (`(none)`: an optional key); a test checks that the declared defaults
//! deserialise.

use crate::config::validate_params;
use crate::error::ConfigError;
use crate::registry::{ParamKind, ParamSpec};
use serde::de::DeserializeOwned;

const COUNT: ParamKind = ParamKind::closed(0.0, 1.8446744073709552e19);

/// `[aggregate]`.
pub const AGGREGATE: &[ParamSpec] = &[
    ParamSpec {
        name: "particles",
        unit: "-",
        default: None,
        kind: ParamKind::closed(2.0, 1.0e9),
        description: "number of grains",
    },
    ParamSpec {
        name: "radius_ratio",
        unit: "-",
        default: Some("0.7142857142857143"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 1.0,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "smallest / largest grain radius",
    },
    ParamSpec {
        name: "seed",
        unit: "-",
        default: Some("0"),
        kind: COUNT,
        description: "random seed of the build",
    },
    ParamSpec {
        name: "overlap_target",
        unit: "-",
        default: Some("0.003"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 0.1,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "static overlap at the centre / mean radius, which sets k_n",
    },
    ParamSpec {
        name: "porosity_guess",
        unit: "-",
        default: Some("0.36"),
        kind: ParamKind::closed(0.2, 0.9),
        description: "porosity assumed before the build",
    },
    ParamSpec {
        name: "coordination_guess",
        unit: "-",
        default: Some("6.0"),
        kind: ParamKind::closed(1.0, 14.0),
        description: "coordination number assumed for k_n",
    },
    ParamSpec {
        name: "cloud_radius",
        unit: "R",
        default: Some("2.0"),
        kind: ParamKind::Number {
            min: 1.0,
            max: 100.0,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "radius of the initial cloud",
    },
    ParamSpec {
        name: "compaction_time",
        unit: "1/sqrt(pi G rho)",
        default: Some("4.0"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 1.0e4,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "time the wall takes to shrink to the body",
    },
    ParamSpec {
        name: "settle_time",
        unit: "1/sqrt(pi G rho)",
        default: Some("6.0"),
        kind: ParamKind::closed(0.0, 1.0e4),
        description: "settling time after compaction",
    },
    ParamSpec {
        name: "restitution",
        unit: "-",
        default: Some("0.2"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 1.0,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "restitution during the build",
    },
    ParamSpec {
        name: "packing",
        unit: "",
        default: Some("(none)"),
        kind: ParamKind::Text,
        description: "a packing CSV to reuse instead of building",
    },
];

/// `[cohesion]`.
pub const COHESION: &[ParamSpec] = &[
    ParamSpec {
        name: "mapping",
        unit: "",
        default: Some("\"rumpf\""),
        kind: ParamKind::Choice {
            allowed: &["rumpf", "direct", "calibrated"],
        },
        description: "how a region's cohesion becomes sigma_yy",
    },
    ParamSpec {
        name: "interface_factor",
        unit: "-",
        default: Some("1.5"),
        kind: ParamKind::closed(0.0, 1.0e3),
        description: "sigma_yy of an interface / that of the weaker region",
    },
    ParamSpec {
        name: "calibration",
        unit: "",
        default: Some("(none)"),
        kind: ParamKind::Text,
        description: "a talus lab calibration directory",
    },
];

/// `[time]`.
pub const TIME: &[ParamSpec] = &[
    ParamSpec {
        name: "steps_per_contact",
        unit: "-",
        default: Some("25.0"),
        kind: ParamKind::closed(5.0, 1.0e5),
        description: "steps per contact duration of the smallest grains",
    },
    ParamSpec {
        name: "impact_speed",
        unit: "sqrt(pi G rho) R",
        default: Some("1.633"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 1.0e3,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "impact speed the contact duration is taken at",
    },
];

/// `[output]`.
pub const OUTPUT: &[ParamSpec] = &[
    ParamSpec {
        name: "series_every",
        unit: "1/sqrt(pi G rho)",
        default: Some("0.25"),
        kind: ParamKind::Number {
            min: 0.0,
            max: 1.0e4,
            min_inclusive: false,
            max_inclusive: true,
        },
        description: "time between rows of the series",
    },
    ParamSpec {
        name: "snapshots",
        unit: "",
        default: Some("true"),
        kind: ParamKind::Bool,
        description: "write VTU snapshots",
    },
    ParamSpec {
        name: "checkpoint_seconds",
        unit: "s",
        default: Some("300.0"),
        kind: ParamKind::positive(),
        description: "wall seconds between checkpoints",
    },
    ParamSpec {
        name: "checkpoint_steps",
        unit: "-",
        default: Some("(none)"),
        kind: ParamKind::closed(1.0, 1.8446744073709552e19),
        description: "also checkpoint every this many steps",
    },
    ParamSpec {
        name: "halt_after_steps",
        unit: "-",
        default: Some("(none)"),
        kind: ParamKind::closed(1.0, 1.8446744073709552e19),
        description: "stop as if killed after this many steps (tests)",
    },
];

/// The table at `key` of `t` (empty when absent), checked against `params`, then
/// deserialised; a type error names the field (`aggregate.particles`), not just the table.
pub fn section<T: DeserializeOwned>(
    t: &toml::Table,
    key: &str,
    params: &[ParamSpec],
) -> Result<T, ConfigError> {
    let v = t
        .get(key)
        .cloned()
        .unwrap_or(toml::Value::Table(toml::Table::new()));
    let table = v
        .as_table()
        .ok_or_else(|| ConfigError::new(key, format!("expected a table, found `{v}`")))?;
    validate_params(params, table, key, &[], key)?;
    serde_path_to_error::deserialize(v.clone()).map_err(|e| {
        let field = e.path().to_string();
        let at = if field == "." {
            key.to_string()
        } else {
            format!("{key}.{field}")
        };
        ConfigError::new(at, e.inner().message().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::config::{AggregateSpec, CohesionSpec, OutputSpec, TimeSpec};

    /// A table holding every declared default (required keys: `required`), and one holding
    /// only the required keys: both must deserialise to the same struct, so the declarations
    /// and the serde defaults agree.
    fn agree<T: DeserializeOwned + PartialEq + std::fmt::Debug>(
        params: &[ParamSpec],
        required: &str,
    ) {
        let minimal: toml::Table = required.parse().unwrap();
        let mut full = minimal.clone();
        for p in params.iter().filter(|p| p.default != Some("(none)")) {
            if let Some(d) = p.default {
                let v: toml::Table = format!("x = {d}").parse().unwrap();
                full.insert(p.name.to_string(), v["x"].clone());
            }
        }
        let wrap = |t: toml::Table| {
            let mut outer = toml::Table::new();
            outer.insert("s".into(), toml::Value::Table(t));
            outer
        };
        let a: T = section(&wrap(full), "s", params).unwrap();
        let b: T = section(&wrap(minimal), "s", params).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn declared_defaults_are_the_serde_defaults() {
        agree::<AggregateSpec>(AGGREGATE, "particles = 500");
        agree::<CohesionSpec>(COHESION, "");
        agree::<TimeSpec>(TIME, "");
        agree::<OutputSpec>(OUTPUT, "");
    }

    #[test]
    fn a_type_error_names_the_field() {
        let t: toml::Table = "[s]\nparticles = 2.5".parse().unwrap();
        let e = section::<AggregateSpec>(&t, "s", AGGREGATE).unwrap_err();
        assert_eq!(e.key, "s.particles", "{e}");
    }
}
