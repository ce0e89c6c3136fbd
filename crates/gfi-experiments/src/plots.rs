//! Figures as PNG and SVG, drawn with plotters and an embedded font (DejaVu Sans, `assets/`;
//! no system font library is needed), written atomically like the reports.
//!
//! One chart model serves every experiment: series drawn as lines, points or steps, each told
//! apart by colour *and* by dash or marker (so the figures survive grey-scale printing and
//! colour blindness); interquartile bands; a log axis with ticks at decades; integer ticks for
//! step axes; and the legend in a panel of its own beside the plot, never over the data.
//!
//! Every text is measured in the embedded font before anything is drawn ([`layout`], a pure
//! function of the chart's texts and the canvas): the title shrinks and then wraps to the
//! figure's width; the legend panel widens to its longest label (within a share of the canvas),
//! labels that would still not fit wrap at spaces (or between letters), and a legend too tall
//! shrinks its font to a floor and then takes columns. Nothing is cut or runs off the canvas,
//! in PNG or SVG; a legend that cannot fit is an error, not an overflow.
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
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::ExperimentError;
use crate::persist::write_atomic;
use crate::stats::Cell;
use crate::table2::{Learners, Row, Run, Table2};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// The font family every text is drawn in (the embedded font, registered under this name).
const FAMILY: &str = "sans-serif";
/// Figure size in pixels.
const SIZE: (u32, u32) = (1000, 560);
/// The legend panel's least width (a short legend keeps the plot at its usual size).
const LEGEND_MIN_WIDTH: i32 = 250;
/// The legend panel's greatest width, as a share of the canvas in per mille (the plot keeps
/// the rest).
const LEGEND_MAX_PER_MILLE: i32 = 420;
/// Legend font sizes (pixels), tried largest first; the last is the floor.
const LEGEND_SIZES: [u32; 4] = [14, 13, 12, 11];
/// Columns the legend may take when one column would not fit the canvas's height.
const LEGEND_MAX_COLUMNS: i32 = 3;
/// Inner padding of the legend panel (left and right of the entries, pixels).
const LEGEND_PAD: i32 = 8;
/// Length of a legend sample (the line with its marker, pixels).
const SAMPLE_LENGTH: i32 = 34;
/// Half the height of a legend sample (markers reach 5 pixels and a stroke of 2 one more).
const SAMPLE_HALF: i32 = 6;
/// Space between a sample and its text.
const SAMPLE_GAP: i32 = 8;
/// Space between two legend columns.
const COLUMN_GAP: i32 = 12;
/// The plot's margin on every side (pixels).
const MARGIN: i32 = 12;
/// Height of the x axis's label area and width of the y axis's (pixels).
const X_LABEL_AREA: i32 = 44;
/// See [`X_LABEL_AREA`].
const Y_LABEL_AREA: i32 = 70;
/// Title font sizes (pixels), tried largest first; a title that does not fit in one line at
/// the last is wrapped at it.
const TITLE_SIZES: [u32; 7] = [21, 20, 19, 18, 17, 16, 15];
/// Axis title font sizes, tried largest first; the last is the floor.
const DESC_SIZES: [u32; 6] = [15, 14, 13, 12, 11, 10];
/// Pixels added to a measured text width: the advance is truncated to whole pixels and a last
/// glyph's ink may reach a pixel past it.
const TEXT_SLACK: i32 = 2;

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

/// A rectangle in canvas pixels: columns `x0..x1`, rows `y0..y1` (the ends excluded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Rect {
    /// First column.
    pub x0: i32,
    /// First row.
    pub y0: i32,
    /// One past the last column.
    pub x1: i32,
    /// One past the last row.
    pub y1: i32,
}

impl Rect {
    /// Whether it lies inside a canvas of `size` pixels.
    pub(crate) fn inside(&self, (w, h): (u32, u32)) -> bool {
        self.x0 >= 0 && self.y0 >= 0 && self.x1 <= w as i32 && self.y1 <= h as i32
    }

    /// Whether it shares a pixel with `other`.
    pub(crate) fn overlaps(&self, other: &Rect) -> bool {
        self.x0 < other.x1 && other.x0 < self.x1 && self.y0 < other.y1 && other.y0 < self.y1
    }

    /// The smallest rectangle holding both.
    pub(crate) fn union(&self, other: &Rect) -> Rect {
        Rect {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }
}

/// What a legend entry stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Entry {
    /// `chart.bands[i]`.
    Band(usize),
    /// `chart.series[i]`.
    Series(usize),
}

/// Where one legend entry goes, in canvas pixels.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegendBox {
    /// The band or series it stands for.
    pub entry: Entry,
    /// The sample (a swatch, or a line with its marker), centred on its first text line.
    pub sample: Rect,
    /// The text: `lines` one below the other, each no wider than this.
    pub text: Rect,
    /// The label, word-wrapped (a word wider than a line is broken between characters).
    pub lines: Vec<String>,
}

impl LegendBox {
    /// The whole entry: sample and text.
    pub(crate) fn bounds(&self) -> Rect {
        self.sample.union(&self.text)
    }
}

/// A block of text lines (the title, each line centred on the canvas), in canvas pixels.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TextBlock {
    /// Font size (pixels).
    pub size: u32,
    /// The lines, top to bottom.
    pub lines: Vec<String>,
    /// Where they lie.
    pub rect: Rect,
}

