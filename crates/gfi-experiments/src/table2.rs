//! The paper's Table 2: the rigid throwers' optimum, GFI (with and without Automatic Range
//! Expansion), random fill-in and Moore's learner after 200 tries, and the tries random fill-in
//! needs to catch up with GFI — each cell the mean over many seeds with its spread.
//!
//! Every run is a pure function of (master seed, row, method, run index), so the table is
//! bit-identical at any thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use gfi_core::{
    ActionBounds, GfiConfig, GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Penalty,
    Plant, Region, RfiConfig, query,
};
use thrower_rigid::optimum::{OptimumConfig, optimum_curve};
use thrower_rigid::{RigidConfig, STEPS, Thrower1d, Thrower2d};

use crate::error::ExperimentError;

/// The paper's Table 2, for the report's side-by-side columns.
pub const PAPER: [PaperRow; 4] = [
    PaperRow { task: "1d 2.5k", opt: 24.4, gfi: 55.0, rfi: 267.6, catch_up: "over 100k" },
    PaperRow { task: "1d 5k", opt: 164.6, gfi: 254.4, rfi: 817.7, catch_up: "10k" },
    PaperRow { task: "1d 10k", opt: 467.1, gfi: 1072.3, rfi: 2443.8, catch_up: "10k" },
    PaperRow { task: "2d 2.5,1.2k", opt: 39.2, gfi: 155.5, rfi: 1246.9, catch_up: "over 100k" },
];

/// One row of the paper's table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperRow {
    /// Task label.
    pub task: &'static str,
    /// Opt. value.
    pub opt: f64,
    /// GFI after 200 tries.
    pub gfi: f64,
    /// RFI after 200 tries.
    pub rfi: f64,
    /// RFI tries to catch up.
    pub catch_up: &'static str,
}

/// Everything a Table 2 run depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2Config {
    /// Master seed.
    pub master_seed: u64,
    /// Independent runs per cell.
    pub runs: usize,
    /// Executions per learner, seeds included (the paper's 200).
    pub tries: u64,
    /// Largest RFI run for the catch-up search (200 000 in the full run).
    pub catch_up_max: u64,
    /// Scale on the probability-of-success spread (the spec's lever; 1 = median sensitivity).
    pub spread_scale: f64,
    /// ARE step as a fraction of the range.
    pub are_step_fraction: f64,
    /// Local modifications per iteration.
    pub local_candidates: usize,
    /// Combination candidates per iteration.
    pub combination_candidates: usize,
    /// RFI box for shoulder and elbow (rad/s): [lo, hi].
    pub rfi_arm_box: [f64; 2],
    /// RFI box for the waist (rad/s).
    pub rfi_waist_box: [f64; 2],
    /// Teacher seeds: shoulder ramps v_k = c·k/6 for these c (rad/s).
    pub seed_ramps: Vec<f64>,
    /// The seeds' elbow ramp as a multiple of the shoulder ramp (0: shoulder only, the spec's
    /// default; the spec's second prototype found 0.5 a large lever at 5k).
    pub seed_elbow_ratio: f64,
    /// Learning-curve checkpoints (executions).
    pub checkpoints: Vec<u64>,
}

impl Table2Config {
    /// The full run: 20 runs per cell, RFI catch-up up to 200k tries.
    pub fn full() -> Self {
        Self {
            master_seed: 1994,
            runs: 20,
            tries: 200,
            catch_up_max: 200_000,
            spread_scale: 1.0,
            are_step_fraction: 0.05,
            local_candidates: 5,
            combination_candidates: 5,
            rfi_arm_box: [0.0, 3.0],
            rfi_waist_box: [0.0, 1.0],
            seed_ramps: vec![-1.0, -1.5, -2.0],
            seed_elbow_ratio: 0.0,
            checkpoints: vec![10, 20, 50, 100, 200],
        }
    }

    /// The quick variant for CI and regression: 4 runs per cell, catch-up up to 20k.
    pub fn quick() -> Self {
        Self { runs: 4, catch_up_max: 20_000, ..Self::full() }
    }

