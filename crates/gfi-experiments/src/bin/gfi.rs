//! `gfi`: the command-line tool. `gfi table2` reproduces the paper's Table 2; `run`, `resume`
//! and `evaluate` work on one learner's saved state.
//!
//! It never panics on its output: a closed pipe on standard output (`gfi … | head`) ends it
//! quietly with status 141 (128 + SIGPIPE, what a shell reports for Unix tools killed by the
//! signal); any other failure to write (a full device) is reported on standard error with
//! status 1; a failure to write standard error itself turns a success into status 1. Usage
//! errors exit with status 2. Arguments are checked before anything is created on disk.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use clap::{Parser, Subcommand};
use gfi_experiments::single::{self, LearnerKind, RunOptions, Task};
use gfi_experiments::table2::{self, Table2Config};
use gfi_experiments::{
    ExperimentError, convergence, cup_depth, lock, persist, process, protocol, puma, report,
    runner, serve, sim2real, state, tails,
};

/// Exit status for a closed standard output.
const EXIT_CLOSED_PIPE: u8 = 141;

/// Set when a message could not be written to standard error.
static STDERR_FAILED: AtomicBool = AtomicBool::new(false);

/// Why the tool stops early.
enum Stop {
    /// Standard output was closed by its reader.
    ClosedPipe,
    /// A failure, reported on standard error.
    Failed(String),
}

impl From<ExperimentError> for Stop {
    fn from(e: ExperimentError) -> Self {
        Stop::Failed(e.to_string())
    }
}

/// Writes `text` to standard output and flushes it.
fn say(text: &str) -> Result<(), Stop> {
    let mut out = io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Stop::ClosedPipe),
        Err(e) => Err(Stop::Failed(format!("cannot write to standard output: {e}"))),
    }
}

/// Writes a line to standard error; a failure is remembered, not fatal.
fn note(line: &str) {
    let mut err = io::stderr().lock();
    if writeln!(err, "{line}").and_then(|()| err.flush()).is_err() {
        STDERR_FAILED.store(true, Ordering::Relaxed);
    }
}

fn non_negative_integer(s: &str) -> Result<u64, String> {
    s.parse::<u64>().map_err(|_| format!("`{s}` is not a non-negative integer"))
}

fn count(s: &str) -> Result<usize, String> {
    s.parse::<usize>().map_err(|_| format!("`{s}` is not a non-negative integer"))
}

fn number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("`{s}` is not a finite number")),
    }
}

