//! The flexible PUMA's outputs: `results.json` (every run's table, curve and numbers),
//! `report.md` (our numbers beside the paper's, the targets, the teachers and references
//! with their commands, the whips, the max-throw study, the timing, the configuration, the
//! figures) and the figures. Written atomically, the report last.

use std::fmt::Write as _;
use std::path::Path;

use crate::table2::Cell;

use super::{PAPER, Puma, PumaLearner, STEPS, Strategy, figures};
use crate::error::ExperimentError;

fn cell(c: &Cell) -> String {
    format!("{:.0} ({:.0}–{:.0})", c.mean, c.q25, c.q75)
}

fn command(a: &[f64], v: [f64; 2]) -> String {
    let joint = |j: usize| {
        (0..STEPS).map(|k| format!("{:.3}", a[j * STEPS + k])).collect::<Vec<_>>().join(", ")
    };
    let frac = |j: usize| {
        (0..STEPS).map(|k| format!("{:.2}", a[j * STEPS + k] / v[j])).collect::<Vec<_>>().join(", ")
    };
    format!(
        "joint 3 [{}], joint 5 [{}] rad/s (of the limits: [{}] / [{}])",
        joint(0),
        joint(1),
        frac(0),
        frac(1)
    )
}

fn pct(num: usize, den: usize) -> String {
    if den == 0 { "–".into() } else { format!("{:.0} %", 100.0 * num as f64 / den as f64) }
}

