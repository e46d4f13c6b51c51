//! Stress-demand maps of a shape's finite-element field: the cohesion the criterion demands
//! at each point of the meridian plane y = 0, of the equatorial plane z = 0 and of the
//! surface (longitude east from +x, geocentric latitude), as filled cells coloured from the
//! lowest demand (dark) to the highest (yellow), the most demanding point of each map
//! marked; PNG and SVG.

use crate::plot::{atomically, register_font, write_png};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use talus_core::fem::body_mesh::BodyMesh;

/// One map: its name, title, what its cells are, axis labels and ranges, picture size.
struct Map {
    stem: &'static str,
    title: &'static str,
    kind: MapKind,
    labels: [&'static str; 2],
    size: (u32, u32),
}

/// What a map shows.
#[derive(Clone, Copy)]
enum MapKind {
    /// The grid plane through the centre spanned by these two axes.
    Slice([usize; 2]),
    /// The surface in longitude and latitude (degrees).
    Surface,
}

const MAPS: [Map; 3] = [
    Map {
        stem: "demand-meridian",
        title: "meridian plane y = 0",
        kind: MapKind::Slice([0, 2]),
        labels: ["x / R", "z / R"],
        size: (620, 560),
    },
    Map {
        stem: "demand-equator",
        title: "equatorial plane z = 0",
        kind: MapKind::Slice([0, 1]),
        labels: ["x / R", "y / R"],
        size: (620, 560),
    },
    Map {
        stem: "demand-surface",
        title: "surface",
        kind: MapKind::Surface,
        labels: ["longitude east of +x (deg)", "latitude (deg)"],
        size: (900, 520),
    },
];

/// The files `write_maps` writes into `dir`.
pub fn map_files(dir: &Path) -> Vec<std::path::PathBuf> {
    MAPS.iter()
        .flat_map(|s| ["png", "svg"].map(|e| dir.join(format!("{}.{e}", s.stem))))
        .collect()
}

/// Write every map of `demand` (one value per node of `mesh`) into `dir`, titled `label`.
pub fn write_maps(dir: &Path, mesh: &BodyMesh, demand: &[f64], label: &str) -> Result<(), String> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for map in &MAPS {
        let cells = match map.kind {
            MapKind::Slice(axes) => slice_cells(mesh, demand, axes),
            MapKind::Surface => surface_cells(mesh, demand),
        };
        let title = format!("{label}, {}", map.title);
        let stem = dir.join(map.stem);
        atomically(&stem.with_extension("svg"), |tmp| {
            draw(
                SVGBackend::new(tmp, map.size).into_drawing_area(),
                &cells,
                &title,
                map,
                1,
            )
        })?;
        write_png(&stem.with_extension("png"), map.size, |area, scale| {
            draw(area, &cells, &title, map, scale)
        })?;
    }
    Ok(())
}

/// A patch of a map: its outline, the demand at its node, and where its node is.
struct Cell {
    outline: Vec<(f64, f64)>,
    value: f64,
    node: (f64, f64),
}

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
    let mut cells = Vec::new();
    for a in -half..half {
        for b in -half..half {
            let corners = [
                node(a, b),
                node(a + 1, b),
                node(a + 1, b + 1),
                node(a, b + 1),
            ];
            push_quarters(&mut cells, corners.map(plane), corners.map(|n| demand[n]));
        }
    }
    cells
}

fn mid(p: (f64, f64), q: (f64, f64)) -> (f64, f64) {
    ((p.0 + q.0) / 2.0, (p.1 + q.1) / 2.0)
}

/// Split the quadrilateral `xy` (corners in order) into four quarters, each around one
/// corner and coloured by that corner's `value`.
fn push_quarters(cells: &mut Vec<Cell>, xy: [(f64, f64); 4], value: [f64; 4]) {
    let centre = mid(mid(xy[0], xy[2]), mid(xy[1], xy[3]));
    for k in 0..4 {
        let (prev, next) = (xy[(k + 3) % 4], xy[(k + 1) % 4]);
        cells.push(Cell {
            outline: vec![xy[k], mid(xy[k], next), centre, mid(xy[k], prev)],
            value: value[k],
            node: xy[k],
        });
    }
}

/// A surface node in the map: longitude (`None` at a pole) and latitude, degrees.
type LonLat = (Option<f64>, f64);

