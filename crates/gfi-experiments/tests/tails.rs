//! The tails experiment: the quick variant runs in seconds and its summaries are what its
//! runs say; its bits do not depend on the thread count; a Table 2 row's first runs are
//! Table 2's own; the worst seeds' learners are saved and reproduce their numbers; settings are
//! checked and named; and `gfi tails` follows every command's output rules.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use gfi_core::StateView;
use gfi_experiments::ExperimentError;
use gfi_experiments::table2::{Learners, Table2Config};
use gfi_experiments::tails::{TailsConfig, run, run_with_progress, worst_state_file};

fn gfi() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gfi"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfi-tails-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The quick variant on the family only (no SQP optimum to compute).
fn small() -> TailsConfig {
    TailsConfig { rigid: Vec::new(), ..TailsConfig::quick() }
}

fn in_pool(threads: usize, cfg: &TailsConfig) -> String {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let t = pool.install(|| run(cfg)).expect("run");
    serde_json::to_string(&t).expect("json")
}

#[test]
fn one_thread_and_two_threads_give_identical_bits() {
    let cfg = TailsConfig::quick();
    assert_eq!(in_pool(1, &cfg), in_pool(2, &cfg));
}

#[test]
fn the_quick_variant_summarises_its_runs() {
    let cfg = TailsConfig::quick();
    let t = run(&cfg).unwrap();
    assert_eq!(t.tasks.len(), cfg.rigid.len() + cfg.family.len());
    assert_eq!(t.tasks[0].label, "1d 2.5k");
    assert_eq!(t.tasks[1].name, "family-m4-n1-valley");
    for task in &t.tasks {
        assert!(task.opt > 0.0 && task.opt.is_finite(), "{}", task.name);
        assert_eq!(task.learners.len(), cfg.learners.len());
        for lt in &task.learners {
            assert_eq!(lt.runs.len(), cfg.runs);
            assert_eq!(lt.budgets.len(), cfg.budgets.len());
            assert!(lt.worst_state.is_none());
            for (k, b) in lt.budgets.iter().enumerate() {
                assert_eq!(b.budget, cfg.budgets[k]);
                let at: Vec<f64> = lt.runs.iter().map(|r| r[k]).collect();
                let worst = at.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let best = at.iter().copied().fold(f64::INFINITY, f64::min);
                assert_eq!(b.worst.to_bits(), worst.to_bits());
                assert_eq!(at[b.worst_run].to_bits(), worst.to_bits());
                assert!(best <= b.median && b.median <= b.p90 && b.p90 <= b.worst);
                assert!(best <= b.mean && b.mean <= b.worst);
                assert_eq!(b.worst_ratio.to_bits(), (b.worst / task.opt).to_bits());
                assert_eq!(b.median_ratio.to_bits(), (b.median / task.opt).to_bits());
                // The family's optimum is the least penalty of any action: no learner beats it.
                if task.name.starts_with("family-") {
                    assert!(
                        best >= task.opt,
                        "{} {:?}: {best} < {}",
                        task.name,
                        lt.learner,
                        task.opt
                    );
                }
            }
            // A table only grows: the best entry's penalty never gets worse with the budget.
            for r in &lt.runs {
                assert!(r.windows(2).all(|w| w[1] <= w[0]), "{}: {r:?}", task.name);
            }
        }
    }
    let md = gfi_experiments::tails::markdown(&t, "test", 1.0);
    assert!(md.contains("### family-m4-n2-basins (N = 2, M = 4"));
    assert!(md.contains("| GFI ours |"));
}

