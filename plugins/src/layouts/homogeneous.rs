//! One region, `body`, filling the whole sphere.

use serde::{Deserialize, Serialize};
use talus_core::layout::{BodyLayout, MATERIAL_PARAMS, Material, Region};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// A homogeneous body: one region `body` from the centre to the surface.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Homogeneous {
    /// The material of the whole body.
    #[serde(default = "default_material")]
    pub body: Material,
}

fn default_material() -> Material {
    Material { cohesion: 0.0 }
}

#[typetag::serde(name = "homogeneous")]
impl BodyLayout for Homogeneous {
    fn regions(&self) -> Vec<Region> {
        vec![Region {
            name: "body".into(),
            inner_radius: 0.0,
            outer_radius: 1.0,
            material: self.body.clone(),
        }]
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "homogeneous",
        summary: "one region `body` filling the sphere",
        params: &[ParamSpec {
            name: "body",
            unit: "",
            default: Some("{ cohesion = 0.0 }"),
            kind: ParamKind::Table { params: MATERIAL_PARAMS },
            description: "material of the whole body",
        }],
        example: r#"model = "homogeneous"
body = { cohesion = 0.1 }"#,
    }
}
