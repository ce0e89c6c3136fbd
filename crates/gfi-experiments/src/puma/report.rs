//! The flexible PUMA's outputs: `results.json` (every run's table, curve and numbers),
//! `report.md` (our numbers beside the paper's, the targets, the teachers and references
//! with their commands, the whips, the max-throw study, the timing, the configuration, the
//! figures) and the figures; for a comparison of both models, each run's outputs in a
//! subdirectory of its own beside the comparison's `results.json`, `report.md` (both side by
//! side, the paper's claims on each, the crude tables on the converged model) and figures.
//! Written atomically, the report last.

use std::fmt::Write as _;
use std::path::Path;

use crate::stats::Cell;

use serde::Serialize;

use super::{Both, PAPER, Puma, PumaLearner, PumaModel, STEPS, Strategy, figures};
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
    let _ = writeln!(
        s,
        "# The flexible PUMA (paper §3.2, §4.2), in simulation: the {} model\n",
        c.model.label()
    );
    let model = match c.model {
        PumaModel::Crude => format!(
            "`thrower-flex` at its defaults, the paper's crude model (N = 3, variant P, \
             Dormand–Prince, steel 30 × 1.2 mm, ζ₁ = 0.02, the PUMA 760 driven through joints 3 \
             and 5, velocity limits {:.1}°/s and {:.1}°/s, the travel window, reject policy) with \
             one parameter changed for this experiment: the simulated time is **{} s** instead of \
             the paper's 2 s, because the slowest smooth teacher throws are still in the air at \
             2 s (`docs/reproduction-puma.md`)",
            v[0].to_degrees(),
            v[1].to_degrees(),
            c.horizon
        ),
        PumaModel::Converged => format!(
            "`thrower-flex`'s converged model (`FlexConfig::converged()`: N = 16, variant C2k, \
             Radau IIA at 1e-5; the paper's steel 30 × 1.2 mm, ζ₁ = 0.02, the PUMA 760 driven \
             through joints 3 and 5, velocity limits {:.1}°/s and {:.1}°/s, the travel window, \
             reject policy), simulated for **{} s**",
            v[0].to_degrees(),
            v[1].to_degrees(),
            c.horizon
        ),
    };
    let _ = writeln!(
        s,
        "The model is {model}. Each learner makes {} \
         iterations after the {} teacher throws, {} runs each. The learned range is the paper's \
         operation-mode test: the largest d such that every goal from the shortest teacher ({:.0} mm) \
         to d on a {:.0} mm grid is hit within {:.0} mm by the bracketing lookup's action thrown on \
         the model. Cells: mean over the runs (interquartile range).\n",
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

/// "mean (q25–q75)", or "–" for a cell without values.
fn cell_or_dash(c: &Cell) -> String {
    if c.mean.is_finite() { cell(c) } else { "–".into() }
}

/// A landing, or "failed".
fn landing(d: Option<f64>) -> String {
    d.map_or("failed".into(), |d| format!("{d:.0}"))
}

/// The settings in which the converged run differs from the crude one, besides the model and
/// its horizon: "name crude → converged" items.
fn differences(b: &Both) -> Vec<String> {
    let (c, v) = (&b.config.crude, &b.config.converged);
    let mut out = Vec::new();
    let mut diff = |name: &str, x: String, y: String| {
        if x != y {
            out.push(format!("{name} {x} → {y}"));
        }
    };
    diff("runs", c.runs.to_string(), v.runs.to_string());
    diff("iterations", c.iterations.to_string(), v.iterations.to_string());
    diff("learning curve every", c.checkpoint_every.to_string(), v.checkpoint_every.to_string());
    diff(
        "the diagnostic learner",
        if c.gfi_diagnostic.is_some() { "run" } else { "not run" }.into(),
        if v.gfi_diagnostic.is_some() { "run" } else { "not run" }.into(),
    );
    diff(
        "random commands for the ceiling",
        c.random_search.to_string(),
        v.random_search.to_string(),
    );
    diff(
        "compass searches for the ceiling",
        c.ceiling_starts.to_string(),
        v.ceiling_starts.to_string(),
    );
    diff("monotone samples", c.monotone.samples.to_string(), v.monotone.samples.to_string());
    diff("monotone compass searches", c.monotone.starts.to_string(), v.monotone.starts.to_string());
    diff(
        "throws per compass search",
        c.monotone.max_throws.to_string(),
        v.monotone.max_throws.to_string(),
    );
    diff("damping values of the study", c.damping.len().to_string(), v.damping.len().to_string());
    diff("timed trials", c.timing_trials.to_string(), v.timing_trials.to_string());
    diff("master seed", c.master_seed.to_string(), v.master_seed.to_string());
    out
}

/// The mean learned range of learner `l` on a run (NaN when it did not run).
fn range_of(p: &Puma, l: PumaLearner) -> f64 {
    p.learner(l).map_or(f64::NAN, |r| r.summary.range.mean)
}

/// The longest teacher's landing (mm).
fn longest_teacher(p: &Puma) -> f64 {
    p.teachers.iter().map(|t| t.landing).fold(f64::NAN, f64::max)
}

/// The study point of the longest learned throw at the model's default damping.
fn longest_study_point(p: &Puma) -> Option<&super::StudyPoint> {
    let mt = p.max_throw.iter().find(|m| m.motion.starts_with("longest learned"))?;
    mt.points.iter().find(|x| (x.zeta - 0.02).abs() < 1e-12).or(mt.points.first())
}

/// "holds" or "does not hold".
fn verdict(holds: bool) -> &'static str {
    if holds { "**holds**" } else { "**does not hold**" }
}

