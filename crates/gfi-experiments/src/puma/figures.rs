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

use super::{Both, Puma, PumaLearner, PumaModel, STEPS, Strategy};

fn line(color: usize, dashed: bool) -> Style {
    Style { color: COLORS[color % COLORS.len()], dashed, marker: Marker::None }
}

/// The paper's Fig. 3 from the model: the stick (clamp to cup; the arm's links are not drawn)
/// every 20 ms while the ball is in the cup and after it left, and the ball every 20 ms until
/// it lands. On axes of equal scale in the plotting area the figure's layout leaves.
fn shape(p: &Puma) -> Result<Option<Chart>, ExperimentError> {
    let Some(l) = p.longest.as_ref() else { return Ok(None) };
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
    let mut chart = Chart {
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
    };
    let frame = equal_aspect_frame(&chart)?;
    chart.series.extend(frame);
    Ok(Some(chart))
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

/// Every figure of a run: (file stem, chart), in the order of [`figure_list`].
fn charts(p: &Puma) -> Result<Vec<(String, Chart)>, ExperimentError> {
    let mut out = Vec::new();
    if let Some(c) = shape(p)? {
        out.push(("shape_longest".into(), c));
    }
    if let Some(c) = velocity_profiles(p) {
        out.push(("velocity_profiles".into(), c));
    }
    out.push(("learned_range".into(), learned_range(p)));
    for i in 0..p.max_throw.len() {
        if let Some(c) = max_throw(p, i) {
            out.push((format!("max_throw_{i}"), c));
        }
    }
    Ok(out)
}

/// Writes every figure into `dir` as PNG and SVG.
pub(crate) fn write_figures(p: &Puma, dir: &Path) -> Result<(), ExperimentError> {
    for (stem, chart) in charts(p)? {
        render(&chart, dir, &stem)?;
    }
    Ok(())
}

/// The learned range against iterations on both models: the mean of each learner's runs,
/// solid on the crude model and dashed on the converged one, each model's best monotone throw
/// as a grey line.
fn learned_range_both(b: &Both) -> Chart {
    let mut series = Vec::new();
    let mut x_end = 1.0f64;
    for (m, model) in PumaModel::ALL.iter().enumerate() {
        let p = b.of(*model);
        for r in &p.learners {
            let i = PumaLearner::ALL.iter().position(|l| *l == r.learner).unwrap_or(0);
            let s = &r.summary;
            x_end = s.curve.last().map_or(x_end, |(n, _)| x_end.max(*n as f64));
            series.push(Series {
                name: format!(
                    "{}, {} (mean of {})",
                    r.learner.short_label(),
                    model.label(),
                    r.runs.len()
                ),
                points: s.curve.iter().map(|(n, c)| (*n as f64, c.mean)).collect(),
                style: Style {
                    color: COLORS[i % COLORS.len()],
                    dashed: m == 1,
                    marker: Marker::nth(i),
                },
                kind: Kind::Line,
            });
        }
    }
    for (m, model) in PumaModel::ALL.iter().enumerate() {
        let d = b.of(*model).best_monotone.best.landing;
        series.push(Series {
            name: format!("best monotone, {}: {d:.0} mm", model.label()),
            points: vec![(0.0, d), (x_end, d)],
            style: line(7, m == 1),
            kind: Kind::Line,
        });
    }
    Chart {
        title: "Learned range on the crude model (solid) and the converged model (dashed)".into(),
        x_label: "learning iterations after the three teachers".into(),
        y_label: "end of the learned range (mm)".into(),
        x_axis: XAxis::Linear,
        bands: Vec::new(),
        series,
    }
}

/// Every crude table's entries: the landing recorded on the crude model against the landing of
/// the same command on the converged model, one series per class, the diagonal (a command that
/// survives lies on it) as a line.
fn transfer_landings(b: &Both) -> Chart {
    let mut per_class: Vec<Vec<(f64, f64)>> = vec![Vec::new(); Strategy::ALL.len()];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (res, tr) in b.crude.learners.iter().zip(&b.transfer.learners) {
        for (run, x) in res.runs.iter().zip(&tr.runs) {
            for (e, c) in run.entries.iter().zip(&x.landings) {
                if let (Some(d), Some(c), Some(k)) =
                    (e.landing, c, Strategy::ALL.iter().position(|s| *s == e.strategy))
                {
                    per_class[k].push((d, *c));
                    (lo, hi) = (lo.min(d.min(*c)), hi.max(d.max(*c)));
                }
            }
        }
    }
    let mut series: Vec<Series> = Strategy::ALL
        .iter()
        .zip(per_class)
        .enumerate()
        .map(|(i, (st, points))| Series {
            name: format!("{} ({})", st.label(), points.len()),
            points,
            style: Style { color: COLORS[i % COLORS.len()], dashed: false, marker: Marker::nth(i) },
            kind: Kind::Points,
        })
        .collect();
    if lo.is_finite() && hi.is_finite() {
        series.push(Series {
            name: "converged = crude".into(),
            points: vec![(lo, lo), (hi, hi)],
            style: line(7, true),
            kind: Kind::Line,
        });
    }
    Chart {
        title: "Every crude table entry re-thrown on the converged model".into(),
        x_label: "landing recorded on the crude model (mm)".into(),
        y_label: "landing of the same command on the converged model (mm)".into(),
        x_axis: XAxis::Linear,
        bands: Vec::new(),
        series,
    }
}

/// The figures of a comparison: (file stem, what it shows), in the order written.
pub(crate) fn both_figure_list() -> Vec<(String, String)> {
    vec![
        ("learned_range_both".into(), "learned range against iterations on both models".into()),
        (
            "transfer_landings".into(),
            "every crude table entry: crude landing against converged landing".into(),
        ),
    ]
}

/// Every figure of a comparison: (file stem, chart), in the order of [`both_figure_list`].
fn both_charts(b: &Both) -> Vec<(String, Chart)> {
    vec![
        ("learned_range_both".into(), learned_range_both(b)),
        ("transfer_landings".into(), transfer_landings(b)),
    ]
}

/// Writes a comparison's own figures into `dir` as PNG and SVG.
pub(crate) fn write_both_figures(b: &Both, dir: &Path) -> Result<(), ExperimentError> {
    for (stem, chart) in both_charts(b) {
        render(&chart, dir, &stem)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! Every PUMA figure, built from a small synthetic run with the real labels (every
    //! learner, the references, the longest throw, the study at three dampings), keeps its
    //! legend whole inside the canvas (`crate::plots::tests::assert_whole`).

    use gfi_core::Origin;
    use thrower_flex::ShapeFrame;

    use super::*;
    use crate::plots::tests::assert_whole;
    use crate::puma::Strategy;
    use crate::puma::{
        Beyond, LearnerResult, LearnerRun, Longest, MaxThrow, Natural, PumaConfig, PumaLearner,
        Reference, StudyPoint, Summary, Teacher, Throw, Timing,
    };
    use crate::stats::{Cell, RangeScan};

    /// A cell of spread ±10 % about `m`.
    fn cell(m: f64) -> Cell {
        Cell { mean: m, q25: 0.9 * m, median: m, q75: 1.1 * m }
    }

    /// A throw landing at `landing` (mm).
    fn throw(landing: f64) -> Throw {
        Throw {
            landing,
            action: (0..2 * STEPS).map(|k| 0.1 * k as f64).collect(),
            strategy: Strategy::Whip,
            effort: 80.0,
        }
    }

    /// A reference whose best throw lands at `landing`.
    fn reference(landing: f64) -> Reference {
        Reference {
            best: throw(landing),
            thrown: 1010,
            landed: 497,
            longest_sample: landing,
            searches: 2,
        }
    }

    /// A flexible-PUMA result of the real shapes and labels, with made-up numbers.
    fn synthetic_puma() -> Puma {
        let beyond = Beyond {
            threshold: 3932.0,
            throws: 10,
            whips: 5,
            runs_with_throw: 3,
            runs_with_whip: 2,
            reversals: 6,
            runs_with_reversal: 2,
        };
        let learners = PumaLearner::ALL
            .iter()
            .map(|&learner| LearnerResult {
                learner,
                runs: vec![LearnerRun {
                    stream: 0,
                    curve: vec![(0, Some(1650.0)), (100, Some(3000.0)), (200, Some(4313.0))],
                    range: RangeScan { end: Some(4313.0), goals: 280, mean_effort: Some(60.0) },
                    hit_share: 0.9,
                    longest: throw(4400.0),
                    longest_entry: (150, Origin::LocalLinear),
                    entries: Vec::new(),
                }],
                summary: Summary {
                    range: cell(4313.0),
                    runs_without_range: 0,
                    longest: cell(4400.0),
                    longest_max: 4600.0,
                    hit_share: cell(0.9),
                    effort: cell(60.0),
                    curve: [0, 50, 100, 150, 200]
                        .map(|n| (n, cell(1650.0 + 13.0 * n as f64)))
                        .to_vec(),
                    beyond_monotone: beyond,
                    beyond_ramps: beyond,
                    runs_with_whip: 13,
                    first_whip: Some(cell(40.0)),
                    first_whip_origins: vec![(Origin::LocalLinear, 13)],
                    first_long_whip: None,
                    strategies: vec![(Strategy::Whip, 100)],
                    failures: 0,
                },
            })
            .collect();
        let teachers = [1430.0, 1540.0, 1650.0]
            .map(|target| Teacher {
                target,
                amplitude: 0.3,
                action: (0..2 * STEPS).map(|k| 0.05 * k as f64).collect(),
                landing: target,
                effort: 20.0,
                release_time: 0.9,
                landing_time: 1.6,
            })
            .to_vec();
        let frame = |i: usize| ShapeFrame {
            t: 0.02 * i as f64,
            nodes: (0..4).map(|k| [0.1 * k as f64, 1.0 + 0.01 * (i * k) as f64]).collect(),
            ball: [0.3, 1.0],
            attached: i < 5,
        };
        let longest = Longest {
            learner: PumaLearner::GfiDiagnostic,
            run: 17,
            throw: throw(6452.0),
            entry: (199, Origin::Combination),
            release_time: 1.1,
            shape: (0..10).map(frame).collect(),
            ball_path: (0..30).map(|i| (0.02 * i as f64, [0.2 * i as f64, 1.0])).collect(),
        };
        let study = |motion: String| MaxThrow {
            motion,
            action: (0..2 * STEPS).map(|k| 0.1 * k as f64).collect(),
            points: [0.0, 0.02, 0.125]
                .map(|zeta| StudyPoint {
                    zeta,
                    natural: Some(Natural { landing: 4000.0, release_time: 1.02, releases: 2 }),
                    best_release_time: 1.08,
                    best_landing: 12_345.0,
                    curve: (0..60).map(|k| (0.02 * k as f64, 100.0 * k as f64)).collect(),
                })
                .to_vec(),
        };
        let mut max_throw: Vec<MaxThrow> =
            teachers.iter().map(|t| study(format!("teacher {:.0} mm", t.target))).collect();
        max_throw.push(study(format!(
            "longest learned ({}, {:.0} mm)",
            longest.learner.label(),
            longest.throw.landing
        )));
        Puma {
            config: PumaConfig::quick(),
            model: String::new(),
            velocity_limits: [3.0, 4.0],
            teachers,
            ramp_family: vec![(0.05, Some(300.0)), (1.0, None)],
            best_monotone: reference(3932.0),
            random_ceiling: reference(6452.0),
            learners,
            longest: Some(longest),
            max_throw,
            timing: Timing {
                threads: 1,
                learning_wall: 0.0,
                per_run: Vec::new(),
                references_wall: 0.0,
                trials: 0,
                gfi_ours: 0.0,
                gfi_paper: 0.0,
            },
        }
    }

    #[test]
    fn every_puma_figure_keeps_its_legend_whole_inside_the_canvas() {
        let p = synthetic_puma();
        let charts = charts(&p).expect("charts");
        let stems: Vec<String> = figure_list(&p).into_iter().map(|(s, _)| s).collect();
        assert_eq!(charts.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>(), stems);
        assert_eq!(charts.len(), 3 + 4);
        for (stem, chart) in &charts {
            assert_whole(stem, chart);
        }
        // The learned range names both references with their values, on the canvas.
        let (_, range) = &charts[2];
        let l = crate::plots::layout(range, (1000, 560)).expect("layout");
        let ceiling = l.legend.last().expect("entries").lines.concat();
        assert!(ceiling.ends_with("6452 mm"), "{ceiling}");
    }

    /// A comparison of two synthetic runs, every crude entry re-thrown.
    fn synthetic_both() -> Both {
        use crate::puma::{
            BothConfig, BothTiming, LearnerTransfer, LongTransfer, RunTransfer, Transfer,
            TransferSummary,
        };
        let mut crude = synthetic_puma();
        for (k, r) in crude.learners.iter_mut().enumerate() {
            r.runs[0].entries = (0..40)
                .map(|i| crate::puma::TableEntry {
                    iteration: i,
                    origin: Origin::LocalLinear,
                    landing: Some(1430.0 + 100.0 * i as f64),
                    effort: Some(10.0),
                    strategy: Strategy::ALL[(i as usize + k) % 4],
                })
                .collect();
        }
        let converged = synthetic_puma();
        let range = RangeScan { end: None, goals: 0, mean_effort: None };
        let learners = crude
            .learners
            .iter()
            .map(|r| LearnerTransfer {
                learner: r.learner,
                runs: vec![RunTransfer {
                    landings: (0..40).map(|i| Some(1600.0 + 90.0 * f64::from(i))).collect(),
                    survived: 3,
                    range,
                    hit_share: 0.1,
                    relabelled_start: Some(1600.0),
                    relabelled_range: range,
                    relabelled_longest: 5110.0,
                }],
                summary: TransferSummary {
                    landed: 40,
                    survived: 3,
                    failed: 0,
                    moves: cell(100.0),
                    by_class: Vec::new(),
                    range: cell(1430.0),
                    runs_with_range: 0,
                    hit_share: cell(0.1),
                    relabelled_range: cell(1600.0),
                    relabelled_length: cell(0.0),
                    relabelled_runs_with_range: 0,
                    relabelled_longest: cell(5110.0),
                    long: LongTransfer {
                        crude_threshold: 3932.0,
                        converged_threshold: 4273.0,
                        throws: 10,
                        still_beyond: 2,
                        whips: 5,
                        whips_still_beyond: 1,
                        reversals: 6,
                        reversals_still_beyond: 1,
                        runs_still_beyond: 1,
                    },
                },
            })
            .collect();
        Both {
            config: BothConfig::quick(),
            crude,
            converged,
            transfer: Transfer { tolerance: 10.0, references: Vec::new(), learners },
            timing: BothTiming {
                threads: 1,
                crude_wall: 0.0,
                converged_wall: 0.0,
                transfer_wall: 0.0,
            },
        }
    }

    #[test]
    fn both_models_figures_keep_their_legends_whole_inside_the_canvas() {
        let b = synthetic_both();
        let charts = both_charts(&b);
        let stems: Vec<String> = both_figure_list().into_iter().map(|(s, _)| s).collect();
        assert_eq!(charts.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>(), stems);
        for (stem, chart) in &charts {
            assert_whole(stem, chart);
        }
        // Every learner on both models, then the two references.
        assert_eq!(charts[0].1.series.len(), 2 * PumaLearner::ALL.len() + 2);
        // Every entry of the crude tables, once, in its class.
        let (_, scatter) = &charts[1];
        let points: usize = scatter.series.iter().take(4).map(|s| s.points.len()).sum();
        assert_eq!(points, 40 * PumaLearner::ALL.len());
        // The report names every figure and every learner's transfer.
        let md = crate::puma::both_markdown(&b, "test", 1.0);
        for stem in stems {
            assert!(md.contains(&format!("({stem}.png)")), "{stem}");
        }
        assert!(md.contains("## The crude model's tables on the converged model"));
        assert!(md.contains("## The paper's claims on each model"));
    }

    #[test]
    fn the_stick_is_drawn_on_equal_scales_in_the_plot_the_layout_leaves() {
        let p = synthetic_puma();
        let chart = shape(&p).expect("chart").expect("a longest throw");
        let l = crate::plots::layout(&chart, (1000, 560)).expect("layout");
        let (w, h) = l.inner_size();
        // The frame is the last series: no legend entry, and its corners span the plotting
        // area at one scale for both axes.
        let frame = chart.series.last().expect("frame");
        assert!(frame.name.is_empty());
        let [(x0, y0), (x1, y1)] = frame.points[..] else { panic!("two corners") };
        let (sx, sy) = ((x1 - x0) / f64::from(w), (y1 - y0) / f64::from(h));
        assert!((sx - sy).abs() <= 1e-12 * sx.abs(), "{sx} vs {sy}");
        // Adding it left the layout as it was.
        let mut bare = chart.clone();
        bare.series.pop();
        assert_eq!(crate::plots::layout(&bare, (1000, 560)).expect("layout"), l);
    }
}
