//! Table 2 runs: bit-identical at any thread count, and the ordering the paper reports on a
//! small configuration.

use gfi_experiments::table2::{Learners, Table2Config, catch_up_grid, run};

fn small() -> Table2Config {
    Table2Config { runs: 2, catch_up_max: 2000, ..Table2Config::full() }
}

fn in_pool(threads: usize, cfg: &Table2Config) -> String {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
    let t = pool.install(|| run(cfg)).expect("run");
    serde_json::to_string(&t).expect("json")
}

#[test]
fn one_thread_and_two_threads_give_identical_bits() {
    let cfg = small();
    assert_eq!(in_pool(1, &cfg), in_pool(2, &cfg));
}

#[test]
fn guided_fill_in_beats_random_fill_in_on_every_row() {
    let t = run(&small()).unwrap();
    assert_eq!(t.rows.len(), 4);
    for r in &t.rows {
        for sc in [&r.best_entry, &r.bracketing] {
            let c = &sc.cells;
            let best = c.gfi_paper_best().mean;
            assert!(r.opt < best, "{}: Opt {} vs GFI {best}", r.task, r.opt);
            assert!(best < c.rfi.mean, "{}: GFI {best} vs RFI {}", r.task, c.rfi.mean);
            assert!(r.opt < c.gfi_ours.mean && c.gfi_ours.mean < c.rfi.mean, "{}", r.task);
        }
        assert_eq!(r.runs_of(Learners::GfiPaper).len(), 2);
        assert_eq!(r.runs_of(Learners::Rfi)[0].curve.last().unwrap().0, 2000);
        // The bracketing lookup answers most goals with a bracket on every row.
        let b = &r.runs_of(Learners::GfiOurs)[0].bracketed;
        assert!(
            b.bracketed * 2 > r.grid_size,
            "{}: {} of {} bracketed",
            r.task,
            b.bracketed,
            r.grid_size
        );
        assert_eq!(b.failures, 0);
    }
    assert_eq!(t.rows[3].grid_size, 338);
}

#[test]
fn catch_up_grid_is_logarithmic() {
    assert_eq!(
        catch_up_grid(200, 200_000),
        vec![200, 500, 1000, 2000, 5000, 10_000, 20_000, 50_000, 100_000, 200_000]
    );
    assert!(Table2Config { runs: 0, ..Table2Config::quick() }.runs == 0);
    assert!(run(&Table2Config { runs: 0, ..Table2Config::quick() }).is_err());
}

#[test]
fn outputs_include_json_report_and_figures() {
    let t = run(&small()).unwrap();
    let dir = std::env::temp_dir().join(format!("gfi-outputs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    gfi_experiments::report::write_outputs(&t, &dir, "test", 1.0).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        md.contains("| 1d 2.5k |")
            && md.contains("The paper's Table 2")
            && md.contains("Master seed 1994")
    );
    for stem in ["learning_1d_2_5k", "learning_2d_2_5_1_2k", "effort_1d_10k", "profiles_1d_5k"] {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{stem}.svg");
    }
    // The learned 1-d table has an answer for every goal of the grid.
    assert_eq!(t.rows[0].runs_of(Learners::GfiOurs)[0].answers.len(), 101);
    // The 2-d teacher seeds land where they were aimed: 40 %, 20 % and 80 % of 1200 mm.
    for (landing, want) in t.rows[3].seed_landings.iter().zip([480.0, 240.0, 960.0]) {
        assert!((landing[1] - want).abs() < 1e-6, "{landing:?} vs {want}");
    }
    assert_eq!(t.rows[0].opt_curve.len(), 101);
    std::fs::remove_dir_all(&dir).unwrap();
}
