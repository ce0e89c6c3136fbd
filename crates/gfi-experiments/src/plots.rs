//! Figures of a Table 2 run, as PNG and SVG, drawn with plotters and an embedded font (DejaVu
//! Sans, `assets/`; no system font library is needed): learning curves (performance against
//! tries on a log axis, with Opt as a line), the learned table's effort against distance beside
//! the optimum (1-d rows), and the learned 1-d action profiles.

use std::path::Path;

use plotters::prelude::*;

use crate::error::ExperimentError;
use crate::table2::{Row, Table2};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(90, 90, 90),
];

/// One line (or point set) of a chart.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    points_only: bool,
}

/// A chart: series on linear axes; with `log_x` the x values are log10 and labelled as powers.
struct Chart {
    title: String,
    x_label: &'static str,
    y_label: &'static str,
    log_x: bool,
    series: Vec<Series>,
}

fn plot_err<E: std::fmt::Display>(e: E) -> ExperimentError {
    ExperimentError::Plot(e.to_string())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let all = chart.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && x1.is_finite()) {
        return Err(ExperimentError::Plot(format!("{}: nothing to draw", chart.title)));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.08 * (y1 - y0).max(1e-9);
    let (y0, y1) = (if y0 < 0.0 { y0 - pad } else { 0.0 }, y1 + pad);
    let mut c = ChartBuilder::on(&root)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    let log_x = chart.log_x;
    c.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .x_label_formatter(&|v| {
            if log_x {
                format!("{:.0}", 10f64.powf(*v))
            } else if v.abs() >= 100.0 || v.fract() == 0.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_err)?;
    for (i, s) in chart.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        if s.points_only {
            c.draw_series(s.points.iter().map(|&p| Circle::new(p, 2, color.filled())))
                .map_err(plot_err)?
                .label(s.name.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
        } else {
            c.draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(plot_err)?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(plot_err)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

fn render(chart: &Chart, dir: &Path, stem: &str) -> Result<(), ExperimentError> {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    draw(BitMapBackend::new(&png, (900, 560)).into_drawing_area(), chart)?;
    draw(SVGBackend::new(&svg, (900, 560)).into_drawing_area(), chart)?;
    Ok(())
}

fn mean_curve(runs: &[crate::table2::Run]) -> Vec<(f64, f64)> {
    let Some(first) = runs.first() else { return Vec::new() };
    first
        .curve
        .iter()
        .enumerate()
        .map(|(i, (n, _))| {
            let m = runs.iter().filter_map(|r| r.curve.get(i).map(|c| c.1)).sum::<f64>()
                / runs.len() as f64;
            ((*n as f64).log10(), m)
        })
        .collect()
}

fn slug(task: &str) -> String {
    task.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

fn learning_curves(row: &Row) -> Chart {
    let rfi = mean_curve(&row.runs_rfi);
    let x_end = rfi.last().map(|p| p.0).unwrap_or(3.0);
    Chart {
        title: format!("{}: performance against tries", row.task),
        x_label: "executions (log scale)",
        y_label: "performance (mean penalty)",
        log_x: true,
        series: vec![
            Series { name: "GFI".into(), points: mean_curve(&row.runs_gfi), points_only: false },
            Series {
                name: "GFI + ARE".into(),
                points: mean_curve(&row.runs_gfi_are),
                points_only: false,
            },
            Series { name: "RFI".into(), points: rfi, points_only: false },
            Series {
                name: "Moore".into(),
                points: mean_curve(&row.runs_moore),
                points_only: false,
            },
            Series {
                name: "Opt".into(),
                points: vec![(1.0, row.opt), (x_end, row.opt)],
                points_only: false,
            },
        ],
    }
}

fn effort_curve(row: &Row) -> Option<Chart> {
    let first = row.runs_gfi.first()?;
    if row.opt_curve.first()?.0.len() != 1 {
        return None;
    }
    Some(Chart {
        title: format!(
            "{}: effort against distance (GFI run 0 after {} tries)",
            row.task,
            first.curve.last()?.0
        ),
        x_label: "goal distance (mm)",
        y_label: "effort ((rad/s²)²)",
        log_x: false,
        series: vec![
            Series {
                name: "optimum".into(),
                points: row.opt_curve.iter().map(|(g, e)| (g[0], *e)).collect(),
                points_only: false,
            },
            Series {
                name: "learned table (best entry per goal)".into(),
                points: first.answers.iter().map(|a| (a.goal[0], a.effort)).collect(),
                points_only: true,
            },
        ],
    })
}

fn profiles(row: &Row) -> Option<Chart> {
    let first = row.runs_gfi.first()?;
    if first.profiles.is_empty() || first.profiles[0].1.len() != 12 {
        return None;
    }
    let mut series = Vec::new();
    for (goal, a) in &first.profiles {
        for (j, name) in ["shoulder", "elbow"].iter().enumerate() {
            let pts: Vec<(f64, f64)> = (0..6).map(|k| ((k + 1) as f64, a[j * 6 + k])).collect();
            series.push(Series {
                name: format!("{name}, goal {goal:.0} mm"),
                points: pts,
                points_only: false,
            });
        }
    }
    Some(Chart {
        title: format!("{}: learned joint-velocity profiles (GFI run 0)", row.task),
        x_label: "step (200 ms each)",
        y_label: "joint velocity (rad/s)",
        log_x: false,
        series,
    })
}

/// Writes every figure of `t` into `dir` as PNG and SVG.
pub fn write_plots(t: &Table2, dir: &Path) -> Result<(), ExperimentError> {
    // Registering twice is harmless; a bad font would be a build defect, reported as an error.
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| ExperimentError::Plot("embedded font rejected".into()))?;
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
