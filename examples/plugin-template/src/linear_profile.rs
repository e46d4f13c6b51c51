//! A body of N equal-thickness concentric layers whose bulk cohesion falls linearly from the
//! centre layer to the surface layer (a stepped radial cohesion profile).

use serde::{Deserialize, Serialize};
use talus::core::prelude::*;

/// N layers, layer k (1-based, innermost first) spanning (k−1)/N < r ≤ k/N, with cohesion
/// c_k = centre + (surface − centre)(k − 1)/(N − 1) (normalised by π ρ² G R²).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearProfile {
    /// Number of layers N (≥ 1).
    pub layers: u32,
    /// Cohesion of the innermost layer.
    pub centre_cohesion: f64,
    /// Cohesion of the outermost layer.
    pub surface_cohesion: f64,
}

#[typetag::serde(name = "linear-profile")]
impl BodyLayout for LinearProfile {
    fn regions(&self) -> Vec<Region> {
        let n = self.layers.max(1);
        (1..=n)
            .map(|k| {
                let t = if n == 1 {
                    0.0
                } else {
                    (k - 1) as f64 / (n - 1) as f64
                };
                Region {
                    name: format!("layer_{k}"),
                    inner_radius: (k - 1) as f64 / n as f64,
                    outer_radius: k as f64 / n as f64,
                    material: Material {
                        // both ends exact: (1 − t) c_centre + t c_surface
                        cohesion: (1.0 - t) * self.centre_cohesion + t * self.surface_cohesion,
                    },
                }
            })
            .collect()
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "linear-profile",
        summary: "N equal layers, cohesion linear from centre to surface (template)",
        params: &[
            ParamSpec { name: "layers", unit: "-", default: None, kind: ParamKind::integer(1, 64), description: "number of layers N" },
            ParamSpec { name: "centre_cohesion", unit: "pi rho^2 G R^2", default: None, kind: ParamKind::non_negative(), description: "cohesion of the innermost layer" },
            ParamSpec { name: "surface_cohesion", unit: "pi rho^2 G R^2", default: None, kind: ParamKind::non_negative(), description: "cohesion of the outermost layer" },
        ],
        example: "model = \"linear-profile\"\nlayers = 3\ncentre_cohesion = 0.5\nsurface_cohesion = 0.1",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_tile_the_body_and_follow_the_profile() {
        let l = LinearProfile {
            layers: 4,
            centre_cohesion: 0.4,
            surface_cohesion: 0.1,
        };
        let r = l.regions();
        assert_eq!(r.len(), 4);
        assert_eq!((r[0].inner_radius, r[3].outer_radius), (0.0, 1.0));
        let volume: f64 = r.iter().map(|g| g.volume_fraction()).sum();
        assert!((volume - 1.0).abs() < 1e-15);
        assert!((r[0].material.cohesion - 0.4).abs() < 1e-15);
        assert!((r[3].material.cohesion - 0.1).abs() < 1e-15);
        assert!((r[1].material.cohesion - 0.3).abs() < 1e-15);
    }
}