/// A figure's layout: the title across the top, the plot on the left and the legend panel on
/// the right, every text measured in the embedded font.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    /// The canvas (pixels).
    pub canvas: (u32, u32),
    /// The title, centred over the whole figure.
    pub title: TextBlock,
    /// The plot's area: axes, labels and margins included.
    pub plot: Rect,
    /// The legend panel (the canvas's right part beside the plot).
    pub panel: Rect,
    /// The legend's font size (pixels).
    pub legend_size: u32,
    /// One box per named band and series, bands first, in chart order.
    pub legend: Vec<LegendBox>,
    /// The axis titles' font size (pixels): the largest at which both fit along their axis.
    pub desc_size: u32,
}

impl Layout {
    /// The plotting area inside the axes (pixels): the plot less its margins and label areas.
    pub(crate) fn inner_size(&self) -> (i32, i32) {
        (
            self.plot.x1 - self.plot.x0 - Y_LABEL_AREA - 2 * MARGIN,
            self.plot.y1 - self.plot.y0 - X_LABEL_AREA - 2 * MARGIN,
        )
    }
}

/// The width of `text` in the embedded font at `size` pixels, as the bitmap backend draws it
/// (the sum of the glyphs' advances with kerning, [`TEXT_SLACK`] added). The SVG backend asks
/// for a font size of `size`/1.24 where the bitmap scales the font's ascent-to-descent height
/// (1.164 em in DejaVu Sans) to `size`, so the SVG's text is some 6 % narrower in the same font:
/// room for a viewer's own sans-serif.
pub(crate) fn text_width(text: &str, size: u32) -> Result<i32, ExperimentError> {
    let (w, _) = (FAMILY, size).into_font().box_size(text).map_err(plot_err)?;
    Ok(i32::try_from(w).map_err(plot_err)? + TEXT_SLACK)
}

/// Height of one text line at `size` pixels, ⌈1.25 size⌉. The bitmap's ink runs from 0.30 size
/// above the drawing point to 0.71 below (baseline at half the size, the font's ascent and
/// descent 0.80 and 0.20 of it); the SVG's from 0.14 above to 0.81 below (baseline 0.76 em below,
/// the em 1/1.24 of the size). Drawn [`line_drop`] below the line's top, both stay inside.
pub(crate) fn line_height(size: u32) -> i32 {
    (5 * size as i32 + 3) / 4
}

/// How far below its line's top a line of text is drawn (top-anchored): ⌈0.32 size⌉.
pub(crate) fn line_drop(size: u32) -> i32 {
    (8 * size as i32 + 24) / 25
}

/// The vertical centre of a line's small letters below the line's top, where a legend sample
/// is centred: [`line_drop`] plus 0.28 size (rounded).
fn line_middle(size: u32) -> i32 {
    line_drop(size) + (7 * size as i32 + 12) / 25
}

/// `text` in lines no wider than `max` pixels at `size`: greedily at spaces (runs of spaces
/// become one), a word wider than a line broken between characters. A single character wider
/// than `max` stays a line of its own (the caller sees the overflow).
pub(crate) fn wrap(text: &str, size: u32, max: i32) -> Result<Vec<String>, ExperimentError> {
    let mut lines = Vec::new();
    let mut current = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        if !current.is_empty() {
            let joined = format!("{current} {word}");
            if text_width(&joined, size)? <= max {
                current = joined;
                continue;
            }
            lines.push(std::mem::take(&mut current));
        }
        let mut rest = word;
        while text_width(rest, size)? > max {
            // The longest prefix that fits, at least one character.
            let mut cut = rest.chars().next().map_or(rest.len(), char::len_utf8);
            for (i, _) in rest.char_indices().skip(2) {
                if text_width(&rest[..i], size)? > max {
                    break;
                }
                cut = i;
            }
            if cut >= rest.len() {
                break;
            }
            lines.push(rest[..cut].to_owned());
            rest = &rest[cut..];
        }
        current = rest.to_owned();
    }
    if !current.is_empty() || lines.is_empty() {
        lines.push(current);
    }
    Ok(lines)
}

/// The widest of `lines` at `size` (pixels).
fn widest(lines: &[String], size: u32) -> Result<i32, ExperimentError> {
    let mut w = 0;
    for l in lines {
        w = w.max(text_width(l, size)?);
    }
    Ok(w)
}

/// The legend's entries: each named band, then each named series, with its label.
fn legend_entries(chart: &Chart) -> Vec<(Entry, &str)> {
    let bands = chart.bands.iter().enumerate().map(|(i, b)| (Entry::Band(i), b.name.as_str()));
    let series = chart.series.iter().enumerate().map(|(i, s)| (Entry::Series(i), s.name.as_str()));
    bands.chain(series).filter(|(_, name)| !name.is_empty()).collect()
}

/// The title at the largest of [`TITLE_SIZES`] at which it fits in one line of `max` pixels,
/// else word-wrapped at the smallest; centred on column `centre` from row `top`.
fn title_block(title: &str, max: i32, centre: i32, top: i32) -> Result<TextBlock, ExperimentError> {
    let mut size = TITLE_SIZES[TITLE_SIZES.len() - 1];
    let mut lines = None;
    for &s in &TITLE_SIZES {
        if text_width(title, s)? <= max {
            (size, lines) = (s, Some(vec![title.to_owned()]));
            break;
        }
    }
    let lines = match lines {
        Some(l) => l,
        None => wrap(title, size, max)?,
    };
    let w = widest(&lines, size)?;
    let rect = Rect {
        x0: centre - w / 2 - 1,
        y0: top,
        x1: centre + w / 2 + 1,
        y1: top + lines.len() as i32 * line_height(size),
    };
    Ok(TextBlock { size, lines, rect })
}