/// One claim on both models: its cells and verdicts.
struct Claim {
    claim: String,
    paper: String,
    cells: [String; 2],
}

/// The paper's §3.2 and §4.2 claims, each measured on both runs with a stated criterion.
fn claims(b: &Both) -> Vec<Claim> {
    let on = |f: &dyn Fn(&Puma) -> String| [f(&b.crude), f(&b.converged)];
    let mut out = Vec::new();
    out.push(Claim {
        claim: "range expansion works: from three teachers, 100 iterations of GFI learn a range \
                far beyond them (criterion: GFI ours' mean learned range at least the paper's \
                gain, 108 cm, beyond the longest teacher)"
            .into(),
        paper: format!(
            "{:.0}–{:.0} cm → {:.0} cm (+108 cm)",
            PAPER.teachers_cm[0], PAPER.teachers_cm[1], PAPER.gfi_range_cm
        ),
        cells: on(&|p| {
            let (ours, paper) =
                (range_of(p, PumaLearner::GfiOurs), range_of(p, PumaLearner::GfiPaper));
            let gain = ours - longest_teacher(p);
            format!(
                "GFI ours {ours:.0} mm (+{gain:.0} mm), GFI paper {paper:.0} mm (+{:.0} mm): {}",
                paper - longest_teacher(p),
                verdict(gain >= 1080.0)
            )
        }),
    });
    out.push(Claim {
        claim: "GFI learns a longer range than Moore's algorithm (criterion: ratio of mean \
                learned ranges > 1)"
            .into(),
        paper: format!(
            "{:.0} / {:.0} cm = {:.2}",
            PAPER.gfi_range_cm,
            PAPER.moore_cm,
            PAPER.gfi_range_cm / PAPER.moore_cm
        ),
        cells: on(&|p| {
            let m = range_of(p, PumaLearner::Moore);
            let (ours, paper) =
                (range_of(p, PumaLearner::GfiOurs) / m, range_of(p, PumaLearner::GfiPaper) / m);
            format!(
                "Moore {m:.0} mm; GFI ours {ours:.2} × {}, GFI paper {paper:.2} × {}",
                verdict(ours > 1.0),
                verdict(paper > 1.0)
            )
        }),
    });
    out.push(Claim {
        claim: "GFI learns a longer range than random fill-in (Table 2's claim, here on the \
                flexible thrower; criterion: ratio > 1)"
            .into(),
        paper: "Table 2 (rigid throwers)".into(),
        cells: on(&|p| {
            let r = range_of(p, PumaLearner::Rfi);
            let (ours, paper) =
                (range_of(p, PumaLearner::GfiOurs) / r, range_of(p, PumaLearner::GfiPaper) / r);
            format!(
                "RFI {r:.0} mm; GFI ours {ours:.2} × {}, GFI paper {paper:.2} × {}",
                verdict(ours > 1.0),
                verdict(paper > 1.0)
            )
        }),
    });
    out.push(Claim {
        claim: "smooth forward acceleration saturates because of the velocity limits \
                (criterion: the teachers' ramp family peaks below full amplitude)"
            .into(),
        paper: format!("≈ {:.0} cm", PAPER.monotone_cm),
        cells: on(&|p| {
            let max = p.ramp_family_max();
            let full = p.ramp_family.last().and_then(|r| r.1);
            let peak = p.ramp_family.iter().find(|r| r.1 == Some(max)).map_or(f64::NAN, |r| r.0);
            format!(
                "ramps peak at {max:.0} mm (a = {peak:.2}; {} at a = 1): {}; but the best monotone \
                 command throws {:.0} mm",
                landing(full),
                verdict(peak < 1.0),
                p.best_monotone.best.landing
            )
        }),
    });
    out.push(Claim {
        claim: "the long throws are qualitatively different from the teachers: they reverse a \
                joint (criterion: a reversal — a whip or a wind-up — among GFI ours' throws \
                longer than the model's best monotone throw in most runs)"
            .into(),
        paper: "the whip of Fig. 3".into(),
        cells: on(&|p| match p.learner(PumaLearner::GfiOurs) {
            Some(r) => {
                let x = &r.summary.beyond_monotone;
                format!(
                    "beyond {:.0} mm: {} throws, {} reversals; a reversal in {} of {} runs: {}",
                    x.threshold,
                    x.throws,
                    x.reversals,
                    x.runs_with_reversal,
                    r.runs.len(),
                    verdict(2 * x.runs_with_reversal > r.runs.len())
                )
            }
            None => "–".into(),
        }),
    });
    out.push(Claim {
        claim: "… and they are whips: forward to flex the stick, backward, forward again \
                (criterion: a whip among GFI ours' throws longer than the best monotone throw \
                in most runs)"
            .into(),
        paper: "forward, reversed past flat, forward as it falls back".into(),
        cells: on(&|p| match p.learner(PumaLearner::GfiOurs) {
            Some(r) => {
                let x = &r.summary.beyond_monotone;
                format!(
                    "{} whips and {} wind-ups of the {} throws; a whip in {} of {} runs: {}",
                    x.whips,
                    x.reversals - x.whips,
                    x.throws,
                    x.runs_with_whip,
                    r.runs.len(),
                    verdict(2 * x.runs_with_whip > r.runs.len())
                )
            }
            None => "–".into(),
        }),
    });
    out.push(Claim {
        claim: "a whip throws farther than any monotone command (criterion: the model's \
                ceiling, a search over the whole action box, is a whip or wind-up beyond the \
                best monotone throw)"
            .into(),
        paper: "the whip throws farther than smooth acceleration can".into(),
        cells: on(&|p| {
            let c = &p.random_ceiling.best;
            let reversal = matches!(c.strategy, Strategy::Whip | Strategy::WindUp);
            format!(
                "ceiling {:.0} mm ({}) against {:.0} mm: {}",
                c.landing,
                c.strategy.label(),
                p.best_monotone.best.landing,
                verdict(reversal && c.landing > p.best_monotone.best.landing)
            )
        }),
    });
    out.push(Claim {
        claim: "the whip comes from local modifications and extrapolations from them \
                (GFI ours' first whips by origin)"
            .into(),
        paper: format!(
            "local modifications at iterations {} and {}, then extrapolations",
            PAPER.first_modifications[0], PAPER.first_modifications[1]
        ),
        cells: on(&|p| match p.learner(PumaLearner::GfiOurs) {
            Some(r) => {
                let x = &r.summary;
                let o: Vec<String> =
                    x.first_whip_origins.iter().map(|(o, n)| format!("{o:?} {n}")).collect();
                match &x.first_whip {
                    Some(f) => format!(
                        "first whip in {} of {} runs, median iteration {:.0}; origins: {}",
                        x.runs_with_whip,
                        r.runs.len(),
                        f.median,
                        o.join(", ")
                    ),
                    None => "no whip".into(),
                }
            }
            None => "–".into(),
        }),
    });
    out.push(Claim {
        claim: "§4.2: the best release of a held ball is near the end of the motion \
                (criterion: the longest learned throw's best 20 ms release within the last \
                200 ms step or the 50 ms after it, 1.0–1.25 s)"
            .into(),
        paper: format!(
            "≈ {:.0} ms of the {:.0} ms motion",
            PAPER.best_release_ms[0], PAPER.best_release_ms[1]
        ),
        cells: on(&|p| match longest_study_point(p) {
            Some(d) => format!(
                "{:.0} ms at ζ₁ = {}: {}",
                1000.0 * d.best_release_time,
                d.zeta,
                verdict((1.0..=1.25).contains(&d.best_release_time))
            ),
            None => "–".into(),
        }),
    });
    out
}

