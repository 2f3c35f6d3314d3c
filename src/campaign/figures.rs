//! The figures of a campaign report (SVG, plotters): an atlas of graphs coloured by a metric
//! and a heat map of a metric over two numeric axes, each with a colour bar; the CDF is the
//! simulator's curves figure ([`crate::sim::figures::curves_figure`]). Every figure is drawn
//! under a temporary name and renamed when complete ([`write_atomically`]).
//!
//! Each cell of either figure is one SVG `<polygon>` (the colour bar and the plates are
//! `<rect>`s) and each vehicle of an atlas cell one `<circle>`, so a reader can count them.

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{IntoSegmentedCoord, SegmentValue};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::results::ResultsError;

/// The colour of a cell without a value.
const NO_VALUE: RGBColor = RGBColor(0xc8, 0xc8, 0xc8);

/// Steps of a colour bar.
const BAR_STEPS: usize = 64;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A figure that could not be drawn at `path`, as an I/O error of the file.
pub(crate) fn figure_error(path: &Path, e: impl std::fmt::Display) -> ResultsError {
    ResultsError::Io { path: path.display().to_string(), source: std::io::Error::other(format!("cannot draw: {e}")) }
}

/// Draws a figure with `draw` into `dir/.NAME.tmp`, then renames it to `dir/NAME`: a figure
/// under its name is complete. `dir` is created if missing; on an error the temporary file is
/// removed.
pub(crate) fn write_atomically(
    dir: &Path,
    name: &str,
    draw: impl FnOnce(&Path) -> Result<(), ResultsError>,
) -> Result<PathBuf, ResultsError> {
    fn io(path: &Path) -> impl Fn(std::io::Error) -> ResultsError + '_ {
        move |source| ResultsError::Io { path: path.display().to_string(), source }
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let temporary = dir.join(format!(".{name}.tmp"));
    let path = dir.join(name);
    let drawn = draw(&temporary).and_then(|()| std::fs::rename(&temporary, &path).map_err(io(&path)));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    drawn.map(|()| path)
}

/// Viridis at nine evenly spaced points (dark purple to yellow), interpolated linearly between.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (0x44, 0x01, 0x54),
    (0x47, 0x2d, 0x7b),
    (0x3b, 0x52, 0x8b),
    (0x2c, 0x72, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x28, 0xae, 0x80),
    (0x5e, 0xc9, 0x62),
    (0xad, 0xdc, 0x30),
    (0xfd, 0xe7, 0x25),
];

/// The colour of `value` on the scale `lo..=hi` (viridis: dark is low), grey for none.
fn shade(value: Option<f64>, range: Option<(f64, f64)>) -> RGBColor {
    let (Some(v), Some((lo, hi))) = (value, range) else { return NO_VALUE };
    let f = if hi > lo { ((v - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.5 };
    let at = f * (VIRIDIS.len() - 1) as f64;
    let k = (at.floor() as usize).min(VIRIDIS.len() - 2);
    let t = at - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + t * (f64::from(b) - f64::from(a))).round().clamp(0.0, 255.0) as u8;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Black or white, whichever reads on `c`.
fn ink(c: RGBColor) -> RGBColor {
    let luma = 0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2);
    if luma > 140.0 {
        BLACK
    } else {
        WHITE
    }
}

/// The smallest and largest value (`None` when there is none).
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    lo.is_finite().then_some((lo, hi))
}

/// A number for a label: 4 significant digits.
pub(crate) fn short(x: f64) -> String {
    if x != 0.0 && !(1e-3..1e5).contains(&x.abs()) {
        format!("{x:.3e}")
    } else {
        let text = format!("{x:.4}");
        let text = text.trim_end_matches('0').trim_end_matches('.');
        if text.is_empty() || text == "-" {
            "0".to_string()
        } else {
            text.to_string()
        }
    }
}

