//! Project automation, run as `cargo xtask <task>` (the alias lives in `.cargo/config.toml`).
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::process::ExitCode;

mod tidy;

const HELP: &str = "\
cargo xtask <task>

tasks:
  reproduce-table2   the paper's Table 2 (not built yet)
  ci                 what .ci/run runs: fmt check, clippy -D warnings, tests
  help               this text
";

fn main() -> ExitCode {
    let task = std::env::args().nth(1);
    match task.as_deref() {
        Some("reproduce-table2") => {
            eprintln!(
                "reproduce-table2 is not built yet: it needs gfi-core, thrower-rigid and \
                 gfi-experiments (see the open issues). Nothing was run."
            );
            ExitCode::from(2)
        }
        Some("ci") => ci(),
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

/// Runs the CI checks in order and stops at the first failure.
fn ci() -> ExitCode {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let root = tidy::workspace_root();
    let steps: [&[&str]; 3] = [
        &["fmt", "--all", "--", "--check"],
        &["clippy", "--workspace", "--all-targets", "--locked", "--", "-D", "warnings"],
        &["test", "--workspace", "--locked"],
    ];
    for args in steps {
        eprintln!("== cargo {}", args.join(" "));
        let status = std::process::Command::new(&cargo).args(args).current_dir(&root).status();
        match status {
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
    ExitCode::SUCCESS
}