    /// Checks every setting, including the learner configurations the runs will build (so
    /// that a bad setting fails before anything is written or learned).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad =
            |name: &'static str, value: f64| Err(ExperimentError::InvalidConfig { name, value });
        if self.runs == 0 {
            return bad("runs", 0.0);
        }
        if self.runs > 1 << 20 {
            return bad("runs", self.runs as f64);
        }
        if self.catch_up_max > gfi_core::limits::MAX_ENTRIES as u64 {
            return bad("catch_up_max", self.catch_up_max as f64);
        }
        // The teacher seeds must be valid actions: every setpoint within ±v_max.
        let v_max = RigidConfig::default().v_max;
        if !self.seed_elbow_ratio.is_finite() {
            return bad("seed_elbow_ratio", self.seed_elbow_ratio);
        }
        let widest = self.seed_elbow_ratio.abs().max(1.0);
        if let Some(&c) =
            self.seed_ramps.iter().find(|c| !(c.is_finite() && c.abs() * widest <= v_max))
        {
            return bad("seed_ramps", c);
        }
        for (n, m, waist, region) in [
            (1, 12, false, Region::new(vec![0.0], vec![2500.0])),
            (2, 18, true, Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0])),
        ] {
            let mut gfi = LearnerConfig::new(Method::Gfi(gfi_config(self)), region.clone(), 0);
            gfi.validate(n, m)?;
            gfi.goal =
                GoalChoice::RangeExpansion { axis: 0, step_fraction: self.are_step_fraction };
            gfi.validate(n, m)?;
            let rfi = if waist { rfi_box::<18>(self, true)? } else { rfi_box::<12>(self, false)? };
            LearnerConfig::new(Method::Rfi(RfiConfig { sampling: rfi }), region, 0)
                .validate(n, m)?;
        }
        if self.tries < self.seed_ramps.len() as u64 + 1 {
            return bad("tries", self.tries as f64);
        }
        if self.catch_up_max < self.tries {
            return bad("catch_up_max", self.catch_up_max as f64);
        }
        Ok(())
    }
}

/// Mean and spread of one cell over its runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Mean.
    pub mean: f64,
    /// Lower quartile.
    pub q25: f64,
    /// Median.
    pub median: f64,
    /// Upper quartile.
    pub q75: f64,
}

impl Cell {
    /// Summary of `values` (quartiles by linear interpolation).
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            if v.is_empty() {
                return f64::NAN;
            }
            let x = p * (v.len() - 1) as f64;
            let (i, f) = (x.floor() as usize, x - x.floor());
            if i + 1 < v.len() { v[i] * (1.0 - f) + v[i + 1] * f } else { v[i] }
        };
        let mean = if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        Self { mean, q25: q(0.25), median: q(0.5), q75: q(0.75) }
    }
}

/// The best table entry for one goal of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Answer {
    /// The goal (mm).
    pub goal: Vec<f64>,
    /// The entry's effort.
    pub effort: f64,
    /// Its landing error (mm).
    pub error: f64,
}

/// One learner run: performance at each checkpoint, and its parts at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// The run's stream index.
    pub stream: u64,
    /// (executions, performance) at each checkpoint.
    pub curve: Vec<(u64, f64)>,
    /// Final performance, error and effort parts.
    pub performance: gfi_core::Performance,
    /// For the first run of each guided method: the best entry for every goal of the grid.
    pub answers: Vec<Answer>,
    /// For the first run of each guided method: the best entry's action for goals at 25, 50, 75
    /// and 100 % of the first task dimension's range.
    pub profiles: Vec<(f64, Vec<f64>)>,
}

