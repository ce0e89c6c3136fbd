//! Figures as PNG and SVG, drawn with plotters and an embedded font (DejaVu Sans, `assets/`;
//! no system font library is needed), written atomically like the reports.
//!
//! One chart model serves every experiment: series drawn as lines, points or steps, each told
//! apart by colour *and* by dash or marker (so the figures survive grey-scale printing and
//! colour blindness); interquartile bands; a log axis with ticks at decades; integer ticks for
//! step axes; and the legend in a panel of its own beside the plot, never over the data.
//!
//! For the flexible PUMA (`crate::puma`): the stick's shape with the ball's path on equal
//! scales, joint-velocity profiles as steps, the learned range against iterations, and the
//! max-throw study's distance against release time.
//!
//! For Table 2: learning curves (performance against tries, log axis, mean with the band of the
//! middle half of the runs, Opt as a line), the learned table's effort against distance beside
//! the optimum (1-d rows), and the learned 1-d joint-velocity profiles as steps.

use std::path::Path;

use plotters::coord::combinators::IntoLogRange;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::error::ExperimentError;
use crate::persist::write_atomic;
use crate::table2::{Cell, Learners, Row, Run, Table2};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// Figure size in pixels.
const SIZE: (u32, u32) = (1000, 560);
/// Width of the legend panel on the right.
const LEGEND_WIDTH: u32 = 250;

/// A colour-blind-safe palette (Okabe & Ito), then greys.
pub(crate) const COLORS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(120, 120, 120),
];

/// A point marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Marker {
    /// No marker.
    None,
    /// A filled circle.
    Circle,
    /// A filled square.
    Square,
    /// A triangle.
    Triangle,
    /// A cross.
    Cross,
}

impl Marker {
    /// The i-th marker of a cycle that never repeats a neighbour.
    pub(crate) fn nth(i: usize) -> Marker {
        [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Cross][i % 4]
    }
}

/// How one series looks: colour, solid or dashed, marker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Style {
    /// Colour.
    pub color: RGBColor,
    /// Dashed line.
    pub dashed: bool,
    /// Marker at each point.
    pub marker: Marker,
}

impl Style {
    /// The i-th style: colour i, solid for even i and dashed for odd, marker i.
    pub(crate) fn nth(i: usize) -> Style {
        Style { color: COLORS[i % COLORS.len()], dashed: i % 2 == 1, marker: Marker::nth(i) }
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Points joined by straight lines.
    Line,
    /// Points only.
    Points,
    /// Piecewise constant: point (k, v) holds v over [k − 1, k] (a velocity setpoint of step k).
    Steps,
}

/// One series.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    /// Legend text.
    pub name: String,
    /// Points in data coordinates (x > 0 on a log axis).
    pub points: Vec<(f64, f64)>,
    /// Look.
    pub style: Style,
    /// Drawing kind.
    pub kind: Kind,
}

/// A shaded band between two curves over the same x values (the middle half of the runs).
#[derive(Debug, Clone)]
pub(crate) struct Band {
    /// Legend text.
    pub name: String,
    /// (x, lower, upper).
    pub points: Vec<(f64, f64, f64)>,
    /// Colour (drawn translucent).
    pub color: RGBColor,
}

/// The x axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum XAxis {
    /// Linear, automatic ticks.
    Linear,
    /// Logarithmic, ticks at decades (grid lines at 2 and 5 times them).
    Log,
    /// Linear with a tick at every integer (steps).
    Integer,
}

/// A chart.
#[derive(Debug, Clone)]
pub(crate) struct Chart {
    /// Caption.
    pub title: String,
    /// x axis title.
    pub x_label: String,
    /// y axis title.
    pub y_label: String,
    /// x axis kind.
    pub x_axis: XAxis,
    /// Bands, drawn under the series.
    pub bands: Vec<Band>,
    /// Series (one with an empty name is drawn but has no line in the legend).
    pub series: Vec<Series>,
}