/// A vertical colour bar over `range` in `area` (none without a value), labelled `label`, with
/// a grey swatch for cells without a value when `missing`.
fn colour_bar(area: &Area, path: &Path, range: Option<(f64, f64)>, label: &str, missing: bool) -> Result<(), ResultsError> {
    let h = i32::try_from(area.dim_in_pixel().1).unwrap_or(0);
    let (top, bottom, left) = (30, h - if missing { 70 } else { 40 }, 10);
    let width = 22;
    let err = |e| figure_error(path, e);
    let font = ("sans-serif", 13).into_font();
    area.draw(&Text::new(label.to_string(), (left, 8), font.clone())).map_err(err)?;
    let Some((lo, hi)) = range else {
        let style = TextStyle::from(font).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Rectangle::new([(left, top), (left + width, top + 16)], NO_VALUE.filled())).map_err(err)?;
        area.draw(&Text::new("no value", (left + width + 7, top + 8), style)).map_err(err)?;
        return Ok(());
    };
    let height = f64::from((bottom - top).max(1));
    for k in 0..BAR_STEPS {
        let f0 = k as f64 / BAR_STEPS as f64;
        let f1 = (k + 1) as f64 / BAR_STEPS as f64;
        let y0 = bottom - (f0 * height).round() as i32;
        let y1 = bottom - (f1 * height).round() as i32;
        let value = lo + (f0 + f1) / 2.0 * (hi - lo);
        area.draw(&Rectangle::new([(left, y1), (left + width, y0)], shade(Some(value), range).filled())).map_err(err)?;
    }
    area.draw(&Rectangle::new([(left, top), (left + width, bottom)], BLACK.stroke_width(1))).map_err(err)?;
    let ticks = if hi > lo { 5 } else { 1 };
    for t in 0..ticks {
        let f = if ticks == 1 { 0.5 } else { t as f64 / (ticks - 1) as f64 };
        let y = bottom - (f * height).round() as i32;
        let value = if ticks == 1 { lo } else { lo + f * (hi - lo) };
        area.draw(&PathElement::new(vec![(left + width, y), (left + width + 4, y)], BLACK.stroke_width(1))).map_err(err)?;
        let style = TextStyle::from(font.clone()).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(short(value), (left + width + 7, y), style)).map_err(err)?;
    }
    if missing {
        let y = h - 45;
        area.draw(&Rectangle::new([(left, y), (left + width, y + 16)], NO_VALUE.filled())).map_err(err)?;
        let style = TextStyle::from(font).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new("no value", (left + width + 7, y + 8), style)).map_err(err)?;
    }
    Ok(())
}

/// A cell as one polygon: the rectangle `(x0, y0)–(x1, y1)`.
fn cell_polygon<C: Clone>(x0: C, y0: C, x1: C, y1: C, colour: RGBColor) -> Polygon<(C, C)> {
    Polygon::new(vec![(x0.clone(), y0.clone()), (x1.clone(), y0), (x1, y1.clone()), (x0, y1)], colour.filled())
}

/// One cell of an atlas: a graph with its informed vehicles, its label and its value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AtlasCell {
    /// The label (the graph's).
    pub(crate) label: String,
    /// The adjacency matrix, when it reads as one (else the cell shows no graph).
    pub(crate) adjacency: Option<Vec<Vec<f64>>>,
    /// The pinning gains, one per vehicle (`> 0`: informed).
    pub(crate) informed: Vec<f64>,
    /// The metric's value (the median of the cell's rows), `None` without one.
    pub(crate) value: Option<f64>,
}