/// Per class, pooled over every learner: entries that landed on the crude model, those within
/// the tolerance on the converged one, and the median move (mm).
fn pooled_by_class(b: &Both) -> Vec<(Strategy, usize, usize, f64)> {
    let tol = b.transfer.tolerance;
    Strategy::ALL
        .iter()
        .map(|&s| {
            let mut moves = Vec::new();
            let (mut landed, mut survived) = (0, 0);
            for (res, tr) in b.crude.learners.iter().zip(&b.transfer.learners) {
                for (run, x) in res.runs.iter().zip(&tr.runs) {
                    for (e, c) in run.entries.iter().zip(&x.landings) {
                        let Some(d) = e.landing else { continue };
                        if e.strategy != s {
                            continue;
                        }
                        landed += 1;
                        if let Some(c) = c {
                            moves.push((c - d).abs());
                            survived += usize::from((c - d).abs() <= tol);
                        }
                    }
                }
            }
            (s, landed, survived, Cell::of(&moves).median)
        })
        .collect()
}

/// The Markdown report of a comparison: both runs side by side, the paper's claims on each,
/// the crude tables on the converged model.
pub fn both_markdown(b: &Both, revision: &str, wall_seconds: f64) -> String {
    let (cr, cv) = (&b.crude, &b.converged);
    let mut s = String::new();
    let _ = writeln!(s, "# The flexible PUMA (paper §3.2, §4.2) on both models\n");
    let _ = writeln!(
        s,
        "The same experiment on {} simulated for {} s — the paper's own simulation — and on {} \
         simulated for {} s. Each run's own report, results and figures are in \
         [`crude/`](crude/report.md) and [`converged/`](converged/report.md); each run's results \
         are those of `gfi puma --model <model>` with its configuration, bit for bit but for the \
         timing. Learned range: the \
         largest d such that every goal from the shortest teacher ({:.0} mm) to d on a {:.0} mm \
         grid is hit within {:.0} mm by the operation-mode lookup thrown on the model. Cells: \
         mean over the runs (interquartile range).\n",
        PumaModel::Crude.describe(),
        b.config.crude.horizon,
        PumaModel::Converged.describe(),
        b.config.converged.horizon,
        b.config.crude.shortest_target(),
        b.config.crude.grid_step,
        b.config.crude.accuracy,
    );
    let diffs = differences(b);
    if !diffs.is_empty() {
        let _ = writeln!(
            s,
            "The converged run differs from the crude one in: {} (a converged throw costs \
             10 to 20 times a crude one).\n",
            diffs.join("; ")
        );
    }

    let _ = writeln!(s, "## Side by side\n");
    let _ = writeln!(
        s,
        "| learner | learned range, crude (mm) | converged (mm) | longest throw, crude | converged | goals hit up to the longest throw, crude | converged | throws > best monotone: reversals / all (runs with a whip), crude | converged | first whip: median iteration (runs), crude | converged |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for l in PumaLearner::ALL {
        let (x, y) = (cr.learner(l), cv.learner(l));
        if x.is_none() && y.is_none() {
            continue;
        }
        let range =
            |r: Option<&super::LearnerResult>| r.map_or("–".into(), |r| cell(&r.summary.range));
        let longest =
            |r: Option<&super::LearnerResult>| r.map_or("–".into(), |r| cell(&r.summary.longest));
        let hits = |r: Option<&super::LearnerResult>| {
            r.map_or("–".into(), |r| format!("{:.0} %", 100.0 * r.summary.hit_share.mean))
        };
        let whips = |r: Option<&super::LearnerResult>| {
            r.map_or("–".into(), |r| {
                let b = &r.summary.beyond_monotone;
                format!("{} / {} ({} of {})", b.reversals, b.throws, b.runs_with_whip, r.runs.len())
            })
        };
        let first = |r: Option<&super::LearnerResult>| {
            r.map_or("–".into(), |r| match &r.summary.first_whip {
                Some(f) => {
                    format!("{:.0} ({} of {})", f.median, r.summary.runs_with_whip, r.runs.len())
                }
                None => "none".into(),
            })
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.label(),
            range(x),
            range(y),
            longest(x),
            longest(y),
            hits(x),
            hits(y),
            whips(x),
            whips(y),
            first(x),
            first(y)
        );
    }

    let _ = writeln!(s, "\n## References on each model\n");
    let _ = writeln!(s, "| | crude | converged |\n|---|---|---|");
    let teachers = |p: &Puma| {
        p.teachers
            .iter()
            .map(|t| format!("{:.1} (a = {:.4})", t.landing, t.amplitude))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "| teachers (mm; ramp amplitude) | {} | {} |", teachers(cr), teachers(cv));
    let _ = writeln!(
        s,
        "| the teachers' ramp family, longest (mm) | {:.0} | {:.0} |",
        cr.ramp_family_max(),
        cv.ramp_family_max()
    );
    let reference = |r: &super::Reference| {
        format!(
            "{:.0} mm, {}, effort {:.1} ({} thrown)",
            r.best.landing,
            r.best.strategy.label(),
            r.best.effort,
            r.thrown
        )
    };
    let _ = writeln!(
        s,
        "| best monotone throw | {} | {} |",
        reference(&cr.best_monotone),
        reference(&cv.best_monotone)
    );
    let _ = writeln!(
        s,
        "| ceiling (random search, refined) | {} | {} |",
        reference(&cr.random_ceiling),
        reference(&cv.random_ceiling)
    );
    let longest = |p: &Puma| {
        p.longest.as_ref().map_or("–".into(), |l| {
            format!(
                "{:.0} mm, {} ({} run {}), released {:.3} s",
                l.throw.landing,
                l.throw.strategy.label(),
                l.learner.label(),
                l.run,
                l.release_time
            )
        })
    };
    let _ = writeln!(s, "| longest learned throw (GFI) | {} | {} |", longest(cr), longest(cv));
    let held = |p: &Puma| {
        longest_study_point(p).map_or("–".into(), |d| {
            format!(
                "natural {}, best held-ball release {:.0} mm at {:.2} s (ζ₁ = {})",
                landing(d.natural.map(|n| n.landing)),
                d.best_landing,
                d.best_release_time,
                d.zeta
            )
        })
    };
    let _ = writeln!(s, "| its max-throw study | {} | {} |", held(cr), held(cv));

    let _ = writeln!(s, "\n## The paper's claims on each model\n");
    let _ = writeln!(s, "| claim | paper | crude | converged |\n|---|---|---|---|");
    for c in claims(b) {
        let _ = writeln!(s, "| {} | {} | {} | {} |", c.claim, c.paper, c.cells[0], c.cells[1]);
    }

    let t = &b.transfer;
    let _ = writeln!(s, "\n## The crude model's tables on the converged model\n");
    let _ = writeln!(
        s,
        "Every entry of every crude table re-thrown on the converged model (it *survives* when it \
         lands within {:.0} mm of its recorded landing); the crude table as learned in operation \
         mode on the converged model (the learned range that survives, from {:.0} mm, and the share \
         of goals up to its longest throw still hit); the crude table's actions relabelled by their \
         converged landings (the experience the crude model's learning gathered, as a table of the \
         converged model: its learned range from its shortest teacher's converged landing); and the \
         crude model's long throws (beyond its best monotone throw, {:.0} mm) against the converged \
         model's best monotone throw ({:.0} mm).\n",
        t.tolerance,
        b.config.crude.shortest_target(),
        cr.best_monotone.best.landing,
        cv.best_monotone.best.landing,
    );
    let _ = writeln!(
        s,
        "| learner | entries landed (crude) | survive within {:.0} mm | fail on converged | abs move (mm) | surviving learned range: runs with one | mean (mm) | goals still hit | relabelled: range end (mm) | its length (mm) | runs with one | its longest throw (mm) | long throws still beyond: all | whips | reversals | runs |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        t.tolerance
    );
    for lt in &t.learners {
        let x = &lt.summary;
        let n = lt.runs.len();
        let _ = writeln!(
            s,
            "| {} | {} | {} ({}) | {} | {} | {} of {n} | {:.0} | {:.0} % | {} | {} | {} of {n} | {} | {} of {} | {} of {} | {} of {} | {} of {n} |",
            lt.learner.label(),
            x.landed,
            x.survived,
            pct(x.survived, x.landed),
            x.failed,
            cell_or_dash(&x.moves),
            x.runs_with_range,
            x.range.mean,
            100.0 * x.hit_share.mean,
            cell_or_dash(&x.relabelled_range),
            cell_or_dash(&x.relabelled_length),
            x.relabelled_runs_with_range,
            cell_or_dash(&x.relabelled_longest),
            x.long.still_beyond,
            x.long.throws,
            x.long.whips_still_beyond,
            x.long.whips,
            x.long.reversals_still_beyond,
            x.long.reversals,
            x.long.runs_still_beyond,
        );
    }
    let (landed, survived): (usize, usize) =
        t.learners.iter().fold((0, 0), |(a, b), l| (a + l.summary.landed, b + l.summary.survived));
    let _ = writeln!(
        s,
        "\nOver every learner: {survived} of {landed} entries ({}) survive.\n",
        pct(survived, landed)
    );
    let _ = writeln!(
        s,
        "| class (every learner) | entries landed (crude) | survive | median abs move (mm) |\n|---|---|---|---|"
    );
    for (st, landed, survived, m) in pooled_by_class(b) {
        let _ = writeln!(
            s,
            "| {} | {landed} | {survived} ({}) | {:.0} |",
            st.label(),
            pct(survived, landed),
            m
        );
    }
    let _ = writeln!(
        s,
        "\n| crude reference | class | crude (mm) | converged (mm) |\n|---|---|---|---|"
    );
    for r in &t.references {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {} |",
            r.label,
            r.strategy.label(),
            r.crude,
            landing(r.converged)
        );
    }

    let _ = writeln!(s, "\n## Figures\n");
    for (stem, what) in figures::both_figure_list() {
        let _ = writeln!(s, "- {what}: [`{stem}.svg`]({stem}.svg)\n\n  ![{what}]({stem}.png)");
    }
    let _ = writeln!(s, "\n## Timing\n");
    let tm = &b.timing;
    let _ = writeln!(
        s,
        "On {} worker threads: the crude run {:.1} s, the converged run {:.1} s, the transfer \
         {:.1} s. Per throw (the timed single-thread GFI ours trials, learner included): crude \
         {:.2} ms, converged {:.2} ms.",
        tm.threads,
        tm.crude_wall,
        tm.converged_wall,
        tm.transfer_wall,
        1000.0 * cr.timing.gfi_ours / cr.timing.trials.max(1) as f64,
        1000.0 * cv.timing.gfi_ours / cv.timing.trials.max(1) as f64,
    );
    let _ = writeln!(s, "\n## Configuration\n");
    let _ = writeln!(
        s,
        "```json\n{}\n```\n",
        serde_json::to_string_pretty(&b.config).unwrap_or_default()
    );
    let _ = writeln!(s, "Revision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// The top of a comparison's `results.json`: its configuration, the transfer and the timing
/// (each run's own results are in its subdirectory).
#[derive(Serialize)]
struct BothFile<'a> {
    config: &'a super::BothConfig,
    transfer: &'a super::Transfer,
    timing: &'a super::BothTiming,
}

/// Writes a comparison into `dir`: each run's outputs ([`write_outputs`]) into `crude/` and
/// `converged/`, then `results.json` (the configuration, the transfer, the timing), the
/// comparison's figures and `report.md`, each atomically, the report last.
pub fn write_both_outputs(
    b: &Both,
    dir: &Path,
    revision: &str,
    wall_seconds: f64,
) -> Result<(), ExperimentError> {
    let out = crate::runner::OutputDir::prepare(dir)?;
    for (model, wall) in
        PumaModel::ALL.into_iter().zip([b.timing.crude_wall, b.timing.converged_wall])
    {
        write_outputs(b.of(model), &dir.join(model.label()), revision, wall)?;
    }
    out.write_json(
        "results.json",
        &BothFile { config: &b.config, transfer: &b.transfer, timing: &b.timing },
    )?;
    figures::write_both_figures(b, dir)?;
    out.write_text("report.md", &both_markdown(b, revision, wall_seconds))
}
