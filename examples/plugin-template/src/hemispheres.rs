//! A body whose two hemispheres, split by a plane through the centre, are of different
//! materials (a contact binary's two lobes merged, a body resurfaced on one side): a layout
//! that is not concentric, so talus measures its regions over their own grains and judges them
//! by finite elements.

use serde::{Deserialize, Serialize};
use talus::core::prelude::*;

/// Region `north` holds the points with x · n > 0 (n the unit `axis`), `south` the rest.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hemispheres {
    /// The normal of the dividing plane, body frame (any non-zero length).
    pub axis: [f64; 3],
    /// Bulk cohesion of the `north` hemisphere (normalised by π ρ² G R²).
    pub north_cohesion: f64,
    /// Bulk cohesion of the `south` hemisphere.
    pub south_cohesion: f64,
}

#[typetag::serde(name = "hemispheres")]
impl BodyLayout for Hemispheres {
    fn regions(&self) -> Vec<Region> {
        let half = |name: &str, cohesion: f64| Region {
            name: name.into(),
            inner_radius: 0.0,
            outer_radius: 1.0,
            material: Material { cohesion },
        };
        vec![
            half("north", self.north_cohesion),
            half("south", self.south_cohesion),
        ]
    }

    fn concentric(&self) -> bool {
        false
    }

    fn region_at(&self, x: [f64; 3]) -> usize {
        let n = self.axis;
        usize::from(x[0] * n[0] + x[1] * n[1] + x[2] * n[2] <= 0.0)
    }

    fn validate(&self) -> Result<(), String> {
        if self.axis.iter().all(|&a| a == 0.0) {
            return Err("`axis` is [0, 0, 0]: the dividing plane needs a normal".into());
        }
        Ok(())
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "hemispheres",
        summary: "two hemispheres of different materials, split by a plane through the centre (template)",
        params: &[
            ParamSpec { name: "axis", unit: "-", default: None, kind: ParamKind::Vector3, description: "normal of the dividing plane; `north` lies on its side" },
            ParamSpec { name: "north_cohesion", unit: "pi rho^2 G R^2", default: None, kind: ParamKind::non_negative(), description: "cohesion of the north hemisphere" },
            ParamSpec { name: "south_cohesion", unit: "pi rho^2 G R^2", default: None, kind: ParamKind::non_negative(), description: "cohesion of the south hemisphere" },
        ],
        example: "model = \"hemispheres\"\naxis = [0.0, 0.0, 1.0]\nnorth_cohesion = 0.3\nsouth_cohesion = 0.1",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_hemisphere_is_half_the_body() {
        let l = Hemispheres {
            axis: [1.0, 1.0, 0.0],
            north_cohesion: 0.3,
            south_cohesion: 0.1,
        };
        let f = talus::core::layout::volume_fractions(&l);
        assert!((f[0] - 0.5).abs() < 1e-3, "{f:?}");
        assert_eq!(l.region_at([0.5, 0.1, 0.0]), 0);
        assert_eq!(l.region_at([-0.5, 0.1, 0.0]), 1);
        assert!(
            Hemispheres {
                axis: [0.0; 3],
                ..l
            }
            .validate()
            .is_err()
        );
    }
}