fn plot_err<E: std::fmt::Display>(e: E) -> ExperimentError {
    ExperimentError::Plot(e.to_string())
}

/// "10", "100", "1k", "10k", "100k", "1M" for 10^e.
fn decade_label(e: i32) -> String {
    match e {
        i32::MIN..=-1 => format!("1e{e}"),
        0..=2 => format!("{}", 10u64.pow(e as u32)),
        3..=5 => format!("{}k", 10u64.pow(e as u32 - 3)),
        _ => format!("{}M", 10u64.pow(e as u32 - 6)),
    }
}

/// A tick label: no more digits than the magnitude needs, trailing zeros dropped.
fn tick(v: f64) -> String {
    let a = v.abs();
    let digits = if a >= 100.0 || a == 0.0 {
        0
    } else if a >= 10.0 {
        1
    } else {
        2
    };
    let s = format!("{v:.digits$}");
    let s =
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_owned() } else { s };
    if s == "-0" { "0".into() } else { s }
}

impl Chart {
    /// x as the bounds see it (log10 on a log axis, so that the step width is one decade).
    fn tx(&self, x: f64) -> f64 {
        if self.x_axis == XAxis::Log { x.log10() } else { x }
    }

    fn bounds(&self) -> Option<(f64, f64, f64, f64)> {
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        let mut see = |x: f64, y: f64| {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        };
        for s in &self.series {
            for &(x, y) in &s.points {
                let x = self.tx(x);
                if s.kind == Kind::Steps {
                    see(x - 1.0, y);
                }
                see(x, y);
            }
        }
        for b in &self.bands {
            for &(x, lo, hi) in &b.points {
                see(self.tx(x), lo);
                see(self.tx(x), hi);
            }
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return None;
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        // Effort and penalty axes start at 0; signed data gets a margin on both sides.
        let pad = 0.06 * (y1 - y0).max(y1.abs() * 1e-3).max(1e-9);
        let y0 = if y0 >= 0.0 { 0.0 } else { y0 - pad };
        Some((x0, x1, y0, y1 + pad))
    }
}

fn draw_marker<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    area: &DrawingArea<DB, CT>,
    p: (f64, f64),
    style: &Style,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let c = style.color;
    let r = match style.marker {
        Marker::None => return Ok(()),
        Marker::Circle => area.draw(&Circle::new(p, 4, c.filled())),
        Marker::Square => {
            area.draw(&(EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())))
        }
        Marker::Triangle => area.draw(&TriangleMarker::new(p, 5, c.filled())),
        Marker::Cross => area.draw(&Cross::new(p, 4, c.stroke_width(2))),
    };
    r.map_err(plot_err)
}