/// The patches of the surface in (longitude, latitude), degrees: the surface nodes are the
/// six faces of the cubed-sphere grid, each grid square split into quarters as in
/// [`slice_cells`]. A square's longitudes are unwrapped about its first corner off the
/// poles, and a square across the ±180° seam is drawn on both sides. A pole has no
/// longitude: the segments to it run along its neighbours' meridians, and its quarter
/// spans the pole's edge of the map between them.
fn surface_cells(mesh: &BodyMesh, demand: &[f64]) -> Vec<Cell> {
    let half = mesh.grid_half();
    let lon_lat = |n: usize| -> LonLat {
        let x = mesh.nodes[n];
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        let polar = x[0].hypot(x[1]) < 1e-9 * r;
        let lon = x[1].atan2(x[0]).to_degrees();
        ((!polar).then_some(lon), (x[2] / r).asin().to_degrees())
    };
    let mut cells = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [-half, half] {
            for a in -half..half {
                for b in -half..half {
                    let corners = [(a, b), (a + 1, b), (a + 1, b + 1), (a, b + 1)].map(|(i, j)| {
                        let mut q = [0i64; 3];
                        q[axis] = side;
                        q[u] = i;
                        q[v] = j;
                        mesh.grid_node(q)
                    });
                    let Some(square) = unwrapped(corners.map(lon_lat)) else {
                        continue;
                    };
                    let start = cells.len();
                    push_surface_quarters(&mut cells, square, corners.map(|n| demand[n]));
                    let lons = cells[start..]
                        .iter()
                        .flat_map(|c| c.outline.iter().map(|p| p.0));
                    let (lo, hi) = lons.fold((f64::INFINITY, f64::NEG_INFINITY), |m, x| {
                        (m.0.min(x), m.1.max(x))
                    });
                    for shift in [(hi > 180.0, -360.0), (lo < -180.0, 360.0)] {
                        if shift.0 {
                            for k in start..start + 4 {
                                let moved = Cell {
                                    outline: cells[k]
                                        .outline
                                        .iter()
                                        .map(|p| (p.0 + shift.1, p.1))
                                        .collect(),
                                    value: cells[k].value,
                                    node: (cells[k].node.0 + shift.1, cells[k].node.1),
                                };
                                cells.push(moved);
                            }
                        }
                    }
                }
            }
        }
    }
    for c in &mut cells {
        c.outline = clip_x(&clip_x(&c.outline, -180.0, 1.0), 180.0, -1.0);
    }
    cells.retain(|c| c.outline.len() >= 3);
    cells
}

/// The part of polygon `outline` on the side `sign · (x − edge) ≥ 0` of a vertical line
/// (Sutherland-Hodgman): the map's patches that cross the ±180° edge are cut there rather
/// than left to the rasteriser.
fn clip_x(outline: &[(f64, f64)], edge: f64, sign: f64) -> Vec<(f64, f64)> {
    let inside = |p: (f64, f64)| sign * (p.0 - edge) >= 0.0;
    let mut out = Vec::with_capacity(outline.len() + 2);
    for (k, &p) in outline.iter().enumerate() {
        let q = outline[(k + 1) % outline.len()];
        if inside(p) {
            out.push(p);
        }
        if inside(p) != inside(q) {
            let f = (edge - p.0) / (q.0 - p.0);
            out.push((edge, p.1 + f * (q.1 - p.1)));
        }
    }
    out
}

/// The corners with their longitudes unwrapped to within 180° of the first one off a pole;
/// `None` if every corner is a pole.
fn unwrapped(corners: [LonLat; 4]) -> Option<[LonLat; 4]> {
    let reference = corners.iter().find_map(|c| c.0)?;
    let near = |lon: f64| reference + (lon - reference + 180.0).rem_euclid(360.0) - 180.0;
    Some(corners.map(|(lon, lat)| (lon.map(near), lat)))
}

/// The four quarters of a surface square (see [`surface_cells`]).
fn push_surface_quarters(cells: &mut Vec<Cell>, square: [LonLat; 4], value: [f64; 4]) {
    let known: Vec<f64> = square.iter().filter_map(|c| c.0).collect();
    let mean = known.iter().sum::<f64>() / known.len() as f64;
    // the midpoint of a side: on the meridian of its non-polar end if the other is a pole
    let side = |p: LonLat, q: LonLat| {
        let lon = match (p.0, q.0) {
            (Some(a), Some(b)) => (a + b) / 2.0,
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => mean,
        };
        (lon, (p.1 + q.1) / 2.0)
    };
    let lat_mean = square.iter().map(|c| c.1).sum::<f64>() / 4.0;
    let centre = (mean, lat_mean);
    for k in 0..4 {
        let (here, prev, next) = (square[k], square[(k + 3) % 4], square[(k + 1) % 4]);
        let mut outline = match here.0 {
            Some(lon) => vec![(lon, here.1)],
            None => vec![
                (prev.0.unwrap_or(mean), here.1),
                (next.0.unwrap_or(mean), here.1),
            ],
        };
        outline.extend([side(here, next), centre, side(here, prev)]);
        cells.push(Cell {
            outline,
            value: value[k],
            node: (here.0.unwrap_or(0.0), here.1),
        });
    }
}

