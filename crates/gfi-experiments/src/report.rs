//! The Table 2 outputs: `results.json` (every run's raw numbers and learning curve),
//! `report.md` (our table beside the paper's, ratios to Opt, seeds, configuration, revision,
//! the list of figures) and the figures (PNG and SVG). Everything is written atomically, the
//! report last, so a report never links a figure that is not complete on disk.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::ExperimentError;
use crate::stats::Cell;
use crate::table2::{PAPER, Row, Scoring, Table2};

fn cell(c: &Cell) -> String {
    format!("{:.1} ({:.1}–{:.1})", c.mean, c.q25, c.q75)
}

fn ratio(v: f64, opt: f64) -> String {
    format!("{:.2}", v / opt)
}

fn k(n: u64) -> String {
    if n >= 1000 { format!("{}k", (n as f64 / 100.0).round() / 10.0) } else { n.to_string() }
}

/// The catch-up column: additional tries, or "over N" when RFI never got there within its
/// largest run (N = that run's tries less the `tries` both learners had already made: "over
/// 199.8k" for a 200k-try run after 200).
pub fn catch_up_text(catch_up: Option<u64>, max: u64, tries: u64) -> String {
    match catch_up {
        Some(n) => k(n),
        None => format!("over {}", k(max - tries)),
    }
}

