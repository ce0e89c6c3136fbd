//! `cargo xtask regress` and `cargo xtask bless`: the quick Table 2 against a committed golden
//! summary, `fixtures/table2_quick.json`. Only `bless` writes that file.
//!
//! Tolerances: the runs are deterministic, so on the machine that blessed them every learner
//! cell agrees to the last bit; the comparison allows a relative 1e-9 (cells, Opt) and requires
//! the catch-up column to be equal.

use std::path::Path;
use std::process::ExitCode;

use serde_json::{Value, json};

use crate::{run_table2, tidy};

/// The learners' cells, under both scorings.
const CELLS: [&str; 5] = ["gfi_paper", "gfi_paper_are", "gfi_ours", "rfi", "moore"];
const SCORINGS: [&str; 2] = ["best_entry", "bracketing"];
const TOLERANCE: f64 = 1e-9;

fn summary(results: &Value) -> Value {
    let rows: Vec<Value> = results["rows"]
        .as_array()
        .map(|rows| {
            rows.iter()
                .map(|r| {
                    let mut o = json!({ "task": r["task"], "opt": r["opt"] });
                    for sc in SCORINGS {
                        let mut cells = json!({
                            "catch_up": r[sc]["catch_up"],
                            "catch_up_ours": r[sc]["catch_up_ours"],
                        });
                        for c in CELLS {
                            cells[c] = r[sc]["cells"][c]["mean"].clone();
                        }
                        o[sc] = cells;
                    }
                    o
                })
                .collect()
        })
        .unwrap_or_default();
    json!({ "config": results["config"], "rows": rows })
}

fn quick_summary() -> Option<Value> {
    let out = tidy::workspace_root().join("target/regress");
    if !run_table2(&["--quick".to_string()], &out) {
        return None;
    }
    let text = std::fs::read_to_string(out.join("results.json")).ok()?;
    serde_json::from_str::<Value>(&text).ok().map(|v| summary(&v))
}

fn golden_path() -> std::path::PathBuf {
    tidy::workspace_root().join("fixtures/table2_quick.json")
}

fn close(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= TOLERANCE * x.abs().max(y.abs()).max(1.0),
        _ => a == b,
    }
}

pub(crate) fn regress() -> ExitCode {
    let Ok(text) = std::fs::read_to_string(golden_path()) else {
        eprintln!("error: {} is missing; run `cargo xtask bless`", golden_path().display());
        return ExitCode::FAILURE;
    };
    let Ok(golden) = serde_json::from_str::<Value>(&text) else {
        eprintln!("error: {} is not valid JSON", golden_path().display());
        return ExitCode::FAILURE;
    };
    let Some(now) = quick_summary() else {
        eprintln!("error: the quick Table 2 run failed");
        return ExitCode::FAILURE;
    };
    let mut drift = Vec::new();
    if golden["config"] != now["config"] {
        drift.push("configuration differs from the blessed one".to_string());
    }
    let (g, n) = (golden["rows"].as_array(), now["rows"].as_array());
    match (g, n) {
        (Some(g), Some(n)) if g.len() == n.len() => {
            for (gr, nr) in g.iter().zip(n) {
                if !close(&gr["opt"], &nr["opt"]) {
                    drift.push(format!(
                        "{} opt: blessed {} now {}",
                        gr["task"], gr["opt"], nr["opt"]
                    ));
                }
                for sc in SCORINGS {
                    for key in CELLS.iter().copied().chain(["catch_up", "catch_up_ours"]) {
                        let (b, now) = (&gr[sc][key], &nr[sc][key]);
                        if !close(b, now) {
                            drift.push(format!("{} {sc} {key}: blessed {b} now {now}", gr["task"]));
                        }
                    }
                }
            }
        }
        _ => drift.push("row count differs".into()),
    }
    if drift.is_empty() {
        eprintln!("== regress: quick Table 2 matches {}", golden_path().display());
        ExitCode::SUCCESS
    } else {
        eprintln!("== regress: drift against {}:", golden_path().display());
        for d in drift {
            eprintln!("   {d}");
        }
        ExitCode::FAILURE
    }
}

pub(crate) fn bless() -> ExitCode {
    let Some(now) = quick_summary() else {
        eprintln!("error: the quick Table 2 run failed");
        return ExitCode::FAILURE;
    };
    let path = golden_path();
    if let Ok(old) = std::fs::read_to_string(&path) {
        eprintln!("== old {}:\n{old}", path.display());
    }
    let text = serde_json::to_string_pretty(&now).unwrap_or_default() + "\n";
    eprintln!("== new:\n{text}");
    if let Err(e) = write(&path, &text) {
        eprintln!("error: writing {}: {e}", path.display());
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

fn write(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(tmp, path)
}
