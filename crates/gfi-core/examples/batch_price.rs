//! The price of batching: our GFI on the rigid throwers' Table 2 rows with k proposals in
//! flight (k = 1, 2, 4, 8, 16), as k workers would run them. After the three teacher seeds the
//! learner is asked for k proposals ([`Learner::propose_batch`]); each answer is told back and
//! one new proposal asked for at once, so k stay pending until the budget of 200 tries is
//! spent. The answered proposal is the oldest (`oldest`, every worker equally fast) or one drawn
//! from a seeded stream among the pending (`random`, workers of random speed). Reported: the
//! mean best-entry performance over the evaluation grid (101 goals in 1-d, 26 × 13 in 2-d)
//! as × Opt at 200 tries with its excess over k = 1 on the same streams (± the standard error
//! of the paired differences), and the excess at 50, 100 and 200 tries. The streams
//! are Table 2's for our GFI (`gfi-experiments`' `stream_of(row, GfiOurs, run)`), so k = 1
//! over 20 runs is Table 2's column of ours, and Opt is `docs/reproduction.md`'s.
//!
//! ```text
//! cargo run --release -p gfi-core --example batch_price -- [runs] [threads] [paper]
//! ```
//!
//! (default 20 runs on 2 threads; `paper` measures `GfiConfig::paper()` instead of ours.) The
//! numbers do not depend on the thread count.
#![allow(clippy::print_stdout)]

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use gfi_core::rng::{stream, uniform01};
use gfi_core::{
    GfiConfig, GfiError, Learner, LearnerConfig, Method, Penalty, Plant, Region, query,
};
use thrower_rigid::{RigidConfig, STEPS, Thrower1d, Thrower2d};

/// Batch sizes measured.
const KS: [usize; 5] = [1, 2, 4, 8, 16];
/// Tries per run, the teacher seeds included (Table 2's 200).
const TRIES: u64 = 200;
/// Learning-curve checkpoints (tries).
const CHECKPOINTS: [u64; 3] = [50, 100, 200];
/// Table 2's master seed.
const MASTER_SEED: u64 = 1994;

/// Which pending proposal is answered next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Order {
    /// The oldest: k equally fast workers.
    Oldest,
    /// One drawn uniformly among the pending from a seeded stream: workers of random speed.
    Random,
}

/// One Table 2 row: its plant, region, grid, teacher seeds and Opt.
struct Row<const N: usize, const M: usize, P> {
    label: &'static str,
    index: u64,
    plant: P,
    region: Region,
    grid: Vec<[f64; N]>,
    seeds: Vec<[f64; M]>,
    opt: f64,
}

/// The shoulder ramps v_k = c·k/6 of Table 2's teacher seeds (c = −1, −1.5, −2 rad/s), the
/// waist at rest when `waist` (then the shoulder follows the waist's six setpoints).
fn ramps<const M: usize>(waist: bool) -> Vec<[f64; M]> {
    [-1.0, -1.5, -2.0]
        .iter()
        .map(|&c| {
            let mut a = [0.0; M];
            let off = if waist { STEPS } else { 0 };
            for k in 0..STEPS {
                a[off + k] = c * (k + 1) as f64 / STEPS as f64;
            }
            a
        })
        .collect()
}

/// Table 2's 2-d teacher seeds: each ramp with the waist ramp that lands it at 40 %, 20 % and
/// 80 % of the region's 1200 mm lateral extent (scan, then bisection, as `gfi-experiments`
/// builds them).
fn seeds_2d(plant: &Thrower2d) -> Vec<[f64; 18]> {
    let mut seeds = ramps::<18>(true);
    let v_max = plant.config().v_max;
    for (seed, fraction) in seeds.iter_mut().zip([0.4, 0.2, 0.8]) {
        let target = fraction * 1200.0;
        let lands = |w: f64, s: &mut [f64; 18]| {
            for k in 0..STEPS {
                s[k] = w * (k + 1) as f64 / STEPS as f64;
            }
            plant.throw(s).expect("the teacher seeds are valid throws").landing_mm[1]
        };
        let scan = v_max / 128.0;
        let mut hi = scan;
        while lands(hi, seed) < target {
            hi += scan;
            assert!(hi <= v_max, "no waist ramp reaches {target} mm");
        }
        let mut lo = hi - scan;
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if lands(mid, seed) < target { lo = mid } else { hi = mid }
        }
        lands(hi, seed);
    }
    seeds
}

