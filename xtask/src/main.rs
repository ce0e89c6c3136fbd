//! Project automation, run as `cargo xtask <task>` (the alias lives in `.cargo/config.toml`).
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod python;
mod regress;
mod tidy;
mod workers;

const HELP: &str = "\
cargo xtask <task>

tasks:
  reproduce-table2 [--quick] [--runs N] [--out DIR] [--force]
                     the paper's Table 2: builds gfi-experiments in release and runs it;
                     writes DIR/results.json and DIR/report.md (default target/table2, or
                     target/table2-quick with --quick); an earlier run's DIR is replaced only
                     with --force
  reproduce-puma [--quick] [--runs N] [--model M] [--out DIR] [--force]
                     the flexible PUMA (§3.2, §4.2) on thrower-flex: builds gfi-experiments in
                     release and runs it on M = both models (the default: the paper's crude
                     model and the converged one, side by side, and the crude tables re-thrown
                     on the converged model), crude or converged; writes DIR/results.json,
                     report.md and the figures, each model's in DIR/crude and DIR/converged
                     (default target/puma, or target/puma-quick)
  tails [--quick] [--runs N] [--out DIR] [--force]
                     tails and asymptotes: every learner for many seeds on Table 2's rows and the
                     benchmark family at budgets 100 to 5000 (mean, median, p90, worst seed
                     against the known optimum); builds gfi-experiments in release and runs it;
                     writes DIR/results.json, report.md, the figures and the worst seeds'
                     learners (default target/tails, or target/tails-quick)
  flex-convergence [--quick] [--out DIR] [--force]
                     convergence in N of the flexible thrower: the PUMA run's commands (teachers,
                     best monotone throw, ceiling, learned throws) at N = 3 to 64 for variants P, C
                     and C2k, the tolerance check, frequencies, time per throw and the converged
                     preset's rule; builds gfi-experiments in release and runs it; writes
                     DIR/results.json, report.md and the figures (default target/flex-convergence,
                     or target/flex-convergence-quick)
  plant-workers [--trials T] [--sleep-ms S]
                     the wall-clock speedup of gfi plant --workers k (k = 1 to 16) on the toy plant
                     taking S ms a trial (default 200 trials, 50 ms); builds gfi in release,
                     prints a markdown table (docs/plant-protocol.md)
  regress [--only S] the quick variants (Table 2, sim-to-real, PUMA) against fixtures/*_quick.json
                     (S: table2, sim2real or puma, to check one)
  bless [--only S]   rewrites those fixtures from quick runs (the only writer)
  test               the README's test command: cargo test --workspace --locked, then the
                     Python suites (each in a venv of its own under target/py with its pinned
                     requirements: the MuJoCo reality's and the gfi package's pytest, the
                     package built from python/ by maturin)
  pytest             the Python suites only
  ci                 what .ci/run runs: fmt check, clippy -D warnings (the workspace and the
                     python/ crate), test (above), regress
  stress [--load K] [--runs R]
                     the README's test command (cargo xtask test) R times
                     (default 1) while K busy loops per core (default 4) run beside it: no test
                     may depend on the machine's speed; run it before every submission
  sim-to-real [--quick] [--runs N] [--out DIR] [--force]
                     the paper's §4.3: builds the gfi-reality plant and gfi in release, learns
                     on the two real-plant stand-ins (and the MuJoCo reality when
                     GFI_MUJOCO_PYTHON names its Python) with and without mental practice, the
                     paper's recipe and ours; writes DIR/results.json (with the verdict per
                     reality), report.md and figures (default target/sim-to-real)
  fuzz [--seconds N] [--target T]
                     libFuzzer on the learner-state decoder (fuzz/, cargo-fuzz on the nightly
                     toolchain; default 60 s, target decode_state); installs nothing: run
                     `cargo install cargo-fuzz` once first
  help               this text
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = args.first().map(String::as_str);
    let rest = if args.is_empty() { &[][..] } else { &args[1..] };
    match task {
        Some("reproduce-table2") => experiment("table2", rest),
        Some("reproduce-puma") => experiment("puma", rest),
        Some("tails") => experiment("tails", rest),
        Some("flex-convergence") => experiment("flex-convergence", rest),
        Some("regress") => match regress::only(rest) {
            Ok(only) => regress::regress(only.as_deref()),
            Err(e) => usage(&e),
        },
        Some("bless") => match regress::only(rest) {
            Ok(only) => regress::bless(only.as_deref()),
            Err(e) => usage(&e),
        },
        Some("ci") => ci(),
        Some("test") => test(),
        Some("pytest") => match python::pytest(&tidy::workspace_root()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("== failed: {e}");
                ExitCode::FAILURE
            }
        },
        Some("stress") => stress(rest),
        Some("plant-workers") => workers::plant_workers(&tidy::workspace_root(), rest),
        Some("fuzz") => fuzz(rest),
        Some("sim-to-real") => experiment("sim-to-real", rest),
        Some("help") | Some("--help") | Some("-h") | None => {
            print!("{HELP}");
            ExitCode::SUCCESS
        }
        Some(other) => {
            eprintln!("unknown task `{other}`\n\n{HELP}");
            ExitCode::from(2)
        }
    }
}

pub(crate) fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned())
}

/// The git revision of the working tree (with "-dirty" when it has changes), or "unknown".
pub(crate) fn revision(root: &Path) -> String {
    let out =
        Command::new("git").args(["rev-parse", "--short=12", "HEAD"]).current_dir(root).output();
    let Ok(out) = out else { return "unknown".into() };
    if !out.status.success() {
        return "unknown".into();
    }
    let mut rev = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    let dirty = Command::new("git").args(["status", "--porcelain"]).current_dir(root).output();
    if dirty.is_ok_and(|d| !d.stdout.is_empty()) {
        rev.push_str("-dirty");
    }
    rev
}

/// Runs `gfi <args> --out <out> --revision <rev>` in release.
pub(crate) fn run_gfi(gfi_args: &[String], out: &Path) -> bool {
    let root = tidy::workspace_root();
    let mut args: Vec<String> =
        ["run", "--release", "--locked", "-q", "-p", "gfi-experiments", "--bin", "gfi", "--"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    args.extend(gfi_args.iter().cloned());
    args.push("--out".into());
    args.push(out.display().to_string());
    args.push("--revision".into());
    args.push(revision(&root));
    eprintln!("== cargo {}", args.join(" "));
    matches!(Command::new(cargo()).args(&args).current_dir(&root).status(), Ok(s) if s.success())
}

/// `gfi <subcommand>` with `--quick`, `--runs N` and `--force` (and for puma `--model M`,
/// `both` unless given) passed on and `--out DIR`
/// (default `target/<subcommand>`, or `target/<subcommand>-quick` with `--quick`, so that a
/// quick run never meets a full one's results): the arguments for [`run_gfi`] and the output
/// directory, or the usage error.
fn experiment_args(subcommand: &str, rest: &[String]) -> Result<(Vec<String>, PathBuf), ExitCode> {
    let quick = rest.iter().any(|a| a == "--quick");
    let default = if quick { format!("{subcommand}-quick") } else { subcommand.to_owned() };
    let mut out = tidy::workspace_root().join("target").join(default);
    let mut args = vec![subcommand.to_string()];
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => match it.next() {
                Some(d) => out = PathBuf::from(d),
                None => return Err(usage("--out needs a directory")),
            },
            "--quick" | "--force" => args.push(a.clone()),
            "--runs" => match it.next() {
                Some(n) if n.parse::<usize>().is_ok() => {
                    args.push(a.clone());
                    args.push(n.clone());
                }
                _ => return Err(usage("--runs needs a number")),
            },
            "--model" if subcommand == "puma" => match it.next() {
                Some(m) => {
                    args.push(a.clone());
                    args.push(m.clone());
                }
                None => return Err(usage("--model needs crude, converged or both")),
            },
            other => return Err(usage(&format!("unknown argument `{other}`"))),
        }
    }
    // reproduce-puma runs both models unless told otherwise (`gfi puma` alone: the crude one).
    if subcommand == "puma" && !args.iter().any(|a| a == "--model") {
        args.push("--model".into());
        args.push("both".into());
    }
    Ok((args, out))
}

/// `gfi <subcommand>` in release (see [`experiment_args`]); sim-to-real builds its real plant
/// first.
fn experiment(subcommand: &str, rest: &[String]) -> ExitCode {
    let (args, out) = match experiment_args(subcommand, rest) {
        Ok(a) => a,
        Err(code) => return code,
    };
    let mut args = args;
    if subcommand == "sim-to-real"
        && let Some(python) = std::env::var_os("GFI_MUJOCO_PYTHON")
    {
        // The project's MuJoCo reality beside the two stand-ins (realities/mujoco/README.md for
        // its virtual environment).
        let script = tidy::workspace_root().join("realities/mujoco/gfi_mujoco_reality.py");
        args.push("--add-reality".into());
        args.push(format!("{} {}", python.to_string_lossy(), script.display()));
    }
    let ready = subcommand != "sim-to-real" || build_reality();
    if ready && run_gfi(&args, &out) { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

/// Builds `gfi-reality` (crate flex-reality) in release, beside the `gfi` it serves.
pub(crate) fn build_reality() -> bool {
    let build = ["build", "--release", "--locked", "-q", "-p", "flex-reality"];
    eprintln!("== cargo {}", build.join(" "));
    let status = Command::new(cargo()).args(build).current_dir(tidy::workspace_root()).status();
    matches!(status, Ok(s) if s.success())
}

/// `cargo +nightly fuzz run <target> -- -max_total_time=<seconds>` in the repository root (the
/// fuzz crate is a workspace of its own, excluded from the stable build).
fn fuzz(rest: &[String]) -> ExitCode {
    let (mut seconds, mut target) = (60u64, "decode_state".to_owned());
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => match it.next().and_then(|n| n.parse::<u64>().ok()) {
                Some(n) if n > 0 => seconds = n,
                _ => return usage("--seconds needs a positive number"),
            },
            "--target" => match it.next() {
                Some(t) => target = t.clone(),
                None => return usage("--target needs a name"),
            },
            other => return usage(&format!("unknown argument `{other}`")),
        }
    }
    let root = tidy::workspace_root();
    let args = [
        "+nightly".to_owned(),
        "fuzz".into(),
        "run".into(),
        target,
        "--".into(),
        format!("-max_total_time={seconds}"),
    ];
    eprintln!("== cargo {}", args.join(" "));
    // rustup's proxy picks the toolchain from `+nightly`; CARGO would pin the stable one.
    match Command::new("cargo").args(&args).current_dir(&root).status() {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => {
            eprintln!("== fuzzing failed ({s}); crashes are kept under fuzz/artifacts/");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("== could not run cargo: {e}");
            ExitCode::FAILURE
        }
    }
}

pub(crate) fn usage(msg: &str) -> ExitCode {
    eprintln!("error: {msg}\n\n{HELP}");
    ExitCode::from(2)
}

/// `cargo test --workspace --locked` (the README's test command) `runs` times beside `load`
/// busy loops per core, stopping at the first failure. The loops are threads of this process
/// that spin until the tests end.
fn stress(rest: &[String]) -> ExitCode {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let (mut load, mut runs) = (4usize, 1usize);
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        let n = || it.clone().next().and_then(|n| n.parse::<usize>().ok());
        match a.as_str() {
            "--load" => match n() {
                Some(k) => {
                    load = k;
                    it.next();
                }
                None => return usage("--load needs a number"),
            },
            "--runs" => match n() {
                Some(r) if r > 0 => {
                    runs = r;
                    it.next();
                }
                _ => return usage("--runs needs a positive number"),
            },
            other => return usage(&format!("unknown argument `{other}`")),
        }
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let stop = Arc::new(AtomicBool::new(false));
    let loops: Vec<_> = (0..load * cores)
        .map(|_| {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    eprintln!("== {} busy loops ({load} per core on {cores} cores)", loops.len());
    let mut code = ExitCode::SUCCESS;
    for run in 1..=runs {
        eprintln!("== run {run} of {runs}: the README's test command (cargo xtask test)");
        let start = std::time::Instant::now();
        let ok = test() == ExitCode::SUCCESS;
        eprintln!(
            "== run {run}: {} in {:.0} s",
            if ok { "passed" } else { "FAILED" },
            start.elapsed().as_secs_f64()
        );
        if !ok {
            code = ExitCode::FAILURE;
            break;
        }
    }
    stop.store(true, Ordering::Relaxed);
    for l in loops {
        let _ = l.join();
    }
    code
}

/// Runs the CI checks in order and stops at the first failure.
fn ci() -> ExitCode {
    let root = tidy::workspace_root();
    let steps: [&[&str]; 4] = [
        &["fmt", "--all", "--", "--check"],
        &["clippy", "--workspace", "--all-targets", "--locked", "--", "-D", "warnings"],
        // The Python package's crate is a workspace of its own.
        &["fmt", "--manifest-path", "python/Cargo.toml", "--", "--check"],
        &[
            "clippy",
            "--manifest-path",
            "python/Cargo.toml",
            "--all-targets",
            "--locked",
            "--",
            "-D",
            "warnings",
        ],
    ];
    for args in steps {
        eprintln!("== cargo {}", args.join(" "));
        match Command::new(cargo()).args(args).current_dir(&root).status() {
            Ok(s) if s.success() => {}
            Ok(s) => {
                eprintln!("== failed: cargo {} ({s})", args.join(" "));
                return ExitCode::FAILURE;
            }
            Err(e) => {
                eprintln!("== could not run cargo: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if test() != ExitCode::SUCCESS {
        return ExitCode::FAILURE;
    }
    regress::regress(None)
}

/// The README's test command: the workspace's tests, then the Python suites.
fn test() -> ExitCode {
    let root = tidy::workspace_root();
    let args = ["test", "--workspace", "--locked"];
    eprintln!("== cargo {}", args.join(" "));
    match Command::new(cargo()).args(args).current_dir(&root).status() {
        Ok(s) if s.success() => {}
        Ok(s) => {
            eprintln!("== failed: cargo {} ({s})", args.join(" "));
            return ExitCode::FAILURE;
        }
        Err(e) => {
            eprintln!("== could not run cargo: {e}");
            return ExitCode::FAILURE;
        }
    }
    match python::pytest(&root) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("== failed: {e}");
            ExitCode::FAILURE
        }
    }
}
