//! `gfi`: the command-line tool. `gfi table2` reproduces the paper's Table 2.
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use gfi_experiments::report;
use gfi_experiments::table2::{self, Table2Config};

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
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Table2 { quick, runs, seed, out, revision, threads } => {
            let mut cfg = if quick { Table2Config::quick() } else { Table2Config::full() };
            if let Some(r) = runs {
                cfg.runs = r;
            }
            if let Some(s) = seed {
                cfg.master_seed = s;
            }
            if let Some(n) = threads
                && let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n).build_global()
            {
                eprintln!("error: cannot set {n} threads: {e}");
                return ExitCode::from(2);
            }
            let start = Instant::now();
            let table = match table2::run(&cfg) {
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
    }
}