/// One run: performance (× Opt) at each checkpoint with k proposals in flight.
fn run<const N: usize, const M: usize, P: Plant<N, M> + Clone>(
    row: &Row<N, M, P>,
    gfi: &GfiConfig,
    run: u64,
    k: usize,
    order: Order,
) -> Result<Vec<f64>, GfiError> {
    let stream_index = (row.index << 40) | (4 << 32) | run;
    let mut lc = LearnerConfig::new(Method::Gfi(gfi.clone()), row.region.clone(), MASTER_SEED);
    lc.stream_index = stream_index;
    let mut plant = row.plant.clone();
    let mut l = Learner::<N, M>::new(lc, plant.bounds())?;
    l.seed(&mut plant, &row.seeds)?;
    let mut answers = stream(MASTER_SEED, "batch-answers", stream_index);
    let penalty = Penalty::default();
    let mut curve = Vec::with_capacity(CHECKPOINTS.len());
    while l.iteration() < TRIES {
        let in_flight = l.iteration() + l.pending_count() as u64;
        let want = (k as u64).min(TRIES - l.iteration()) as usize;
        if l.pending_count() < want && in_flight < TRIES {
            l.propose_batch(&plant, want - l.pending_count())?;
        }
        let pending = l.pending_proposals();
        let i = match order {
            Order::Oldest => 0,
            Order::Random => {
                ((uniform01(&mut answers) * pending.len() as f64) as usize).min(pending.len() - 1)
            }
        };
        let p = pending[i];
        l.record(p.id, plant.execute(&p.action))?;
        if CHECKPOINTS.contains(&l.iteration()) {
            curve.push(query::performance(l.table(), &row.grid, &penalty)?.penalty / row.opt);
        }
    }
    Ok(curve)
}

/// Performance curves: `[order][k][run][checkpoint]`.
type Curves = Vec<Vec<Vec<Vec<f64>>>>;

/// Every run's curve for every k and order.
fn measure<const N: usize, const M: usize, P: Plant<N, M> + Clone + Sync>(
    row: &Row<N, M, P>,
    gfi: &GfiConfig,
    runs: u64,
    threads: usize,
) -> Curves {
    let orders = [Order::Oldest, Order::Random];
    let jobs: Vec<(usize, usize, u64)> = (0..orders.len())
        .flat_map(|o| (0..KS.len()).flat_map(move |k| (0..runs).map(move |r| (o, k, r))))
        .collect();
    let next = AtomicUsize::new(0);
    let results = Mutex::new(vec![Vec::new(); jobs.len()]);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(o, k, r)) = jobs.get(j) else { break };
                    let curve = run(row, gfi, r, KS[k], orders[o])
                        .unwrap_or_else(|e| panic!("{} k = {} run {r}: {e}", row.label, KS[k]));
                    results.lock().expect("no worker panicked")[j] = curve;
                }
            });
        }
    });
    let results = results.into_inner().expect("no worker panicked");
    let runs = runs as usize;
    (0..orders.len())
        .map(|o| {
            (0..KS.len()).map(|k| results[(o * KS.len() + k) * runs..][..runs].to_vec()).collect()
        })
        .collect()
}

/// Mean of column `c` over the runs.
fn mean(runs: &[Vec<f64>], c: usize) -> f64 {
    runs.iter().map(|r| r[c]).sum::<f64>() / runs.len() as f64
}