/// An atlas: one cell per graph and informed set, coloured by its value, the graph drawn on
/// a white plate (vehicles on a circle, informed ones black, the others grey), its label and
/// value below; a colour bar on the right.
pub(crate) fn atlas_figure(path: &Path, title: &str, metric: &str, cells: &[AtlasCell]) -> Result<(), ResultsError> {
    let err = |e| figure_error(path, e);
    let count = cells.len().max(1);
    let columns = ((count as f64 * 1.6).sqrt().ceil() as usize).clamp(1, count);
    let rows = count.div_ceil(columns);
    let side: u32 = match columns {
        0..=4 => 150,
        5..=8 => 120,
        9..=16 => 80,
        _ => 56,
    };
    let (grid_w, grid_h) = (side * columns as u32, side * rows as u32);
    let size = (grid_w + 130 + 20, grid_h + 60);
    {
        let root = SVGBackend::new(path, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(err)?;
        let (grid, bar) = root.split_horizontally(grid_w + 10);
        let grid = grid.margin(0, 0, 10, 0);
        let range = span(cells.iter().filter_map(|c| c.value));
        let areas = grid.shrink((0, 0), (grid_w, grid_h)).split_evenly((rows, columns));
        for (cell, area) in cells.iter().zip(&areas) {
            draw_atlas_cell(area, path, cell, range, side)?;
        }
        colour_bar(&bar, path, range, metric, cells.iter().any(|c| c.value.is_none()))?;
        root.present().map_err(err)?;
    }
    Ok(())
}

fn draw_atlas_cell(area: &Area, path: &Path, cell: &AtlasCell, range: Option<(f64, f64)>, side: u32) -> Result<(), ResultsError> {
    let err = |e| figure_error(path, e);
    let s = i32::try_from(side).unwrap_or(56);
    let colour = shade(cell.value, range);
    area.draw(&cell_polygon(2, 2, s - 2, s - 2, colour)).map_err(err)?;
    // The plate: the top three quarters, inset.
    let (px0, py0, px1, py1) = (s / 12, s / 12, s - s / 12, s * 3 / 4);
    area.draw(&Rectangle::new([(px0, py0), (px1, py1)], WHITE.filled())).map_err(err)?;
    if let Some(adjacency) = &cell.adjacency {
        let n = adjacency.len();
        let (cx, cy) = (f64::from(px0 + px1) / 2.0, f64::from(py0 + py1) / 2.0);
        let radius = f64::from((px1 - px0).min(py1 - py0)) * 0.38;
        let at = |i: usize| {
            let angle = std::f64::consts::TAU * i as f64 / n.max(1) as f64 - std::f64::consts::FRAC_PI_2;
            let (x, y) = if n == 1 { (cx, cy) } else { (cx + radius * angle.cos(), cy + radius * angle.sin()) };
            (x.round() as i32, y.round() as i32)
        };
        for (i, row) in adjacency.iter().enumerate() {
            for (j, &w) in row.iter().enumerate().skip(i + 1) {
                if w != 0.0 {
                    area.draw(&PathElement::new(vec![at(i), at(j)], BLACK.stroke_width(1))).map_err(err)?;
                }
            }
        }
        let dot = (side / 22).max(2);
        for i in 0..n {
            let informed = cell.informed.get(i).is_some_and(|&b| b > 0.0);
            let style = if informed { BLACK.filled() } else { RGBColor(0x90, 0x90, 0x90).filled() };
            area.draw(&Circle::new(at(i), dot, style)).map_err(err)?;
        }
    }
    let font_size = if side >= 100 { 12 } else { 9 };
    let style = ("sans-serif", font_size).into_font().color(&ink(colour)).pos(Pos::new(HPos::Center, VPos::Center));
    let value = cell.value.map_or_else(|| "none".to_string(), short);
    let text = if side >= 100 { format!("{}: {value}", cell.label) } else { value };
    area.draw(&Text::new(text, (s / 2, (py1 + s - 2) / 2), style)).map_err(err)?;
    Ok(())
}

/// A heat map's data: the distinct values of each axis, sorted, and each occupied cell's
/// position `(i, j)` in them with its value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HeatMap {
    /// The two axes' column names (x, y).
    pub(crate) axes: (String, String),
    /// The x axis' distinct values, ascending.
    pub(crate) xs: Vec<f64>,
    /// The y axis' distinct values, ascending.
    pub(crate) ys: Vec<f64>,
    /// The cells that have rows: `(i, j, value)`, `value` the median of the metric there.
    pub(crate) cells: Vec<(usize, usize, Option<f64>)>,
}

/// A heat map: one rectangle per occupied `(x, y)` cell of the two axes' distinct values (each
/// value one column or row, labelled with it), coloured by its value; a colour bar on the right.
pub(crate) fn heat_map_figure(path: &Path, title: &str, metric: &str, map: &HeatMap) -> Result<(), ResultsError> {
    let err = |e| figure_error(path, e);
    let (nx, ny) = (map.xs.len().max(1), map.ys.len().max(1));
    {
        let root = SVGBackend::new(path, (880, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (plot, bar) = root.split_horizontally(740);
        let label = |values: &[f64], every: usize| {
            let values = values.to_vec();
            move |v: &SegmentValue<usize>| match v {
                SegmentValue::CenterOf(i) if i % every == 0 => values.get(*i).map_or_else(String::new, |x| short(*x)),
                _ => String::new(),
            }
        };
        let (x_label, y_label) = (label(&map.xs, nx.div_ceil(16)), label(&map.ys, ny.div_ceil(20)));
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((0..nx - 1).into_segmented(), (0..ny - 1).into_segmented())
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx)
            .y_labels(ny)
            .x_label_formatter(&x_label)
            .y_label_formatter(&y_label)
            .x_desc(map.axes.0.as_str())
            .y_desc(map.axes.1.as_str())
            .draw()
            .map_err(err)?;
        let range = span(map.cells.iter().filter_map(|c| c.2));
        // Segment i spans Exact(i) to Exact(i + 1); the last one ends at Last.
        let edge = |i: usize, n: usize| if i < n { SegmentValue::Exact(i) } else { SegmentValue::Last };
        let polygon = |&(i, j, v): &(usize, usize, Option<f64>)| {
            cell_polygon(edge(i, nx), edge(j, ny), edge(i + 1, nx), edge(j + 1, ny), shade(v, range))
        };
        chart.draw_series(map.cells.iter().map(polygon)).map_err(err)?;
        colour_bar(&bar.margin(40, 0, 0, 0), path, range, metric, map.cells.iter().any(|c| c.2.is_none()))?;
        root.present().map_err(err)?;
    }
    Ok(())
}
