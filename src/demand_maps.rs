//! Stress-demand maps of a shape's finite-element field: the cohesion the criterion demands
//! at each point of the meridian plane y = 0 and of the equatorial plane z = 0, as filled
//! cells coloured from the lowest demand (dark) to the highest (yellow), the most demanding
//! point of each slice marked; PNG and SVG.

use crate::plot::{atomically, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use talus_core::fem::body_mesh::BodyMesh;

/// One slice: its name, the two grid axes that span it and the body axes' labels.
struct Slice {
    stem: &'static str,
    title: &'static str,
    axes: [usize; 2],
    labels: [&'static str; 2],
}

const SLICES: [Slice; 2] = [
    Slice {
        stem: "demand-meridian",
        title: "meridian plane y = 0",
        axes: [0, 2],
        labels: ["x / R", "z / R"],
    },
    Slice {
        stem: "demand-equator",
        title: "equatorial plane z = 0",
        axes: [0, 1],
        labels: ["x / R", "y / R"],
    },
];

/// The files `write_maps` writes into `dir`.
pub fn map_files(dir: &Path) -> Vec<std::path::PathBuf> {
    SLICES
        .iter()
        .flat_map(|s| ["png", "svg"].map(|e| dir.join(format!("{}.{e}", s.stem))))
        .collect()
}

/// Write both slices of `demand` (one value per node of `mesh`) into `dir`, titled `label`.
pub fn write_maps(dir: &Path, mesh: &BodyMesh, demand: &[f64], label: &str) -> Result<(), String> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for slice in &SLICES {
        let cells = slice_cells(mesh, demand, slice.axes);
        let title = format!("{label}, {}", slice.title);
        let stem = dir.join(slice.stem);
        for ext in ["svg", "png"] {
            let path = stem.with_extension(ext);
            atomically(&path, |tmp| {
                if ext == "svg" {
                    draw(
                        SVGBackend::new(tmp, (620, 560)).into_drawing_area(),
                        &cells,
                        &title,
                        slice,
                    )
                } else {
                    draw(
                        BitMapBackend::new(tmp, (620, 560)).into_drawing_area(),
                        &cells,
                        &title,
                        slice,
                    )
                }
            })?;
        }
    }
    Ok(())
}

/// A patch of a slice: its four corners in the plane and the demand at its node.
type Cell = ([(f64, f64); 4], f64);

/// The patches of the grid plane spanned by `axes` through the centre (the third grid
/// coordinate 0): each grid cell split into four quarters, each around one corner node and
/// coloured by that node's own value (a node's patches make up its dual cell), so a peak
/// at one node shows undiluted.
fn slice_cells(mesh: &BodyMesh, demand: &[f64], axes: [usize; 2]) -> Vec<Cell> {
    let half = mesh.grid_half();
    let node = |a: i64, b: i64| {
        let mut q = [0i64; 3];
        q[axes[0]] = a;
        q[axes[1]] = b;
        mesh.grid_node(q)
    };
    let plane = |n: usize| (mesh.nodes[n][axes[0]], mesh.nodes[n][axes[1]]);
    let mid = |p: (f64, f64), q: (f64, f64)| ((p.0 + q.0) / 2.0, (p.1 + q.1) / 2.0);
    let mut cells = Vec::new();
    for a in -half..half {
        for b in -half..half {
            let corners = [
                node(a, b),
                node(a + 1, b),
                node(a + 1, b + 1),
                node(a, b + 1),
            ];
            let xy = corners.map(plane);
            let centre = mid(mid(xy[0], xy[2]), mid(xy[1], xy[3]));
            for k in 0..4 {
                let (prev, next) = (xy[(k + 3) % 4], xy[(k + 1) % 4]);
                let patch = [xy[k], mid(xy[k], next), centre, mid(xy[k], prev)];
                cells.push((patch, demand[corners[k]]));
            }
        }
    }
    cells
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cells: &[Cell],
    title: &str,
    slice: &Slice,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (lo, hi) = cells
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), c| {
            (l.min(c.1), h.max(c.1))
        });
    let extent = cells
        .iter()
        .flat_map(|c| c.0)
        .fold(0.0f64, |m, (x, y)| m.max(x.abs()).max(y.abs()))
        * 1.05;
    let (title_area, plot_area) = root.split_vertically(56);
    title_area
        .draw(&Text::new(title.to_string(), (12, 8), ("sans-serif", 15)))
        .map_err(e)?;
    title_area
        .draw(&Text::new(
            format!(
                "cohesion demanded at the nodes: {lo:.4} (dark) to {hi:.4} (yellow); x: the highest"
            ),
            (12, 30),
            ("sans-serif", 13),
        ))
        .map_err(e)?;
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(-extent..extent, -extent..extent)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(slice.labels[0])
        .y_desc(slice.labels[1])
        .draw()
        .map_err(e)?;
    let span = (hi - lo).max(1e-300);
    chart
        .draw_series(cells.iter().map(|(xy, v)| {
            let c = viridis((v - lo) / span);
            Polygon::new(xy.to_vec(), c.filled())
        }))
        .map_err(e)?;
    if let Some((xy, _)) = cells.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        let (x, y) = xy[0];
        chart
            .draw_series([Cross::new((x, y), 8, RED.stroke_width(2))])
            .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Viridis (van der Walt & Smith, matplotlib), interpolated linearly between nine of its
/// colours; `t` in [0, 1].
fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let x = t.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
