//! `gfi`: the command-line tool. `gfi table2` reproduces the paper's Table 2.
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use gfi_experiments::single::{self, LearnerKind, Task};
use gfi_experiments::table2::{self, Table2Config};
use gfi_experiments::{ExperimentError, report};

#[derive(Parser)]
#[command(name = "gfi", about = "Guided Table Fill In: reproduce the paper's experiments")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The paper's Table 2 (rigid throwers).
    Table2 {
        /// The quick variant (4 runs per cell, catch-up to 20k tries).
        #[arg(long)]
        quick: bool,
        /// Runs per cell (overrides the variant's).
        #[arg(long)]
        runs: Option<usize>,
        /// Master seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory.
        #[arg(long, default_value = "target/table2")]
        out: PathBuf,
        /// Revision recorded in the report.
        #[arg(long, default_value = "unknown")]
        revision: String,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Scale on the probability-of-success spread.
        #[arg(long)]
        spread_scale: Option<f64>,
        /// ARE step as a fraction of the range.
        #[arg(long)]
        are_step: Option<f64>,
        /// Teacher seeds' elbow ramp as a multiple of the shoulder ramp.
        #[arg(long)]
        seed_elbow_ratio: Option<f64>,
        /// Local-modification candidates per iteration.
        #[arg(long)]
        local_candidates: Option<usize>,
        /// Combination candidates per iteration.
        #[arg(long)]
        combination_candidates: Option<usize>,
    },
    /// Run one learner on one task and save its state.
    Run {
        /// Task: 1d-2.5k, 1d-5k, 1d-10k or 2d.
        #[arg(long, value_parser = parse_task)]
        task: Task,
        /// Learner: gfi, gfi-are, rfi or moore.
        #[arg(long, value_parser = parse_learner, default_value = "gfi")]
        learner: LearnerKind,
        /// Executions in all, the 3 teacher seeds included.
        #[arg(long, default_value_t = 200)]
        trials: u64,
        /// Master seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory (the state goes to DIR/learner.gfi).
        #[arg(long, default_value = "target/gfi-run")]
        out: PathBuf,
        /// Save a checkpoint every this many executions.
        #[arg(long, default_value_t = 50)]
        checkpoint_every: u64,
    },
    /// Resume a saved learner and run it up to a number of executions in all.
    Resume {
        /// The saved state.
        #[arg(long)]
        state: PathBuf,
        /// Executions in all.
        #[arg(long)]
        trials: u64,
        /// Save a checkpoint every this many executions.
        #[arg(long, default_value_t = 50)]
        checkpoint_every: u64,
    },
    /// Evaluate a saved learner's table on its task grid.
    Evaluate {
        /// The saved state.
        #[arg(long)]
        state: PathBuf,
    },
}

fn parse_task(s: &str) -> Result<Task, String> {
    Task::parse(s).ok_or_else(|| format!("unknown task `{s}` (1d-2.5k, 1d-5k, 1d-10k, 2d)"))
}

fn parse_learner(s: &str) -> Result<LearnerKind, String> {
    LearnerKind::parse(s).ok_or_else(|| format!("unknown learner `{s}` (gfi, gfi-are, rfi, moore)"))
}

fn report_summary(r: Result<single::Summary, ExperimentError>) -> ExitCode {
    match r {
        Ok(s) => {
            println!(
                "iterations {} entries {} performance {:.3} (error {:.3} mm, effort {:.3})",
                s.iterations,
                s.entries,
                s.performance.penalty,
                s.performance.error,
                s.performance.effort
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Table2 {
            quick,
            runs,
            seed,
            out,
            revision,
            threads,
            spread_scale,
            are_step,
            seed_elbow_ratio,
            local_candidates,
            combination_candidates,
        } => {
            let mut cfg = if quick { Table2Config::quick() } else { Table2Config::full() };
            if let Some(r) = runs {
                cfg.runs = r;
            }
            if let Some(s) = seed {
                cfg.master_seed = s;
            }
            if let Some(v) = spread_scale {
                cfg.spread_scale = v;
            }
            if let Some(v) = are_step {
                cfg.are_step_fraction = v;
            }
            if let Some(v) = seed_elbow_ratio {
                cfg.seed_elbow_ratio = v;
            }
            if let Some(v) = local_candidates {
                cfg.local_candidates = v;
            }
            if let Some(v) = combination_candidates {
                cfg.combination_candidates = v;
            }
            if let Some(n) = threads
                && let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n).build_global()
            {
                eprintln!("error: cannot set {n} threads: {e}");
                return ExitCode::from(2);
            }
            let start = Instant::now();
            // Drawn on stderr, and hidden by indicatif when stderr is not a terminal.
            let bar = indicatif::ProgressBar::new(table2::job_count(&cfg));
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} learner runs [{elapsed}]",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let result = table2::run_with_progress(&cfg, &|| bar.inc(1));
            bar.finish_and_clear();
            let table = match result {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let wall = start.elapsed().as_secs_f64();
            if let Err(e) = report::write_outputs(&table, &out, &revision, wall) {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
            print!("{}", report::markdown(&table, &revision, wall));
            eprintln!(
                "wrote {}/results.json and {}/report.md in {wall:.1} s",
                out.display(),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Command::Run { task, learner, trials, seed, out, checkpoint_every } => {
            if let Err(source) = std::fs::create_dir_all(&out) {
                eprintln!("error: cannot create {}: {source}", out.display());
                return ExitCode::FAILURE;
            }
            let state = out.join("learner.gfi");
            let r = single::run_new(task, learner, trials, seed, &state, checkpoint_every);
            if r.is_ok() {
                eprintln!("state saved to {}", state.display());
            }
            report_summary(r)
        }
        Command::Resume { state, trials, checkpoint_every } => {
            report_summary(single::resume(&state, trials, checkpoint_every))
        }
        Command::Evaluate { state } => report_summary(single::evaluate(&state)),
    }
}
