//! `cargo xtask regress` and `cargo xtask bless`: each experiment's quick variant against a
//! committed golden summary in `fixtures/` (`table2_quick.json`, `sim2real_quick.json`,
//! `puma_quick.json`). Only `bless` writes those files; `--only S` restricts either to one.
//!
//! Tolerances: the runs are deterministic, so on the machine that blessed them every number
//! agrees to the last bit; the comparison allows a relative 1e-9 on every number of the
//! summary and requires everything else (configurations, catch-up columns, labels) to be equal.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde_json::{Value, json};

use crate::{run_gfi, tidy};

const TOLERANCE: f64 = 1e-9;

/// One experiment under regression: its fixture and how to make its quick summary.
struct Suite {
    name: &'static str,
    fixture: &'static str,
    summary: fn() -> Option<Value>,
}

const SUITES: [Suite; 3] = [
    Suite { name: "quick Table 2", fixture: "fixtures/table2_quick.json", summary: table2_summary },
    Suite {
        name: "quick sim-to-real",
        fixture: "fixtures/sim2real_quick.json",
        summary: sim2real_summary,
    },
    Suite { name: "quick PUMA", fixture: "fixtures/puma_quick.json", summary: puma_summary },
];

/// The suite a `--only` key names: the fixture's stem without `_quick` (table2, sim2real,
/// puma).
fn selected(s: &Suite, only: Option<&str>) -> bool {
    only.is_none_or(|k| s.fixture == format!("fixtures/{k}_quick.json"))
}

/// The `--only S` option of regress and bless (`None`: every suite).
pub(crate) fn only(rest: &[String]) -> Result<Option<String>, String> {
    match rest {
        [] => Ok(None),
        [flag, key] if flag == "--only" => {
            if SUITES.iter().any(|s| selected(s, Some(key))) {
                Ok(Some(key.clone()))
            } else {
                Err(format!("unknown suite `{key}` (table2, sim2real, puma)"))
            }
        }
        _ => Err(format!("unknown arguments {rest:?} (--only S)")),
    }
}

/// The learners' cells of Table 2, under both scorings.
const CELLS: [&str; 5] = ["gfi_paper", "gfi_paper_are", "gfi_ours", "rfi", "moore"];
const SCORINGS: [&str; 2] = ["best_entry", "bracketing"];

fn table2_summary() -> Option<Value> {
    let out = tidy::workspace_root().join("target/regress");
    if !run_gfi(&["table2", "--quick", "--force"].map(String::from), &out) {
        return None;
    }
    let results = read_json(&out.join("results.json"))?;
    let rows: Vec<Value> = results["rows"]
        .as_array()?
        .iter()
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
        .collect();
    Some(json!({ "config": results["config"], "rows": rows }))
}

fn sim2real_summary() -> Option<Value> {
    let root = tidy::workspace_root();
    let out = root.join("target/regress-sim2real");
    if !crate::build_reality() {
        return None;
    }
    let args = ["sim-to-real", "--quick", "--force"].map(String::from);
    if !run_gfi(&args, &out) {
        return None;
    }
    let mut results = read_json(&out.join("results.json"))?;
    // Everything but wall times and paths: every reality's runs (both arms' evaluations, every round's
    // calibrations, residual models and executed throws) and the verdict.
    strip_key(&mut results, "sim_seconds");
    // The realities' command lines hold the checkout's absolute path.
    strip_key(&mut results, "command");
    Some(results)
}

/// Removes every field `key` from `v`, at any depth.
fn strip_key(v: &mut Value, key: &str) {
    match v {
        Value::Object(m) => {
            m.remove(key);
            for x in m.values_mut() {
                strip_key(x, key);
            }
        }
        Value::Array(a) => {
            for x in a {
                strip_key(x, key);
            }
        }
        _ => {}
    }
}

fn puma_summary() -> Option<Value> {
    let out = tidy::workspace_root().join("target/regress-puma");
    if !run_gfi(&["puma", "--quick", "--force"].map(String::from), &out) {
        return None;
    }
    let results = read_json(&out.join("results.json"))?;
    // Everything but the wall times: the teachers, the references, every learner's summary and
    // every run's range and longest throw, and the study's numbers.
    let learners: Vec<Value> = results["learners"]
        .as_array()?
        .iter()
        .map(|l| {
            let runs: Vec<Value> = l["runs"]
                .as_array()
                .map(|rs| {
                    rs.iter()
                        .map(|r| {
                            json!({
                                "range": r["range"],
                                "curve": r["curve"],
                                "hit_share": r["hit_share"],
                                "longest": r["longest"]["landing"],
                                "longest_entry": r["longest_entry"],
                            })
                        })
                        .collect()
                })
                .unwrap_or_default();
            json!({ "learner": l["learner"], "summary": l["summary"], "runs": runs })
        })
        .collect();
    let study: Vec<Value> = results["max_throw"]
        .as_array()?
        .iter()
        .map(|m| {
            let points: Vec<Value> = m["points"]
                .as_array()
                .map(|ps| {
                    ps.iter()
                        .map(|p| {
                            json!({
                                "zeta": p["zeta"],
                                "natural": p["natural"],
                                "best_release_time": p["best_release_time"],
                                "best_landing": p["best_landing"],
                            })
                        })
                        .collect()
                })
                .unwrap_or_default();
            json!({ "motion": m["motion"], "points": points })
        })
        .collect();
    let teachers: Vec<Value> = results["teachers"]
        .as_array()?
        .iter()
        .map(|t| json!({ "amplitude": t["amplitude"], "landing": t["landing"], "effort": t["effort"] }))
        .collect();
    let reference =
        |r: &Value| json!({ "best": r["best"], "thrown": r["thrown"], "landed": r["landed"] });
    Some(json!({
        "config": results["config"],
        "teachers": teachers,
        "best_monotone": reference(&results["best_monotone"]),
        "random_ceiling": reference(&results["random_ceiling"]),
        "learners": learners,
        "longest": results["longest"]["throw"],
        "max_throw": study,
    }))
}

