//! A user-defined contact sub-model, added from outside talus and named from a config.
//!
//! DMT cohesion (Derjaguin, Muller & Toporov 1975): two spheres in contact attract with the
//! constant pull-off force F = 4π γ R*, with γ the surface energy (force / length) and R* the
//! effective radius. It fills the `cohesion` slot of a contact law. The example runs the real
//! engine through the collision probe and checks the physics: a slow impact sticks (its kinetic
//! energy cannot pay for separation), a fast one separates with a lower restitution than
//! without cohesion.
//!
//! Run: `cargo run --release --example custom_contact`

use serde::{Deserialize, Serialize};
use talus::core::dem::config::build_contact_law;
use talus::core::dem::contact::{CohesionModel, ContactWork};
use talus::core::dem::probe::{CollisionSetup, collide};
use talus::core::registry::{Category, ParamKind, ParamSpec, PluginDescriptor};
use talus_plugins as _; // the shipped normal and damping models

/// Constant DMT pull-off.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Dmt {
    /// Surface energy γ (force / length).
    surface_energy: f64,
}

#[typetag::serde(name = "dmt")]
impl CohesionModel for Dmt {
    fn force(&self, w: &ContactWork) -> f64 {
        4.0 * std::f64::consts::PI * self.surface_energy * w.effective_radius
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "dmt",
        summary: "DMT cohesion, constant pull-off 4 pi gamma R* (user example)",
        params: &[ParamSpec { name: "surface_energy", unit: "force/length", default: None, kind: ParamKind::non_negative(), description: "gamma" }],
        example: "model = \"dmt\"\nsurface_energy = 1.0e-3",
    }
}

fn law(cohesion: &str) -> talus::core::dem::contact::ContactLaw {
    let text = format!(
        "[normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[damping]\nmodel = \"restitution\"\ncoefficient = 0.8\n{cohesion}"
    );
    build_contact_law(&text.parse().expect("TOML"), "contact").unwrap_or_else(|e| panic!("{e}"))
}

fn main() {
    let sticky = "[cohesion]\nmodel = \"dmt\"\nsurface_energy = 5.0e-2\n";
    let setup = |v: f64| CollisionSetup {
        radius: 0.05,
        density: 1.5,
        speed: v,
        angle_deg: 0.0,
        dt: None,
        spin: 0.0,
        record: false,
    };
    let slow = collide(law(sticky), &setup(0.01)).expect("engine");
    let fast = collide(law(sticky), &setup(1.0)).expect("engine");
    let plain = collide(law(""), &setup(1.0)).expect("engine");
    println!(
        "slow impact with DMT: separated = {}, restitution {:.4}",
        slow.separated, slow.restitution
    );
    println!(
        "fast impact with DMT: restitution {:.4}; without cohesion {:.4}",
        fast.restitution, plain.restitution
    );
    assert!(!slow.separated, "a slow sticky impact must not separate");
    assert!(
        fast.separated && fast.restitution < plain.restitution,
        "cohesion must cost rebound energy"
    );
    println!("DMT cohesion behaves as it must: slow impacts stick, fast ones rebound less.");
}
