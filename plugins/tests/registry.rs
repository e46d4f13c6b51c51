//! The registry must know every shipped plugin, once, and each descriptor must match what
//! `typetag` actually deserialises.

use talus_core::config::build_plugin;
use talus_core::dem::contact::{
    CohesionModel, DampingModel, NormalModel, RollingModel, TangentialModel,
};
use talus_core::dem::field::Field;
use talus_core::experiment::protocol::SpinProtocol;
use talus_core::layout::BodyLayout;
use talus_core::registry::{self, Category};
use talus_core::yield_criterion::YieldCriterion;
use talus_plugins as _;

#[test]
fn every_shipped_plugin_is_registered() {
    assert_eq!(
        registry::names(Category::YieldCriterion),
        ["drucker-prager", "mohr-coulomb"]
    );
    assert_eq!(
        registry::names(Category::BodyLayout),
        ["core-shell", "homogeneous"]
    );
}

#[test]
fn no_two_plugins_share_a_name() {
    assert!(
        registry::duplicate_names().is_empty(),
        "{:?}",
        registry::duplicate_names()
    );
}

/// Every descriptor's example parses through validation and `typetag`, and the serialised
/// plugin has exactly the keys the descriptor documents (so docs and code cannot drift).
#[test]
fn descriptors_match_their_implementations() {
    for d in registry::all() {
        let value: toml::Value = toml::Value::Table(d.example.parse().unwrap());
        macro_rules! roundtrip {
            ($t:ty) => {{
                let c = build_plugin::<$t>(d.category, &value, "x")
                    .unwrap_or_else(|e| panic!("{}: {e}", d.name));
                toml::Table::try_from(&c).unwrap()
            }};
        }
        let serialised: toml::Table = match d.category {
            Category::YieldCriterion => roundtrip!(dyn YieldCriterion),
            Category::BodyLayout => roundtrip!(dyn BodyLayout),
            Category::ContactNormal => roundtrip!(dyn NormalModel),
            Category::ContactDamping => roundtrip!(dyn DampingModel),
            Category::ContactCohesion => roundtrip!(dyn CohesionModel),
            Category::ContactTangential => roundtrip!(dyn TangentialModel),
            Category::ContactRolling => roundtrip!(dyn RollingModel),
            Category::Field => roundtrip!(dyn Field),
            Category::SpinProtocol => roundtrip!(dyn SpinProtocol),
        };
        assert_eq!(
            serialised.get("model").and_then(|m| m.as_str()),
            Some(d.name)
        );
        let mut keys: Vec<&str> = serialised
            .keys()
            .map(|k| k.as_str())
            .filter(|k| *k != "model")
            .collect();
        let mut documented: Vec<&str> = d.params.iter().map(|p| p.name).collect();
        keys.sort();
        documented.sort();
        assert_eq!(keys, documented, "plugin {}", d.name);
    }
}

#[test]
fn bad_tables_are_rejected_with_path_value_and_allowed() {
    let check = |text: &str, needles: &[&str]| {
        let v = toml::Value::Table(text.parse().unwrap());
        let err = build_plugin::<dyn BodyLayout>(Category::BodyLayout, &v, "layout").unwrap_err();
        let msg = err.to_string();
        for n in needles {
            assert!(msg.contains(n), "`{msg}` lacks `{n}`");
        }
    };
    check(
        r#"model = "onion""#,
        &["layout.model", "onion", "\"core-shell\"", "\"homogeneous\""],
    );
    check(
        r#"model = "core-shell"
core_radius = 1.0"#,
        &["layout.core_radius", "1", "[0, 1)"],
    );
    check(
        r#"model = "core-shell"
core_radius = 0.5
shel = { cohesion = 0.1 }"#,
        &["layout.shel", "\"shell\""],
    );
    check(
        r#"model = "core-shell"
core_radius = 0.5
shell = { cohesion = -0.1 }"#,
        &["layout.shell.cohesion", "-0.1"],
    );
    check(
        r#"model = "core-shell""#,
        &["layout.core_radius", "missing"],
    );
    check(
        r#"model = "core-shell"
core_radius = nan"#,
        &["layout.core_radius", "NaN"],
    );
}
