//! The sphere: the shape of HSS15's analysis, the ellipsoid with equal axes.

use serde::{Deserialize, Serialize};
use talus_core::registry::{Category, PluginDescriptor};
use talus_core::shape::Shape;

/// A sphere of radius R (the unit of length).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {}

#[typetag::serde(name = "sphere")]
impl Shape for Sphere {
    fn label(&self) -> String {
        "sphere".into()
    }

    fn ellipsoid_axes(&self) -> Option<[f64; 3]> {
        Some([1.0; 3])
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Shape,
        name: "sphere",
        summary: "the sphere of radius R",
        params: &[],
        example: "model = \"sphere\"",
    }
}
