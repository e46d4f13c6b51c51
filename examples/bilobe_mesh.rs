//! Writes `examples/shapes/bilobe.obj`: a bilobed body (two lobes along x joined by a waist,
//! flattened to 1 : 0.8 : 0.7), a star-shaped map of a level-3 icosphere (1280 faces). It is symmetric
//! under x → −x, y → −y and z → −z, so its principal axes are x, y, z and it spins steadily
//! about z, as `talus analytic` assumes for a mesh.
//!
//! `cargo run --release --example bilobe_mesh`

use talus::plugins::shapes::obj::obj_text;
use talus::plugins::shapes::polyhedron::icosphere;

/// Radius along the unit direction `d`: an elongated body with a Gaussian waist at x = 0.
fn radius(d: [f64; 3]) -> f64 {
    (1.0 + 0.6 * d[0] * d[0]) * (1.0 - 0.3 * (-(d[0] / 0.35).powi(2)).exp())
}

fn main() {
    let (v, f) = icosphere(3);
    let v: Vec<[f64; 3]> = v
        .into_iter()
        .map(|d| {
            let r = radius(d);
            [d[0] * r, d[1] * r * 0.8, d[2] * r * 0.7]
        })
        .collect();
    let text = obj_text(
        &v,
        &f,
        "bilobe: talus example mesh (cargo run --release --example bilobe_mesh)\n\
         r(d) = (1 + 0.6 d_x^2)(1 - 0.3 exp(-(d_x/0.35)^2)), then y x 0.8, z x 0.7",
    );
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/shapes/bilobe.obj");
    std::fs::write(path, text).expect("write the mesh");
    println!("wrote {path}: {} vertices, {} faces", v.len(), f.len());
}
