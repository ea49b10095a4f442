//! The SVG plots of every report, in one place (plotters' SVG backend: no
//! fonts or system libraries needed): line charts against travel distance or
//! patch length, class timelines, and score-against-k panels.

use std::path::Path;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One line of a line chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Colour; `None` takes the series' place in the palette.
    pub colour: Option<RGBColor>,
}

/// The palette's blue, its first colour.
pub const BLUE: RGBColor = COLOURS[0];
/// The palette's red.
pub const RED: RGBColor = COLOURS[3];

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The axes of a line chart.
pub struct Axes<'a> {
    /// Label of the x axis.
    pub x_label: &'a str,
    /// Label of the y axis.
    pub y_label: &'a str,
    /// The y axis, fixed.
    pub y_range: (f64, f64),
    /// x on a log2 axis.
    pub log2_x: bool,
    /// x values the axis spans even where no series has a point (an
    /// experiment's settings, so that a setting without results keeps its
    /// place); the axis spans every point and these, 0.3 beyond either end.
    pub x_span: &'a [f64],
}

/// The error of a plotters call on the plot at `path`, naming the file.
fn plot_error(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> anyhow::Error + '_ {
    move |e| anyhow!("plot {}: {e}", path.display())
}

/// The chart of [`line_chart`] and [`class_timeline`]: f64 × f64 on an SVG file.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Fills `root` white and builds its chart: `title` on top, x labels below,
/// y labels in a band `y_label_width` pixels wide, axes `x` × `y`.
fn titled_chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    y_label_width: u32,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    err: &impl Fn(&dyn std::fmt::Display) -> anyhow::Error,
) -> Result<Chart<'a, 'b>> {
    root.fill(&WHITE).map_err(|e| err(&e))?;
    ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(y_label_width)
        .build_cartesian_2d(x, y)
        .map_err(|e| err(&e))
}

/// Draws `pts` as a line of width 2 in colour `c`, with a legend entry `label`.
fn labelled_line(
    chart: &mut Chart<'_, '_>,
    pts: Vec<(f64, f64)>,
    c: RGBColor,
    label: String,
    err: &impl Fn(&dyn std::fmt::Display) -> anyhow::Error,
) -> Result<()> {
    chart
        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
        .map_err(|e| err(&e))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    Ok(())
}

/// Draws the legend at `position` and writes the file.
fn legend_and_present<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    root: &DrawingArea<SVGBackend<'b>, Shift>,
    position: SeriesLabelPosition,
    err: &impl Fn(&dyn std::fmt::Display) -> anyhow::Error,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// A line chart with markers.
pub fn line_chart(path: &Path, title: &str, axes: &Axes<'_>, series: &[Series]) -> Result<()> {
    let Axes {
        x_label,
        y_label,
        y_range,
        log2_x,
        x_span,
    } = *axes;
    let tx = |x: f64| if log2_x { x.log2() } else { x };
    let xs = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .chain(x_span.iter().copied())
        .map(tx);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo - 0.3, hi + 0.3)
    } else {
        (0.0, 1.0)
    };
    let root = SVGBackend::new(path, (760, 460)).into_drawing_area();
    let err = plot_error(path);
    let mut chart = titled_chart(&root, title, 55, lo..hi, y_range.0..y_range.1, &err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&|x| {
            if log2_x {
                format!("{}", 2f64.powf(*x).round())
            } else {
                format!("{x:.0}")
            }
        })
        .draw()
        .map_err(|e| err(&e))?;
    for (i, s) in series.iter().enumerate() {
        let c = s.colour.unwrap_or(COLOURS[i % COLOURS.len()]);
        let pts: Vec<(f64, f64)> = s.points.iter().map(|&(x, y)| (tx(x), y)).collect();
        labelled_line(&mut chart, pts.clone(), c, s.label.clone(), &err)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(|e| err(&e))?;
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::LowerRight, &err)
}