/// The excess of `runs` over `base` (same streams) at checkpoint `c` in per cent of the
/// base's mean, and its standard error from the paired differences.
fn excess(runs: &[Vec<f64>], base: &[Vec<f64>], c: usize) -> (f64, f64) {
    let n = runs.len() as f64;
    let d: Vec<f64> = runs.iter().zip(base).map(|(r, b)| r[c] - b[c]).collect();
    let md = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - md) * (x - md)).sum::<f64>() / (n - 1.0).max(1.0);
    let b = mean(base, c);
    (100.0 * md / b, 100.0 * (var / n).sqrt() / b)
}

/// The two tables: × Opt at the budget with the excess over k = 1 (both orders), and the
/// learning curve's excess at every checkpoint (oldest answered first).
fn report(rows: &[(&str, Curves)]) {
    let ks: Vec<String> = KS.iter().map(|k| format!("k = {k}")).collect();
    let last = CHECKPOINTS.len() - 1;
    println!(
        "\n× Opt at {TRIES} tries (excess over k = 1 on the same streams ± its standard error)\n"
    );
    println!("| task | answered | {} |", ks.join(" | "));
    println!("|---|---|{}", "---|".repeat(KS.len()));
    for (label, curves) in rows {
        for (o, name) in ["oldest", "random"].iter().enumerate() {
            let base = &curves[o][0];
            let cells: Vec<String> = (0..KS.len())
                .map(|k| {
                    let m = mean(&curves[o][k], last);
                    if k == 0 {
                        return format!("{m:.2}");
                    }
                    let (e, se) = excess(&curves[o][k], base, last);
                    format!("{m:.2} ({e:+.1} ± {se:.1} %)")
                })
                .collect();
            println!("| {label} | {name} | {} |", cells.join(" | "));
        }
    }
    let at: Vec<String> = CHECKPOINTS.iter().map(|c| c.to_string()).collect();
    println!(
        "\nExcess over k = 1 at {} tries (%, oldest answered first; k = 1: × Opt)\n",
        at.join(" / ")
    );
    println!("| task | {} |", ks.join(" | "));
    println!("|---|{}", "---|".repeat(KS.len()));
    for (label, curves) in rows {
        let base = &curves[0][0];
        let cells: Vec<String> = (0..KS.len())
            .map(|k| {
                let x: Vec<String> = (0..CHECKPOINTS.len())
                    .map(|c| {
                        if k == 0 {
                            format!("{:.2}", mean(base, c))
                        } else {
                            format!("{:+.0}", excess(&curves[0][k], base, c).0)
                        }
                    })
                    .collect();
                x.join(" / ")
            })
            .collect();
        println!("| {label} | {} |", cells.join(" | "));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let paper = args.get(3).map(String::as_str) == Some("paper");
    let gfi = if paper { GfiConfig::paper() } else { GfiConfig::default() };
    let t1 = Thrower1d::new(RigidConfig::default()).expect("the default thrower");
    let t2 = Thrower2d::new(RigidConfig::default()).expect("the default thrower");
    println!(
        "GFI {}, {runs} runs per cell, {TRIES} tries, best-entry performance",
        if paper { "paper" } else { "ours" }
    );
    let mut rows = Vec::new();
    for (index, (label, range, opt)) in
        [("1d 2.5k", 2500.0, 35.5), ("1d 5k", 5000.0, 159.5), ("1d 10k", 10000.0, 423.5)]
            .into_iter()
            .enumerate()
    {
        let region = Region::new(vec![0.0], vec![range]);
        let row = Row {
            label,
            index: index as u64,
            plant: t1.clone(),
            grid: query::grid(&region, [101]).expect("a valid grid"),
            region,
            seeds: ramps::<12>(false),
            opt,
        };
        rows.push((label, measure(&row, &gfi, runs, threads)));
    }
    let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
    let row = Row {
        label: "2d 2.5,1.2k",
        index: 3,
        seeds: seeds_2d(&t2),
        plant: t2,
        grid: query::grid(&region, [26, 13]).expect("a valid grid"),
        region,
        opt: 50.3,
    };
    rows.push((row.label, measure(&row, &gfi, runs, threads)));
    report(&rows);
}
