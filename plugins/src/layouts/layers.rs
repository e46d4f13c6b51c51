//! N concentric layers, each with its own material: a radial cohesion profile in steps.

use serde::{Deserialize, Serialize};
use talus_core::layout::{BodyLayout, MATERIAL_PARAMS, Material, Region};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Concentric layers: layer k spans `radii[k-1] < r ≤ radii[k]` (normalised by the body
/// radius, with `radii[-1] = 0` and the last layer reaching the surface at 1).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "LayersTable", into = "LayersTable")]
pub struct Layers {
    radii: Vec<f64>,
    materials: Vec<Material>,
    names: Vec<String>,
}

/// The TOML form of [`Layers`], checked by `TryFrom`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayersTable {
    /// Outer radii of every layer but the outermost, strictly increasing in (0, 1).
    pub radii: Vec<f64>,
    /// One material per layer, innermost first (`radii.len() + 1` of them).
    pub materials: Vec<Material>,
    /// Region names, innermost first; empty (the default) names them `layer_1` … `layer_N`.
    #[serde(default)]
    pub names: Vec<String>,
}

impl TryFrom<LayersTable> for Layers {
    type Error = String;

    fn try_from(t: LayersTable) -> Result<Self, String> {
        let n = t.radii.len() + 1;
        if t.materials.len() != n {
            return Err(format!(
                "`materials` needs one table per layer: {n} for {} radii, got {}",
                t.radii.len(),
                t.materials.len()
            ));
        }
        let mut inner = 0.0;
        for (k, &r) in t.radii.iter().enumerate() {
            if !(r > inner && r < 1.0) {
                return Err(format!(
                    "`radii[{k}]` = {r}: radii must increase strictly inside (0, 1)"
                ));
            }
            inner = r;
        }
        let names = if t.names.is_empty() {
            (1..=n).map(|k| format!("layer_{k}")).collect()
        } else {
            t.names
        };
        if names.len() != n {
            return Err(format!("`names` needs {n} names, got {}", names.len()));
        }
        for (k, name) in names.iter().enumerate() {
            let ok =
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !ok || names[..k].contains(name) {
                return Err(format!(
                    "`names[{k}]` = \"{name}\": names must be distinct and made of letters, digits and _"
                ));
            }
        }
        Ok(Self {
            radii: t.radii,
            materials: t.materials,
            names,
        })
    }
}

impl From<Layers> for LayersTable {
    fn from(l: Layers) -> Self {
        Self {
            radii: l.radii,
            materials: l.materials,
            names: l.names,
        }
    }
}

#[typetag::serde(name = "layers")]
impl BodyLayout for Layers {
    fn regions(&self) -> Vec<Region> {
        let bounds: Vec<f64> = std::iter::once(0.0)
            .chain(self.radii.iter().copied())
            .chain(std::iter::once(1.0))
            .collect();
        (0..self.materials.len())
            .map(|k| Region {
                name: self.names[k].clone(),
                inner_radius: bounds[k],
                outer_radius: bounds[k + 1],
                material: self.materials[k].clone(),
            })
            .collect()
    }
}

static RADIUS: ParamKind = ParamKind::open(0.0, 1.0);
static MATERIAL: ParamKind = ParamKind::Table {
    params: MATERIAL_PARAMS,
};
static NAME: ParamKind = ParamKind::Text;

inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "layers",
        summary: "N concentric layers, each with its own material (a stepped radial cohesion profile)",
        params: &[
            ParamSpec {
                name: "radii",
                unit: "R",
                default: None,
                kind: ParamKind::List { item: &RADIUS, min_len: 0 },
                description: "outer radii of every layer but the outermost, increasing",
            },
            ParamSpec {
                name: "materials",
                unit: "",
                default: None,
                kind: ParamKind::List { item: &MATERIAL, min_len: 1 },
                description: "one material per layer, innermost first",
            },
            ParamSpec {
                name: "names",
                unit: "",
                default: Some("[]"),
                kind: ParamKind::List { item: &NAME, min_len: 0 },
                description: "region names, innermost first (letters, digits, _); empty: layer_1 ... layer_N",
            },
        ],
        example: r#"model = "layers"
radii = [0.4, 0.7]
materials = [{ cohesion = 0.5 }, { cohesion = 0.3 }, { cohesion = 0.1 }]
names = ["core", "mantle", "shell"]"#,
    }
}