/// Draw one map with every length (fonts, margins, strokes, markers) multiplied by `scale`,
/// the supersampling factor of the bitmap (1 for SVG).
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    cells: &[Cell],
    title: &str,
    map: &Map,
    scale: u32,
) -> Result<(), String> {
    let px = |n: u32| n * scale;
    let pxi = |n: i32| n * scale as i32;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (lo, hi) = cells
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), c| {
            (l.min(c.value), h.max(c.value))
        });
    let (x_range, y_range) = match map.kind {
        MapKind::Surface => (-180.0..180.0, -90.0..90.0),
        MapKind::Slice(_) => {
            let extent = cells
                .iter()
                .flat_map(|c| c.outline.iter())
                .fold(0.0f64, |m, (x, y)| m.max(x.abs()).max(y.abs()))
                * 1.05;
            (-extent..extent, -extent..extent)
        }
    };
    let (title_area, plot_area) = root.split_vertically(px(56));
    title_area
        .draw(&Text::new(
            title.to_string(),
            (pxi(12), pxi(8)),
            ("sans-serif", px(15)),
        ))
        .map_err(e)?;
    title_area
        .draw(&Text::new(
            format!(
                "cohesion demanded at the nodes: {lo:.4} (dark) to {hi:.4} (yellow); x: the highest"
            ),
            (pxi(12), pxi(30)),
            ("sans-serif", px(13)),
        ))
        .map_err(e)?;
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(px(12))
        .x_label_area_size(px(40))
        .y_label_area_size(px(48))
        .build_cartesian_2d(x_range, y_range)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(map.labels[0])
        .y_desc(map.labels[1])
        .label_style(("sans-serif", px(12)))
        .axis_desc_style(("sans-serif", px(12)))
        .axis_style(BLACK.stroke_width(px(1)))
        .set_all_tick_mark_size(px(5))
        .draw()
        .map_err(e)?;
    let span = (hi - lo).max(1e-300);
    chart
        .draw_series(cells.iter().map(|c| {
            let colour = viridis((c.value - lo) / span);
            Polygon::new(c.outline.clone(), colour.filled())
        }))
        .map_err(e)?;
    if let Some(c) = cells.iter().max_by(|a, b| a.value.total_cmp(&b.value)) {
        let (x, y) = c.node;
        chart
            .draw_series([Cross::new((x, y), pxi(8), RED.stroke_width(px(2)))])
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

#[cfg(test)]
mod tests {
    use super::*;
    use talus_core::fem::body_mesh::{RayMap, build, level_radii};

    /// Shoelace area of a polygon.
    fn area(outline: &[(f64, f64)]) -> f64 {
        let n = outline.len();
        (0..n)
            .map(|k| {
                let (p, q) = (outline[k], outline[(k + 1) % n]);
                p.0 * q.1 - q.0 * p.1
            })
            .sum::<f64>()
            .abs()
            / 2.0
    }

    /// The surface map's patches tile the whole longitude-latitude rectangle once: across
    /// the ±180° seam and at the poles nothing is missing or drawn twice (total area
    /// 360° × 180° to 1e-9), and an ellipsoid's warp does not change that.
    #[test]
    fn surface_patches_tile_the_map_once() {
        for warp in [[1.0, 1.0, 1.0], [1.4, 1.0, 0.6]] {
            let (levels, regions) = level_radii(&[1.0], 3);
            let radius = move |t: f64, d: [f64; 3]| {
                let q: f64 = (0..3).map(|k| (d[k] / warp[k]).powi(2)).sum();
                Ok(t / q.sqrt())
            };
            let rays = RayMap {
                warp,
                radius: &radius,
            };
            let mesh = build(&levels, &regions, &rays).unwrap();
            let demand = vec![0.0; mesh.nodes.len()];
            let total: f64 = surface_cells(&mesh, &demand)
                .iter()
                .map(|c| area(&c.outline))
                .sum();
            assert!(
                (total / (360.0 * 180.0) - 1.0).abs() < 1e-9,
                "warp {warp:?}: {total}"
            );
        }
    }
}
