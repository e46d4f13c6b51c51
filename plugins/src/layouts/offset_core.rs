//! A spherical core whose centre need not be the body's, under a shell: the simplest interior
//! that is not concentric (a denser or stronger fragment settled off-centre).

use serde::{Deserialize, Serialize};
use talus_core::layout::{BodyLayout, MATERIAL_PARAMS, Material, Region};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// A ball of radius `core_radius` centred at `centre` (both normalised by the body radius,
/// body frame with the centre of mass at the origin), the rest of the body its shell. With
/// `centre = [0, 0, 0]` it is concentric and equals `core-shell`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffsetCore {
    /// Core radius as a fraction of the body radius, in (0, 1).
    pub core_radius: f64,
    /// The core's centre, normalised by the body radius.
    pub centre: [f64; 3],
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

impl OffsetCore {
    /// Distance of the core's centre from the body's (normalised).
    fn offset(&self) -> f64 {
        let c = self.centre;
        (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    }
}

#[typetag::serde(name = "offset-core")]
impl BodyLayout for OffsetCore {
    fn regions(&self) -> Vec<Region> {
        let d = self.offset();
        let core = Region {
            name: "core".into(),
            inner_radius: (d - self.core_radius).max(0.0),
            outer_radius: d + self.core_radius,
            material: self.core.clone(),
        };
        let shell = Region {
            name: "shell".into(),
            inner_radius: if d == 0.0 { self.core_radius } else { 0.0 },
            outer_radius: 1.0,
            material: self.shell.clone(),
        };
        vec![core, shell]
    }

    fn concentric(&self) -> bool {
        self.offset() == 0.0
    }

    fn region_at(&self, x: [f64; 3]) -> usize {
        let c = self.centre;
        let d2 = (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2);
        if d2 <= self.core_radius * self.core_radius {
            0
        } else {
            1
        }
    }

    fn validate(&self) -> Result<(), String> {
        let d = self.offset();
        if d + self.core_radius >= 1.0 {
            return Err(format!(
                "the core (radius {}, centre {:?}, {d:.4} from the body's centre) reaches the \
                 surface: core_radius + |centre| must stay below 1",
                self.core_radius, self.centre
            ));
        }
        Ok(())
    }

    fn set_core_radius(&mut self, core_radius: f64) -> Result<(), String> {
        if !(core_radius > 0.0 && core_radius + self.offset() < 1.0) {
            return Err(format!(
                "core radius must lie in (0, {}) for a core centred at {:?}, got {core_radius}",
                1.0 - self.offset(),
                self.centre
            ));
        }
        self.core_radius = core_radius;
        Ok(())
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::BodyLayout,
        name: "offset-core",
        summary: "a spherical core centred anywhere inside the body, under a shell (not concentric unless centred)",
        params: &[
            ParamSpec {
                name: "core_radius",
                unit: "R",
                default: None,
                kind: ParamKind::open(0.0, 1.0),
                description: "core radius as a fraction of the body radius",
            },
            ParamSpec {
                name: "centre",
                unit: "R",
                default: None,
                kind: ParamKind::Vector3,
                description: "the core's centre, body frame, normalised by the body radius (|centre| + core_radius < 1)",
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
        example: r#"model = "offset-core"
core_radius = 0.4
centre = [0.3, 0.0, 0.0]
core = { cohesion = 0.5 }
shell = { cohesion = 0.1 }"#,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use talus_core::layout::volume_fractions;

    fn layout(centre: [f64; 3]) -> OffsetCore {
        OffsetCore {
            core_radius: 0.4,
            centre,
            core: default_core(),
            shell: default_shell(),
        }
    }

    #[test]
    fn its_volume_fractions_are_the_core_ball_and_the_rest() {
        let f = volume_fractions(&layout([0.3, 0.1, -0.2]));
        assert!((f[0] - 0.064).abs() < 1e-3, "core {}", f[0]);
        assert!((f[0] + f[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn centred_it_is_concentric_and_agrees_with_the_radius_rule() {
        let l = layout([0.0; 3]);
        assert!(l.concentric());
        for r in [0.1, 0.39, 0.41, 0.9] {
            let x = [r * 0.6, r * 0.8, 0.0];
            assert_eq!(l.region_at(x), l.region_index(r), "r {r}");
        }
        assert!(!layout([0.3, 0.0, 0.0]).concentric());
    }

    #[test]
    fn a_core_reaching_the_surface_is_refused() {
        assert!(layout([0.7, 0.0, 0.0]).validate().is_err());
        assert!(layout([0.5, 0.0, 0.0]).validate().is_ok());
    }
}