/// A reliability diagram: for each curve, the accuracy against the mean
/// confidence of every non-empty bin (markers sized by nothing, joined in
/// bin order), beside the diagonal of a calibrated classifier; both axes
/// [0, 1].
pub fn reliability_diagram(path: &Path, title: &str, curves: &[Series]) -> Result<()> {
    let root = SVGBackend::new(path, (560, 520)).into_drawing_area();
    let err = plot_error(path);
    let mut chart = titled_chart(&root, title, 55, 0.0..1.0, 0.0..1.0, &err)?;
    chart
        .configure_mesh()
        .x_desc("confidence (largest posterior), bin mean")
        .y_desc("accuracy in the bin")
        .x_label_formatter(&|x| format!("{x:.1}"))
        .y_label_formatter(&|y| format!("{y:.1}"))
        .draw()
        .map_err(|e| err(&e))?;
    labelled_line(
        &mut chart,
        vec![(0.0, 0.0), (1.0, 1.0)],
        COLOURS[7],
        "calibrated".into(),
        &err,
    )?;
    for (i, s) in curves.iter().enumerate() {
        let c = s.colour.unwrap_or(COLOURS[i % COLOURS.len()]);
        labelled_line(&mut chart, s.points.clone(), c, s.label.clone(), &err)?;
        chart
            .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(|e| err(&e))?;
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperLeft, &err)
}

/// Class over time as step lines: one series per row (true, single, filtered),
/// y = class index with the class names as tick labels.
pub fn class_timeline(
    path: &Path,
    title: &str,
    class_names: &[String],
    rows: &[(&str, &[u32])],
) -> Result<()> {
    let n = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let k = class_names.len();
    let root = SVGBackend::new(path, (900, 160 + 90 * rows.len() as u32)).into_drawing_area();
    let err = plot_error(path);
    let y_range = -0.5f64..(k as f64 - 0.5);
    let mut chart = titled_chart(&root, title, 100, 0f64..n as f64, y_range, &err)?;
    let names = class_names.to_vec();
    chart
        .configure_mesh()
        .x_desc("window (1 s each)")
        .y_labels(k)
        .y_label_formatter(&move |y| {
            let i = y.round();
            if (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(|e| err(&e))?;
    for (ri, (label, classes)) in rows.iter().enumerate() {
        let c = COLOURS[ri % COLOURS.len()];
        // Offset each row a little so that coinciding lines stay visible.
        let off = (ri as f64 - (rows.len() as f64 - 1.0) / 2.0) * 0.08;
        let mut pts = Vec::with_capacity(2 * classes.len());
        for (t, &cl) in classes.iter().enumerate() {
            pts.push((t as f64, f64::from(cl) + off));
            pts.push((t as f64 + 1.0, f64::from(cl) + off));
        }
        labelled_line(&mut chart, pts, c, label.to_string(), &err)?;
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperRight, &err)
}

/// One panel of [`score_panels`]: a score against k.
pub struct Panel {
    /// Panel title.
    pub caption: String,
    /// (k, score) of every candidate; non-finite scores are left out.
    pub scores: Vec<(usize, f64)>,
    /// The chosen k, drawn as a filled red marker.
    pub chosen: usize,
}

/// One panel per entry in a grid of two columns: its score against k (1 to
/// `k_max`), the true k as a dashed line and the chosen k as a red marker.
pub fn score_panels(
    path: &Path,
    title: &str,
    k_true: usize,
    k_max: usize,
    panels: &[Panel],
) -> Result<()> {
    let err = plot_error(path);
    let cols = 2usize;
    let grid_rows = panels.len().max(1).div_ceil(cols);
    let root = SVGBackend::new(path, (900, 40 + 260 * grid_rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 18))
        .map_err(|e| err(&e))?;
    let areas = root.split_evenly((grid_rows, cols));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let pts: Vec<(f64, f64)> = panel
            .scores
            .iter()
            .filter(|(_, s)| s.is_finite())
            .map(|&(k, s)| (k as f64, s))
            .collect();
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        let (lo, hi) = if lo.is_finite() && hi > lo {
            let pad = 0.08 * (hi - lo);
            (lo - pad, hi + pad)
        } else if lo.is_finite() {
            (lo - 1.0, lo + 1.0)
        } else {
            (0.0, 1.0)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.caption, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(62)
            .build_cartesian_2d(0.5f64..(k_max as f64 + 0.5), lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("k")
            .x_labels(k_max)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.3e}"))
            .draw()
            .map_err(|e| err(&e))?;
        // The true k, dashed.
        let kt = k_true as f64;
        let steps = 24;
        chart
            .draw_series((0..steps).step_by(2).map(|i| {
                let y0 = lo + (hi - lo) * i as f64 / steps as f64;
                let y1 = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
                PathElement::new(vec![(kt, y0), (kt, y1)], BLACK.mix(0.6))
            }))
            .map_err(|e| err(&e))?;
        chart
            .draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(2)))
            .map_err(|e| err(&e))?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))
            .map_err(|e| err(&e))?;
        if let Some(&p) = pts.iter().rev().find(|p| p.0 == panel.chosen as f64) {
            chart
                .draw_series(std::iter::once(Circle::new(p, 6, RED.filled())))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