#[test]
fn a_table2_rows_first_runs_are_table2s_own() {
    // Table 2's streams: row 0, learner field m, run r. At the same master seed and tries the
    // tails run of GFI ours and GFI paper on the 1d 2.5k row is Table 2's, at every budget.
    let t2 = gfi_experiments::table2::run(&Table2Config {
        runs: 1,
        catch_up_max: 200,
        checkpoints: vec![50, 200],
        ..Table2Config::full()
    })
    .unwrap();
    let cfg = TailsConfig {
        runs: 1,
        budgets: vec![50, 200],
        family: Vec::new(),
        learners: vec![Learners::GfiOurs, Learners::GfiPaper, Learners::Moore],
        ..TailsConfig::quick()
    };
    let t = run(&cfg).unwrap();
    let (row, task) = (&t2.rows[0], &t.tasks[0]);
    assert_eq!(task.opt.to_bits(), row.opt.to_bits());
    for lt in &task.learners {
        let theirs: Vec<f64> = row.runs_of(lt.learner)[0].curve.iter().map(|c| c.1).collect();
        assert_eq!(lt.runs[0], theirs, "{:?}", lt.learner);
    }
}

#[test]
fn the_worst_seeds_learners_are_saved_and_reproduce_their_numbers() {
    let d = tmp("states");
    let (_lock, _) = gfi_experiments::persist::prepare_result_dir(&d, false, "test").unwrap();
    let cfg = small();
    let t = run_with_progress(&cfg, Some(&d), &|| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&run(&cfg).unwrap().tasks[0].learners[0].runs).unwrap(),
        serde_json::to_string(&t.tasks[0].learners[0].runs).unwrap()
    );
    for task in &t.tasks {
        for lt in &task.learners {
            let file = lt.worst_state.as_deref().unwrap();
            assert_eq!(file, worst_state_file(&task.name, lt.learner));
            let view = StateView::from_bytes(&std::fs::read(d.join(file)).unwrap()).unwrap();
            assert_eq!((view.task_dim(), view.action_dim()), (task.task_dim, task.action_dim));
            let last = lt.budgets.last().unwrap();
            assert_eq!(view.iteration(), last.budget);
            assert_eq!(view.config().stream_index, last.worst_stream);
            let info = gfi_experiments::state::StateInfo::of(&view).unwrap().unwrap();
            assert_eq!(
                (info.command.as_str(), info.task.as_deref()),
                ("tails", Some(task.name.as_str()))
            );
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn settings_are_checked_and_named() {
    let name = |cfg: TailsConfig| -> String {
        match cfg.validate() {
            Err(ExperimentError::InvalidConfig { name, .. })
            | Err(ExperimentError::InvalidSetting { name, .. }) => name.to_owned(),
            other => panic!("expected a named setting, got {other:?}"),
        }
    };
    let q = TailsConfig::quick;
    assert_eq!(name(TailsConfig { runs: 0, ..q() }), "runs");
    assert_eq!(name(TailsConfig { budgets: vec![], ..q() }), "budgets");
    assert_eq!(name(TailsConfig { budgets: vec![50, 50], ..q() }), "budgets");
    assert_eq!(name(TailsConfig { budgets: vec![3, 50], ..q() }), "budgets");
    assert_eq!(name(TailsConfig { family: vec!["family-m5-n1-valley".into()], ..q() }), "family");
    assert_eq!(name(TailsConfig { rigid: vec!["3d".into()], ..q() }), "rigid");
    assert_eq!(name(TailsConfig { rigid: vec![], family: vec![], ..q() }), "rigid");
    assert_eq!(name(TailsConfig { learners: vec![], ..q() }), "learners");
    assert_eq!(name(TailsConfig { seed_ramps: vec![99.0], ..q() }), "seed_ramps");
    assert!(run(&TailsConfig { runs: 0, ..small() }).is_err());
    assert!(TailsConfig::full().validate().is_ok() && q().validate().is_ok());
    // A typo in a configuration file is an error, not a default.
    let mut json = serde_json::to_value(q()).unwrap();
    json["budget"] = serde_json::json!([10]);
    assert!(serde_json::from_value::<TailsConfig>(json).is_err());
}

fn tails(out: &Path, extra: &[&str]) -> std::process::Output {
    gfi()
        .args(["tails", "--quick", "--runs", "1", "--config"])
        .arg(quick_family_file())
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// A configuration file of the quick variant without the Table 2 row (fast in debug builds).
fn quick_family_file() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gfi-tails-config-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("quick.json");
    std::fs::write(&f, serde_json::to_string(&small()).unwrap()).unwrap();
    f
}

#[test]
fn gfi_tails_writes_its_results_and_replaces_them_only_with_force() {
    let d = tmp("cli");
    let out = d.join("out");
    let first = tails(&out, &[]);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let report = String::from_utf8_lossy(&first.stdout);
    assert!(report.starts_with("# Tails and asymptotes"), "{report}");
    for f in ["results.json", "report.md", ".gfi-output", "tails_family_m4_n1_valley.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(out.join("worst_family_m4_n2_basins_gfi.gfi").is_file());
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["config"]["runs"], 1);
    let before = std::fs::read(out.join("results.json")).unwrap();
    let again = tails(&out, &[]);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("pass --force to replace it"));
    assert_eq!(std::fs::read(out.join("results.json")).unwrap(), before);
    let forced = tails(&out, &["--force", "--seed", "2"]);
    assert!(forced.status.success(), "{}", String::from_utf8_lossy(&forced.stderr));
    assert_ne!(std::fs::read(out.join("results.json")).unwrap(), before);
    // A directory gfi did not write is never written into.
    let foreign = d.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), b"mine").unwrap();
    let o = tails(&foreign, &["--force"]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_dir(&foreign).unwrap().count(), 1);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn gfi_tails_checks_its_settings_before_it_creates_anything() {
    let d = tmp("nothing");
    let nested = d.join("a/b");
    for args in
        [vec!["tails", "--runs", "0", "--out"], vec!["tails", "--quick", "--runs", "0", "--out"]]
    {
        let out = gfi().args(&args).arg(&nested).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("runs"), "{args:?}");
        assert!(!d.exists(), "{args:?} created {}", d.display());
    }
    let out = gfi().args(["tails", "--runs", "-1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // --print-config prints the configuration the flags give, and runs nothing.
    let out = gfi().args(["tails", "--quick", "--runs", "7", "--print-config"]).output().unwrap();
    assert!(out.status.success());
    let cfg: TailsConfig = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(cfg, TailsConfig { runs: 7, ..TailsConfig::quick() });
    // --quick with --config: the file's settings at the quick counts.
    let file = d.with_extension("json");
    let mut full = TailsConfig::full();
    full.master_seed = 7;
    std::fs::write(&file, serde_json::to_string(&full).unwrap()).unwrap();
    let out = gfi().args(["tails", "--quick", "--print-config", "--config"]).arg(&file).output();
    let cfg: TailsConfig = serde_json::from_slice(&out.unwrap().stdout).unwrap();
    let q = TailsConfig::quick();
    assert_eq!((cfg.runs, &cfg.budgets, cfg.master_seed), (q.runs, &q.budgets, 7));
    assert_eq!(cfg.family, full.family);
    std::fs::remove_file(&file).unwrap();
}

#[test]
fn gfi_tails_does_not_panic_on_a_closed_pipe_or_a_full_device() {
    let d = tmp("faults");
    let full = || std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    for (i, fault) in ["closed pipe", "full stdout", "full stderr"].into_iter().enumerate() {
        let mut c = gfi();
        c.args(["tails", "--quick", "--runs", "1", "--config"])
            .arg(quick_family_file())
            .arg("--out")
            .arg(d.join(i.to_string()))
            .stdin(Stdio::null());
        match i {
            0 => {
                let (reader, writer) = std::io::pipe().unwrap();
                drop(reader);
                c.stdout(writer).stderr(Stdio::piped());
            }
            1 => {
                c.stdout(full()).stderr(Stdio::piped());
            }
            _ => {
                c.stdout(Stdio::null()).stderr(full());
            }
        }
        let out = c.spawn().unwrap().wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{fault}: {err}");
        match i {
            0 => assert_eq!(out.status.code(), Some(141), "{fault}: {err}"),
            1 => {
                assert_eq!(out.status.code(), Some(1), "{fault}");
                assert!(err.contains("error: cannot write to standard output"), "{err}");
            }
            _ => assert!(matches!(out.status.code(), Some(0 | 1)), "{fault}"),
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}
