//! The registry must know every shipped plugin, once, and each descriptor must match what
//! `typetag` actually deserialises.

use talus_core::config::build_plugin;
use talus_core::dem::contact::{
    CohesionModel, DampingModel, NormalModel, RollingModel, TangentialModel,
};
use talus_core::dem::field::Field;
use talus_core::experiment::protocol::SpinProtocol;
use talus_core::layout::BodyLayout;
use talus_core::registry::{self, Category, ParamKind, ParamSpec, PluginDescriptor};
use talus_core::registry_check;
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
        ["core-shell", "homogeneous", "layers", "offset-core"]
    );
}

#[test]
fn the_registry_checks_itself_clean() {
    let problems = registry_check::problems();
    assert!(problems.is_empty(), "{problems:#?}");
}

/// A descriptor that disagrees with its plugin is caught, each way it can disagree.
#[test]
fn the_self_check_finds_descriptors_that_disagree_with_their_plugins() {
    let problems = |d: &PluginDescriptor| registry_check::descriptor_problems(d).join("\n");
    // a descriptor with no typetag registration behind it
    let ghost = PluginDescriptor {
        category: Category::ContactNormal,
        name: "ghost",
        summary: "",
        params: &[],
        example: "model = \"ghost\"",
    };
    assert!(
        problems(&ghost).contains("no typetag registration"),
        "{}",
        problems(&ghost)
    );
    // hertz documented with a default stiffness that the struct does not have
    static DEFAULTED: [ParamSpec; 1] = [ParamSpec {
        name: "stiffness",
        unit: "",
        default: Some("1.0"),
        kind: ParamKind::positive(),
        description: "",
    }];
    let defaulted = PluginDescriptor {
        category: Category::ContactNormal,
        name: "hertz",
        summary: "",
        params: &DEFAULTED,
        example: "model = \"hertz\"\nstiffness = 2.0",
    };
    let p = problems(&defaulted);
    assert!(
        p.contains("leaving it out fails") && p.contains("stiffness"),
        "{p}"
    );
    // linear-spring's descriptor forgetting a field of the struct
    static PARTIAL: [ParamSpec; 0] = [];
    let partial = PluginDescriptor {
        category: Category::ContactTangential,
        name: "linear-spring",
        summary: "",
        params: &PARTIAL,
        example: "model = \"linear-spring\"",
    };
    let p = problems(&partial);
    assert!(
        p.contains("does not deserialise") || p.contains("fails its own descriptor"),
        "{p}"
    );
    // an example that is not even TOML
    let broken = PluginDescriptor {
        example: "model = ",
        ..ghost
    };
    assert!(problems(&broken).contains("not TOML"));
}

/// A criterion registered with typetag only (its descriptor forgotten).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Undocumented {}

#[typetag::serde(name = "undocumented")]
impl YieldCriterion for Undocumented {
    fn label(&self) -> String {
        "undocumented".into()
    }
    fn yield_function(&self, _: &talus_core::stress::PrincipalStresses, _: f64, c: f64) -> f64 {
        -c
    }
}

#[test]
fn a_type_known_to_typetag_without_descriptor_is_named_as_such() {
    // mohr-coulomb exists as a yield criterion, not as a layout: plain "unknown"
    let v = toml::Value::Table("model = \"mohr-coulomb\"".parse().unwrap());
    let err = build_plugin::<dyn BodyLayout>(Category::BodyLayout, &v, "layout").unwrap_err();
    assert!(!err.message.contains("PluginDescriptor"), "{err}");
    assert!(registry_check::typetag_knows(
        Category::YieldCriterion,
        "mohr-coulomb"
    ));
    assert!(!registry_check::typetag_knows(
        Category::YieldCriterion,
        "tresca"
    ));
    // a forgotten descriptor is named as the cause
    let v = toml::Value::Table("model = \"undocumented\"".parse().unwrap());
    let err =
        build_plugin::<dyn YieldCriterion>(Category::YieldCriterion, &v, "criterion").unwrap_err();
    assert!(
        err.message.contains("no PluginDescriptor names it"),
        "{err}"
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
            Category::Shape => roundtrip!(dyn talus_core::shape::Shape),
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
