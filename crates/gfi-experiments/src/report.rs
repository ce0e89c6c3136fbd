//! The Table 2 outputs: `results.json` (every run's raw numbers and learning curve),
//! `report.md` (our table beside the paper's, ratios to Opt, seeds, configuration, revision,
//! the list of figures) and the figures (PNG and SVG). Everything is written atomically, the
//! report last, so a report never links a figure that is not complete on disk.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::ExperimentError;
use crate::persist::write_atomic;
use crate::table2::{Cell, PAPER, Table2};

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
pub fn catch_up_text(row: &crate::table2::Row, max: u64, tries: u64) -> String {
    match row.catch_up {
        Some(n) => k(n),
        None => format!("over {}", k(max - tries)),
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
         **GFI {t}** is the paper's definition, \"using automatic range expansion when it produces \
         improved results\": per row, the better mean of GFI with uniform goals and GFI+ARE (both \
         shown). The catch-up column counts the additional tries random fill-in needs to equal \
         GFI {t}; \"over N\" means it did not within its largest run of {max} tries, i.e. N = {max} − {t} \
         additional tries.\n",
        c.runs,
        t = c.tries,
        max = k(c.catch_up_max),
    );
    let _ = writeln!(
        s,
        "| task | Opt | GFI {t} | GFI (uniform goals) | GFI+ARE | RFI {t} | RFI tries to catch up | Moore {t} | GFI/Opt | RFI/Opt | Moore/Opt |",
        t = c.tries
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &t.rows {
        let best = if r.gfi_are.mean < r.gfi.mean { &r.gfi_are } else { &r.gfi };
        let _ = writeln!(
            s,
            "| {} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.task,
            r.opt,
            cell(best),
            cell(&r.gfi),
            cell(&r.gfi_are),
            cell(&r.rfi),
            catch_up_text(r, c.catch_up_max, c.tries),
            cell(&r.moore),
            ratio(best.mean, r.opt),
            ratio(r.rfi.mean, r.opt),
            ratio(r.moore.mean, r.opt),
        );
    }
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
        let best = r.gfi.mean.min(r.gfi_are.mean);
        let order = r.opt < best && best < r.rfi.mean;
        let ratio_ok = best / r.opt <= p.gfi / p.opt;
        let catch_ok = r.catch_up.is_none_or(|n| n >= 10_000);
        let _ = writeln!(
            s,
            "- {}: Opt < GFI < RFI {}; GFI/Opt {:.2} vs the paper's {:.2} {}; RFI needs ≥ 10k more tries {}.",
            r.task,
            if order { "holds" } else { "**fails**" },
            best / r.opt,
            p.gfi / p.opt,
            if ratio_ok { "(no worse)" } else { "(**worse**)" },
            if catch_ok { "holds" } else { "**fails**" },
        );
    }
    let _ = writeln!(
        s,
        "\nWhere a target fails, `docs/reproduction.md` says why and which parameters move the numbers."
    );
    let _ = writeln!(s, "\n## RFI catch-up curves (mean performance by total tries)\n");
    for r in &t.rows {
        let pts: Vec<String> =
            r.rfi_curve.iter().map(|(n, v)| format!("{}: {:.1}", k(*n), v)).collect();
        let _ = writeln!(s, "- {}: {}", r.task, pts.join(", "));
    }
    let _ = writeln!(s, "\n## Seeds and configuration\n");
    let _ = writeln!(
        s,
        "Master seed {}; run r of method m in row i uses stream index (i << 40) | (m << 32) | r under it \
         (m = 0 GFI, 1 GFI+ARE, 2 Moore, 3 RFI), r = 0..{}.\n",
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
/// missing), each atomically, the report last. Callers that learn first should check the
/// directory with [`crate::persist::prepare_output_dir`] before they start.
pub fn write_outputs(
    t: &Table2,
    dir: &Path,
    revision: &str,
    wall_seconds: f64,
) -> Result<(), ExperimentError> {
    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        op: "create directory",
        path: dir.to_path_buf(),
        source,
    })?;
    let json = serde_json::to_string_pretty(t).map_err(|e| ExperimentError::Json(e.to_string()))?;
    write_atomic(&dir.join("results.json"), json.as_bytes())?;
    crate::plots::write_plots(t, dir)?;
    write_atomic(&dir.join("report.md"), markdown(t, revision, wall_seconds).as_bytes())
}
