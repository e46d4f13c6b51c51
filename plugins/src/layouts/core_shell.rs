//! A concentric core (r ≤ R_b) under a shell (R_b < r ≤ 1), HSS15's test body.

use serde::{Deserialize, Serialize};
use talus_core::layout::{BodyLayout, MATERIAL_PARAMS, Material, Region};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// Core + shell. With `core_radius = 0` the body has only the shell region.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoreShell {
    /// Core radius R_b as a fraction of the body radius, in [0, 1).
    pub core_radius: f64,
    /// Material of the core.
    #[serde(default = "default_core")]
    pub core: Material,
    /// Material of the shell.
    #[serde(default = "default_shell")]
    pub shell: Material,
}

fn default_core() -> Material {
    Material { cohesion: 0.5 }
}

fn default_shell() -> Material {
    Material { cohesion: 0.1 }
}

impl CoreShell {
    /// A core-shell layout with HSS15's materials (core 0.5, shell 0.1).
    pub fn new(core_radius: f64) -> Self {
        Self {
            core_radius,
            core: default_core(),
            shell: default_shell(),
        }
    }
}

#[typetag::serde(name = "core-shell")]
impl BodyLayout for CoreShell {
    fn regions(&self) -> Vec<Region> {
        let shell = Region {
            name: "shell".into(),
            inner_radius: self.core_radius,
            outer_radius: 1.0,
            material: self.shell.clone(),
        };
        if self.core_radius > 0.0 {
            let core = Region {
                name: "core".into(),
                inner_radius: 0.0,
                outer_radius: self.core_radius,
                material: self.core.clone(),
            };
            vec![core, shell]
        } else {
            vec![shell]
        }
    }

    fn set_core_radius(&mut self, core_radius: f64) -> Result<(), String> {
        if !(0.0..1.0).contains(&core_radius) {
            return Err(format!("core radius must lie in [0, 1), got {core_radius}"));
        }
        self.core_radius = core_radius;
        Ok(())
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "core-shell",
        summary: "a concentric core (r <= core_radius) under a shell, each with its own material",
        params: &[
            ParamSpec {
                name: "core_radius",
                unit: "R",
                default: None,
                kind: ParamKind::closed_open(0.0, 1.0),
                description: "core radius as a fraction of the body radius (0: no core)",
            },
            ParamSpec {
                name: "core",
                unit: "",
                default: Some("{ cohesion = 0.5 }"),
                kind: ParamKind::Table { params: MATERIAL_PARAMS },
                description: "material of the core",
            },
            ParamSpec {
                name: "shell",
                unit: "",
                default: Some("{ cohesion = 0.1 }"),
                kind: ParamKind::Table { params: MATERIAL_PARAMS },
                description: "material of the shell",
            },
        ],
        example: r#"model = "core-shell"
core_radius = 0.5
core = { cohesion = 0.5 }
shell = { cohesion = 0.1 }"#,
    }
}
