//! The flexible PUMA's figures, drawn with the crate's chart model (`crate::plots`): the
//! stick's shape every 20 ms with the ball's path (the paper's Fig. 3, from the model), the
//! joint-velocity setpoints of the longest learned throw beside the teachers', the learned
//! range against iterations with the references as lines, and the max-throw study's distance
//! against release time per damping value.

use std::path::Path;

use crate::error::ExperimentError;
use crate::plots::{
    Band, COLORS, Chart, Kind, Marker, Series, Style, XAxis, equal_aspect_frame, render,
};

use super::{Puma, STEPS};

fn line(color: usize, dashed: bool) -> Style {
    Style { color: COLORS[color % COLORS.len()], dashed, marker: Marker::None }
}

/// The paper's Fig. 3 from the model: the stick (clamp to cup; the arm's links are not drawn)
/// every 20 ms while the ball is in the cup and after it left, and the ball every 20 ms until
/// it lands.
fn shape(p: &Puma) -> Option<Chart> {
    let l = p.longest.as_ref()?;
    let mut series = Vec::new();
    let (mut named_in, mut named_out) = (false, false);
    for f in &l.shape {
        let (name, style) = if f.attached {
            let n =
                if named_in { String::new() } else { "stick every 20 ms, ball in the cup".into() };
            named_in = true;
            (n, line(0, false))
        } else {
            let n =
                if named_out { String::new() } else { "stick every 20 ms, ball released".into() };
            named_out = true;
            (n, Style { color: COLORS[7], dashed: false, marker: Marker::None })
        };
        series.push(Series {
            name,
            points: f.nodes.iter().map(|n| (n[0], n[1])).collect(),
            style,
            kind: Kind::Line,
        });
    }
    series.push(Series {
        name: "ball every 20 ms".into(),
        points: l.ball_path.iter().map(|(_, b)| (b[0], b[1])).collect(),
        style: Style { color: COLORS[1], dashed: false, marker: Marker::Circle },
        kind: Kind::Points,
    });
    series.extend(equal_aspect_frame(&series));
    Some(Chart {
        title: format!(
            "Longest learned throw ({}, run {}): {:.0} mm, {} (model)",
            l.learner.label(),
            l.run,
            l.throw.landing,
            l.throw.strategy.label()
        ),
        x_label: "forward (m)".into(),
        y_label: "height (m)".into(),
        x_axis: XAxis::Linear,
        bands: Vec::new(),
        series,
    })
}

/// The setpoints of the longest learned throw and of the teachers, as the steps they are.
fn velocity_profiles(p: &Puma) -> Option<Chart> {
    let l = p.longest.as_ref()?;
    let mut motions: Vec<(String, &[f64])> =
        vec![(format!("learned {:.0} mm", l.throw.landing), l.throw.action.as_slice())];
    for t in &p.teachers {
        motions.push((format!("teacher {:.0} mm", t.landing), t.action.as_slice()));
    }
    let mut series = Vec::new();
    for (i, (name, a)) in motions.iter().enumerate() {
        for (j, joint) in ["joint 3", "joint 5"].iter().enumerate() {
            series.push(Series {
                name: format!("{joint}, {name}"),
                points: (0..STEPS).map(|k| ((k + 1) as f64, a[j * STEPS + k])).collect(),
                style: Style {
                    color: COLORS[i % COLORS.len()],
                    dashed: j == 1,
                    marker: Marker::nth(i),
                },
                kind: Kind::Steps,
            });
        }
    }
    Some(Chart {
        title: "Joint-velocity setpoints: the longest learned throw and the teachers".into(),
        x_label: "time (steps of 200 ms)".into(),
        y_label: "joint velocity setpoint (rad/s)".into(),
        x_axis: XAxis::Integer,
        bands: Vec::new(),
        series,
    })
}