fn draw_path<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
    area: &DrawingArea<DB, CT>,
    path: Vec<(f64, f64)>,
    style: &Style,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let stroke = style.color.stroke_width(2);
    let r = if style.dashed {
        area.draw(&DashedPathElement::new(path, 8, 5, stroke))
    } else {
        area.draw(&PathElement::new(path, stroke))
    };
    r.map_err(plot_err)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let (x0, x1, y0, y1) = chart
        .bounds()
        .ok_or_else(|| ExperimentError::Plot(format!("{}: nothing to draw", chart.title)))?;
    let (plot_area, legend_area) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    // Tick counts: decades on a log axis, every integer on a step axis.
    let span = (x1.floor() - x0.ceil()).max(0.0) as usize + 1;
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .caption(&chart.title, ("sans-serif", 21))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70);
    let x_axis = chart.x_axis;
    let x_fmt = move |v: &f64| match x_axis {
        XAxis::Log => {
            let e = v.log10();
            if (e - e.round()).abs() < 1e-9 {
                decade_label(e.round() as i32)
            } else {
                String::new()
            }
        }
        XAxis::Integer => {
            if (v - v.round()).abs() < 1e-9 {
                format!("{}", v.round() as i64)
            } else {
                String::new()
            }
        }
        XAxis::Linear => tick(*v),
    };
    // Two arms (the key-point decorator changes the coordinate type).
    macro_rules! body {
        ($c:expr) => {{
            let mut c = $c;
            let mut mesh = c.configure_mesh();
            if x_axis != XAxis::Linear {
                mesh.x_labels(span);
            }
            mesh.x_desc(chart.x_label.as_str())
                .y_desc(chart.y_label.as_str())
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(plot_err)?;
            let area = c.plotting_area();
            for b in &chart.bands {
                let mut poly: Vec<(f64, f64)> =
                    b.points.iter().map(|&(x, _, hi)| (x, hi)).collect();
                poly.extend(b.points.iter().rev().map(|&(x, lo, _)| (x, lo)));
                area.draw(&Polygon::new(poly, b.color.mix(0.18).filled())).map_err(plot_err)?;
            }
            for s in &chart.series {
                let pts = s.points.clone();
                match s.kind {
                    Kind::Line => draw_path(area, pts.clone(), &s.style)?,
                    Kind::Points => {}
                    Kind::Steps => {
                        let mut path = Vec::with_capacity(2 * pts.len());
                        for &(x, y) in &pts {
                            path.push((x - 1.0, y));
                            path.push((x, y));
                        }
                        draw_path(area, path, &s.style)?;
                    }
                }
                for &(x, y) in &pts {
                    let p = if s.kind == Kind::Steps { (x - 0.5, y) } else { (x, y) };
                    draw_marker(area, p, &s.style)?;
                }
            }
        }};
    }
    if x_axis == XAxis::Log {
        let xr = (10f64.powf(x0)..10f64.powf(x1)).log_scale();
        body!(builder.build_cartesian_2d(xr, y0..y1).map_err(plot_err)?);
    } else {
        body!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(plot_err)?);
    }
    draw_legend(&legend_area, chart)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// The legend, in its own panel: a sample of each band and series with its name.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", 14).into_font();
    let (mut y, step, x) = (56i32, 24i32, 8i32);
    for b in &chart.bands {
        area.draw(&Rectangle::new([(x, y - 6), (x + 34, y + 6)], b.color.mix(0.18).filled()))
            .map_err(plot_err)?;
        area.draw(&Text::new(b.name.clone(), (x + 42, y - 8), font.clone())).map_err(plot_err)?;
        y += step;
    }
    for s in chart.series.iter().filter(|s| !s.name.is_empty()) {
        let st = s.style;
        let stroke = st.color.stroke_width(2);
        if s.kind != Kind::Points {
            if st.dashed {
                area.draw(&DashedPathElement::new([(x, y), (x + 34, y)], 8, 5, stroke))
                    .map_err(plot_err)?;
            } else {
                area.draw(&PathElement::new(vec![(x, y), (x + 34, y)], stroke))
                    .map_err(plot_err)?;
            }
        }
        let m = (x + 17, y);
        let c = st.color;
        match st.marker {
            Marker::None => Ok(()),
            Marker::Circle => area.draw(&Circle::new(m, 4, c.filled())),
            Marker::Square => {
                area.draw(&(EmptyElement::at(m) + Rectangle::new([(-4, -4), (4, 4)], c.filled())))
            }
            Marker::Triangle => area.draw(&TriangleMarker::new(m, 5, c.filled())),
            Marker::Cross => area.draw(&Cross::new(m, 4, c.stroke_width(2))),
        }
        .map_err(plot_err)?;
        area.draw(&Text::new(s.name.clone(), (x + 42, y - 8), font.clone())).map_err(plot_err)?;
        y += step;
    }
    Ok(())
}