#[derive(Parser)]
#[command(name = "gfi", about = "Guided Table Fill In: reproduce the paper's experiments")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The paper's Table 2 (rigid throwers): writes results.json, report.md and the figures
    /// (PNG and SVG) into the output directory and prints the report.
    Table2 {
        /// The quick variant (4 runs per cell, catch-up to 20k tries); with --config, the
        /// file's settings at those counts.
        #[arg(long)]
        quick: bool,
        /// Runs per cell (overrides the variant's).
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        runs: Option<usize>,
        /// Largest random fill-in run of the catch-up search, in tries (overrides the variant's).
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        catch_up_max: Option<u64>,
        /// Master seed.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Output directory (created; checked writable before the run starts).
        #[arg(long, default_value = "target/table2")]
        out: PathBuf,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// Worker threads; 0 or absent: one per core. Results do not depend on it.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// The whole configuration as JSON (see --print-config), before the flags above.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the configuration the other flags give, as JSON, and exit without running.
        #[arg(long)]
        print_config: bool,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
        /// The paper's ARE: the frontier's width as a fraction of the range.
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        are_step: Option<f64>,
        /// Teacher seeds' elbow ramp as a multiple of the shoulder ramp.
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        seed_elbow_ratio: Option<f64>,
    },
    /// The flexible PUMA (the paper's §3.2 and §4.2) on the thrower-flex model: GFI, Moore and
    /// random fill-in from three teacher throws into a range not known in advance, the whip, the
    /// max-throw study; writes results.json, report.md and the figures into the output
    /// directory and prints the report.
    Puma {
        /// The model: crude (the paper's simulation: N = 3, variant P; the default), converged
        /// (N = 16, C2k, Radau IIA; fewer runs and smaller searches) or both (each into a
        /// subdirectory of its own, side by side, and the crude tables re-thrown on the
        /// converged model). With --config: the file's model (both: a file of both runs).
        #[arg(long, value_parser = parse_model)]
        model: Option<puma::ModelChoice>,
        /// The quick variant (2 runs of 30 iterations, small searches, two damping values);
        /// with --config, the file's settings at 2 runs of 30 iterations.
        #[arg(long)]
        quick: bool,
        /// Runs per learner (overrides the variant's).
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        runs: Option<usize>,
        /// Learning iterations after the teachers (overrides the variant's).
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        iterations: Option<u64>,
        /// Trials in flight while learning (k workers; default 1, the paper's).
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        in_flight: Option<usize>,
        /// Master seed.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Output directory (created; checked writable before the run starts).
        #[arg(long, default_value = "target/puma")]
        out: PathBuf,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// Worker threads; 0 or absent: one per core. Results do not depend on it.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// The whole configuration as JSON (see --print-config), before the flags above.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the configuration the other flags give, as JSON, and exit without running.
        #[arg(long)]
        print_config: bool,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
    },
    /// Tails and asymptotes: every learner for many seeds on Table 2's rows and the benchmark
    /// family, performance at a ladder of budgets (mean, median, p90, worst seed, against the
    /// known optimum); writes results.json, report.md, the figures and the worst seeds'
    /// learners into the output directory and prints the report.
    Tails {
        /// The quick variant (3 seeds, budgets 20/50/100, one Table 2 row, two family
        /// members); with --config, the file's settings at its seeds and budgets.
        #[arg(long)]
        quick: bool,
        /// Seeds per task and learner (overrides the variant's).
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        runs: Option<usize>,
        /// Master seed.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Output directory (created; checked writable before the run starts).
        #[arg(long, default_value = "target/tails")]
        out: PathBuf,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// Worker threads; 0 or absent: one per core. Results do not depend on it.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// The whole configuration as JSON (see --print-config), before the flags above.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the configuration the other flags give, as JSON, and exit without running.
        #[arg(long)]
        print_config: bool,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
    },
    /// Convergence in N of the flexible thrower: the commands of one PUMA run on the crude model
    /// (teachers, best monotone throw, ceiling, the learned throws) thrown at N = 3 … 64 for
    /// the three variants, the tolerance checked at 10× tighter, the frequencies, the time per
    /// throw, and the converged preset the rule picks; writes results.json, report.md and the
    /// figures into the output directory and prints the report.
    FlexConvergence {
        /// The quick variant (the quick PUMA run's commands).
        #[arg(long)]
        quick: bool,
        /// Output directory (created; checked writable before the run starts).
        #[arg(long, default_value = "target/flex-convergence")]
        out: PathBuf,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// Worker threads; 0 or absent: one per core. Results (but the times) do not depend
        /// on it.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
    },
    /// The cup with walls: the flexible PUMA commands (the PUMA run's teachers, best monotone
    /// throw, ceiling and learned throws, and ramps) thrown with the cup's depth at 0, 1, 2
    /// and 4 cm on the crude and the converged model (docs/thrower-flex.md).
    CupDepth {
        /// The quick variant (the quick PUMA run's commands).
        #[arg(long)]
        quick: bool,
        /// The ball's radius (m; 0, the default, is the paper's point ball).
        #[arg(long, default_value_t = 0.0, value_parser = number, allow_negative_numbers = true)]
        ball_radius: f64,
        /// Output directory (created; checked writable before the run starts).
        #[arg(long, default_value = "target/cup-depth")]
        out: PathBuf,
        /// Worker threads; 0 or absent: one per core. Results do not depend on it.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
    },
    /// Run one learner on one task and save its state.
    Run {
        /// Task: 1d-2.5k, 1d-5k, 1d-10k or 2d.
        #[arg(long, value_parser = parse_task)]
        task: Task,
        /// Learner: gfi (ours), gfi-paper, gfi-paper-are (the paper's range expansion), rfi or
        /// moore.
        #[arg(long, value_parser = parse_learner, default_value = "gfi")]
        learner: LearnerKind,
        /// Executions in all, the 3 teacher seeds included (so at least 3).
        #[arg(long, default_value_t = 200, value_parser = non_negative_integer, allow_negative_numbers = true)]
        trials: u64,
        /// Master seed.
        #[arg(long, default_value_t = 1, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: u64,
        /// Output directory (the state goes to DIR/learner.gfi).
        #[arg(long, default_value = "target/gfi-run")]
        out: PathBuf,
        /// Save after every multiple of this many executions, counted from the start with the
        /// teacher seeds (50: after 50, 100, …), and at the end.
        #[arg(long, default_value_t = 50, value_parser = non_negative_integer, allow_negative_numbers = true)]
        checkpoint_every: u64,
        /// Replace an existing state in DIR.
        #[arg(long)]
        force: bool,
    },
    /// Resume a saved learner and run it up to a number of executions in all.
    Resume {
        /// The saved state.
        #[arg(long)]
        state: PathBuf,
        /// Executions in all, the ones already in the state included.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        trials: u64,
        /// Where to save (default: over the input, which is kept until the new state is
        /// durable on disk).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Save after every multiple of this many executions in all (seeds included).
        #[arg(long, default_value_t = 50, value_parser = non_negative_integer, allow_negative_numbers = true)]
        checkpoint_every: u64,
        /// Replace an existing regular file at --out.
        #[arg(long)]
        force: bool,
        /// The learner the state must hold (refused if it holds another).
        #[arg(long, value_parser = parse_learner)]
        learner: Option<LearnerKind>,
    },
    /// The paper's §4.3: learning on a "real" plant in another process (gfi-reality) with and
    /// without mental practice on a calibrated crude model; writes results.json, report.md and
    /// the figures into the output directory and prints the report.
    SimToReal {
        /// The quick variant (1 run per reality, 40 real trials, 2 rounds of 300 simulated trials); with
        /// --config, the file's settings at those counts.
        #[arg(long)]
        quick: bool,
        /// Runs (seeds), overriding the variant's.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        runs: Option<usize>,
        /// Master seed.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Output directory.
        #[arg(long, default_value = "target/sim-to-real")]
        out: PathBuf,
        /// A real plant: its program and arguments, split on whitespace (`--seed S --noise-mm
        /// σ` are appended). Repeat for several realities; default: the two stand-ins,
        /// gfi-reality beside this program on its own block and on another one
        /// (`--clamp-stiffness 12 --clamp-damping 0.012`).
        #[arg(long)]
        reality: Vec<String>,
        /// A real plant added to the default stand-ins (same form as --reality; repeatable),
        /// e.g. the MuJoCo reality: `--add-reality 'python realities/mujoco/gfi_mujoco_reality.py'`.
        #[arg(long, conflicts_with = "reality")]
        add_reality: Vec<String>,
        /// Worker threads; 0 or absent: one per core.
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// The whole configuration as JSON (see --print-config), before the flags above.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the configuration as JSON and exit.
        #[arg(long)]
        print_config: bool,
        /// Replace the results of an earlier run in --out (a directory gfi wrote; nothing else
        /// is ever replaced).
        #[arg(long)]
        force: bool,
    },
    /// Learn on a plant in another process that speaks the plant protocol (JSON lines on its
    /// standard input and output; docs/plant-protocol.md). The state is saved after every
    /// trial; run the same command again to resume it.
    Plant {
        /// The plant's program (for example python3).
        #[arg(long)]
        command: String,
        /// An argument for the program (repeat for more).
        #[arg(long = "arg", allow_hyphen_values = true)]
        args: Vec<String>,
        /// Executions in all, seeds included.
        #[arg(long, value_parser = non_negative_integer, allow_negative_numbers = true)]
        trials: u64,
        /// Output directory (the state goes to DIR/learner.gfi; resumed when it exists).
        #[arg(long, default_value = "target/gfi-plant")]
        out: PathBuf,
        /// Learner: gfi (ours, the default), gfi-paper, gfi-paper-are, rfi or moore; when the
        /// state is resumed, it must be the state's.
        #[arg(long, value_parser = parse_learner)]
        learner: Option<LearnerKind>,
        /// Master seed (new runs only).
        #[arg(long, default_value_t = 1, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: u64,
        /// Seconds to wait for each answer of the plant before it is killed.
        #[arg(long, default_value_t = 30.0, value_parser = number, allow_negative_numbers = true)]
        timeout: f64,
        /// Seconds to wait for the plant's hello (it may calibrate or home first).
        #[arg(long, default_value_t = 300.0, value_parser = number, allow_negative_numbers = true)]
        hello_timeout: f64,
        /// Uniform random seeds when the plant names no teacher actions.
        #[arg(long, default_value_t = 3, value_parser = count, allow_negative_numbers = true)]
        random_seeds: usize,
        /// Start over, replacing an existing state in DIR.
        #[arg(long)]
        force: bool,
        /// Resume although the plant's hello differs from the one stored in the state (the
        /// robot setup changed on purpose); its shape and action box must still be the same.
        #[arg(long)]
        accept_new_plant: bool,
        /// Plant processes at once: k copies of the program (k simulators, or robots of one
        /// setup), k trials in flight; the table depends on the seed and the answers only,
        /// never on which plant was faster.
        #[arg(long, default_value_t = 1, value_parser = count, allow_negative_numbers = true)]
        workers: usize,
    },
    /// Serve a model as a plant: speak the plant protocol (docs/plant-protocol.md) on standard
    /// input and output, so that any program can throw on the project's models.
    Serve {
        /// The model: `flex` (the flexible PUMA thrower).
        #[arg(long, value_parser = ["flex"])]
        plant: String,
        /// Start from a named model: `crude` (the paper's: N = 3, variant P, explicit
        /// integration) or `converged` (docs/thrower-flex.md); the flags below override it.
        #[arg(long, default_value = "crude", value_parser = ["crude", "converged"])]
        preset: String,
        /// The reading of the imposed first segment: p (the paper's), c or c2k.
        #[arg(long, value_parser = parse_variant)]
        variant: Option<thrower_flex::Variant>,
        /// Segments N (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64).
        #[arg(long, value_parser = count, allow_negative_numbers = true)]
        segments: Option<usize>,
        /// Integrator: dopri5 (explicit) or radau5 (stiff; needed from N of about 8 on).
        #[arg(long, value_parser = parse_integrator)]
        integrator: Option<thrower_flex::Integrator>,
        /// Integrator tolerance (rtol = atol).
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        /// Damping: the first mode's damping ratio ζ₁ (the paper's default 0.02).
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        damping: Option<f64>,
        /// Recapture rule: paper (the ball takes the cup's state) or plastic.
        #[arg(long, value_parser = ["paper", "plastic"])]
        recapture: Option<String>,
        /// Ball (and cup) mass (kg).
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        ball_mass: Option<f64>,
        /// Cup depth (m): the wall's height above the cup's base; 0, the default, is the
        /// paper's flat face (docs/thrower-flex.md, "The cup with walls").
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        cup_depth: Option<f64>,
        /// Cup rim radius (m), 0.04 by default.
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        cup_radius: Option<f64>,
        /// Ball radius (m): its centre sits this far above the cup's base and it lands when it
        /// touches the floor; 0, the default, is the paper's point ball.
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        ball_radius: Option<f64>,
        /// Simulated time of a throw from the start of the motion (s); default: the preset's
        /// (crude: 2.5, as `gfi puma`; converged: 3).
        #[arg(long, value_parser = number, allow_negative_numbers = true)]
        horizon: Option<f64>,
        /// Gaussian noise on the reported landing (mm, σ), seeded by --seed and the trial id.
        #[arg(long, default_value_t = 0.0, value_parser = number, allow_negative_numbers = true)]
        noise_mm: f64,
        /// Seed of the measurement noise.
        #[arg(long, default_value_t = 1, value_parser = non_negative_integer, allow_negative_numbers = true)]
        seed: u64,
        /// Do not search for the teacher ramps (the hello then names no seeds).
        #[arg(long)]
        no_teachers: bool,
    },
    /// Evaluate a saved learner's table (any state, of any shape) on an evenly spaced grid of
    /// its desired region.
    Evaluate {
        /// The saved state.
        #[arg(long)]
        state: PathBuf,
        /// Print the evaluation as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Print a saved state's table as JSON lines: a header (dimensions, region, action box, the
    /// stored hello or task, the configuration), then one line per entry.
    Inspect {
        /// The saved state.
        #[arg(long)]
        state: PathBuf,
    },
}

