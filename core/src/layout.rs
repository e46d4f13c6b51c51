//! The body-layout extension point: how a body is divided into regions, each with its own
//! material.
//!
//! Lengths are normalised by the body radius (the outer surface is at 1), points are in the
//! body's frame with the centre of mass at the origin. A layout answers which region holds a
//! point ([`BodyLayout::region_at`]). A **concentric** layout (the default) is one whose regions
//! are the spherical shells their radii describe: the sphere's closed forms (HSS15) judge it,
//! and the DEM measures its region stresses over those shells. A layout that is not concentric
//! (an off-centre core, boulders) says so ([`BodyLayout::concentric`]): the analysis then uses
//! the finite elements, regions by element, and the DEM measures each region over its own
//! grains.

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

/// One region of a body. In a concentric layout it is the spherical shell
/// `inner_radius <= r <= outer_radius`; in one that is not, the radii are the region's radial
/// extent (the nearest and farthest distance of its points from the centre), for information.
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
    /// Volume fraction of the sphere this region occupies, if it is the concentric shell its
    /// radii describe (see [`volume_fractions`] for any layout).
    pub fn volume_fraction(&self) -> f64 {
        self.outer_radius.powi(3) - self.inner_radius.powi(3)
    }
}

/// A division of a body into regions.
#[typetag::serde(tag = "model")]
pub trait BodyLayout: Send + Sync + Debug {
    /// The regions. A concentric layout lists them innermost first, contiguous from 0 to 1,
    /// none empty; any layout names each region once.
    fn regions(&self) -> Vec<Region>;

    /// Whether the regions are the concentric spherical shells their radii describe (the
    /// default). A layout that overrides [`BodyLayout::region_at`] with anything else must
    /// return `false`.
    fn concentric(&self) -> bool {
        true
    }

    /// Index into [`BodyLayout::regions`] of the region holding the normalised point `x`
    /// (body frame, centre of mass at the origin, body radius 1; a point beyond the surface
    /// belongs to the region it would reach first going inwards). The default is the
    /// concentric rule, [`BodyLayout::region_index`] of `|x|`.
    fn region_at(&self, x: [f64; 3]) -> usize {
        self.region_index((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt())
    }

    /// Checks across parameters beyond the registry's ranges (e.g. an inclusion that must lie
    /// inside the body); `Err` is a message for the user.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    /// Override the core radius (for command-line overrides). Layouts without a core reject it.
    fn set_core_radius(&mut self, _core_radius: f64) -> Result<(), String> {
        Err("this layout has no core".into())
    }

    /// Index into [`BodyLayout::regions`] of the concentric region holding normalised radius
    /// `r` (a radius on a boundary belongs to the inner region; beyond 1 it is the outermost).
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

impl crate::registry::PluginChecks for dyn BodyLayout {
    fn plugin_checks(&self) -> Result<(), String> {
        self.validate()?;
        check_regions(self)
    }
}

/// Quasi-random points [`volume_fractions`] and [`check_regions`] sample a layout that is not
/// concentric with (a Halton sequence over the cube, those inside the ball kept: about 4.6 ×
/// 10⁵ points; fractions good to better than 10⁻³ of the body, as tested on a half-ball and
/// an off-centre ball).
pub const VOLUME_SAMPLES: usize = 1 << 20;

/// The fraction of the unit ball each region of `layout` fills: in closed form for a
/// concentric layout, else counted at [`VOLUME_SAMPLES`] quasi-random points of the cube
/// that lie in the ball (deterministic).
pub fn volume_fractions(layout: &dyn BodyLayout) -> Vec<f64> {
    let regions = layout.regions();
    if layout.concentric() {
        return regions.iter().map(Region::volume_fraction).collect();
    }
    let mut counts = vec![0usize; regions.len()];
    let mut inside = 0usize;
    for_each_sample_point(|x| {
        let k = layout.region_at(x);
        if let Some(c) = counts.get_mut(k) {
            *c += 1;
        }
        inside += 1;
    });
    counts.iter().map(|&c| c as f64 / inside as f64).collect()
}

/// Call `f` at each of the first [`VOLUME_SAMPLES`] points of the Halton sequence in bases
/// 2, 3 and 5, mapped to [-1, 1]³, that lie inside the unit ball.
fn for_each_sample_point(mut f: impl FnMut([f64; 3])) {
    fn radical_inverse(mut i: usize, base: usize) -> f64 {
        let (mut x, mut scale) = (0.0, 1.0 / base as f64);
        while i > 0 {
            x += (i % base) as f64 * scale;
            i /= base;
            scale /= base as f64;
        }
        x
    }
    for i in 1..=VOLUME_SAMPLES {
        let x = [2, 3, 5].map(|b| 2.0 * radical_inverse(i, b) - 1.0);
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] < 1.0 {
            f(x);
        }
    }
}

/// The checks every layout must pass, whatever its kind: at least one region, names unique
/// and non-empty; a concentric layout's radii contiguous from 0 to 1, none empty; every region
/// of one that is not concentric holding part of the body, and `region_at` answering only
/// indices of its regions.
pub fn check_regions(layout: &dyn BodyLayout) -> Result<(), String> {
    let regions = layout.regions();
    if regions.is_empty() {
        return Err("the layout has no region".into());
    }
    for (k, g) in regions.iter().enumerate() {
        if g.name.is_empty() {
            return Err(format!("region {k} has an empty name"));
        }
        if regions[..k].iter().any(|h| h.name == g.name) {
            return Err(format!(
                "two regions are named \"{}\"; names key the outputs and must differ",
                g.name
            ));
        }
    }
    if layout.concentric() {
        return check_concentric(&regions);
    }
    let mut counts = vec![0usize; regions.len()];
    let mut stray = None;
    for_each_sample_point(|x| match counts.get_mut(layout.region_at(x)) {
        Some(c) => *c += 1,
        None => stray = Some(x),
    });
    if let Some(x) = stray {
        return Err(format!(
            "region_at({x:?}) names region {} of a layout with {} regions",
            layout.region_at(x),
            regions.len()
        ));
    }
    if let Some(k) = counts.iter().position(|&c| c == 0) {
        return Err(format!(
            "region \"{}\" holds none of {VOLUME_SAMPLES} sample points of the body: make it \
             larger or remove it",
            regions[k].name
        ));
    }
    Ok(())
}

fn check_concentric(regions: &[Region]) -> Result<(), String> {
    let mut inner = 0.0;
    for g in regions {
        if g.inner_radius != inner || g.outer_radius <= g.inner_radius {
            return Err(format!(
                "region \"{}\" spans radii {} to {}: the regions of a concentric layout run \
                 innermost first, each from where the last ended ({inner}) outwards, none empty",
                g.name, g.inner_radius, g.outer_radius
            ));
        }
        inner = g.outer_radius;
    }
    if inner != 1.0 {
        return Err(format!(
            "the outermost region ends at radius {inner}, not at the surface (1)"
        ));
    }
    Ok(())
}
