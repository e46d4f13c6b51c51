//! Small plotting layer over plotters: figures made of side-by-side panels of line and marker
//! series, written as both SVG and PNG (no system font needed: DejaVu Sans is embedded).

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

pub(crate) fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stroke {
    /// A thick solid line.
    Bold,
    /// A thin solid line.
    Thin,
    /// A dashed line.
    Dashed,
    /// A dotted line.
    Dotted,
    /// Markers only (filled circles).
    Markers,
    /// Independent segments: points taken in pairs (start, end), thin lines.
    Segments,
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// (x, y) points; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub stroke: Stroke,
    /// Colour index into the palette.
    pub color: usize,
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Axis ranges; `None` = fit the data.
    pub x_range: Option<(f64, f64)>,
    /// y range; `None` = fit the data.
    pub y_range: Option<(f64, f64)>,
    /// The series.
    pub series: Vec<Series>,
}

/// The palette (colour-blind friendly, Wong 2011).
pub fn color(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(86, 180, 233),
        RGBColor(230, 159, 0),
        RGBColor(0, 0, 0),
        RGBColor(240, 228, 66),
    ];
    P[i % P.len()]
}

fn data_range(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a { 0.04 * (b - a) } else { 0.5 };
        (a - d, b + d)
    };
    (
        panel.x_range.unwrap_or_else(|| pad(x0, x1)),
        panel.y_range.unwrap_or_else(|| pad(y0, y1)),
    )
}

/// The corner of the plot (upper right preferred on ties) whose quarter holds the fewest data
/// points, for the legend.
fn emptiest_corner(
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let mut count = [0usize; 4]; // upper right, lower right, upper left, lower left
    for s in &panel.series {
        for &(x, y) in &s.points {
            if !(x.is_finite() && y.is_finite()) || x < x0 || x > x1 || y < y0 || y > y1 {
                continue;
            }
            count[usize::from(y < ym) + 2 * usize::from(x < xm)] += 1;
        }
    }
    match (0..4).min_by_key(|&k| (count[k], k)) {
        Some(1) => SeriesLabelPosition::LowerRight,
        Some(2) => SeriesLabelPosition::UpperLeft,
        Some(3) => SeriesLabelPosition::LowerLeft,
        _ => SeriesLabelPosition::UpperRight,
    }
}

/// The outer part of a bold curve, about three pixels wide: one-pixel polylines shifted over
/// a circle of one pixel's radius (the caller draws the centre line, which carries the
/// legend). A single wide stroke is drawn segment by segment, and on a dense curve the
/// segments' square ends make bumps and kinks that the data do not have.
fn draw_bold_rim<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: &[(f64, f64)],
    c: RGBColor,
    scale: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (px, py) = chart.plotting_area().get_pixel_range();
    let per_x = scale as f64 * (xr.end - xr.start) / (px.end - px.start).max(1) as f64;
    let per_y = scale as f64 * (yr.end - yr.start) / (py.end - py.start).max(1) as f64;
    let rim = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (0.7, 0.7),
        (-0.7, 0.7),
        (0.7, -0.7),
        (-0.7, -0.7),
    ];
    for (dx, dy) in rim {
        let shifted = pts.iter().map(|&(x, y)| (x + dx * per_x, y + dy * per_y));
        chart
            .draw_series(LineSeries::new(shifted, c.stroke_width(scale)))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Draw one panel with every length (fonts, margins, strokes, markers) multiplied by `scale`,
/// the supersampling factor of the bitmap (1 for SVG).
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    scale: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let px = |n: u32| n * scale;
    let ((x0, x1), (y0, y1)) = data_range(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", px(20)))
        .margin(px(12))
        .x_label_area_size(px(40))
        .y_label_area_size(px(55))
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", px(12)))
        .axis_desc_style(("sans-serif", px(12)))
        .bold_line_style(RGBColor(205, 205, 205).stroke_width(px(1)))
        .light_line_style(RGBColor(235, 235, 235).stroke_width(px(1)))
        .axis_style(BLACK.stroke_width(px(1)))
        .set_all_tick_mark_size(px(5))
        .draw()
        .map_err(|e| e.to_string())?;
    for s in &panel.series {
        let c = color(s.color);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && p.1 >= y0 && p.1 <= y1)
            .collect();
        let anno = match s.stroke {
            Stroke::Bold => {
                draw_bold_rim(&mut chart, &pts, c, scale)?;
                chart.draw_series(LineSeries::new(pts, c.stroke_width(px(1))))
            }
            Stroke::Thin => chart.draw_series(LineSeries::new(pts, c.stroke_width(px(1)))),
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(
                pts,
                px(8),
                px(5),
                c.stroke_width(px(2)),
            )),
            Stroke::Dotted => chart.draw_series(DashedLineSeries::new(
                pts,
                px(2),
                px(4),
                c.stroke_width(px(2)),
            )),
            Stroke::Markers => {
                chart.draw_series(pts.into_iter().map(|p| Circle::new(p, px(4), c.filled())))
            }
            Stroke::Segments => chart.draw_series(
                s.points
                    .chunks_exact(2)
                    .map(|w| PathElement::new(vec![w[0], w[1]], c.stroke_width(px(1)))),
            ),
        }
        .map_err(|e| e.to_string())?;
        if !s.label.is_empty() {
            let stroke = s.stroke;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                // one element type for every stroke: unused parts are transparent, and the
                // composed parts are placed relative to the anchor
                let parts = legend_segments(stroke);
                let k_px = scale as i32;
                let path = |k: usize| {
                    let (a, b, w) = parts[k];
                    let style = if w == 0 {
                        TRANSPARENT.stroke_width(0)
                    } else {
                        c.stroke_width(w * scale)
                    };
                    PathElement::new(vec![(a * k_px, 0), (b * k_px, 0)], style)
                };
                let marker = if stroke == Stroke::Markers {
                    c.filled()
                } else {
                    TRANSPARENT.filled()
                };
                EmptyElement::at((x, y))
                    + path(0)
                    + path(1)
                    + path(2)
                    + Circle::new((9 * k_px, 0), px(4), marker)
            });
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.stroke_width(px(1)))
        .label_font(("sans-serif", px(12)))
        .legend_area_size(px(30))
        .margin(px(5))
        .position(emptiest_corner(panel, (x0, x1), (y0, y1)))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The legend's sample of a series drawn as `stroke`, 18 pixels wide: the same line, dashes