/// One row of our table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Task label.
    pub task: String,
    /// Opt. value over the evaluation grid.
    pub opt: f64,
    /// The per-goal optimum effort over the grid.
    pub opt_curve: OptCurve,
    /// Goals of the grid.
    pub grid_size: usize,
    /// GFI (uniform goals) after `tries`.
    pub gfi: Cell,
    /// GFI with Automatic Range Expansion.
    pub gfi_are: Cell,
    /// RFI after `tries`.
    pub rfi: Cell,
    /// Moore's learner after `tries`.
    pub moore: Cell,
    /// Mean RFI performance at each catch-up checkpoint (total executions).
    pub rfi_curve: Vec<(u64, f64)>,
    /// Additional RFI tries needed to equal the better GFI variant, or `None` (over the max).
    pub catch_up: Option<u64>,
    /// Raw runs.
    pub runs_gfi: Vec<Run>,
    /// Raw runs.
    pub runs_gfi_are: Vec<Run>,
    /// Raw runs.
    pub runs_rfi: Vec<Run>,
    /// Raw runs.
    pub runs_moore: Vec<Run>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2 {
    /// The configuration.
    pub config: Table2Config,
    /// The four rows.
    pub rows: Vec<Row>,
}

#[derive(Clone, Copy)]
enum Which {
    Gfi,
    GfiAre,
    Moore,
    Rfi,
}

/// The log grid of catch-up checkpoints up to `max`.
pub fn catch_up_grid(tries: u64, max: u64) -> Vec<u64> {
    let mut out = vec![tries];
    let mut base = 100u64;
    while base <= max {
        for m in [2, 5, 10] {
            let n = base * m;
            if n > tries && n <= max && !out.contains(&n) {
                out.push(n);
            }
        }
        base *= 10;
    }
    out.sort_unstable();
    out
}

/// The teacher seeds: shoulder ramps v_k = c·k/6, elbow ramps `elbow_ratio` times those (the
/// waist, if any, at rest).
pub(crate) fn ramps<const A: usize>(c: &[f64], elbow_ratio: f64, waist: bool) -> Vec<[f64; A]> {
    c.iter()
        .map(|&c| {
            let mut a = [0.0; A];
            let off = if waist { STEPS } else { 0 };
            for k in 0..STEPS {
                let v = c * (k + 1) as f64 / STEPS as f64;
                a[off + k] = v;
                a[off + STEPS + k] = elbow_ratio * v;
            }
            a
        })
        .collect()
}

/// The RFI sampling box.
pub(crate) fn rfi_box<const A: usize>(
    cfg: &Table2Config,
    waist: bool,
) -> Result<ActionBounds, ExperimentError> {
    let mut lower = vec![cfg.rfi_arm_box[0]; A];
    let mut upper = vec![cfg.rfi_arm_box[1]; A];
    if waist {
        for k in 0..STEPS {
            lower[k] = cfg.rfi_waist_box[0];
            upper[k] = cfg.rfi_waist_box[1];
        }
    }
    Ok(ActionBounds::new(lower, upper)?)
}

/// The GFI configuration of a Table 2 run.
pub(crate) fn gfi_config(cfg: &Table2Config) -> GfiConfig {
    GfiConfig {
        local_candidates: cfg.local_candidates,
        combination_candidates: cfg.combination_candidates,
        screen: gfi_core::ScreenConfig { spread_scale: cfg.spread_scale, ..Default::default() },
        ..GfiConfig::default()
    }
}