/// An invisible series (no marker, no legend line) whose two corners widen the narrower of
/// the data ranges of `series` about its centre so that both axes get the same scale (a
/// metre as long across as up, for drawings of the stick); a floor at y = 0 stays the bottom
/// edge. For linear axes.
pub(crate) fn equal_aspect_frame(series: &[Series]) -> Option<Series> {
    let pts =
        series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return None;
    }
    // The plot area in pixels: the figure less the legend, the label areas and the margins.
    let w = f64::from(SIZE.0 - LEGEND_WIDTH - 70 - 24);
    let h = f64::from(SIZE.1 - 44 - 30 - 24);
    // The chart starts a non-negative y axis at 0 (and pads the top by 6 %, which this
    // leaves as it is).
    let y0 = if y0 >= 0.0 { 0.0 } else { y0 };
    let per_px = ((x1 - x0) / w).max((y1 - y0) / h).max(1e-12);
    let cx = 0.5 * (x0 + x1);
    let (ya, yb) = if y0 == 0.0 {
        (0.0, per_px * h)
    } else {
        let cy = 0.5 * (y0 + y1);
        (cy - 0.5 * per_px * h, cy + 0.5 * per_px * h)
    };
    Some(Series {
        name: String::new(),
        points: vec![(cx - 0.5 * per_px * w, ya), (cx + 0.5 * per_px * w, yb)],
        style: Style { color: COLORS[7], dashed: false, marker: Marker::None },
        kind: Kind::Points,
    })
}

/// The PNG encoding of an RGB8 image.
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, ExperimentError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(plot_err)?;
    writer.write_image_data(rgb).map_err(plot_err)?;
    writer.finish().map_err(plot_err)?;
    Ok(out)
}

fn register_font() -> Result<(), ExperimentError> {
    // Registering twice is harmless; a bad font would be a build defect, reported as an error.
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| ExperimentError::Plot("embedded font rejected".into()))
}

/// Draws `chart` into `dir/<stem>.png` and `dir/<stem>.svg`. Both are rendered in memory and
/// written atomically, so a failure (a full disk) leaves no truncated figure.
pub(crate) fn render(chart: &Chart, dir: &Path, stem: &str) -> Result<(), ExperimentError> {
    register_font()?;
    let mut rgb = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(), chart)?;
    let png = encode_png(&rgb, SIZE)?;
    let mut svg = String::new();
    draw(SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(), chart)?;
    write_atomic(&dir.join(format!("{stem}.png")), &png)?;
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())
}

/// The mean and the interquartile range of the runs' learning curves at each checkpoint.
pub(crate) fn curve_summary(runs: &[Run]) -> Vec<(u64, Cell)> {
    let Some(first) = runs.first() else { return Vec::new() };
    first
        .curve
        .iter()
        .enumerate()
        .map(|(i, (n, _))| {
            let vals: Vec<f64> = runs.iter().filter_map(|r| r.curve.get(i).map(|c| c.1)).collect();
            (*n, Cell::of(&vals))
        })
        .collect()
}

