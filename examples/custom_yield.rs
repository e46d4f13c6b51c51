//! A user-defined yield criterion, added from outside talus and used from a config.
//!
//! Matsuoka-Nakai (Matsuoka & Nakai 1974): with compression-positive stresses shifted by the
//! cohesion, p_i = c cot φ − σ_i (σ tension positive), yield is I1 I2 / I3 = (9 − sin² φ) /
//! (1 − sin² φ). The cone touches Mohr-Coulomb on both its compression and extension
//! meridians, so on the averaged stress of a spinning sphere it must give the same cohesion as
//! Mohr-Coulomb; this example checks that, using only the yield function (talus finds the
//! cohesion at yield by root finding).
//!
//! Run: `cargo run --release --example custom_yield`

use serde::{Deserialize, Serialize};
use talus::core::analytic::study::AnalyticFile;
use talus::core::prelude::*;
use talus_plugins as _; // the shipped plugins (layouts) are used too

/// The Matsuoka-Nakai criterion (no parameters of its own).
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MatsuokaNakai {}

#[typetag::serde(name = "matsuoka-nakai")]
impl YieldCriterion for MatsuokaNakai {
    fn label(&self) -> String {
        "Matsuoka-Nakai".into()
    }

    fn yield_function(&self, s: &PrincipalStresses, phi: f64, cohesion: f64) -> f64 {
        let shift = cohesion / phi.tan();
        let p = s.0.map(|x| shift - x); // compression positive, shifted to the cone apex
        if p.iter().any(|&x| x <= 0.0) {
            return 1.0 + p.iter().map(|x| (-x).max(0.0)).sum::<f64>(); // beyond the apex: yielded
        }
        let i1 = p[0] + p[1] + p[2];
        let i2 = p[0] * p[1] + p[1] * p[2] + p[2] * p[0];
        let i3 = p[0] * p[1] * p[2];
        let k = (9.0 - phi.sin().powi(2)) / (1.0 - phi.sin().powi(2));
        // normalised so that it is dimensionless and decreases with cohesion
        (i1 * i2 / i3 - k) / k
    }
}

talus::core::inventory::submit! {
    PluginDescriptor {
        category: Category::YieldCriterion,
        name: "matsuoka-nakai",
        summary: "Matsuoka-Nakai cone, shifted by c cot(phi) (user example)",
        params: &[],
        example: r#"model = "matsuoka-nakai""#,
    }
}

fn main() {
    let config = r#"
        friction_angle_deg = 35.0
        criterion = { model = "matsuoka-nakai" }
        criteria = [{ model = "mohr-coulomb" }, { model = "matsuoka-nakai" }]
        [layout]
        model = "core-shell"
        core_radius = 0.5
    "#;
    let table: toml::Table = config.parse().expect("valid TOML");
    let file = AnalyticFile::from_table(&table).unwrap_or_else(|e| panic!("{e}"));
    let layout = file.layout.expect("layout");
    let mut lowest = Vec::new();
    for criterion in file.criteria {
        let study = talus::core::analytic::study::LimitStudy {
            friction_angle: 35f64.to_radians(),
            poisson_ratio: 0.25,
            criterion,
            layout: layout_clone(&*layout),
        };
        let b = study.bounds(1.3);
        println!(
            "{:<16} shell lowest {:.6}  highest {:.6} | core lowest {:.6}",
            study.criterion.label(),
            b[1].lowest_cohesion,
            b[1].highest_cohesion,
            b[0].lowest_cohesion
        );
        lowest.push((b[1].lowest_cohesion, b[0].lowest_cohesion));
    }
    let (mc, mn) = (lowest[0], lowest[1]);
    assert!(
        (mc.0 - mn.0).abs() < 1e-9 && (mc.1 - mn.1).abs() < 1e-9,
        "MN must equal MC on averaged stress"
    );
    println!(
        "Matsuoka-Nakai equals Mohr-Coulomb on the averaged (axisymmetric) stress, as it must."
    );
}

/// Layouts are plain serde values: a round trip through TOML clones one.
fn layout_clone(
    l: &dyn talus::core::layout::BodyLayout,
) -> Box<dyn talus::core::layout::BodyLayout> {
    let v = toml::Value::try_from(l).expect("layout serialises");
    v.try_into().expect("layout deserialises")
}
