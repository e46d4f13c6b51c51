//! A user-defined contact sub-model, added from outside talus and named from a config: a
//! liquid (capillary) bridge between two wet grains, a cohesion slot with a *reach*.
//!
//! The bridge forms when the grains touch and pulls with F = 2πRγ cos θ / (1 + 2.1 ŝ + 10 ŝ²),
//! ŝ = (s/2) √(R/V), at a separation s ≥ 0 (zero while they overlap), γ the surface tension,
//! θ the contact angle, V the liquid volume and R the radius of the (equal) grains, here 2R*
//! (Willett, Adams, Johnson & Seville 2000, their closed approximation). It ruptures at
//! s_c = (1 + θ/2) V^{1/3} (Lian, Thornton & Adams 1993). So a pair pulled apart keeps its
//! bridge up to s_c: loading and unloading differ, which the slot says with `has_reach` and
//! `reach`; the engine keeps the contact alive as a neck until the gap exceeds the reach.
//!
//! The example runs the real engine through the pull probe (press, then pull apart at imposed
//! separation) and checks the physics: the pull at touch, the force at half the rupture
//! distance, and the rupture distance itself.
//!
//! Run: `cargo run --release --example custom_contact`

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use talus::core::dem::config::build_contact_law;
use talus::core::dem::pull::{PullSetup, pull};
use talus::core::prelude::*;
use talus_plugins as _; // the shipped normal model

/// A pendular liquid bridge.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CapillaryBridge {
    /// Surface tension γ (force / length).
    surface_tension: f64,
    /// Contact angle θ (degrees).
    contact_angle_deg: f64,
    /// Liquid volume of the bridge V (length³).
    volume: f64,
}

impl CapillaryBridge {
    /// Rupture distance s_c = (1 + θ/2) V^{1/3} (θ in radians).
    fn rupture(&self) -> f64 {
        (1.0 + 0.5 * self.contact_angle_deg.to_radians()) * self.volume.cbrt()
    }

    /// The pull at separation `s` (≥ 0) between grains of radius `r`.
    fn pull(&self, s: f64, r: f64) -> f64 {
        let s_hat = 0.5 * s * (r / self.volume).sqrt();
        let cos = self.contact_angle_deg.to_radians().cos();
        2.0 * PI * r * self.surface_tension * cos / (1.0 + 2.1 * s_hat + 10.0 * s_hat * s_hat)
    }
}

#[typetag::serde(name = "capillary-bridge")]
impl CohesionModel for CapillaryBridge {
    fn force(&self, w: &ContactWork) -> f64 {
        self.pull((-w.overlap).max(0.0), 2.0 * w.effective_radius)
    }

    fn has_reach(&self) -> bool {
        true
    }

    fn reach(&self, _r_eff: f64) -> f64 {
        self.rupture()
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::ContactCohesion,
        name: "capillary-bridge",
        summary: "liquid bridge (Willett et al. 2000), formed at touch, ruptures at (1 + theta/2) V^(1/3) (user example)",
        params: &[
            ParamSpec { name: "surface_tension", unit: "force/length", default: None, kind: ParamKind::non_negative(), description: "gamma" },
            ParamSpec { name: "contact_angle_deg", unit: "deg", default: None, kind: ParamKind::closed_open(0.0, 90.0), description: "theta" },
            ParamSpec { name: "volume", unit: "length^3", default: None, kind: ParamKind::positive(), description: "liquid volume V" },
        ],
        example: "model = \"capillary-bridge\"\nsurface_tension = 0.07\ncontact_angle_deg = 20.0\nvolume = 1.0e-6",
    }
}

fn main() {
    let text = "[normal]\nmodel = \"hertz\"\nstiffness = 1.0e5\n[cohesion]\nmodel = \"capillary-bridge\"\nsurface_tension = 0.07\ncontact_angle_deg = 20.0\nvolume = 1.0e-7\n";
    let law = build_contact_law(&text.parse().expect("TOML"), "contact")
        .unwrap_or_else(|e| panic!("{e}"));
    let bridge = CapillaryBridge {
        surface_tension: 0.07,
        contact_angle_deg: 20.0,
        volume: 1.0e-7,
    };
    let radius = 0.05;
    let setup = PullSetup {
        radius,
        density: 1.5,
        depth: 1e-4,
        steps: 20_000,
    };
    let r = pull(law, &setup).expect("engine");
    let at_touch = bridge.pull(0.0, radius);
    let rupture = bridge.rupture();
    println!(
        "largest pull {:.5e} (2 pi R gamma cos theta = {at_touch:.5e})",
        r.max_attraction
    );
    let broke = r.break_overlap.expect("the bridge ruptures");
    println!("ruptures at a gap of {:.5e} (s_c = {rupture:.5e})", -broke);
    // the force on the way out at half the rupture distance
    let half = r
        .series
        .iter()
        .filter(|row| !row.loading)
        .min_by(|a, b| {
            let d = |row: &&talus::core::dem::pull::PullRow| (row.overlap + 0.5 * rupture).abs();
            d(a).total_cmp(&d(b))
        })
        .expect("rows");
    let expected = bridge.pull(-half.overlap, radius);
    println!(
        "pull at s = {:.4e}: {:.5e} (formula {expected:.5e})",
        -half.overlap, -half.normal_force
    );
    let step = (setup.depth + 2.0 * rupture) / setup.steps as f64;
    // the rows nearest touch are a step away from it, where ŝ or Hertz's k ξ^{3/2} is not zero
    assert!((r.max_attraction - at_touch).abs() < 2e-3 * at_touch);
    assert!((broke + rupture).abs() < step, "the bridge lives up to s_c");
    assert!((-half.normal_force - expected).abs() < 1e-12 * expected);
    println!("the bridge behaves as it must: it holds the grains up to its rupture distance.");
}