#[allow(clippy::too_many_arguments)]
fn run_one<const N: usize, const A: usize, P: Plant<N, A> + Clone>(
    plant: &P,
    which: Which,
    cfg: &Table2Config,
    region: &Region,
    grid: &[[f64; N]],
    stream: u64,
    checkpoints: &[u64],
    waist: bool,
    first: bool,
) -> Result<Run, ExperimentError> {
    let mut p = plant.clone();
    let method = match which {
        Which::Gfi | Which::GfiAre => Method::Gfi(gfi_config(cfg)),
        Which::Moore => Method::Moore(MooreConfig::default()),
        Which::Rfi => Method::Rfi(RfiConfig { sampling: rfi_box::<A>(cfg, waist)? }),
    };
    let mut lc = LearnerConfig::new(method, region.clone(), cfg.master_seed);
    lc.stream_index = stream;
    if let Which::GfiAre = which {
        lc.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: cfg.are_step_fraction };
    }
    let mut l = Learner::<N, A>::new(lc, p.bounds())?;
    l.seed(&mut p, &ramps::<A>(&cfg.seed_ramps, cfg.seed_elbow_ratio, waist))?;
    let penalty = Penalty::default();
    let mut curve = Vec::with_capacity(checkpoints.len());
    for &c in checkpoints {
        if c > l.iteration() {
            l.run(&mut p, c - l.iteration())?;
        }
        curve.push((c, query::performance(l.table(), grid, &penalty)?.penalty));
    }
    let performance = query::performance(l.table(), grid, &penalty)?;
    let guided = matches!(which, Which::Gfi | Which::GfiAre);
    let (mut answers, mut profiles) = (Vec::new(), Vec::new());
    if first && guided {
        for g in grid {
            let b = query::best_entry(l.table(), g, &penalty)?;
            answers.push(Answer {
                goal: g.to_vec(),
                effort: l.table().entries()[b.index].effort,
                error: b.error,
            });
        }
        for f in [0.25, 0.5, 0.75, 1.0] {
            let mut g = [0.0; N];
            g[0] = region.lower[0] + f * (region.upper[0] - region.lower[0]);
            let b = query::best_entry(l.table(), &g, &penalty)?;
            profiles.push((g[0], l.table().entries()[b.index].action.to_vec()));
        }
    }
    Ok(Run { stream, curve, performance, answers, profiles })
}

fn stream_of(row: usize, which: Which, run: usize) -> u64 {
    let w = match which {
        Which::Gfi => 0,
        Which::GfiAre => 1,
        Which::Moore => 2,
        Which::Rfi => 3,
    };
    ((row as u64) << 40) | (w << 32) | run as u64
}