/// The Markdown report.
pub fn markdown(p: &Puma, revision: &str, wall_seconds: f64) -> String {
    let c = &p.config;
    let v = p.velocity_limits;
    let mono = p.best_monotone.best.landing;
    let ceiling = p.random_ceiling.best.landing;
    let mut s = String::new();
    let _ = writeln!(s, "# The flexible PUMA (paper §3.2, §4.2), in simulation\n");
    let _ = writeln!(
        s,
        "The model is `thrower-flex` at its defaults (N = 3, variant P, steel 30 × 1.2 mm, ζ₁ = \
         0.02, the PUMA 760 driven through joints 3 and 5, velocity limits {:.1}°/s and {:.1}°/s, \
         the travel window, reject policy) with one parameter changed for this experiment: the \
         simulated time is **{} s** instead of the paper's 2 s, because the slowest smooth teacher \
         throws are still in the air at 2 s (`docs/reproduction-puma.md`). Each learner makes {} \
         iterations after the {} teacher throws, {} runs each. The learned range is the paper's \
         operation-mode test: the largest d such that every goal from the shortest teacher ({:.0} mm) \
         to d on a {:.0} mm grid is hit within {:.0} mm by the bracketing lookup's action thrown on \
         the model. Cells: mean over the runs (interquartile range).\n",
        v[0].to_degrees(),
        v[1].to_degrees(),
        c.horizon,
        c.iterations,
        p.teachers.len(),
        c.runs,
        c.shortest_target(),
        c.grid_step,
        c.accuracy,
    );

    let _ = writeln!(s, "## Results\n");
    let _ = writeln!(
        s,
        "| learner | learned range (mm) | runs without a range | longest throw (mm) | longest of all runs | goals hit up to the longest throw | effort over the learned range | failed throws | whips among throws > best monotone | runs with such a whip | whips among throws > the ramps' best | runs with such a whip | first whip: iteration (runs) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &p.learners {
        let x = &r.summary;
        let first = match &x.first_whip {
            Some(f) => format!(
                "median {:.0}, {}–{} ({} of {})",
                f.median,
                f.q25,
                f.q75,
                x.runs_with_whip,
                r.runs.len()
            ),
            None => "none".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.0} | {:.0} % | {:.1} | {} | {} of {} ({}) | {} of {} | {} of {} ({}) | {} of {} | {} |",
            r.learner.label(),
            cell(&x.range),
            x.runs_without_range,
            cell(&x.longest),
            x.longest_max,
            100.0 * x.hit_share.mean,
            x.effort.mean,
            x.failures,
            x.beyond_monotone.whips,
            x.beyond_monotone.throws,
            pct(x.beyond_monotone.whips, x.beyond_monotone.throws),
            x.beyond_monotone.runs_with_whip,
            r.runs.len(),
            x.beyond_ramps.whips,
            x.beyond_ramps.throws,
            pct(x.beyond_ramps.whips, x.beyond_ramps.throws),
            x.beyond_ramps.runs_with_whip,
            r.runs.len(),
            first,
        );
    }
    if p.learner(PumaLearner::GfiDiagnostic).is_some() {
        let _ = writeln!(
            s,
            "\n**{}** is a diagnostic, not a configuration under test: our learner with the effort \
             dimension of the probability-of-success screen switched off, nothing else changed.",
            PumaLearner::GfiDiagnostic.label()
        );
    }
    let _ = writeln!(
        s,
        "\nReferences on the same model and limits: the best monotone throw (both joints' setpoints \
         non-negative and non-decreasing) **{mono:.0} mm** ({} commands thrown); the model's ceiling, \
         the longest of {} random commands over the whole action box ({:.0} mm; {} landed) refined by {} \
         compass searches inside the box from the longest of them, **{ceiling:.0} mm** ({} commands \
         thrown in all), a {}.\n",
        p.best_monotone.thrown,
        p.config.random_search,
        p.random_ceiling.longest_sample,
        p.random_ceiling.landed,
        p.random_ceiling.searches,
        p.random_ceiling.thrown,
        p.random_ceiling.best.strategy.label(),
    );

    let _ = writeln!(s, "## Against the targets\n");
    let moore = p.learner(PumaLearner::Moore).map(|r| r.summary.range.mean);
    for l in [PumaLearner::GfiPaper, PumaLearner::GfiOurs, PumaLearner::GfiDiagnostic] {
        let Some(r) = p.learner(l) else { continue };
        let x = &r.summary;
        let beyond = x.range.mean > mono;
        let ratio = moore.map(|m| x.range.mean / m);
        let most = 2 * x.beyond_monotone.runs_with_whip > r.runs.len();
        let _ = writeln!(
            s,
            "- {}: learned range {:.0} mm against the best monotone throw {mono:.0} mm: {}; {} Moore's {:.0} mm ({}); a whip among the throws longer than the best monotone one in {} of {} runs: {}; a reversal (whip or wind-up) among them in {} of {} runs ({} of {} such throws).",
            l.label(),
            x.range.mean,
            if beyond { "**beyond**" } else { "**not beyond**" },
            ratio.map_or("–".into(), |q| format!("{q:.2} ×")),
            moore.unwrap_or(f64::NAN),
            if ratio.is_some_and(|q| q >= 1.25) {
                "target ≥ 1.25: **met**"
            } else {
                "target ≥ 1.25: **not met**"
            },
            x.beyond_monotone.runs_with_whip,
            r.runs.len(),
            if most { "**most runs**" } else { "**not most runs**" },
            x.beyond_monotone.runs_with_reversal,
            r.runs.len(),
            x.beyond_monotone.reversals,
            x.beyond_monotone.throws,
        );
    }

    let _ = writeln!(s, "\n## The paper beside ours\n");
    let gfi = |l: PumaLearner| p.learner(l).map_or(f64::NAN, |r| r.summary.range.mean);
    let moore_longest = p.learner(PumaLearner::Moore).map_or(f64::NAN, |r| r.summary.longest.mean);
    let _ = writeln!(s, "| claim | paper | ours |\n|---|---|---|");
    let _ = writeln!(
        s,
        "| teacher throws | {:.0}–{:.0} cm, smooth forward | {} (ramps found by bisection) |",
        PAPER.teachers_cm[0],
        PAPER.teachers_cm[1],
        p.teachers.iter().map(|t| format!("{:.0}", t.landing)).collect::<Vec<_>>().join(", ")
            + " mm",
    );
    let _ = writeln!(
        s,
        "| GFI's learned range after {} iterations | {:.0} cm | GFI paper {:.0} mm, GFI ours {:.0} mm |",
        PAPER.iterations,
        PAPER.gfi_range_cm,
        gfi(PumaLearner::GfiPaper),
        gfi(PumaLearner::GfiOurs)
    );
    let _ = writeln!(
        s,
        "| Moore's algorithm | {:.0} cm (maximum distance) | learned range {:.0} mm, longest throw {:.0} mm |",
        PAPER.moore_cm,
        moore.unwrap_or(f64::NAN),
        moore_longest
    );
    let _ = writeln!(
        s,
        "| smooth forward acceleration saturates | ≈ {:.0} cm | best monotone {mono:.0} mm; the teachers' ramp family tops out at {:.0} mm |",
        PAPER.monotone_cm,
        p.ramp_family_max(),
    );
    let _ = writeln!(
        s,
        "| GFI / Moore | {:.2} | GFI paper {:.2}, GFI ours {:.2} (learned ranges) |",
        PAPER.gfi_range_cm / PAPER.moore_cm,
        gfi(PumaLearner::GfiPaper) / moore.unwrap_or(f64::NAN),
        gfi(PumaLearner::GfiOurs) / moore.unwrap_or(f64::NAN)
    );
    let _ = writeln!(
        s,
        "| the whip | found by GFI, after unusual local modifications at iterations {} and {} and extrapolations from them | see the whip columns above |",
        PAPER.first_modifications[0], PAPER.first_modifications[1]
    );
    if let Some(mt) = p.max_throw.last() {
        let d = mt.points.iter().find(|x| (x.zeta - 0.02).abs() < 1e-12).or(mt.points.first());
        if let Some(d) = d {
            let _ = writeln!(
                s,
                "| best release (ball held in the cup) | ≈ {:.0} ms of the {:.0} ms motion | {:.0} ms for the longest learned throw at ζ₁ = {} |",
                PAPER.best_release_ms[0],
                PAPER.best_release_ms[1],
                1000.0 * d.best_release_time,
                d.zeta
            );
        }
    }
    let _ = writeln!(
        s,
        "| 2000 simulated trials | {:.0} min on a SPARC 10 | GFI ours {:.2} s, GFI paper {:.2} s ({} trials, one thread) |",
        PAPER.sim_2000_minutes, p.timing.gfi_ours, p.timing.gfi_paper, p.timing.trials
    );

    let _ = writeln!(s, "\n## Teacher throws\n");
    let _ = writeln!(
        s,
        "| target | ramp amplitude (of the limits) | lands | effort | release | lands at | command |\n|---|---|---|---|---|---|---|"
    );
    for t in &p.teachers {
        let _ = writeln!(
            s,
            "| {:.0} mm | {:.6} | {:.4} mm | {:.3} | {:.3} s | {:.3} s | {} |",
            t.target,
            t.amplitude,
            t.landing,
            t.effort,
            t.release_time,
            t.landing_time,
            command(&t.action, v)
        );
    }
    let _ = writeln!(s, "\n## References\n");
    for (name, r) in [
        ("best monotone", &p.best_monotone),
        ("the ceiling (random search, refined)", &p.random_ceiling),
    ] {
        let _ = writeln!(
            s,
            "- {name}: {:.0} mm, effort {:.1}, {}: {}",
            r.best.landing,
            r.best.effort,
            r.best.strategy.label(),
            command(&r.best.action, v)
        );
    }
    let _ = writeln!(
        s,
        "\nThe monotone search: {} random monotone commands (each joint's six setpoints uniform on [0, v_max] and sorted) and a 5 × 5 grid of constant profiles, then compass searches from the best {} that keep every command monotone (steps {} down to {} of the limits, at most {} throws each).",
        c.monotone.samples,
        c.monotone.starts,
        c.monotone.initial_step,
        c.monotone.final_step,
        c.monotone.max_throws
    );

    let _ = writeln!(s, "\n## Strategies\n");
    let _ = writeln!(
        s,
        "Classes (`puma::strategy`), with a minimum reversal of {} of each joint's limit: **whip** forward–backward–forward on a joint; **wind-up** backward first, then forward; **monotone** forward only, never slowing by more than the minimum reversal; **other** the rest.\n",
        c.min_reversal
    );
    let _ = write!(s, "| learner |");
    for st in Strategy::ALL {
        let _ = write!(s, " {} |", st.label());
    }
    let _ = writeln!(s, " first whips by origin |\n|---|---|---|---|---|---|");
    for r in &p.learners {
        let _ = write!(s, "| {} |", r.learner.label());
        for (_, n) in &r.summary.strategies {
            let _ = write!(s, " {n} |");
        }
        let o: Vec<String> =
            r.summary.first_whip_origins.iter().map(|(o, n)| format!("{o:?} {n}")).collect();
        let _ = writeln!(s, " {} |", if o.is_empty() { "–".into() } else { o.join(", ") });
    }
    if let Some(l) = &p.longest {
        let _ = writeln!(
            s,
            "\nThe longest learned throw ({} run {}, stored at iteration {} as {:?}): {:.0} mm, {}, released at {:.3} s: {}",
            l.learner.label(),
            l.run,
            l.entry.0,
            l.entry.1,
            l.throw.landing,
            l.throw.strategy.label(),
            l.release_time,
            command(&l.throw.action, v)
        );
    }

    let _ = writeln!(s, "\n## Learning curves (learned range end, mean over the runs, mm)\n");
    if let Some(first) = p.learners.first() {
        let _ = write!(s, "| iteration |");
        for r in &p.learners {
            let _ = write!(s, " {} |", r.learner.label());
        }
        let _ = writeln!(s, "\n|---|{}", "---|".repeat(p.learners.len()));
        for (i, (it, _)) in first.summary.curve.iter().enumerate() {
            let _ = write!(s, "| {it} |");
            for r in &p.learners {
                let _ =
                    write!(s, " {:.0} |", r.summary.curve.get(i).map_or(f64::NAN, |c| c.1.mean));
            }
            let _ = writeln!(s);
        }
    }

    let _ = writeln!(s, "\n## The max-throw study (§4.2)\n");
    let _ = writeln!(
        s,
        "Release and recapture suppressed (the ball held in the cup); at every 20 ms output time the ballistic landing of a release with the cup's state; the longest kept, as the paper did. Times on the schedule's clock (the setpoints run from 0 to 1.2 s; the blends start the motion at −50 ms).\n"
    );
    let _ = writeln!(
        s,
        "| motion | ζ₁ | natural release: lands (mm) | at (s) | releases | held ball: best release (s) | lands (mm) | best / natural |\n|---|---|---|---|---|---|---|---|"
    );
    for m in &p.max_throw {
        for pt in &m.points {
            let (nl, nt, nr) = match pt.natural {
                Some(n) => (
                    format!("{:.0}", n.landing),
                    format!("{:.3}", n.release_time),
                    n.releases.to_string(),
                ),
                None => ("failed".into(), "–".into(), "–".into()),
            };
            // A natural release that lands behind the robot (≤ 0) has no meaningful ratio.
            let ratio = pt
                .natural
                .filter(|n| n.landing > 0.0)
                .map_or("–".into(), |n| format!("{:.2}", pt.best_landing / n.landing));
            let _ = writeln!(
                s,
                "| {} | {} | {nl} | {nt} | {nr} | {:.2} | {:.0} | {ratio} |",
                m.motion, pt.zeta, pt.best_release_time, pt.best_landing
            );
        }
    }

    let _ = writeln!(s, "\n## Timing\n");
    let t = &p.timing;
    let _ = writeln!(
        s,
        "On {} worker threads: all learner runs (learning and the learned-range tests) {:.1} s wall; the reference searches {:.1} s. Mean time of one run's {} learning iterations alone: {}. {} GFI iterations on one thread: GFI ours {:.2} s ({:.2} ms a trial), GFI paper {:.2} s; the paper: 2000 simulated trials in {:.0} minutes on a SPARC 10 (1.35 s a trial), and 100 real ones in about 45 minutes.",
        t.threads,
        t.learning_wall,
        t.references_wall,
        c.iterations,
        t.per_run
            .iter()
            .map(|(l, x)| format!("{} {:.3} s", l.label(), x))
            .collect::<Vec<_>>()
            .join(", "),
        t.trials,
        t.gfi_ours,
        1000.0 * t.gfi_ours / t.trials.max(1) as f64,
        t.gfi_paper,
        PAPER.sim_2000_minutes,
    );

    let _ = writeln!(s, "\n## Figures\n");
    for (stem, what) in figures::figure_list(p) {
        let _ = writeln!(s, "- {what}: [`{stem}.svg`]({stem}.svg)\n\n  ![{what}]({stem}.png)");
    }
    let _ = writeln!(s, "\n## Seeds and configuration\n");
    let _ = writeln!(
        s,
        "Master seed {}; run r of learner m uses stream index (m << 32) | r (m = 0 GFI paper, 1 GFI ours, 2 Moore, 3 RFI, 4 the diagnostic); the searches use the streams \"puma random search\" and \"puma monotone search\", one index per chunk of 500 commands. Model: `{}`.\n",
        c.master_seed, p.model
    );
    let _ = writeln!(s, "```json\n{}\n```\n", serde_json::to_string_pretty(c).unwrap_or_default());
    let _ = writeln!(s, "Revision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// Writes `results.json`, the figures (PNG and SVG) and `report.md` into `dir`, each
/// atomically, the report last. Callers that learn first should prepare the directory with
/// [`crate::runner::OutputDir::prepare`] before they start.
pub fn write_outputs(
    p: &Puma,
    dir: &Path,
    revision: &str,
    wall_seconds: f64,
) -> Result<(), ExperimentError> {
    let out = crate::runner::OutputDir::prepare(dir)?;
    out.write_json("results.json", p)?;
    figures::write_figures(p, dir)?;
    out.write_text("report.md", &markdown(p, revision, wall_seconds))
}