/// The learned range against iterations: the mean of each learner's runs with the band of
/// their middle half; the best monotone throw and the ceiling (the random search refined) as lines.
fn learned_range(p: &Puma) -> Chart {
    let (mut bands, mut series) = (Vec::new(), Vec::new());
    let mut x_end = 1.0f64;
    for (i, r) in p.learners.iter().enumerate() {
        let s = &r.summary;
        let style = Style::nth(i);
        x_end = s.curve.last().map_or(x_end, |(n, _)| x_end.max(*n as f64));
        bands.push(Band {
            name: format!("{}: middle half", r.learner.short_label()),
            points: s.curve.iter().map(|(n, c)| (*n as f64, c.q25, c.q75)).collect(),
            color: style.color,
        });
        series.push(Series {
            name: format!("{} (mean of {})", r.learner.short_label(), r.runs.len()),
            points: s.curve.iter().map(|(n, c)| (*n as f64, c.mean)).collect(),
            style,
            kind: Kind::Line,
        });
    }
    for (name, d, c) in [
        ("best monotone", p.best_monotone.best.landing, 6),
        ("ceiling (random search, refined)", p.random_ceiling.best.landing, 7),
    ] {
        series.push(Series {
            name: format!("{name}: {d:.0} mm"),
            points: vec![(0.0, d), (x_end, d)],
            style: line(c, true),
            kind: Kind::Line,
        });
    }
    Chart {
        title: "Learned range (every goal hit within 1 cm from the shortest teacher)".into(),
        x_label: "learning iterations after the three teachers".into(),
        y_label: "end of the learned range (mm)".into(),
        x_axis: XAxis::Linear,
        bands,
        series,
    }
}

/// The max-throw study of motion `m`: the ballistic landing of a release at every 20 ms
/// output time, the ball held in the cup, one line per damping value.
fn max_throw(p: &Puma, m: usize) -> Option<Chart> {
    let mt = p.max_throw.get(m)?;
    let series = mt
        .points
        .iter()
        .enumerate()
        .map(|(i, pt)| Series {
            name: format!(
                "ζ₁ {}: {:.0} mm, {:.2} s",
                pt.zeta, pt.best_landing, pt.best_release_time
            ),
            points: pt.curve.clone(),
            style: line(i, i % 2 == 1),
            kind: Kind::Line,
        })
        .collect();
    Some(Chart {
        title: format!("Held ball, released at each 20 ms step: {}", mt.motion),
        x_label: "release time (s; the setpoints run from 0 to 1.2 s)".into(),
        y_label: "landing of a release there (mm; legend: the best, when)".into(),
        x_axis: XAxis::Linear,
        bands: Vec::new(),
        series,
    })
}

/// The figures of a run: (file stem, what it shows), in the order written.
pub(crate) fn figure_list(p: &Puma) -> Vec<(String, String)> {
    let mut out = Vec::new();
    if p.longest.is_some() {
        out.push((
            "shape_longest".into(),
            "the longest learned throw, every 20 ms (Fig. 3)".into(),
        ));
        out.push(("velocity_profiles".into(), "its setpoints beside the teachers'".into()));
    }
    out.push(("learned_range".into(), "learned range against iterations".into()));
    for (i, m) in p.max_throw.iter().enumerate() {
        out.push((format!("max_throw_{i}"), format!("held-ball release study: {}", m.motion)));
    }
    out
}

/// Writes every figure into `dir` as PNG and SVG.
pub(crate) fn write_figures(p: &Puma, dir: &Path) -> Result<(), ExperimentError> {
    if let Some(c) = shape(p) {
        render(&c, dir, "shape_longest")?;
    }
    if let Some(c) = velocity_profiles(p) {
        render(&c, dir, "velocity_profiles")?;
    }
    render(&learned_range(p), dir, "learned_range")?;
    for i in 0..p.max_throw.len() {
        if let Some(c) = max_throw(p, i) {
            render(&c, dir, &format!("max_throw_{i}"))?;
        }
    }
    Ok(())
}