fn read_json(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Every difference between `blessed` and `now`, as "path: blessed … now …" lines: numbers
/// within the relative tolerance are equal, everything else must match exactly.
fn differences(path: &str, blessed: &Value, now: &Value, out: &mut Vec<String>) {
    match (blessed, now) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, va) in a {
                let p = format!("{path}.{k}");
                match b.get(k) {
                    Some(vb) => differences(&p, va, vb, out),
                    None => out.push(format!("{p}: missing now")),
                }
            }
            for k in b.keys().filter(|k| !a.contains_key(*k)) {
                out.push(format!("{path}.{k}: new"));
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                differences(&format!("{path}[{i}]"), va, vb, out);
            }
        }
        (Value::Number(_), Value::Number(_)) => {
            let (x, y) = (blessed.as_f64().unwrap_or(f64::NAN), now.as_f64().unwrap_or(f64::NAN));
            if (x - y).abs() > TOLERANCE * x.abs().max(y.abs()).max(1.0) {
                out.push(format!("{path}: blessed {blessed} now {now}"));
            }
        }
        _ if blessed == now => {}
        _ => out.push(format!("{path}: blessed {blessed} now {now}")),
    }
}

fn golden_path(s: &Suite) -> PathBuf {
    tidy::workspace_root().join(s.fixture)
}

pub(crate) fn regress(only: Option<&str>) -> ExitCode {
    let mut failed = false;
    for s in SUITES.iter().filter(|s| selected(s, only)) {
        let path = golden_path(s);
        let Some(golden) = read_json(&path) else {
            eprintln!("error: {} is missing or not JSON; run `cargo xtask bless`", path.display());
            failed = true;
            continue;
        };
        let Some(now) = (s.summary)() else {
            eprintln!("error: the {} run failed", s.name);
            failed = true;
            continue;
        };
        let mut drift = Vec::new();
        differences("", &golden, &now, &mut drift);
        if drift.is_empty() {
            eprintln!("== regress: {} matches {}", s.name, path.display());
        } else {
            failed = true;
            eprintln!("== regress: {} drifted from {}:", s.name, path.display());
            for d in drift.iter().take(40) {
                eprintln!("   {d}");
            }
            if drift.len() > 40 {
                eprintln!("   … and {} more", drift.len() - 40);
            }
        }
    }
    if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}

pub(crate) fn bless(only: Option<&str>) -> ExitCode {
    for s in SUITES.iter().filter(|s| selected(s, only)) {
        let Some(now) = (s.summary)() else {
            eprintln!("error: the {} run failed", s.name);
            return ExitCode::FAILURE;
        };
        let path = golden_path(s);
        let text = serde_json::to_string_pretty(&now).unwrap_or_default() + "\n";
        if let Ok(old) = std::fs::read_to_string(&path) {
            let mut drift = Vec::new();
            if let Ok(old) = serde_json::from_str::<Value>(&old) {
                differences("", &old, &now, &mut drift);
            }
            eprintln!("== {}: {} differences from the old {}", s.name, drift.len(), path.display());
            for d in drift.iter().take(40) {
                eprintln!("   {d}");
            }
        }
        if let Err(e) = write(&path, &text) {
            eprintln!("error: writing {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!("== wrote {}", path.display());
    }
    ExitCode::SUCCESS
}

fn write(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(tmp, path)
}

#[cfg(test)]
mod tests {
    use super::differences;
    use serde_json::json;

    #[test]
    fn differences_allow_the_tolerance_and_nothing_else() {
        let a = json!({ "x": 1.0, "y": [1, 2], "s": "a", "o": { "z": 3.0 } });
        let mut d = Vec::new();
        differences(
            "",
            &a,
            &json!({ "x": 1.0 + 1e-12, "y": [1, 2], "s": "a", "o": { "z": 3.0 } }),
            &mut d,
        );
        assert!(d.is_empty(), "{d:?}");
        differences("", &a, &json!({ "x": 1.1, "y": [1], "s": "b", "o": {}, "n": 1 }), &mut d);
        assert_eq!(d.len(), 5, "{d:?}");
    }
}
