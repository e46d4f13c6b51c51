//! A uniform acceleration field (e.g. gravity on a bed).

use serde::{Deserialize, Serialize};
use talus_core::dem::field::Field;
use talus_core::dem::particles::{Particles, Vec3};
use talus_core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};

/// g, the same everywhere.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uniform {
    /// Acceleration vector (length / time²).
    pub acceleration: [f64; 3],
}

#[typetag::serde(name = "uniform")]
impl Field for Uniform {
    fn accelerations(&self, _time: f64, _p: &Particles, acc: &mut [Vec3]) {
        acc.fill(Vec3::from(self.acceleration));
    }

    fn same_everywhere(&self) -> Option<Vec3> {
        Some(Vec3::from(self.acceleration))
    }

    fn potential_energy(&self, p: &Particles) -> Option<f64> {
        let g = Vec3::from(self.acceleration);
        Some(
            -(0..p.len())
                .map(|i| p.mass[i] * g.dot(&p.position[i]))
                .sum::<f64>(),
        )
    }
}

inventory::submit! {
    PluginDescriptor {
        category: Category::Field,
        name: "uniform",
        summary: "uniform acceleration field",
        params: &[ParamSpec { name: "acceleration", unit: "length/time^2", default: None, kind: ParamKind::Vector3, description: "the acceleration vector" }],
        example: "model = \"uniform\"\nacceleration = [0.0, 0.0, -9.81]",
    }
}