fn parse_task(s: &str) -> Result<Task, String> {
    Task::parse(s).ok_or_else(|| format!("unknown task `{s}` (1d-2.5k, 1d-5k, 1d-10k, 2d)"))
}

fn parse_variant(s: &str) -> Result<thrower_flex::Variant, String> {
    match s.to_ascii_lowercase().as_str() {
        "p" => Ok(thrower_flex::Variant::P),
        "c" => Ok(thrower_flex::Variant::C),
        "c2k" => Ok(thrower_flex::Variant::C2k),
        _ => Err(format!("unknown variant `{s}` (p, c, c2k)")),
    }
}

fn parse_integrator(s: &str) -> Result<thrower_flex::Integrator, String> {
    match s.to_ascii_lowercase().as_str() {
        "dopri5" => Ok(thrower_flex::Integrator::Dopri5),
        "radau5" => Ok(thrower_flex::Integrator::Radau5),
        _ => Err(format!("unknown integrator `{s}` (dopri5, radau5)")),
    }
}

fn parse_model(s: &str) -> Result<puma::ModelChoice, String> {
    s.parse::<puma::ModelChoice>().map_err(|e| e.to_string())
}

fn parse_learner(s: &str) -> Result<LearnerKind, String> {
    LearnerKind::parse(s)
        .ok_or_else(|| format!("unknown learner `{s}` (gfi, gfi-paper, gfi-paper-are, rfi, moore)"))
}