/// The legend in `cols` columns at font `size`, in a panel ending at the canvas's right edge
/// `right`, between rows `top` and `bottom`, no wider than `max_width`: the panel as wide as
/// the longest label needs (at least [`LEGEND_MIN_WIDTH`]); labels wrapped where a line would
/// be wider than a column allows; entries down a column, then the next. `None` when they do
/// not fit.
fn try_legend(
    entries: &[(Entry, &str)],
    size: u32,
    cols: i32,
    (right, top, bottom): (i32, i32, i32),
    max_width: i32,
) -> Result<Option<(i32, Vec<LegendBox>)>, ExperimentError> {
    let indent = SAMPLE_LENGTH + SAMPLE_GAP;
    let room = (max_width - 2 * LEGEND_PAD - (cols - 1) * COLUMN_GAP) / cols - indent;
    // Fewer than four letters to a line is no legend.
    if room < 4 * size as i32 {
        return Ok(None);
    }
    let mut natural = 0;
    for (_, label) in entries {
        natural = natural.max(text_width(label, size)?);
    }
    let text_w = natural.min(room);
    let col_w = indent + text_w;
    let width = (2 * LEGEND_PAD + cols * col_w + (cols - 1) * COLUMN_GAP)
        .clamp(LEGEND_MIN_WIDTH, max_width);
    let (lh, gap) = (line_height(size), size as i32 / 2);
    let x = right - width + LEGEND_PAD;
    let (mut col, mut y) = (0, top);
    let mut boxes = Vec::with_capacity(entries.len());
    for &(entry, label) in entries {
        let lines = wrap(label, size, text_w)?;
        let line_w = widest(&lines, size)?;
        if line_w > text_w {
            return Ok(None);
        }
        let h = lines.len() as i32 * lh;
        if y + h > bottom {
            (col, y) = (col + 1, top);
            if col == cols || y + h > bottom {
                return Ok(None);
            }
        }
        let x0 = x + col * (col_w + COLUMN_GAP);
        let mid = y + line_middle(size);
        boxes.push(LegendBox {
            entry,
            sample: Rect {
                x0,
                y0: mid - SAMPLE_HALF,
                x1: x0 + SAMPLE_LENGTH + 1,
                y1: mid + SAMPLE_HALF + 1,
            },
            text: Rect { x0: x0 + indent, y0: y, x1: x0 + indent + line_w, y1: y + h },
            lines,
        });
        y += h + gap;
    }
    Ok(Some((width, boxes)))
}

/// The largest of [`DESC_SIZES`] at which every text of `texts` fits its length (pixels), or
/// the smallest.
fn desc_size(texts: &[(&str, i32)]) -> Result<u32, ExperimentError> {
    for &s in &DESC_SIZES {
        let mut fits = true;
        for &(t, room) in texts {
            fits &= text_width(t, s)? <= room;
        }
        if fits {
            return Ok(s);
        }
    }
    Ok(DESC_SIZES[DESC_SIZES.len() - 1])
}

/// The layout of `chart` on a canvas of `canvas` pixels, every text measured in the embedded
/// font: the title across the top (shrunk, then wrapped, to the canvas's width); the legend
/// panel on the right, as wide as its longest label needs within [`LEGEND_MIN_WIDTH`] and
/// [`LEGEND_MAX_PER_MILLE`] of the canvas, its labels wrapped where they would still not fit,
/// its font shrunk through [`LEGEND_SIZES`] and then spread over up to [`LEGEND_MAX_COLUMNS`]
/// columns while the entries do not fit the height; the plot beside it. A pure function of the
/// chart's texts and the canvas (the data do not enter). A legend that does not fit even so is
/// an error.
pub(crate) fn layout(chart: &Chart, canvas: (u32, u32)) -> Result<Layout, ExperimentError> {
    register_font()?;
    let (w, h) = (canvas.0 as i32, canvas.1 as i32);
    let title = title_block(&chart.title, w - 2 * MARGIN, w / 2, MARGIN / 2)?;
    let plot_top = title.rect.y1 + MARGIN / 2;
    let entries = legend_entries(chart);
    let max_width = w * LEGEND_MAX_PER_MILLE / 1000;
    let frame = (w, plot_top + MARGIN, h - MARGIN);
    let mut found = None;
    'search: for cols in 1..=LEGEND_MAX_COLUMNS {
        for &size in &LEGEND_SIZES {
            if let Some((width, boxes)) = try_legend(&entries, size, cols, frame, max_width)? {
                found = Some((size, width, boxes));
                break 'search;
            }
        }
    }
    let (legend_size, width, legend) = found.ok_or_else(|| {
        ExperimentError::Plot(format!(
            "{}: {} legend entries do not fit a {}×{} figure",
            chart.title,
            entries.len(),
            w,
            h
        ))
    })?;
    let plot = Rect { x0: 0, y0: plot_top, x1: w - width, y1: h };
    let panel = Rect { x0: w - width, y0: plot_top, x1: w, y1: h };
    let mut l = Layout { canvas, title, plot, panel, legend_size, legend, desc_size: 0 };
    let (iw, ih) = l.inner_size();
    l.desc_size = desc_size(&[(chart.x_label.as_str(), iw), (chart.y_label.as_str(), ih)])?;
    l.check().map_err(|e| ExperimentError::Plot(format!("{}: {e}", chart.title)))?;
    Ok(l)
}

