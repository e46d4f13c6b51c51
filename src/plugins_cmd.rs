//! `talus plugins`: list the registry.

use talus_core::registry::{self, Category, ParamKind};

/// The registry as JSON: an array of descriptors.
pub fn plugins_json() -> String {
    serde_json::to_string_pretty(&registry::all()).expect("descriptors serialise")
}

/// The registry as text, grouped by category.
pub fn plugins_text() -> String {
    let mut s = String::new();
    for &cat in Category::ALL {
        s += &format!("{cat}:\n");
        for d in registry::of(cat) {
            s += &format!("  {:<16} {}\n", d.name, d.summary);
            for p in d.params {
                let default = p
                    .default
                    .map(|d| format!(" (default {d})"))
                    .unwrap_or(" (required)".into());
                let unit = if p.unit.is_empty() || matches!(p.kind, ParamKind::Table { .. }) {
                    String::new()
                } else {
                    format!(" [{}]", p.unit)
                };
                s += &format!(
                    "      {}{unit}: {}{default}; {}\n",
                    p.name, p.kind, p.description
                );
            }
            s += &format!("      example: {}\n", d.example.replace('\n', "; "));
        }
    }
    s
}