#[allow(clippy::too_many_arguments)]
fn row<const N: usize, const A: usize, P: Plant<N, A> + Clone + Sync>(
    index: usize,
    task: &str,
    plant: &P,
    region: Region,
    grid: Vec<[f64; N]>,
    (opt, opt_curve): (f64, OptCurve),
    cfg: &Table2Config,
    waist: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<Row, ExperimentError> {
    let mut checkpoints: Vec<u64> =
        cfg.checkpoints.iter().copied().filter(|&c| c <= cfg.tries).collect();
    if checkpoints.last() != Some(&cfg.tries) {
        checkpoints.push(cfg.tries);
    }
    let catch = catch_up_grid(cfg.tries, cfg.catch_up_max);
    let mut rfi_checks = checkpoints.clone();
    for c in &catch {
        if !rfi_checks.contains(c) {
            rfi_checks.push(*c);
        }
    }
    rfi_checks.sort_unstable();
    let jobs: Vec<(Which, usize)> = [Which::Gfi, Which::GfiAre, Which::Moore, Which::Rfi]
        .into_iter()
        .flat_map(|w| (0..cfg.runs).map(move |r| (w, r)))
        .collect();
    let runs: Vec<Result<Run, ExperimentError>> = jobs
        .par_iter()
        .map(|&(w, r)| {
            let checks = if let Which::Rfi = w { &rfi_checks } else { &checkpoints };
            let out = run_one::<N, A, P>(
                plant,
                w,
                cfg,
                &region,
                &grid,
                stream_of(index, w, r),
                checks,
                waist,
                r == 0,
            );
            progress();
            out
        })
        .collect();
    let runs: Vec<Run> = runs.into_iter().collect::<Result<_, _>>()?;
    let n = cfg.runs;
    let (g, rest) = runs.split_at(n);
    let (ga, rest) = rest.split_at(n);
    let (mo, rf) = rest.split_at(n);
    let at = |runs: &[Run], c: u64| -> Vec<f64> {
        runs.iter().filter_map(|r| r.curve.iter().find(|(k, _)| *k == c).map(|(_, v)| *v)).collect()
    };
    let final_of = |runs: &[Run]| Cell::of(&at(runs, cfg.tries));
    let (gfi, gfi_are) = (final_of(g), final_of(ga));
    let target = gfi.mean.min(gfi_are.mean);
    let rfi_curve: Vec<(u64, f64)> =
        catch.iter().map(|&c| (c, Cell::of(&at(rf, c)).mean)).collect();
    let catch_up = rfi_curve.iter().find(|(_, m)| *m <= target).map(|(c, _)| c - cfg.tries);
    Ok(Row {
        task: task.to_owned(),
        opt,
        opt_curve,
        grid_size: grid.len(),
        gfi,
        gfi_are,
        rfi: final_of(rf),
        moore: final_of(mo),
        rfi_curve,
        catch_up,
        runs_gfi: g.to_vec(),
        runs_gfi_are: ga.to_vec(),
        runs_rfi: rf.to_vec(),
        runs_moore: mo.to_vec(),
    })
}

/// Per-goal optimum efforts: (goal, effort).
type OptCurve = Vec<(Vec<f64>, f64)>;

/// The Opt. value over `grid` and the per-goal optima.
fn mean_opt<const N: usize, const A: usize, T: thrower_rigid::optimum::Differentiable<N, A>>(
    t: &T,
    grid: &[[f64; N]],
) -> Result<(f64, OptCurve), ExperimentError> {
    let sols = optimum_curve(t, grid, &[], &OptimumConfig::default())?;
    let found: Vec<f64> = sols.iter().flatten().map(|s| s.effort).collect();
    if found.len() != grid.len() {
        return Err(ExperimentError::InvalidConfig {
            name: "unreachable goals in grid",
            value: (grid.len() - found.len()) as f64,
        });
    }
    let curve = grid.iter().zip(&found).map(|(g, e)| (g.to_vec(), *e)).collect();
    Ok((found.iter().sum::<f64>() / found.len() as f64, curve))
}

/// Number of learner runs [`run`] performs (for a progress bar).
pub fn job_count(cfg: &Table2Config) -> u64 {
    4 * 4 * cfg.runs as u64
}

/// Runs the four rows.
pub fn run(cfg: &Table2Config) -> Result<Table2, ExperimentError> {
    run_with_progress(cfg, &|| {})
}

/// Runs the four rows, calling `progress` after each of the [`job_count`] learner runs (from
/// worker threads, in any order; the results do not depend on it).
pub fn run_with_progress(
    cfg: &Table2Config,
    progress: &(dyn Fn() + Sync),
) -> Result<Table2, ExperimentError> {
    cfg.validate()?;
    let t1 = Thrower1d::new(RigidConfig::default())?;
    let t2 = Thrower2d::new(RigidConfig::default())?;
    let ranges = [("1d 2.5k", 2500.0), ("1d 5k", 5000.0), ("1d 10k", 10000.0)];
    // Rows run in parallel too (their runs are already independent); results keep row order.
    let (one_d, two_d) = rayon::join(
        || {
            ranges
                .par_iter()
                .enumerate()
                .map(|(i, &(task, range))| {
                    let region = Region::new(vec![0.0], vec![range]);
                    let grid = query::grid(&region, [101])?;
                    let opt = mean_opt(&t1, &grid)?;
                    row::<1, 12, Thrower1d>(i, task, &t1, region, grid, opt, cfg, false, progress)
                })
                .collect::<Result<Vec<Row>, ExperimentError>>()
        },
        || {
            let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
            let grid = query::grid(&region, [26, 13])?;
            let opt = mean_opt(&t2, &grid)?;
            row::<2, 18, Thrower2d>(3, "2d 2.5,1.2k", &t2, region, grid, opt, cfg, true, progress)
        },
    );
    let mut rows = one_d?;
    rows.push(two_d?);
    Ok(Table2 { config: cfg.clone(), rows })
}
