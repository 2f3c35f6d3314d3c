//! SVG figures in the manner of the paper's Figs. 2–11: position and velocity errors of each
//! vehicle, north (x) and east (y), against time, and the trajectories of the target and the
//! vehicles in the horizontal plane (east to the right, north up).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{Run, SimError};

/// File names written by [`write_figures`], in order.
pub(crate) const FIGURE_FILES: [&str; 5] =
    ["position-error-north.svg", "position-error-east.svg", "velocity-error-north.svg", "velocity-error-east.svg", "trajectories.svg"];

const COLORS: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

/// Switch markers beyond this many are not drawn (the title says how many there were).
const MAX_MARKED_SWITCHES: usize = 500;

fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Output(format!("cannot draw {}: {e}", path.display()))
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// A white 800×480 SVG drawing area at `path`.
fn canvas<'b>(path: &'b Path) -> Result<DrawingArea<SVGBackend<'b>, plotters::coord::Shift>, SimError> {
    let root = SVGBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out_err(path, e))?;
    Ok(root)
}

/// The chart every figure draws on: caption, margins, x and y ranges, labelled mesh.
fn chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    path: &Path,
    (title, size): (&str, u32),
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, 'b>, SimError> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", size))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(|e| out_err(path, e))?;
    chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).draw().map_err(|e| out_err(path, e))?;
    Ok(chart)
}