/// or dots as the series, as three segments (start, end, width in pixels; width 0 unused);
/// markers add a circle instead.
fn legend_segments(stroke: Stroke) -> [(i32, i32, u32); 3] {
    match stroke {
        Stroke::Bold => [(0, 18, 3), (0, 0, 0), (0, 0, 0)],
        Stroke::Dashed => [(0, 7, 2), (11, 18, 2), (0, 0, 0)],
        Stroke::Dotted => [(0, 2, 2), (6, 8, 2), (12, 14, 2)],
        Stroke::Markers => [(0, 0, 0), (0, 0, 0), (0, 0, 0)],
        Stroke::Thin | Stroke::Segments => [(0, 18, 1), (0, 0, 0), (0, 0, 0)],
    }
}

fn draw_all<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Panel],
    scale: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p, scale)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Supersampling factor of the PNGs: drawn at this many times their size, then averaged
/// down, so that lines are anti-aliased (a bitmap line drawn at the final size steps by
/// whole pixels, and a wide, slowly rising curve then shows bumps its data do not have).
const SUPERSAMPLE: u32 = 3;

/// Draw with `draw` at [`SUPERSAMPLE`] times `size` (it is given the drawing area and the
/// factor, by which it multiplies every length it draws) and average each block of pixels
/// into an RGB image of `size`.
fn supersampled(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>, u32) -> Result<(), String>,
) -> Result<Vec<u8>, String> {
    let k = SUPERSAMPLE;
    let (w, h) = (size.0 * k, size.1 * k);
    let mut big = vec![0u8; (w * h * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut big, (w, h)).into_drawing_area(),
        k,
    )?;
    Ok(box_average(&big, w as usize, size, k as usize))
}

/// Write `path` (a PNG of `size` pixels) drawn by `draw` supersampled (see [`supersampled`]),
/// atomically as [`atomically`] does.
pub(crate) fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>, u32) -> Result<(), String>,
) -> Result<(), String> {
    let pixels = supersampled(size, draw)?;
    atomically(path, |tmp| {
        let mut backend = BitMapBackend::new(tmp, size);
        backend
            .blit_bitmap((0, 0), size, &pixels)
            .map_err(|e| e.to_string())?;
        backend.present().map_err(|e| e.to_string())
    })
}

/// Average `k`×`k` blocks of an RGB image `w` pixels wide into one of `size`.
fn box_average(big: &[u8], w: usize, size: (u32, u32), k: usize) -> Vec<u8> {
    let (sw, sh) = (size.0 as usize, size.1 as usize);
    let mut out = vec![0u8; sw * sh * 3];
    for y in 0..sh {
        for x in 0..sw {
            for ch in 0..3 {
                let mut sum = 0u32;
                for dy in 0..k {
                    let row = (y * k + dy) * w;
                    for dx in 0..k {
                        sum += big[(row + x * k + dx) * 3 + ch] as u32;
                    }
                }
                out[(y * sw + x) * 3 + ch] = ((sum + (k * k / 2) as u32) / (k * k) as u32) as u8;
            }
        }
    }
    out
}

/// Write `stem.svg` and `stem.png` (supersampled 3×) with the panels side by side (each
/// 560×440 px), each atomically: drawn to a temporary sibling (same extension, which picks
/// the encoder), then renamed; a failed drawing leaves neither a partial figure nor the
/// temporary.
pub fn write_figure(stem: &Path, panels: &[Panel]) -> Result<(), String> {
    register_font();
    let size = (560 * panels.len().max(1) as u32, 440);
    let svg = stem.with_extension("svg");
    atomically(&svg, |tmp| {
        draw_all(SVGBackend::new(tmp, size).into_drawing_area(), panels, 1)
    })?;
    write_png(&stem.with_extension("png"), size, |area, k| {
        draw_all(area, panels, k)
    })
}

/// Run `draw` on a temporary sibling of `path` with the same extension, then rename it over
/// `path`; errors name `path`, and the temporary is removed on failure.
pub(crate) fn atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}.{ext}", std::process::id()));
    let result = draw(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(|e| e.to_string()));
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: {e}", path.display())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each block of the supersampled image becomes its rounded mean, channel by channel.
    #[test]
    fn box_average_takes_each_blocks_mean() {
        // 4×2 pixels, blocks of 2: left block all 0 and 255 alternating in red, right block
        // constant
        let mut big = vec![0u8; 4 * 2 * 3];
        for (k, px) in big.chunks_mut(3).enumerate() {
            let (x, y) = (k % 4, k / 4);
            if x < 2 {
                px[0] = if (x + y) % 2 == 0 { 255 } else { 0 };
            } else {
                px.copy_from_slice(&[10, 20, 30]);
            }
        }
        let small = box_average(&big, 4, (2, 1), 2);
        assert_eq!(small, vec![128, 0, 0, 10, 20, 30]);
    }
}