/// A configuration file of `what` ("a Table 2", …) configuration.
fn read_config<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T, Stop> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Stop::Failed(format!("read {}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| Stop::Failed(format!("{}: not {what} configuration: {e}", path.display())))
}

/// `--print-config`: the configuration as pretty JSON on standard output.
fn say_config<T: serde::Serialize>(cfg: &T) -> Result<(), Stop> {
    let json = serde_json::to_string_pretty(cfg)
        .map_err(|e| Stop::Failed(format!("cannot encode the configuration: {e}")))?;
    say(&format!("{json}\n"))
}

fn note_removed_stale(removed: &[PathBuf]) {
    for p in removed {
        note(&format!("removed a stale temporary file of a killed run: {}", p.display()));
    }
}

/// Prepares an experiment's result directory by the rule of every command (see
/// `persist::prepare_result_dir`) and takes its lock, saying which stale temporaries it removed.
fn prepare_out(out: &Path, force: bool, what: &str) -> Result<lock::RunLock, Stop> {
    let (lock, removed) = persist::prepare_result_dir(out, force, what)?;
    note_removed_stale(&removed);
    note_stale_lock(&lock);
    Ok(lock)
}

fn note_stale_lock(lock: &lock::RunLock) {
    if let Some(pid) = lock.stale_pid() {
        note(&format!(
            "a run killed earlier (PID {pid}) had left its lock in {}; taken over",
            lock.path().display()
        ));
    }
}

fn print_summary(s: &single::Summary) -> Result<(), Stop> {
    note_removed_stale(&s.removed_stale);
    say(&format!(
        "iterations {} entries {} performance {:.3} (error {:.3} mm, effort {:.3})\n",
        s.iterations, s.entries, s.performance.penalty, s.performance.error, s.performance.effort
    ))?;
    if let Some(p) = &s.saved_to {
        note(&format!("state saved to {}", p.display()));
    }
    Ok(())
}

/// Runs an experiment in a worker pool of `threads` behind a progress bar of `jobs` `unit`
/// (`run` gets the bar's tick), and returns its result with the wall time in seconds.
fn timed<T: Send>(
    threads: Option<usize>,
    jobs: u64,
    unit: &str,
    run: impl FnOnce(&(dyn Fn() + Sync)) -> Result<T, ExperimentError> + Send,
) -> Result<(T, f64), Stop> {
    let start = Instant::now();
    let bar = runner::progress_bar(jobs, unit);
    let result = runner::in_pool(threads, || run(&|| bar.inc(1)))?;
    bar.finish_and_clear();
    Ok((result?, start.elapsed().as_secs_f64()))
}

/// The settings of `gfi table2`.
struct Table2Args {
    quick: bool,
    runs: Option<usize>,
    catch_up_max: Option<u64>,
    seed: Option<u64>,
    out: PathBuf,
    revision: String,
    threads: Option<usize>,
    config: Option<PathBuf>,
    print_config: bool,
    are_step: Option<f64>,
    seed_elbow_ratio: Option<f64>,
    force: bool,
}

fn table2_command(a: Table2Args) -> Result<(), Stop> {
    let Table2Args {
        quick,
        runs,
        catch_up_max,
        seed,
        out,
        revision,
        threads,
        config,
        print_config,
        are_step,
        seed_elbow_ratio,
        force,
    } = a;
    let (out, revision) = (out.as_path(), revision.as_str());
    let mut cfg = match &config {
        Some(path) => read_config::<Table2Config>(path, "a Table 2")?,
        None if quick => Table2Config::quick(),
        None => Table2Config::full(),
    };
    if quick && config.is_some() {
        cfg.runs = Table2Config::quick().runs;
        cfg.catch_up_max = Table2Config::quick().catch_up_max;
    }
    if let Some(r) = runs {
        cfg.runs = r;
    }
    if let Some(m) = catch_up_max {
        cfg.catch_up_max = m;
    }
    if let Some(s) = seed {
        cfg.master_seed = s;
    }
    if let Some(v) = are_step {
        cfg.are_step_fraction = v;
    }
    if let Some(v) = seed_elbow_ratio {
        cfg.seed_elbow_ratio = v;
    }
    // Settings first, then the directory, then the run.
    cfg.validate()?;
    if print_config {
        return say_config(&cfg);
    }
    let _lock = prepare_out(out, force, "gfi table2")?;
    let (table, wall) = timed(threads, table2::job_count(&cfg), "learner runs", |progress| {
        table2::run_with_progress(&cfg, progress)
    })?;
    report::write_outputs(&table, out, revision, wall)?;
    say(&report::markdown(&table, revision, wall))?;
    note(&format!(
        "wrote {d}/results.json, {d}/report.md and the figures in {wall:.1} s",
        d = out.display()
    ));
    Ok(())
}

/// The settings of `gfi puma`.
struct PumaArgs {
    model: Option<puma::ModelChoice>,
    quick: bool,
    runs: Option<usize>,
    iterations: Option<u64>,
    in_flight: Option<usize>,
    seed: Option<u64>,
    out: PathBuf,
    revision: String,
    threads: Option<usize>,
    config: Option<PathBuf>,
    print_config: bool,
    force: bool,
}

fn puma_command(a: PumaArgs) -> Result<(), Stop> {
    if a.model == Some(puma::ModelChoice::Both) {
        return puma_both_command(a);
    }
    let mut cfg = match &a.config {
        Some(path) => {
            let cfg = read_config::<puma::PumaConfig>(path, "a flexible-PUMA")?;
            if let Some(puma::ModelChoice::One(m)) = a.model
                && m != cfg.model
            {
                return Err(Stop::Failed(format!(
                    "{}: the file's model is {}, not the --model {} asked for",
                    path.display(),
                    cfg.model.label(),
                    m.label()
                )));
            }
            cfg
        }
        None => {
            let model = match a.model {
                Some(puma::ModelChoice::One(m)) => m,
                _ => puma::PumaModel::Crude,
            };
            if a.quick {
                puma::PumaConfig::quick_on(model)
            } else {
                puma::PumaConfig::full_on(model)
            }
        }
    };
    if a.quick && a.config.is_some() {
        // As for Table 2: the file's settings at the quick variant's counts.
        let q = puma::PumaConfig::quick_on(cfg.model);
        (cfg.runs, cfg.iterations) = (q.runs, q.iterations);
    }
    override_puma(&mut cfg, &a);
    // Settings first, then the directory, then the run.
    cfg.validate()?;
    if a.print_config {
        return say_config(&cfg);
    }
    let _lock = prepare_out(&a.out, a.force, "gfi puma")?;
    let (p, wall) = timed(a.threads, puma::job_count(&cfg), "jobs", |progress| {
        puma::run_with_progress(&cfg, progress)
    })?;
    puma::write_outputs(&p, &a.out, &a.revision, wall)?;
    say(&puma::markdown(&p, &a.revision, wall))?;
    note(&format!(
        "wrote {d}/results.json, {d}/report.md and the figures in {wall:.1} s",
        d = a.out.display()
    ));
    Ok(())
}

/// `--runs`, `--iterations`, `--in-flight` and `--seed` on one run's configuration.
fn override_puma(cfg: &mut puma::PumaConfig, a: &PumaArgs) {
    if let Some(r) = a.runs {
        cfg.runs = r;
    }
    if let Some(n) = a.iterations {
        cfg.iterations = n;
    }
    if let Some(k) = a.in_flight {
        cfg.in_flight = k;
    }
    if let Some(s) = a.seed {
        cfg.master_seed = s;
    }
}

/// `gfi puma --model both`: both runs side by side (`--runs`, `--iterations`, `--seed` apply to
/// both).
fn puma_both_command(a: PumaArgs) -> Result<(), Stop> {
    let mut cfg = match &a.config {
        Some(path) => read_config::<puma::BothConfig>(path, "a both-models flexible-PUMA")?,
        None if a.quick => puma::BothConfig::quick(),
        None => puma::BothConfig::full(),
    };
    if a.quick && a.config.is_some() {
        let q = puma::BothConfig::quick();
        for (c, q) in cfg.runs_mut().into_iter().zip([&q.crude, &q.converged]) {
            (c.runs, c.iterations) = (q.runs, q.iterations);
        }
    }
    for c in cfg.runs_mut() {
        override_puma(c, &a);
    }
    cfg.validate()?;
    if a.print_config {
        return say_config(&cfg);
    }
    let _lock = prepare_out(&a.out, a.force, "gfi puma")?;
    let (b, wall) = timed(a.threads, puma::both_job_count(&cfg), "jobs", |progress| {
        puma::run_both_with_progress(&cfg, progress)
    })?;
    puma::write_both_outputs(&b, &a.out, &a.revision, wall)?;
    say(&puma::both_markdown(&b, &a.revision, wall))?;
    note(&format!(
        "wrote {d}/results.json, {d}/report.md, the figures and each model's outputs in \
         {d}/crude and {d}/converged in {wall:.1} s",
        d = a.out.display()
    ));
    Ok(())
}

/// The settings of `gfi tails`.
struct TailsArgs {
    quick: bool,
    runs: Option<usize>,
    seed: Option<u64>,
    out: PathBuf,
    revision: String,
    threads: Option<usize>,
    config: Option<PathBuf>,
    print_config: bool,
    force: bool,
}

fn tails_command(a: TailsArgs) -> Result<(), Stop> {
    let mut cfg = match &a.config {
        Some(path) => read_config::<tails::TailsConfig>(path, "a tails")?,
        None if a.quick => tails::TailsConfig::quick(),
        None => tails::TailsConfig::full(),
    };
    if a.quick && a.config.is_some() {
        // As for Table 2: the file's settings at the quick variant's counts.
        let q = tails::TailsConfig::quick();
        (cfg.runs, cfg.budgets) = (q.runs, q.budgets);
    }
    if let Some(r) = a.runs {
        cfg.runs = r;
    }
    if let Some(s) = a.seed {
        cfg.master_seed = s;
    }
    // Settings first, then the directory, then the run.
    cfg.validate()?;
    if a.print_config {
        return say_config(&cfg);
    }
    let _lock = prepare_out(&a.out, a.force, "gfi tails")?;
    let (t, wall) = timed(a.threads, tails::job_count(&cfg), "learner runs", |progress| {
        tails::run_with_progress(&cfg, Some(&a.out), progress)
    })?;
    tails::write_outputs(&t, &a.out, &a.revision, wall)?;
    say(&tails::markdown(&t, &a.revision, wall))?;
    note(&format!(
        "wrote {d}/results.json, {d}/report.md, the figures and the worst seeds' states in \
         {wall:.1} s",
        d = a.out.display()
    ));
    Ok(())
}

fn run(command: Command) -> Result<(), Stop> {
    match command {
        Command::Table2 {
            quick,
            runs,
            catch_up_max,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            are_step,
            seed_elbow_ratio,
            force,
        } => table2_command(Table2Args {
            quick,
            runs,
            catch_up_max,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            are_step,
            seed_elbow_ratio,
            force,
        }),
        Command::Puma {
            model,
            quick,
            runs,
            iterations,
            in_flight,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            force,
        } => puma_command(PumaArgs {
            model,
            quick,
            runs,
            iterations,
            in_flight,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            force,
        }),
        Command::Tails {
            quick,
            runs,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            force,
        } => tails_command(TailsArgs {
            quick,
            runs,
            seed,
            out,
            revision,
            threads,
            config,
            print_config,
            force,
        }),
        Command::FlexConvergence { quick, out, revision, threads, force } => {
            let cfg = if quick {
                convergence::ConvergenceConfig::quick()
            } else {
                convergence::ConvergenceConfig::full()
            };
            // Settings first, then the directory, then the run.
            cfg.validate()?;
            let _lock = prepare_out(&out, force, "gfi flex-convergence")?;
            let jobs = convergence::job_count(&cfg, convergence::command_count(&cfg));
            let (c, wall) = timed(threads, jobs, "jobs", |progress| {
                convergence::run_with_progress(&cfg, progress)
            })?;
            convergence::write_outputs(&c, &out, &revision, wall)?;
            say(&convergence::markdown(&c, &revision, wall))?;
            note(&format!(
                "wrote {d}/results.json, {d}/report.md and the figures in {wall:.1} s",
                d = out.display()
            ));
            Ok(())
        }
        Command::CupDepth { quick, ball_radius, out, threads, force } => {
            let mut cfg = if quick {
                cup_depth::CupDepthConfig::quick()
            } else {
                cup_depth::CupDepthConfig::full()
            };
            cfg.ball_radius = ball_radius;
            cfg.validate()?;
            let _lock = prepare_out(&out, force, "gfi cup-depth")?;
            let jobs = cup_depth::job_count(&cfg, cup_depth::command_count(&cfg));
            let (s, wall) = timed(threads, jobs, "jobs", |progress| {
                cup_depth::run_with_progress(&cfg, progress)
            })?;
            cup_depth::write_outputs(&s, &out)?;
            say(&cup_depth::markdown(&s))?;
            note(&format!(
                "wrote {d}/results.json and {d}/report.md in {wall:.1} s",
                d = out.display()
            ));
            Ok(())
        }
        Command::Run { task, learner, trials, seed, out, checkpoint_every, force } => {
            let opts = RunOptions {
                task,
                learner,
                trials,
                seed,
                state: out.join("learner.gfi"),
                checkpoint_every,
                force,
            };
            print_summary(&single::run_new(&opts)?)
        }
        Command::Resume { state, trials, out, checkpoint_every, force, learner } => {
            print_summary(&single::resume(&single::ResumeOptions {
                input: state,
                output: out,
                trials,
                checkpoint_every,
                force,
                learner,
            })?)
        }
        Command::Evaluate { state, json } => {
            let e = state::evaluate(&state::read_view(&state)?)?;
            if json {
                let text = serde_json::to_string(&e)
                    .map_err(|e| Stop::Failed(format!("cannot encode the evaluation: {e}")))?;
                return say(&format!("{text}\n"));
            }
            let unit = if e.result_unit.is_empty() {
                String::new()
            } else {
                format!(" {}", e.result_unit)
            };
            let performance = match &e.performance {
                Some(p) => format!(
                    "performance {:.3} (error {:.3}{unit}, effort {:.3})",
                    p.penalty, p.error, p.effort
                ),
                None => "performance none (no successful entry yet)".to_owned(),
            };
            say(&format!("iterations {} entries {} {performance}\n", e.iterations, e.entries))
        }
        Command::Inspect { state } => {
            let lines = state::inspect_lines(&state::read_view(&state)?)?;
            let mut text = lines.join("\n");
            text.push('\n');
            say(&text)
        }
        Command::SimToReal {
            quick,
            runs,
            seed,
            out,
            reality,
            add_reality,
            threads,
            revision,
            config,
            print_config,
            force,
        } => {
            let mut cfg = match &config {
                Some(path) => read_config::<sim2real::SimToRealConfig>(path, "a sim-to-real")?,
                None if quick => sim2real::SimToRealConfig::quick(),
                None => sim2real::SimToRealConfig::full(),
            };
            if quick && config.is_some() {
                // As for Table 2: the file's settings at the quick variant's counts.
                let q = sim2real::SimToRealConfig::quick();
                cfg.runs = q.runs;
                cfg.real_trials = q.real_trials;
                cfg.sim_trials = q.sim_trials;
                cfg.executed = q.executed;
                cfg.rounds = q.rounds;
            }
            if let Some(r) = runs {
                cfg.runs = r;
            }
            if let Some(s) = seed {
                cfg.master_seed = s;
            }
            cfg.validate()?;
            if print_config {
                return say_config(&cfg);
            }
            let realities = if reality.is_empty() {
                let mut r = sim2real::RealityCommand::stand_ins()?;
                for a in &add_reality {
                    r.push(sim2real::RealityCommand::parse(a)?);
                }
                r
            } else {
                reality
                    .iter()
                    .map(|r| sim2real::RealityCommand::parse(r))
                    .collect::<Result<Vec<_>, _>>()?
            };
            for r in &realities {
                if !r.program.is_file() {
                    return Err(Stop::Failed(format!(
                        "no real plant at {} (build it: cargo build --release -p flex-reality, or pass --reality)",
                        r.program.display()
                    )));
                }
            }
            let _lock = prepare_out(&out, force, "gfi sim-to-real")?;
            let jobs = sim2real::job_count(&cfg, realities.len());
            let (t, wall) = timed(threads, jobs, "runs", |progress| {
                sim2real::run_with_progress(&cfg, &realities, progress)
            })?;
            sim2real::write_outputs(&t, &out, &revision, wall)?;
            say(&sim2real::markdown(&t, &revision, wall))?;
            note(&format!(
                "wrote {d}/results.json, {d}/report.md and the figures in {wall:.1} s",
                d = out.display()
            ));
            Ok(())
        }
        Command::Serve {
            plant: _,
            preset,
            variant,
            segments,
            integrator,
            tolerance,
            damping,
            recapture,
            ball_mass,
            cup_depth,
            cup_radius,
            ball_radius,
            horizon,
            noise_mm,
            seed,
            no_teachers,
        } => {
            let mut c = if preset == "converged" {
                thrower_flex::FlexConfig::converged()
            } else {
                // The PUMA experiment's crude model: the paper's 2 s leave its slowest teacher
                // ramp in the air, so the hello would offer no teachers.
                puma::PumaConfig::full().flex()
            };
            if let Some(v) = variant {
                c.stick.variant = v;
            }
            if let Some(n) = segments {
                c.stick.segments = n;
                if integrator.is_none() && n >= thrower_flex::RECURSIVE_FROM {
                    c.integrator = thrower_flex::Integrator::Radau5;
                }
            }
            if let Some(i) = integrator {
                c.integrator = i;
            }
            if let Some(t) = tolerance {
                c.tolerance = t;
            }
            if let Some(z) = damping {
                c.stick.dissipation = thrower_flex::Dissipation::FirstModeRatio { zeta: z };
            }
            if let Some(r) = recapture {
                c.cup.recapture = if r == "plastic" {
                    thrower_flex::RecaptureRule::Plastic
                } else {
                    thrower_flex::RecaptureRule::PaperReset
                };
            }
            if let Some(m) = ball_mass {
                c.ball_mass = m;
            }
            serve::set_cup(&mut c, cup_depth, cup_radius, ball_radius);
            if let Some(h) = horizon {
                c.horizon = h;
            }
            if noise_mm < 0.0 {
                return Err(Stop::Failed(format!("invalid --noise-mm {noise_mm}: must be >= 0")));
            }
            let name = serve::describe(&c);
            let mut thrower =
                thrower_flex::AnyFlexThrower::new(c).map_err(ExperimentError::from)?;
            let (hello, missing) = serve::flex_hello(&mut thrower, !no_teachers, name);
            if let Some(e) = missing {
                note(&format!("serving without teachers: {e}"));
            }
            let stdin = io::stdin();
            serve::serve(&mut thrower, &hello, seed, noise_mm, stdin.lock(), io::stdout().lock())?;
            Ok(())
        }
        Command::Plant {
            command,
            args,
            trials,
            out,
            learner,
            seed,
            timeout,
            hello_timeout,
            random_seeds,
            force,
            accept_new_plant,
            workers,
        } => {
            let timeouts = protocol::PlantTimeouts::from_secs(hello_timeout, timeout)?;
            let state = out.join("learner.gfi");
            let s = protocol::run(&protocol::PlantRun {
                program: command,
                args,
                trials,
                state: state.clone(),
                learner,
                seed,
                timeouts,
                random_seeds,
                fresh: force,
                accept_new_plant,
                workers,
            })?;
            if let Some(pid) = s.stale_lock {
                note(&format!(
                    "a run killed earlier (PID {pid}) had left its lock in {}; taken over",
                    out.display()
                ));
            }
            if !s.new_plant.is_empty() {
                note(&format!(
                    "the plant's hello changed ({}); accepted and stored",
                    s.new_plant.join(", ")
                ));
            }
            if s.resumed {
                note(&format!("resumed {}", state.display()));
            }
            say(&format!(
                "{}: iterations {} performance {:.3} (error {:.3}, effort {:.3})\n",
                s.name,
                s.iterations,
                s.performance.penalty,
                s.performance.error,
                s.performance.effort
            ))?;
            note(&format!("state saved to {}", state.display()));
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and version go to standard output, usage errors to standard error.
            let code = e.exit_code();
            let text = e.render().to_string();
            if e.use_stderr() {
                note(text.trim_end());
                return ExitCode::from(code as u8);
            }
            return match say(&text) {
                Ok(()) => ExitCode::from(code as u8),
                Err(Stop::ClosedPipe) => ExitCode::from(EXIT_CLOSED_PIPE),
                Err(Stop::Failed(m)) => {
                    note(&format!("error: {m}"));
                    ExitCode::FAILURE
                }
            };
        }
    };
    if matches!(cli.command, Command::Plant { .. } | Command::SimToReal { .. }) {
        // The plants are process groups of their own: a signal to gfi must end them too.
        if let Err(e) = process::install_signal_handlers() {
            note(&format!("error: cannot install the signal handlers: {e}"));
            return ExitCode::FAILURE;
        }
    }
    match run(cli.command) {
        Ok(()) if STDERR_FAILED.load(Ordering::Relaxed) => ExitCode::FAILURE,
        Ok(()) => ExitCode::SUCCESS,
        Err(Stop::ClosedPipe) => ExitCode::from(EXIT_CLOSED_PIPE),
        Err(Stop::Failed(m)) => {
            note(&format!("error: {m}"));
            ExitCode::FAILURE
        }
    }
}