impl Layout {
    /// What is wrong with it, if anything: the title and every legend entry inside the canvas,
    /// the entries inside the panel, clear of one another and of the title.
    pub(crate) fn check(&self) -> Result<(), String> {
        if !self.title.rect.inside(self.canvas) {
            return Err(format!("title {:?} outside the canvas", self.title.rect));
        }
        for (i, b) in self.legend.iter().enumerate() {
            let r = b.bounds();
            if !(r.inside(self.canvas) && self.panel.union(&r) == self.panel) {
                return Err(format!("legend entry {:?} at {r:?} outside the panel", b.lines));
            }
            if b.sample.overlaps(&b.text) || r.overlaps(&self.title.rect) {
                return Err(format!("legend entry {:?} overlaps its sample or the title", b.lines));
            }
            if let Some(o) = self.legend[..i].iter().find(|o| o.bounds().overlaps(&r)) {
                return Err(format!("legend entries {:?} and {:?} overlap", o.lines, b.lines));
            }
        }
        Ok(())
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

/// Draws `chart` on `root` where [`layout`] puts things: the title across the top, the plot
/// on the left, the legend panel on the right.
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
    let l = layout(chart, root.dim_in_pixel())?;
    draw_title(&root, &l)?;
    let (_, below_title) = root.split_vertically(l.plot.y0);
    let (plot_area, _) = below_title.split_horizontally(l.plot.x1);
    // Tick counts: decades on a log axis, every integer on a step axis.
    let span = (x1.floor() - x0.ceil()).max(0.0) as usize + 1;
    let mut builder = ChartBuilder::on(&plot_area);
    builder.margin(MARGIN).x_label_area_size(X_LABEL_AREA).y_label_area_size(Y_LABEL_AREA);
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
                .label_style((FAMILY, 15))
                .axis_desc_style((FAMILY, l.desc_size))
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
    draw_legend(&root, chart, &l)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// The title, each line centred on the canvas.
fn draw_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    l: &Layout,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let t = &l.title;
    let style =
        TextStyle::from((FAMILY, t.size).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    let centre = l.canvas.0 as i32 / 2;
    for (i, line) in t.lines.iter().enumerate() {
        let y = t.rect.y0 + i as i32 * line_height(t.size) + line_drop(t.size);
        root.draw(&Text::new(line.clone(), (centre, y), style.clone())).map_err(plot_err)?;
    }
    Ok(())
}

/// The legend in its panel, where [`layout`] put each entry: a sample of each band and
/// series, its label beside it.
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
    l: &Layout,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let font = (FAMILY, l.legend_size).into_font();
    let (lh, drop) = (line_height(l.legend_size), line_drop(l.legend_size));
    let missing = || ExperimentError::Plot(format!("{}: legend out of step", chart.title));
    for b in &l.legend {
        let (x, y) = (b.sample.x0, b.sample.y0 + SAMPLE_HALF);
        match b.entry {
            Entry::Band(i) => {
                let band = chart.bands.get(i).ok_or_else(missing)?;
                root.draw(&Rectangle::new(
                    [(x, y - SAMPLE_HALF), (x + SAMPLE_LENGTH, y + SAMPLE_HALF)],
                    band.color.mix(0.18).filled(),
                ))
                .map_err(plot_err)?;
            }
            Entry::Series(i) => {
                let s = chart.series.get(i).ok_or_else(missing)?;
                draw_sample(root, (x, y), s)?;
            }
        }
        for (k, line) in b.lines.iter().enumerate() {
            let at = (b.text.x0, b.text.y0 + k as i32 * lh + drop);
            root.draw(&Text::new(line.clone(), at, font.clone())).map_err(plot_err)?;
        }
    }
    Ok(())
}

/// A series' legend sample from pixel `(x, y)` rightwards: its line (unless it is points
/// only) with its marker in the middle.
fn draw_sample<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    (x, y): (i32, i32),
    s: &Series,
) -> Result<(), ExperimentError>
where
    DB::ErrorType: 'static,
{
    let st = s.style;
    let stroke = st.color.stroke_width(2);
    let end = x + SAMPLE_LENGTH;
    if s.kind != Kind::Points {
        if st.dashed {
            root.draw(&DashedPathElement::new([(x, y), (end, y)], 8, 5, stroke))
                .map_err(plot_err)?;
        } else {
            root.draw(&PathElement::new(vec![(x, y), (end, y)], stroke)).map_err(plot_err)?;
        }
    }
    let m = (x + SAMPLE_LENGTH / 2, y);
    let c = st.color;
    match st.marker {
        Marker::None => Ok(()),
        Marker::Circle => root.draw(&Circle::new(m, 4, c.filled())),
        Marker::Square => {
            root.draw(&(EmptyElement::at(m) + Rectangle::new([(-4, -4), (4, 4)], c.filled())))
        }
        Marker::Triangle => root.draw(&TriangleMarker::new(m, 5, c.filled())),
        Marker::Cross => root.draw(&Cross::new(m, 4, c.stroke_width(2))),
    }
    .map_err(plot_err)
}

/// An invisible series (no marker, no legend line) whose two corners widen the narrower of
/// the data ranges of `chart`'s series about its centre so that both axes get the same scale
/// in the plotting area [`layout`] gives the chart (a metre as long across as up, for
/// drawings of the stick); a floor at y = 0 stays the bottom edge. For linear axes. The
/// layout depends on the chart's texts alone, so adding the series leaves it as it is.
pub(crate) fn equal_aspect_frame(chart: &Chart) -> Result<Option<Series>, ExperimentError> {
    let pts = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Ok(None);
    }
    // The plotting area in pixels: the plot less its label areas and margins.
    let (w, h) = layout(chart, SIZE)?.inner_size();
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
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
    Ok(Some(Series {
        name: String::new(),
        points: vec![(cx - 0.5 * per_px * w, ya), (cx + 0.5 * per_px * w, yb)],
        style: Style { color: COLORS[7], dashed: false, marker: Marker::None },
        kind: Kind::Points,
    }))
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

/// Registers the embedded font as [`FAMILY`], for drawing and for measuring.
fn register_font() -> Result<(), ExperimentError> {
    // Registering twice is harmless; a bad font would be a build defect, reported as an error.
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
        .map_err(|_| ExperimentError::Plot("embedded font rejected".into()))
}