fn scoring_table(s: &mut String, t: &Table2, pick: impl Fn(&Row) -> &Scoring) {
    let c = &t.config;
    let _ = writeln!(
        s,
        "| task | Opt | GFI paper | GFI paper + ARE | **GFI {n}** (paper's definition) | **GFI ours** | RFI {n} | RFI tries to catch up (GFI {n} / ours) | Moore {n} | GFI/Opt | ours/Opt | RFI/Opt | Moore/Opt |",
        n = c.tries
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &t.rows {
        let sc = pick(r);
        let x = &sc.cells;
        let best = x.gfi_paper_best();
        let _ = writeln!(
            s,
            "| {} | {:.1} | {} | {} | {} | {} | {} | {} / {} | {} | {} | {} | {} | {} |",
            r.task,
            r.opt,
            cell(&x.gfi_paper),
            cell(&x.gfi_paper_are),
            cell(&best),
            cell(&x.gfi_ours),
            cell(&x.rfi),
            catch_up_text(sc.catch_up, c.catch_up_max, c.tries),
            catch_up_text(sc.catch_up_ours, c.catch_up_max, c.tries),
            cell(&x.moore),
            ratio(best.mean, r.opt),
            ratio(x.gfi_ours.mean, r.opt),
            ratio(x.rfi.mean, r.opt),
            ratio(x.moore.mean, r.opt),
        );
    }
}

/// The Markdown report.
pub fn markdown(t: &Table2, revision: &str, wall_seconds: f64) -> String {
    let c = &t.config;
    let mut s = String::new();
    let _ = writeln!(s, "# Table 2 reproduction (rigid throwers)\n");
    let _ = writeln!(
        s,
        "Each cell: mean over {} runs, interquartile range in parentheses; ratio = cell / Opt. \
         **GFI paper** is the paper's algorithm with the spec's defaults (`GfiConfig::paper()`), with \
         uniform goals and with the paper's Automatic Range Expansion (every goal on the frontier \
         just beyond the current reach until the range is covered). **GFI {t}** is the paper's \
         definition, \"using automatic range expansion when it produces improved results\": per \
         row, the better mean of the two. **GFI ours** is our learner (`GfiConfig::default()`: \
         local-linear candidates with a null-space effort descent, the hardest of 3 goals, a \
         scale-free screen). The catch-up column counts the additional tries random fill-in \
         needs to equal GFI {t} (and ours); \"over N\" means it did not within its largest run of \
         {max} tries, i.e. N = {max} − {t} additional tries.\n",
        c.runs,
        t = c.tries,
        max = k(c.catch_up_max),
    );
    let _ = writeln!(s, "## Scored by best-entry lookup\n");
    let _ = writeln!(
        s,
        "Performance = mean over the grid of the penalty (effort + 1·error in mm) of the table's \
         lowest-penalty entry for each goal: the stored results, nothing executed.\n"
    );
    scoring_table(&mut s, t, |r| &r.best_entry);
    let _ = writeln!(s, "\n## Scored by bracketing lookup (executed)\n");
    let _ = writeln!(
        s,
        "For each goal the best entry is combined convexly with the lowest-penalty entry on the \
         other side of the goal (2-d: the pair of entries among the {} lowest-penalty ones whose \
         results, with the best entry's, form a triangle containing the goal); the combined \
         action is executed and scored by its actual effort and error. Goals without a bracket \
         use the best entry.\n",
        c.bracket_pool
    );
    scoring_table(&mut s, t, |r| &r.bracketing);
    let _ = writeln!(s, "\n## The paper's Table 2\n");
    let _ = writeln!(
        s,
        "| task | Opt | GFI 200 | RFI 200 | RFI tries to catch up | GFI/Opt | RFI/Opt |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for p in PAPER {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.2} | {:.2} |",
            p.task,
            p.opt,
            p.gfi,
            p.rfi,
            p.catch_up,
            p.gfi / p.opt,
            p.rfi / p.opt
        );
    }
    let _ = writeln!(s, "\n## Targets\n");
    for (r, p) in t.rows.iter().zip(PAPER) {
        for (name, sc) in [("best entry", &r.best_entry), ("bracketing", &r.bracketing)] {
            let x = &sc.cells;
            let best = x.gfi_paper_best().mean;
            let ours = x.gfi_ours.mean;
            let order = r.opt < best && best < x.rfi.mean;
            let catch_ok = sc.catch_up.is_none_or(|n| n >= 10_000);
            let _ = writeln!(
                s,
                "- {} ({name}): Opt < GFI < RFI {}; GFI/Opt {:.2}, ours/Opt {:.2} vs the paper's {:.2} ({}, {}); RFI needs ≥ 10k more tries {}; RFI/Opt {:.2} vs {:.2}.",
                r.task,
                if order { "holds" } else { "**fails**" },
                best / r.opt,
                ours / r.opt,
                p.gfi / p.opt,
                if best / r.opt <= p.gfi / p.opt {
                    "paper's GFI no worse"
                } else {
                    "paper's GFI **worse**"
                },
                if ours / r.opt <= p.gfi / p.opt { "ours no worse" } else { "ours **worse**" },
                if catch_ok { "holds" } else { "**fails**" },
                x.rfi.mean / r.opt,
                p.rfi / p.opt,
            );
        }
    }
    let _ = writeln!(
        s,
        "\nWhere a target fails, `docs/reproduction.md` says why and which parameters move the numbers."
    );
    let _ = writeln!(s, "\n## RFI catch-up curves (mean performance by total tries)\n");
    for r in &t.rows {
        for (name, sc) in [("best entry", &r.best_entry), ("bracketing", &r.bracketing)] {
            let pts: Vec<String> =
                sc.rfi_curve.iter().map(|(n, v)| format!("{}: {:.1}", k(*n), v)).collect();
            let _ = writeln!(s, "- {} ({name}): {}", r.task, pts.join(", "));
        }
    }
    let _ = writeln!(s, "\n## Teacher seeds\n");
    for r in &t.rows {
        let lands: Vec<String> = r
            .seed_landings
            .iter()
            .map(|l| l.iter().map(|v| format!("{v:.0}")).collect::<Vec<_>>().join(", "))
            .map(|l| format!("({l}) mm"))
            .collect();
        let _ = writeln!(s, "- {}: land at {}", r.task, lands.join("; "));
    }
    let _ = writeln!(s, "\n## Seeds and configuration\n");
    let _ = writeln!(
        s,
        "Master seed {}; run r of learner m in row i uses stream index (i << 40) | (m << 32) | r under it \
         (m = 0 GFI paper, 1 GFI paper + ARE, 2 Moore, 3 RFI, 4 GFI ours), r = 0..{}.\n",
        c.master_seed,
        c.runs - 1
    );
    let _ = writeln!(s, "```json\n{}\n```\n", serde_json::to_string_pretty(c).unwrap_or_default());
    let _ = writeln!(s, "## Figures\n");
    let _ = writeln!(
        s,
        "Each as PNG and SVG beside this report. Learning curves show the mean over the runs with \
         the band of their middle half (interquartile range) on a log axis of executions.\n"
    );
    for (stem, what) in crate::plots::figure_list(t) {
        let _ = writeln!(s, "- {what}: [`{stem}.svg`]({stem}.svg)\n\n  ![{what}]({stem}.png)");
    }
    let _ = writeln!(s, "\nRevision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// Writes `results.json`, the figures (PNG and SVG) and `report.md` into `dir` (created if
/// missing), each atomically, the report last. Callers that learn first should prepare the
/// directory with [`crate::runner::OutputDir::prepare`] before they start.
pub fn write_outputs(
    t: &Table2,
    dir: &Path,
    revision: &str,
    wall_seconds: f64,
) -> Result<(), ExperimentError> {
    let out = crate::runner::OutputDir::prepare(dir)?;
    out.write_json("results.json", t)?;
    crate::plots::write_plots(t, dir)?;
    out.write_text("report.md", &markdown(t, revision, wall_seconds))
}
