//! Table 2 runs: bit-identical at any thread count, and the ordering the paper reports on a
//! small configuration.

use gfi_experiments::table2::{Table2Config, catch_up_grid, run};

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
        let best = r.gfi.mean.min(r.gfi_are.mean);
        assert!(r.opt < best, "{}: Opt {} vs GFI {best}", r.task, r.opt);
        assert!(best < r.rfi.mean, "{}: GFI {best} vs RFI {}", r.task, r.rfi.mean);
        assert_eq!(r.runs_gfi.len(), 2);
        assert_eq!(r.runs_rfi[0].curve.last().unwrap().0, 2000);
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
