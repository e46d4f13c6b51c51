//! The homogeneous triaxial ellipsoid x²/a² + y²/b² + z²/c² ≤ 1, spinning about +z: its
//! self-gravity (Chandrasekhar's coefficients) and volume-averaged stress in closed form
//! ([`talus_core::shape`]). Lengths are rescaled to the radius of the sphere of equal volume.

use serde::{Deserialize, Serialize};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};
use talus_core::shape::{Shape, equal_volume_axes};

/// Semi-axes along x, y, z (any unit: only their ratios matter).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ellipsoid {
    /// [a, b, c], each > 0.
    pub axes: [f64; 3],
}

#[typetag::serde(name = "ellipsoid")]
impl Shape for Ellipsoid {
    fn label(&self) -> String {
        let [a, b, c] = self.axes.map(|x| x / self.axes[0]);
        format!("ellipsoid {a:.3}:{b:.3}:{c:.3}")
    }

    fn ellipsoid_axes(&self) -> Option<[f64; 3]> {
        Some(equal_volume_axes(self.axes))
    }

    fn validate(&self) -> Result<(), String> {
        let [a, b, c] = self.axes;
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        if !(lo > 0.0 && hi.is_finite()) {
            return Err(format!(
                "axes [{a:?}, {b:?}, {c:?}] must be positive and finite"
            ));
        }
        let volume = a * b * c;
        if !(volume.is_normal() && (1e-100..=1e100).contains(&volume)) {
            return Err(format!(
                "axes [{a:?}, {b:?}, {c:?}] are out of range: their product {volume:e} must lie in \
                 [1e-100, 1e100]; only their ratios matter, so give them near 1 (e.g. [1.0, \
                 0.8, 0.7])"
            ));
        }
        if hi / lo > 1.0e3 {
            return Err(format!(
                "axes [{a:?}, {b:?}, {c:?}] are degenerate (ratio {:.3e} > 1000)",
                hi / lo
            ));
        }
        Ok(())
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Shape,
        name: "ellipsoid",
        summary: "homogeneous triaxial ellipsoid, semi-axes along x, y, z, spin about +z (closed-form gravity and averaged stress)",
        params: &[ParamSpec { name: "axes", unit: "-", default: None, kind: ParamKind::Vector3, description: "semi-axes [a, b, c] along x, y, z (only ratios matter; R = (abc)^(1/3))" }],
        example: "model = \"ellipsoid\"\naxes = [1.0, 0.8, 0.7]",
    }
}
