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

/// The registry as the Markdown reference of `docs/plugins.md`: per category a table of its
/// models, then per model its parameters (unit, allowed values, default, meaning) and an
/// example table.
pub fn plugins_markdown() -> String {
    let cell = |t: &str| t.replace('|', "\\|").replace('\n', " ");
    let mut s = String::from("## Reference\n");
    for &cat in Category::ALL {
        let models = registry::of(cat);
        if models.is_empty() {
            continue;
        }
        s += &format!("\n### {cat}\n");
        for d in models {
            s += &format!("\n#### `{}`\n\n{}\n", d.name, cell(d.summary));
            if !d.params.is_empty() {
                s +=
                    "\n| parameter | unit | allowed | default | meaning |\n|---|---|---|---|---|\n";
                for p in d.params {
                    s += &format!(
                        "| `{}` | {} | {} | {} | {} |\n",
                        p.name,
                        cell(p.unit),
                        cell(&p.kind.to_string()),
                        p.default
                            .map_or("required".into(), |d| format!("`{}`", cell(d))),
                        cell(p.description)
                    );
                }
            }
            s += &format!("\n```toml\n{}\n```\n", d.example);
        }
    }
    s
}