/// `chart` drawn by the bitmap backend: the canvas's RGB8 pixels, row by row.
fn draw_rgb(chart: &Chart) -> Result<Vec<u8>, ExperimentError> {
    register_font()?;
    let mut rgb = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    draw(BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(), chart)?;
    Ok(rgb)
}

/// `chart` drawn by the SVG backend.
fn draw_svg(chart: &Chart) -> Result<String, ExperimentError> {
    register_font()?;
    let mut svg = String::new();
    draw(SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(), chart)?;
    Ok(svg)
}

/// Draws `chart` into `dir/<stem>.png` and `dir/<stem>.svg`. Both are rendered in memory and
/// written atomically, so a failure (a full disk) leaves no truncated figure.
pub(crate) fn render(chart: &Chart, dir: &Path, stem: &str) -> Result<(), ExperimentError> {
    let png = encode_png(&draw_rgb(chart)?, SIZE)?;
    let svg = draw_svg(chart)?;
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

/// Every figure of `t`: (file stem, chart), in the order written.
fn charts(t: &Table2) -> Vec<(String, Chart)> {
    let mut out = Vec::new();
    for row in &t.rows {
        let s = slug(&row.task);
        out.push((format!("learning_{s}"), learning_curves(row)));
        if let Some(c) = effort_curve(row) {
            out.push((format!("effort_{s}"), c));
        }
        if let Some(c) = profiles(row) {
            out.push((format!("profiles_{s}"), c));
        }
    }
    out
}

/// Writes every figure of `t` into `dir` as PNG and SVG.
pub fn write_plots(t: &Table2, dir: &Path) -> Result<(), ExperimentError> {
    for (stem, chart) in charts(t) {
        render(&chart, dir, &stem)?;
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    //! The layout keeps every text whole and on the canvas: for every figure the project
    //! draws (from small synthetic results) and for adversarial labels, each legend entry's
    //! sample and text lie inside the canvas, in the legend panel, clear of each other; the
    //! bitmap's ink of every label lies in its box; the rendered PNG leaves a white frame
    //! round the canvas and every SVG text lies inside it.

    use super::*;
    use crate::sim2real::{Calibration, Evaluation, Round, Scales, SimToReal, SimToRealConfig};
    use crate::table2::{Answer, Cells, Scoring, Table2Config};

    /// The canvas's border, in pixels, where no figure draws: text running off an edge would
    /// leave ink in it.
    const FRAME: usize = 4;

    /// The pixels the bitmap backend inks for `line` drawn top-anchored at `at` (the centre of
    /// its top when `centred`), or `None` for no ink.
    fn ink(line: &str, size: u32, at: (i32, i32), centred: bool) -> Option<Rect> {
        let font = (FAMILY, size).into_font();
        let (advance, _) = font.box_size(line).expect("measure");
        let x = if centred { at.0 - advance as i32 / 2 } else { at.0 };
        let mut r: Option<Rect> = None;
        font.draw(line, (x, at.1), |px, py, c| {
            if c > 0.0 {
                let p = Rect { x0: px, y0: py, x1: px + 1, y1: py + 1 };
                r = Some(r.map_or(p, |q| q.union(&p)));
            }
            Ok::<(), ()>(())
        })
        .expect("font")
        .expect("draw");
        r
    }

    /// Whether `inner` lies in `outer`.
    fn within(inner: &Rect, outer: &Rect) -> bool {
        outer.union(inner) == *outer
    }

    /// The label of a legend entry.
    fn label(chart: &Chart, e: Entry) -> &str {
        match e {
            Entry::Band(i) => &chart.bands[i].name,
            Entry::Series(i) => &chart.series[i].name,
        }
    }

    /// `s` without white space (wrapping may only add or drop spaces).
    fn letters(s: &str) -> String {
        s.chars().filter(|c| !c.is_whitespace()).collect()
    }

    /// Every legend entry and the title of `l` whole, inside the canvas and clear of each
    /// other and of the plot; the ink of each text line inside its box.
    pub(crate) fn assert_layout(what: &str, chart: &Chart, l: &Layout) {
        let canvas = l.canvas;
        let named = chart.bands.iter().filter(|b| !b.name.is_empty()).count()
            + chart.series.iter().filter(|s| !s.name.is_empty()).count();
        assert_eq!(l.legend.len(), named, "{what}: every named band and series has an entry");
        let size = l.legend_size;
        assert!(LEGEND_SIZES.contains(&size), "{what}: legend font {size}");
        let (lh, drop) = (line_height(size), line_drop(size));
        for (i, b) in l.legend.iter().enumerate() {
            let name = label(chart, b.entry);
            assert!(b.sample.inside(canvas), "{what}: sample of {name:?} at {:?}", b.sample);
            assert!(b.text.inside(canvas), "{what}: text of {name:?} at {:?}", b.text);
            assert!(within(&b.bounds(), &l.panel), "{what}: {name:?} outside the panel");
            assert!(!b.bounds().overlaps(&l.plot), "{what}: {name:?} over the plot");
            assert!(!b.sample.overlaps(&b.text), "{what}: {name:?} over its own sample");
            assert_eq!(letters(&b.lines.concat()), letters(name), "{what}: {name:?} cut");
            for (k, line) in b.lines.iter().enumerate() {
                let w = text_width(line, size).expect("measure");
                assert!(w <= b.text.x1 - b.text.x0, "{what}: line {line:?} wider than its box");
                let at = (b.text.x0, b.text.y0 + k as i32 * lh + drop);
                if let Some(r) = ink(line, size, at, false) {
                    assert!(
                        within(&r, &b.text),
                        "{what}: ink {r:?} of {line:?} out of {:?}",
                        b.text
                    );
                }
            }
            for o in &l.legend[..i] {
                assert!(
                    !o.bounds().overlaps(&b.bounds()),
                    "{what}: {:?} overlaps {:?}",
                    o.lines,
                    b.lines
                );
            }
        }
        let t = &l.title;
        assert!(t.rect.inside(canvas), "{what}: title at {:?}", t.rect);
        assert_eq!(letters(&t.lines.concat()), letters(&chart.title), "{what}: title cut");
        for (k, line) in t.lines.iter().enumerate() {
            let at = (
                canvas.0 as i32 / 2,
                t.rect.y0 + k as i32 * line_height(t.size) + line_drop(t.size),
            );
            if let Some(r) = ink(line, t.size, at, true) {
                assert!(within(&r, &t.rect), "{what}: title ink {r:?} out of {:?}", t.rect);
            }
        }
        assert!(!t.rect.overlaps(&l.plot) && !t.rect.overlaps(&l.panel), "{what}: title");
        let (iw, ih) = l.inner_size();
        assert!(iw > 0 && ih > 0, "{what}: no room for the plot");
        for (d, room) in [(&chart.x_label, iw), (&chart.y_label, ih)] {
            if l.desc_size > DESC_SIZES[DESC_SIZES.len() - 1] {
                assert!(text_width(d, l.desc_size).expect("measure") <= room, "{what}: {d:?}");
            }
        }
    }

    /// The value of attribute `name` in the tag `tag`.
    fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
        let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[at..].split('"').next()
    }

    /// Every `<text>` of `svg`: its tag and its content, unescaped.
    fn svg_texts(svg: &str) -> Vec<(&str, String)> {
        let mut out = Vec::new();
        let mut rest = svg;
        while let Some(start) = rest.find("<text") {
            let after = &rest[start..];
            let (Some(gt), Some(end)) = (after.find('>'), after.find("</text>")) else { break };
            let content = after[gt + 1..end]
                .trim_end()
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&");
            out.push((&after[..gt], content));
            rest = &after[end..];
        }
        out
    }

    /// The rendered figures keep their texts on the canvas: the PNG's outer frame of
    /// [`FRAME`] pixels is white, and every SVG text (measured in the embedded font at the
    /// size plotters was asked for, which is wider than the SVG draws it) lies inside.
    pub(crate) fn assert_rendered(what: &str, chart: &Chart) {
        let rgb = draw_rgb(chart).expect("bitmap");
        let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
        for y in 0..h {
            for x in 0..w {
                if (FRAME..w - FRAME).contains(&x) && (FRAME..h - FRAME).contains(&y) {
                    continue;
                }
                let p = &rgb[3 * (y * w + x)..3 * (y * w + x) + 3];
                assert_eq!(p, [255, 255, 255], "{what}: ink at the canvas's edge, ({x}, {y})");
            }
        }
        let svg = draw_svg(chart).expect("svg");
        let texts = svg_texts(&svg);
        assert!(!texts.is_empty(), "{what}: no SVG text");
        for (tag, content) in texts {
            let num = |n: &str| -> f64 {
                attr(tag, n).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{tag}: {n}"))
            };
            let (x, y) = (num("x"), num("y"));
            let size = (num("font-size") * 1.24).round() as u32;
            let tw = f64::from(text_width(&content, size).expect("measure"));
            let (lo, hi) = match attr(tag, "text-anchor") {
                Some("start") => (0.0, tw),
                Some("end") => (-tw, 0.0),
                _ => (-0.5 * tw, 0.5 * tw),
            };
            match attr(tag, "transform") {
                None => assert!(
                    x + lo >= 0.0 && x + hi <= SIZE.0 as f64,
                    "{what}: SVG text {content:?} from {} to {}",
                    x + lo,
                    x + hi
                ),
                // Rotated a quarter turn anticlockwise: the text runs up from (x, y).
                Some(t) if t.starts_with("rotate(270") => assert!(
                    y - hi >= 0.0 && y - lo <= SIZE.1 as f64,
                    "{what}: SVG text {content:?} from {} to {}",
                    y - hi,
                    y - lo
                ),
                Some(t) => panic!("{what}: unexpected transform {t}"),
            }
        }
    }

    /// Layout and rendering of one figure, as [`assert_layout`] and [`assert_rendered`].
    pub(crate) fn assert_whole(what: &str, chart: &Chart) {
        let l = layout(chart, SIZE).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_layout(what, chart, &l);
        assert_rendered(what, chart);
    }

    /// A cell of spread ±10 % about `m`.
    fn cell(m: f64) -> Cell {
        Cell { mean: m, q25: 0.9 * m, median: m, q75: 1.1 * m }
    }

    /// A Table 2 result of the real rows' shapes and labels, with made-up numbers.
    fn synthetic_table2() -> Table2 {
        let perf = gfi_core::Performance { penalty: 50.0, error: 10.0, effort: 40.0 };
        let scoring = Scoring {
            cells: Cells {
                gfi_paper: cell(55.0),
                gfi_paper_are: cell(60.0),
                gfi_ours: cell(40.0),
                rfi: cell(267.6),
                moore: cell(120.0),
            },
            rfi_curve: vec![(200, 267.6), (100_000, 30.0)],
            catch_up: None,
            catch_up_ours: Some(12_000),
        };
        let tasks = [("1d 2.5k", 1), ("1d 5k", 1), ("1d 10k", 1), ("2d 2.5,1.2k", 2)];
        let rows = tasks
            .iter()
            .map(|&(task, dims)| {
                let goals: Vec<Vec<f64>> =
                    (0..=10).map(|k| vec![250.0 * f64::from(k); dims]).collect();
                let run = |stream: u64| Run {
                    stream,
                    curve: [10, 20, 50, 100, 200].map(|n| (n, 5000.0 / n as f64)).to_vec(),
                    curve_bracketed: [10, 20, 50, 100, 200]
                        .map(|n| (n, 4000.0 / n as f64))
                        .to_vec(),
                    performance: perf,
                    bracketed: gfi_core::query::ExecutedPerformance {
                        performance: perf,
                        bracketed: 90,
                        failures: 0,
                    },
                    answers: goals
                        .iter()
                        .map(|g| Answer { goal: g.clone(), effort: 0.01 * g[0], error: 3.0 })
                        .collect(),
                    profiles: if dims == 1 {
                        [625.0, 1250.0, 1875.0, 2500.0]
                            .map(|g| (g, (0..12).map(|k| 0.1 * f64::from(k) - 0.4).collect()))
                            .to_vec()
                    } else {
                        Vec::new()
                    },
                };
                Row {
                    task: task.into(),
                    opt: 24.4,
                    opt_curve: goals.iter().map(|g| (g.clone(), 0.008 * g[0])).collect(),
                    grid_size: goals.len(),
                    seeds: vec![vec![0.5; 6 * dims]; 3],
                    seed_landings: vec![vec![480.0; dims]; 3],
                    best_entry: scoring.clone(),
                    bracketing: scoring.clone(),
                    runs: Learners::ALL.iter().map(|&l| (l, (0..25).map(run).collect())).collect(),
                }
            })
            .collect();
        Table2 { config: Table2Config::quick(), rows }
    }

    /// A sim-to-real result of the real shapes and labels, with made-up numbers.
    fn synthetic_sim2real() -> SimToReal {
        let evals = |f: f64| -> Vec<Evaluation> {
            (0..5)
                .map(|k| Evaluation {
                    real_trials: 40 * (k + 1),
                    range_mm: f * 2750.0 + 100.0 * k as f64,
                    longest_mm: 3000.0,
                    medium_effort: 17.0,
                })
                .collect()
        };
        let calibration = Calibration {
            scales: Scales::ONE,
            std_errors: Scales::ONE,
            condition: 12.0,
            error_before_cm: 40.0,
            error_after_cm: 4.0,
            held_out_before_cm: 45.0,
            held_out_after_cm: 9.0,
            evaluations: 30,
            termination: "converged".into(),
        };
        let executed = |p: crate::sim2real::Purpose| crate::sim2real::Executed {
            predicted_mm: 2800.0,
            model_mm: 2900.0,
            sigma_mm: Some(30.0),
            real_mm: Some(2790.0),
            purpose: p,
            distance: 0.2,
        };
        let round = Round {
            calibration: Some(calibration),
            structural: None,
            residual: None,
            residual_fallback: None,
            table_error_model_cm: 20.0,
            table_error_corrected_cm: 5.0,
            lookup_misses: 2,
            executed: vec![
                executed(crate::sim2real::Purpose::Range),
                executed(crate::sim2real::Purpose::Explore),
            ],
            prediction_error_cm: 1.0,
            prediction_bias_cm: -1.0,
            prediction_error_near_cm: 0.5,
            prediction_error_far_cm: 2.0,
            sim_seconds: 0.0,
        };
        let arm = |recipe, f| crate::sim2real::Arm {
            recipe,
            evaluations: evals(f),
            rounds: vec![round.clone(); 4],
        };
        let runs: Vec<crate::sim2real::Run> = (0..20)
            .map(|run| crate::sim2real::Run {
                run,
                medium_band: [1500.0, 2000.0],
                alone: evals(1.0),
                arms: vec![
                    arm(crate::sim2real::Recipe::Paper, 1.05),
                    arm(crate::sim2real::Recipe::Ours, 1.1),
                ],
            })
            .collect();
        let realities = (0..3)
            .map(|q| crate::sim2real::RealityRuns {
                reality: format!("reality stand-in number {q} with a long name (N = 6, C2k)"),
                command: "gfi-reality".into(),
                runs: runs.clone(),
            })
            .collect();
        SimToReal {
            config: SimToRealConfig::quick(),
            realities,
            verdict: std::collections::BTreeMap::new(),
        }
    }

    #[test]
    fn every_table2_figure_keeps_its_legend_whole_inside_the_canvas() {
        let t = synthetic_table2();
        let charts = charts(&t);
        let stems: Vec<String> = figure_list(&t).into_iter().map(|(s, _)| s).collect();
        assert_eq!(charts.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>(), stems);
        assert_eq!(charts.len(), 10);
        for (stem, chart) in &charts {
            assert_whole(stem, chart);
        }
        // The learning curves' legend is wider than the old fixed panel of 250 pixels: the
        // panel grew to the longest label, one line each.
        let l = layout(&charts[0].1, SIZE).expect("layout");
        assert!(l.panel.x1 - l.panel.x0 > 250, "{:?}", l.panel);
        assert!(l.legend.iter().all(|b| b.lines.len() == 1), "{:?}", l.legend);
        assert_eq!(l.legend_size, LEGEND_SIZES[0]);
    }

    #[test]
    fn every_sim_to_real_figure_keeps_its_legend_whole_inside_the_canvas() {
        let charts = crate::sim2real::charts(&synthetic_sim2real());
        assert_eq!(charts.len(), 9);
        for (stem, chart) in &charts {
            assert_whole(stem, chart);
        }
    }

    /// A chart of `labels`' series (two points each) and `bands` bands.
    fn chart_of(title: &str, labels: &[String], bands: &[String]) -> Chart {
        Chart {
            title: title.into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_axis: XAxis::Linear,
            bands: bands
                .iter()
                .enumerate()
                .map(|(i, n)| Band {
                    name: n.clone(),
                    points: vec![(0.0, 0.0, 1.0), (1.0, 0.5, 2.0)],
                    color: COLORS[i % COLORS.len()],
                })
                .collect(),
            series: labels
                .iter()
                .enumerate()
                .map(|(i, n)| Series {
                    name: n.clone(),
                    points: vec![(0.0, i as f64), (1.0, i as f64 + 1.0)],
                    style: Style::nth(i),
                    kind: if i % 3 == 2 { Kind::Points } else { Kind::Line },
                })
                .collect(),
        }
    }

    #[test]
    fn long_labels_wrap_at_spaces_or_between_letters_inside_the_canvas() {
        let sentence = "GFI paper + ARE: middle half of runs, ".repeat(8);
        let word = "ceiling(randomsearch,refined):6452mm".repeat(6);
        let mixed = format!("ζ₁ 0.02: {word} then words after it −1e-3 (rad/s²)²");
        let labels = vec![sentence.clone(), word.clone(), mixed, "Opt".into(), String::new()];
        let bands = vec![format!("band: {sentence}")];
        let title = "A title far too long for one line of the figure, ".repeat(4);
        let chart = chart_of(&title, &labels, &bands);
        assert_whole("long labels", &chart);
        let l = layout(&chart, SIZE).expect("layout");
        // The panel stopped at its greatest width; the long labels took several lines, the
        // short one one; the unnamed series has no entry; the title wrapped.
        assert_eq!(l.panel.x1 - l.panel.x0, SIZE.0 as i32 * LEGEND_MAX_PER_MILLE / 1000);
        assert_eq!(l.legend.len(), 5);
        assert!(l.legend[0].lines.len() > 2 && l.legend[2].lines.len() > 2, "{:?}", l.legend);
        assert_eq!(l.legend[4].lines, vec!["Opt".to_owned()]);
        assert!(l.title.lines.len() > 1, "{:?}", l.title);
        // Other canvases: the layout is inside each, and where even the smallest font in
        // three columns has no room for the lines it is an error, not an overflow.
        for canvas in [(900, 560), (1600, 900), (800, 1000)] {
            let l = layout(&chart, canvas).unwrap_or_else(|e| panic!("{canvas:?}: {e}"));
            assert_eq!(l.canvas, canvas);
            assert_layout(&format!("long labels on {canvas:?}"), &chart, &l);
        }
        let err = layout(&chart, (640, 400)).expect_err("no room");
        assert!(matches!(err, ExperimentError::Plot(ref m) if m.contains("do not fit")), "{err}");
    }

    #[test]
    fn many_entries_shrink_the_font_then_take_columns_and_too_many_are_an_error() {
        let labels = |n: usize| -> Vec<String> {
            (0..n).map(|i| format!("joint {}, teacher {} mm", i % 2 + 3, 1000 + 37 * i)).collect()
        };
        let one = layout(&chart_of("few", &labels(8), &[]), SIZE).expect("layout");
        assert_eq!(one.legend_size, LEGEND_SIZES[0]);
        let mut sizes = Vec::new();
        for n in [16, 24, 40, 50] {
            let chart = chart_of(&format!("{n} entries"), &labels(n), &[]);
            assert_whole(&format!("{n} entries"), &chart);
            let l = layout(&chart, SIZE).expect("layout");
            let columns: std::collections::BTreeSet<i32> =
                l.legend.iter().map(|b| b.sample.x0).collect();
            sizes.push((l.legend_size, columns.len()));
        }
        // Smaller and smaller, then in columns.
        assert!(sizes.windows(2).all(|w| (w[0].1, w[1].0) <= (w[1].1, w[0].0)), "{sizes:?}");
        assert!(sizes[0].1 == 1 && sizes[3].1 > 1, "{sizes:?}");
        let err = layout(&chart_of("crowd", &labels(400), &[]), SIZE).expect_err("no room");
        assert!(matches!(err, ExperimentError::Plot(ref m) if m.contains("400 legend entries")));
        assert!(draw_rgb(&chart_of("crowd", &labels(400), &[])).is_err());
    }

    #[test]
    fn layout_is_a_pure_function_of_the_texts() {
        let t = synthetic_table2();
        let (_, chart) = &charts(&t)[0];
        let a = layout(chart, SIZE).expect("layout");
        let mut other = chart.clone();
        for s in &mut other.series {
            s.points.iter_mut().for_each(|p| p.1 *= 7.0);
        }
        assert_eq!(layout(&other, SIZE).expect("layout"), a);
        assert_eq!(draw_svg(chart).expect("svg"), draw_svg(chart).expect("svg"));
        assert_eq!(draw_rgb(chart).expect("rgb"), draw_rgb(chart).expect("rgb"));
    }

    #[test]
    fn wrap_keeps_every_letter_and_each_line_fits() {
        for (text, max) in [
            ("", 50),
            ("one", 5),
            ("a b  c", 1000),
            ("GFI paper + ARE: middle half of runs", 120),
            ("ζ₁ 0.02: 6452 mm, 0.94 s", 60),
        ] {
            let lines = wrap(text, 14, max).expect("wrap");
            assert_eq!(letters(&lines.concat()), letters(text), "{text:?}");
            for l in &lines {
                let w = text_width(l, 14).expect("measure");
                // A single letter wider than the line stands alone.
                assert!(w <= max || l.chars().count() == 1, "{text:?}: {l:?} is {w} px");
            }
        }
        assert_eq!(wrap("a b  c", 14, 1000).expect("wrap"), vec!["a b c".to_owned()]);
    }
}