fn time_plot(run: &Run, dir: &Path, file: &str, suffix: &str, title: &str, unit: &str) -> Result<PathBuf, SimError> {
    let path = dir.join(file);
    let traj = &run.trajectory;
    let t = traj.column("t").expect("t column");
    let n = run.summary.vehicles.len();
    let series: Vec<Vec<f64>> = (1..=n).map(|i| traj.column(&format!("uuv{i}_{suffix}")).expect("error column")).collect();
    let (y0, y1) = range(series.iter().flatten().copied());
    let x1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    {
        let root = canvas(&path)?;
        let mut chart = chart(&root, &path, (title, 20), (0.0..x1, y0..y1), ("t [s]", unit))?;
        let switches = run.summary.topology.as_ref().map_or(&[][..], |t| &t.switch_times[..]);
        if switches.len() <= MAX_MARKED_SWITCHES {
            let grey = BLACK.mix(0.35);
            for &at in switches {
                chart.draw_series(LineSeries::new([(at, y0), (at, y1)], grey.stroke_width(1))).map_err(|e| out_err(&path, e))?;
            }
        }
        for (i, s) in series.iter().enumerate() {
            let c = color(i);
            chart
                .draw_series(LineSeries::new(t.iter().copied().zip(s.iter().copied()), c.stroke_width(2)))
                .map_err(|e| out_err(&path, e))?
                .label(format!("UUV{}", i + 1))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(|e| out_err(&path, e))?;
        root.present().map_err(|e| out_err(&path, e))?;
    }
    Ok(path)
}

fn trajectory_plot(run: &Run, dir: &Path) -> Result<PathBuf, SimError> {
    let path = dir.join(FIGURE_FILES[4]);
    let traj = &run.trajectory;
    let n = run.summary.vehicles.len();
    let mut paths: Vec<(String, Vec<f64>, Vec<f64>)> =
        vec![("target".into(), traj.column("target_y").expect("col"), traj.column("target_x").expect("col"))];
    for i in 1..=n {
        paths.push((format!("UUV{i}"), traj.column(&format!("uuv{i}_y")).expect("col"), traj.column(&format!("uuv{i}_x")).expect("col")));
    }
    let (e0, e1) = range(paths.iter().flat_map(|p| p.1.iter().copied()));
    let (n0, n1) = range(paths.iter().flat_map(|p| p.2.iter().copied()));
    {
        let root = SVGBackend::new(&path, (720, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| out_err(&path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Trajectories of the target and the vehicles", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(e0..e1, n0..n1)
            .map_err(|e| out_err(&path, e))?;
        chart.configure_mesh().x_desc("east y [m]").y_desc("north x [m]").draw().map_err(|e| out_err(&path, e))?;
        for (k, (label, east, north)) in paths.iter().enumerate() {
            let c = if k == 0 { BLACK } else { color(k - 1) };
            let width = if k == 0 { 3 } else { 2 };
            chart
                .draw_series(LineSeries::new(east.iter().copied().zip(north.iter().copied()), c.stroke_width(width)))
                .map_err(|e| out_err(&path, e))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(width)));
            if let (Some(&x), Some(&y)) = (east.first(), north.first()) {
                chart.draw_series(std::iter::once(Circle::new((x, y), 4, c.filled()))).map_err(|e| out_err(&path, e))?;
            }
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(|e| out_err(&path, e))?;
        root.present().map_err(|e| out_err(&path, e))?;
    }
    Ok(path)
}

/// The figures' title suffix: the delay, and the topology's switches (grey vertical lines).
fn channel_caption(run: &Run) -> String {
    let s = &run.summary;
    let delay = match &s.delay {
        Some(d) if d.realized.max > d.realized.min => {
            format!("{} delay in [{:.4}, {:.4}] s", d.profile.kind(), d.realized.min, d.realized.max)
        }
        _ if s.tau > 0.0 => format!("tau = {} s", s.tau),
        _ => "no delay".to_string(),
    };
    match &s.topology {
        Some(t) if t.switch_times.len() > MAX_MARKED_SWITCHES => format!(" ({delay}; {} switches, not marked)", t.switch_times.len()),
        Some(t) if !t.switch_times.is_empty() => format!(" ({delay}; | = topology switch)"),
        _ => format!(" ({delay})"),
    }
}

/// Writes the five figures into `dir` and returns their paths.
pub fn write_figures(run: &Run, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let delay = channel_caption(run);
    Ok(vec![
        time_plot(run, dir, FIGURE_FILES[0], "ex", &format!("Position errors in north{delay}"), "x_i - x_0 [m]")?,
        time_plot(run, dir, FIGURE_FILES[1], "ey", &format!("Position errors in east{delay}"), "y_i - y_0 [m]")?,
        time_plot(run, dir, FIGURE_FILES[2], "evx", &format!("Velocity errors in north{delay}"), "vx_i - vx_0 [m/s]")?,
        time_plot(run, dir, FIGURE_FILES[3], "evy", &format!("Velocity errors in east{delay}"), "vy_i - vy_0 [m/s]")?,
        trajectory_plot(run, dir)?,
    ])
}

/// The position error norms `‖e_p,i(t)‖` of a run with each vehicle's certified ultimate bound
/// drawn as a dashed line in its colour and the band below the largest bound shaded: the picture
/// of "the error settles inside what was proved".
pub fn bound_figure(run: &Run, bounds: &[f64], path: &Path, title: &str) -> Result<PathBuf, SimError> {
    let traj = &run.trajectory;
    let t = traj.column("t").ok_or_else(|| out_err(path, "no t column"))?;
    let n = run.summary.vehicles.len();
    let mut norms = Vec::with_capacity(n);
    for i in 1..=n {
        let (ex, ey) = (traj.column(&format!("uuv{i}_ex")), traj.column(&format!("uuv{i}_ey")));
        let (ex, ey) = ex.zip(ey).ok_or_else(|| out_err(path, "no error columns"))?;
        norms.push(ex.iter().zip(&ey).map(|(x, y)| x.hypot(*y)).collect::<Vec<f64>>());
    }
    let top = bounds.iter().copied().fold(0.0, f64::max);
    let (_, y1) = range(norms.iter().flatten().copied().chain([top]));
    let x1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    {
        let root = canvas(path)?;
        let mut chart = chart(&root, path, (title, 18), (0.0..x1, 0.0..y1), ("t [s]", "|e_p,i| [m]"))?;
        chart
            .draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (x1, top)], BLUE.mix(0.08).filled())))
            .map_err(|e| out_err(path, e))?;
        for (i, s) in norms.iter().enumerate() {
            let c = color(i);
            chart
                .draw_series(LineSeries::new(t.iter().copied().zip(s.iter().copied()), c.stroke_width(2)))
                .map_err(|e| out_err(path, e))?
                .label(format!("UUV{} (certified {:.2} m)", i + 1, bounds.get(i).copied().unwrap_or(f64::NAN)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            if let Some(&b) = bounds.get(i) {
                let dashes = (0..60).map(|k| (k as f64 * x1 / 60.0, (k as f64 + 0.5) * x1 / 60.0));
                for (a, z) in dashes {
                    chart.draw_series(LineSeries::new([(a, b), (z, b)], c.stroke_width(1))).map_err(|e| out_err(path, e))?;
                }
            }
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(|e| out_err(path, e))?;
        root.present().map_err(|e| out_err(path, e))?;
    }
    Ok(path.to_path_buf())
}

/// The empirical CDF of `sorted` (ascending) as a staircase to draw: from `(first, 0)`, up by
/// `1/n` at each value. Its step points `(x_i, (i+1)/n)` are every second point.
pub(crate) fn empirical_cdf(sorted: &[f64]) -> Vec<(f64, f64)> {
    let n = sorted.len().max(1) as f64;
    let mut points = vec![(sorted.first().copied().unwrap_or(0.0), 0.0)];
    for (i, x) in sorted.iter().enumerate() {
        points.push((*x, i as f64 / n));
        points.push((*x, (i + 1) as f64 / n));
    }
    points
}

/// One curve of [`curves_figure`]: a line through its points, or markers only.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The legend entry.
    pub label: String,
    /// The `(x, y)` points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Draw a marker at each point and no line.
    pub markers_only: bool,
}

/// An x–y figure of several curves with a legend (the docs' trade-off and decay-rate pictures).
pub fn curves_figure(path: &Path, title: &str, axes: (&str, &str), curves: &[Curve]) -> Result<PathBuf, SimError> {
    let (x0, x1) = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)));
    let (y0, y1) = range(curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)));
    {
        let root = canvas(path)?;
        let mut chart = chart(&root, path, (title, 18), (x0..x1, y0..y1), axes)?;
        for (i, curve) in curves.iter().enumerate() {
            let c = color(i);
            let points = curve.points.iter().copied();
            let series = if curve.markers_only {
                chart.draw_series(points.map(move |p| Circle::new(p, 5, c.filled()))).map_err(|e| out_err(path, e))?
            } else {
                chart.draw_series(LineSeries::new(points, c.stroke_width(2))).map_err(|e| out_err(path, e))?
            };
            series.label(curve.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(|e| out_err(path, e))?;
        root.present().map_err(|e| out_err(path, e))?;
    }
    Ok(path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_curves_figure_is_an_svg_with_every_label() {
        let path = std::env::temp_dir().join(format!("uuvlmi-curves-{}.svg", std::process::id()));
        let curves = [
            Curve { label: "line A".into(), points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, 0.5)], markers_only: false },
            Curve { label: "marker B".into(), points: vec![(1.5, 1.5)], markers_only: true },
        ];
        curves_figure(&path, "title T", ("x", "y"), &curves).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(svg.starts_with("<svg"), "not an SVG");
        for text in ["line A", "marker B", "title T"] {
            assert!(svg.contains(text), "{text} missing");
        }
        assert_eq!(svg.matches("<circle").count(), 1, "the one marker (legends are line samples)");
    }
}
