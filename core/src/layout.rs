//! The body-layout extension point: how a body is divided into concentric regions, each with
//! its own material.
//!
//! Radii are normalised by the body radius (the outer surface is at 1). The analytic model uses
//! the regions directly; the DEM assigns grains to regions by their distance from the centre of
//! mass.

use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// Bulk material properties of a region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Bulk cohesion, normalised by π ρ² G R² (ρ bulk density, R body radius). Default 0.
    #[serde(default)]
    pub cohesion: f64,
}

/// One concentric region of a body: the spherical shell `inner_radius <= r <= outer_radius`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// Region name, used as a key in outputs (`core`, `shell`, `body`).
    pub name: String,
    /// Inner radius, normalised by the body radius (0 for a solid core).
    pub inner_radius: f64,
    /// Outer radius, normalised by the body radius.
    pub outer_radius: f64,
    /// The region's material.
    pub material: Material,
}

impl Region {
    /// Volume fraction of the body this region occupies.
    pub fn volume_fraction(&self) -> f64 {
        self.outer_radius.powi(3) - self.inner_radius.powi(3)
    }
}

/// A division of a spherical body into concentric regions.
#[typetag::serde(tag = "model")]
pub trait BodyLayout: Send + Sync + Debug {
    /// The regions, innermost first, contiguous from 0 to 1, none empty.
    fn regions(&self) -> Vec<Region>;

    /// Override the core radius (for command-line overrides). Layouts without a core reject it.
    fn set_core_radius(&mut self, _core_radius: f64) -> Result<(), String> {
        Err("this layout has no core".into())
    }

    /// Index into [`BodyLayout::regions`] of the region holding normalised radius `r`
    /// (a radius on a boundary belongs to the inner region; beyond 1 it is the outermost).
    fn region_index(&self, r: f64) -> usize {
        let regions = self.regions();
        regions
            .iter()
            .position(|g| r <= g.outer_radius)
            .unwrap_or(regions.len() - 1)
    }
}

/// Registry parameters of a [`Material`] table, for layout plugins' descriptors.
pub const MATERIAL_PARAMS: &[crate::registry::ParamSpec] = &[crate::registry::ParamSpec {
    name: "cohesion",
    unit: "π ρ² G R²",
    default: Some("0.0"),
    kind: crate::registry::ParamKind::non_negative(),
    description: "bulk cohesion of the region, normalised",
}];
