//! The plugin registry.
//!
//! Every plugin (a yield criterion, a body layout, a contact sub-model…) submits one
//! [`PluginDescriptor`] with [`inventory::submit!`]. The descriptor tells users what the plugin
//! is and which parameters it takes (units, defaults, ranges); the config plumbing
//! ([`crate::config`]) uses it to validate a TOML table before the table is handed to `typetag`,
//! so that errors name the key path, the bad value and what is allowed.
//!
//! A user's own crate registers plugins the same way, without touching talus. Note that a
//! plugin crate must be *linked* for its registrations to exist: a binary that never names the
//! crate gets none of them; `use my_plugins as _;` is enough.

use serde::Serialize;
use std::fmt;

/// The kind of extension point a plugin fills.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Category {
    /// A yield criterion ([`crate::yield_criterion::YieldCriterion`]).
    YieldCriterion,
    /// A body layout ([`crate::layout::BodyLayout`]).
    BodyLayout,
    /// The `normal` slot of a contact law ([`crate::dem::contact::NormalModel`]).
    ContactNormal,
    /// The `damping` slot ([`crate::dem::contact::DampingModel`]).
    ContactDamping,
    /// The `cohesion` slot ([`crate::dem::contact::CohesionModel`]).
    ContactCohesion,
    /// The `tangential` slot ([`crate::dem::contact::TangentialModel`]).
    ContactTangential,
    /// The `rolling` slot ([`crate::dem::contact::RollingModel`]).
    ContactRolling,
    /// An external field or self-gravity ([`crate::dem::field::Field`]).
    Field,
    /// A spin-up protocol ([`crate::experiment::protocol::SpinProtocol`]).
    SpinProtocol,
    /// A body shape for limit analysis ([`crate::shape::Shape`]).
    Shape,
}

impl Category {
    /// Every category, in display order.
    pub const ALL: &'static [Category] = &[
        Category::YieldCriterion,
        Category::BodyLayout,
        Category::ContactNormal,
        Category::ContactDamping,
        Category::ContactCohesion,
        Category::ContactTangential,
        Category::ContactRolling,
        Category::Field,
        Category::SpinProtocol,
        Category::Shape,
    ];

    /// The kebab-case name used in listings and messages.
    pub fn key(self) -> &'static str {
        match self {
            Category::YieldCriterion => "yield-criterion",
            Category::BodyLayout => "body-layout",
            Category::ContactNormal => "contact-normal",
            Category::ContactDamping => "contact-damping",
            Category::ContactCohesion => "contact-cohesion",
            Category::ContactTangential => "contact-tangential",
            Category::ContactRolling => "contact-rolling",
            Category::Field => "field",
            Category::SpinProtocol => "spin-protocol",
            Category::Shape => "shape",
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// The candidate nearest to `name` by edit distance (Levenshtein, case-insensitive), if it is
/// close enough to be a likely typo: at most 1 edit for names up to 4 characters, a third of
/// the length beyond.
pub fn nearest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .iter()
        .map(|c| (edit_distance(&name.to_lowercase(), &c.to_lowercase()), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// ` (did you mean "x"?)` for the nearest of `candidates`, or nothing.
pub fn did_you_mean(name: &str, candidates: &[&str]) -> String {
    nearest(name, candidates)
        .map(|c| format!(" (did you mean \"{c}\"?)"))
        .unwrap_or_default()
}

/// The categories other than `category` that register a plugin called `name`.
pub fn other_categories(category: Category, name: &str) -> Vec<Category> {
    Category::ALL
        .iter()
        .copied()
        .filter(|&c| c != category && find(c, name).is_some())
        .collect()
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != cb));
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// Checks a built plugin runs on itself beyond what its descriptor's ranges say (rules across
/// parameters, e.g. a direction that must not be zero). Every category's trait object
/// implements it by forwarding to that trait's own `validate`, and
/// [`crate::config::build_plugin`] calls it on everything it builds, so no entry point (a config
/// table, a `--criterion` option, a study file) can skip it. `Err` is a message for the user; the
/// caller adds the key.
pub trait PluginChecks {
    /// `Ok` when the plugin's parameters make sense together.
    fn plugin_checks(&self) -> Result<(), String> {
        Ok(())
    }
}

/// The type and allowed values of one plugin parameter.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum ParamKind {
    /// A finite real number in an interval.
    Number {
        /// Lower end of the interval.
        min: f64,
        /// Upper end of the interval.
        max: f64,
        /// Whether `min` itself is allowed.
        min_inclusive: bool,
        /// Whether `max` itself is allowed.
        max_inclusive: bool,
    },
    /// A whole number (a TOML integer) in the closed interval [min, max].
    Integer {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// One string out of a fixed list.
    Choice {
        /// The allowed strings.
        allowed: &'static [&'static str],
    },
    /// A boolean.
    Bool,
    /// Any string (e.g. a name).
    Text,
    /// Three finite numbers `[x, y, z]`.
    Vector3,
    /// A nested table with its own parameters (e.g. the material of a region).
    Table {
        /// The parameters of the nested table.
        params: &'static [ParamSpec],
    },
    /// An array whose every item is of one kind (e.g. the radii of a layered body).
    List {
        /// The kind of every item.
        item: &'static ParamKind,
        /// The fewest items allowed.
        min_len: usize,
    },
}

impl ParamKind {
    /// A closed interval [min, max].
    pub const fn closed(min: f64, max: f64) -> Self {
        ParamKind::Number {
            min,
            max,
            min_inclusive: true,
            max_inclusive: true,
        }
    }

    /// A whole number in [min, max] (a count: steps, grains, an order).
    pub const fn integer(min: i64, max: i64) -> Self {
        ParamKind::Integer { min, max }
    }

    /// A half-open interval [min, max).
    pub const fn closed_open(min: f64, max: f64) -> Self {
        ParamKind::Number {
            min,
            max,
            min_inclusive: true,
            max_inclusive: false,
        }
    }

    /// An open interval (min, max).
    pub const fn open(min: f64, max: f64) -> Self {
        ParamKind::Number {
            min,
            max,
            min_inclusive: false,
            max_inclusive: false,
        }
    }

    /// Any value >= 0.
    pub const fn non_negative() -> Self {
        Self::closed_open(0.0, f64::INFINITY)
    }

    /// Any value > 0.
    pub const fn positive() -> Self {
        Self::open(0.0, f64::INFINITY)
    }

    /// Whether a number lies in the interval (always false for non-number kinds).
    pub fn admits(&self, x: f64) -> bool {
        match *self {
            ParamKind::Number {
                min,
                max,
                min_inclusive,
                max_inclusive,
            } => {
                x.is_finite()
                    && (if min_inclusive { x >= min } else { x > min })
                    && (if max_inclusive { x <= max } else { x < max })
            }
            ParamKind::Integer { min, max } => {
                x.fract() == 0.0 && x >= min as f64 && x <= max as f64
            }
            _ => false,
        }
    }
}

impl fmt::Display for ParamKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamKind::Number {
                min,
                max,
                min_inclusive,
                max_inclusive,
            } => {
                let lo = if *min_inclusive { '[' } else { '(' };
                let hi = if *max_inclusive { ']' } else { ')' };
                let fmt_end = |x: f64| {
                    if x.is_infinite() {
                        if x > 0.0 { "inf".into() } else { "-inf".into() }
                    } else {
                        format!("{x}")
                    }
                };
                write!(
                    f,
                    "a finite number in {lo}{}, {}{hi}",
                    fmt_end(*min),
                    fmt_end(*max)
                )
            }
            ParamKind::Integer { min, max } => {
                write!(
                    f,
                    "a whole number in [{min}, {max}] (an integer, e.g. {min})"
                )
            }
            ParamKind::Choice { allowed } => write!(f, "one of {}", quote_list(allowed)),
            ParamKind::Bool => f.write_str("true or false"),
            ParamKind::Text => f.write_str("a string"),
            ParamKind::Vector3 => f.write_str("an array of three finite numbers [x, y, z]"),
            ParamKind::Table { params } => {
                let names: Vec<&str> = params.iter().map(|p| p.name).collect();
                write!(f, "a table with keys {}", quote_list(&names))
            }
            ParamKind::List { item, min_len } => {
                write!(f, "an array of at least {min_len} item(s), each {item}")
            }
        }
    }
}

