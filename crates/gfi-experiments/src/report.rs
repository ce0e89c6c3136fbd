//! The Table 2 outputs: `results.json` (every run's raw numbers and learning curve) and
//! `report.md` (our table beside the paper's, ratios to Opt, seeds, configuration, revision).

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

/// The catch-up column: additional tries, or "over N" when RFI never got there.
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
        "Each cell: mean over {} runs, interquartile range in parentheses; ratio = cell / Opt. GFI and GFI+ARE are \
         shown separately (the paper reports the better of the two as GFI).\n",
        c.runs
    );
    let _ = writeln!(
        s,
        "| task | Opt | GFI {t} | GFI+ARE {t} | RFI {t} | RFI tries to catch up | Moore {t} | GFI/Opt | GFI+ARE/Opt | RFI/Opt | Moore/Opt |",
        t = c.tries
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.task,
            r.opt,
            cell(&r.gfi),
            cell(&r.gfi_are),
            cell(&r.rfi),
            catch_up_text(r, c.catch_up_max, c.tries),
            cell(&r.moore),
            ratio(r.gfi.mean, r.opt),
            ratio(r.gfi_are.mean, r.opt),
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
    for r in &t.rows {
        let slug: String =
            r.task.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        let _ = write!(s, "- {}: ![learning curves](learning_{slug}.png)", r.task);
        if r.opt_curve.first().is_some_and(|g| g.0.len() == 1) {
            let _ = write!(
                s,
                " ![effort against distance](effort_{slug}.png) ![action profiles](profiles_{slug}.png)"
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "\nRevision: `{revision}`. Wall time: {wall_seconds:.1} s.");
    s
}

/// Writes `results.json`, `report.md` and the figures (PNG and SVG) into `dir` (created if
/// missing); the two text files atomically.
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
    write_atomic(&dir.join("report.md"), markdown(t, revision, wall_seconds).as_bytes())?;
    crate::plots::write_plots(t, dir)
}