/// The file stem of a task label ("1d 2.5k" → "1d_2_5k").
pub fn slug(task: &str) -> String {
    task.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

fn learning_curves(row: &Row) -> Chart {
    let (mut bands, mut series) = (Vec::new(), Vec::new());
    let mut x_end = 200.0f64;
    for (i, l) in Learners::ALL.iter().enumerate() {
        let (name, runs) = (l.label(), row.runs_of(*l));
        let summary = curve_summary(runs);
        let style = Style::nth(i);
        x_end = summary.last().map_or(x_end, |(n, _)| x_end.max(*n as f64));
        bands.push(Band {
            name: format!("{name}: middle half of runs"),
            points: summary.iter().map(|(n, c)| (*n as f64, c.q25, c.q75)).collect(),
            color: style.color,
        });
        series.push(Series {
            name: format!("{name} (mean of {})", runs.len()),
            points: summary.iter().map(|(n, c)| (*n as f64, c.mean)).collect(),
            style,
            kind: Kind::Line,
        });
    }
    series.push(Series {
        name: "Opt".into(),
        points: vec![(10.0, row.opt), (x_end, row.opt)],
        style: Style { color: COLORS[6], dashed: true, marker: Marker::None },
        kind: Kind::Line,
    });
    Chart {
        title: format!("{}: performance against tries", row.task),
        x_label: "executions, teacher seeds included (log scale)".into(),
        y_label: "performance (mean penalty over the grid)".into(),
        x_axis: XAxis::Log,
        bands,
        series,
    }
}

fn effort_curve(row: &Row) -> Option<Chart> {
    let paper = row.runs_of(Learners::GfiPaper).first()?;
    let ours = row.runs_of(Learners::GfiOurs).first()?;
    if row.opt_curve.first()?.0.len() != 1 {
        return None;
    }
    Some(Chart {
        title: format!(
            "{}: effort against distance (run 0 after {} tries)",
            row.task,
            ours.curve.last()?.0
        ),
        x_label: "goal distance (mm)".into(),
        y_label: "effort ((rad/s²)²)".into(),
        x_axis: XAxis::Linear,
        bands: Vec::new(),
        series: vec![
            Series {
                name: "optimum".into(),
                points: row.opt_curve.iter().map(|(g, e)| (g[0], *e)).collect(),
                style: Style { color: COLORS[6], dashed: false, marker: Marker::None },
                kind: Kind::Line,
            },
            Series {
                name: "GFI paper (best entry)".into(),
                points: paper.answers.iter().map(|a| (a.goal[0], a.effort)).collect(),
                style: Style { color: COLORS[0], dashed: false, marker: Marker::Circle },
                kind: Kind::Points,
            },
            Series {
                name: "GFI ours (best entry)".into(),
                points: ours.answers.iter().map(|a| (a.goal[0], a.effort)).collect(),
                style: Style { color: COLORS[1], dashed: false, marker: Marker::Triangle },
                kind: Kind::Points,
            },
        ],
    })
}

fn profiles(row: &Row) -> Option<Chart> {
    let first = row.runs_of(Learners::GfiOurs).first()?;
    if first.profiles.is_empty() || first.profiles[0].1.len() != 12 {
        return None;
    }
    let mut series = Vec::new();
    for (gi, (goal, a)) in first.profiles.iter().enumerate() {
        for (j, name) in ["shoulder", "elbow"].iter().enumerate() {
            let pts: Vec<(f64, f64)> = (0..6).map(|k| ((k + 1) as f64, a[j * 6 + k])).collect();
            series.push(Series {
                name: format!("{name}, goal {goal:.0} mm"),
                points: pts,
                // Goal: colour and marker; joint: solid (shoulder) or dashed (elbow).
                style: Style {
                    color: COLORS[gi % COLORS.len()],
                    dashed: j == 1,
                    marker: Marker::nth(gi),
                },
                kind: Kind::Steps,
            });
        }
    }
    Some(Chart {
        title: format!("{}: learned joint-velocity setpoints (GFI ours, run 0)", row.task),
        x_label: "time (steps of 200 ms)".into(),
        y_label: "joint velocity setpoint (rad/s)".into(),
        x_axis: XAxis::Integer,
        bands: Vec::new(),
        series,
    })
}

/// The figures of a Table 2 run: (file stem, what it shows), in the order written.
pub fn figure_list(t: &Table2) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for row in &t.rows {
        let s = slug(&row.task);
        out.push((format!("learning_{s}"), format!("{}: learning curves", row.task)));
        if effort_curve(row).is_some() {
            out.push((format!("effort_{s}"), format!("{}: effort against distance", row.task)));
        }
        if profiles(row).is_some() {
            out.push((format!("profiles_{s}"), format!("{}: learned profiles", row.task)));
        }
    }
    out
}

/// Writes every figure of `t` into `dir` as PNG and SVG.
pub fn write_plots(t: &Table2, dir: &Path) -> Result<(), ExperimentError> {
    for row in &t.rows {
        let s = slug(&row.task);
        render(&learning_curves(row), dir, &format!("learning_{s}"))?;
        if let Some(c) = effort_curve(row) {
            render(&c, dir, &format!("effort_{s}"))?;
        }
        if let Some(c) = profiles(row) {
            render(&c, dir, &format!("profiles_{s}"))?;
        }
    }
    Ok(())
}