/// `"a", "b", "c"` for messages.
pub fn quote_list(items: &[&str]) -> String {
    items
        .iter()
        .map(|s| format!("\"{s}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One parameter of a plugin.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ParamSpec {
    /// The TOML key.
    pub name: &'static str,
    /// Physical unit, or `"-"` for dimensionless values and `""` for non-numbers.
    pub unit: &'static str,
    /// Default as written in TOML; `None` means the key is required.
    pub default: Option<&'static str>,
    /// Type and allowed values.
    pub kind: ParamKind,
    /// One sentence on what the parameter does.
    pub description: &'static str,
}

/// What a plugin tells the registry about itself.
#[derive(Debug, Serialize)]
pub struct PluginDescriptor {
    /// The extension point it fills.
    pub category: Category,
    /// Its name, as written after `model =` in TOML.
    pub name: &'static str,
    /// A one-line summary.
    pub summary: &'static str,
    /// Its parameters.
    pub params: &'static [ParamSpec],
    /// An example TOML table (inline-table body, e.g. `model = "mohr-coulomb"`).
    pub example: &'static str,
}

inventory::collect!(PluginDescriptor);

/// Every registered plugin, sorted by category then name.
pub fn all() -> Vec<&'static PluginDescriptor> {
    let mut v: Vec<_> = inventory::iter::<PluginDescriptor>.into_iter().collect();
    v.sort_by_key(|d| (d.category, d.name));
    v
}

/// The plugins of one category, sorted by name.
pub fn of(category: Category) -> Vec<&'static PluginDescriptor> {
    all()
        .into_iter()
        .filter(|d| d.category == category)
        .collect()
}

/// The names of the plugins of one category, sorted.
pub fn names(category: Category) -> Vec<&'static str> {
    of(category).into_iter().map(|d| d.name).collect()
}

/// The plugin of a category with a given name.
pub fn find(category: Category, name: &str) -> Option<&'static PluginDescriptor> {
    inventory::iter::<PluginDescriptor>
        .into_iter()
        .find(|d| d.category == category && d.name == name)
}

/// Names registered more than once within a category (should be empty; a test guards it).
pub fn duplicate_names() -> Vec<(Category, &'static str)> {
    let all = all();
    let mut dups: Vec<_> = all
        .windows(2)
        .filter(|w| w[0].category == w[1].category && w[0].name == w[1].name)
        .map(|w| (w[0].category, w[0].name))
        .collect();
    dups.dedup();
    dups
}

#[cfg(test)]
mod nearest_tests {
    use super::*;

    #[test]
    fn a_typo_finds_its_name_and_a_stranger_finds_none() {
        let names = ["mohr-coulomb", "drucker-prager", "hertz"];
        assert_eq!(nearest("mohr-columb", &names), Some("mohr-coulomb"));
        assert_eq!(nearest("Hertz", &names), Some("hertz"));
        assert_eq!(nearest("hetz", &names), Some("hertz"));
        assert_eq!(nearest("jkr", &names), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
