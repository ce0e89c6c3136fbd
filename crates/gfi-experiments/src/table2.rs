//! The paper's Table 2: the rigid throwers' optimum; GFI as the paper describes it, with and
//! without its Automatic Range Expansion; our GFI; random fill-in and Moore's learner after 200
//! tries; and the tries random fill-in needs to catch up — each cell the mean over many seeds
//! with its spread, scored two ways (best-entry lookup, and bracketing lookup executed on the
//! plant).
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
use crate::stats::Cell;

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
#[serde(deny_unknown_fields)]
pub struct Table2Config {
    /// Master seed.
    pub master_seed: u64,
    /// Independent runs per cell.
    pub runs: usize,
    /// Executions per learner, seeds included (the paper's 200).
    pub tries: u64,
    /// Largest RFI run for the catch-up search (200 000 in the full run).
    pub catch_up_max: u64,
    /// GFI as the paper describes it, with the spec's defaults ([`GfiConfig::paper`]).
    pub gfi_paper: GfiConfig,
    /// Our GFI ([`GfiConfig::default`]).
    pub gfi_ours: GfiConfig,
    /// The paper's Automatic Range Expansion: the frontier's width as a fraction of the range.
    pub are_step_fraction: f64,
    /// RFI box for shoulder and elbow (rad/s): [lo, hi].
    pub rfi_arm_box: [f64; 2],
    /// RFI box for the waist (rad/s).
    pub rfi_waist_box: [f64; 2],
    /// Teacher seeds: shoulder ramps v_k = c·k/6 for these c (rad/s).
    pub seed_ramps: Vec<f64>,
    /// The seeds' elbow ramp as a multiple of the shoulder ramp (0: shoulder only, the spec's
    /// default).
    pub seed_elbow_ratio: f64,
    /// 2-d teacher seeds (ours): each shoulder ramp gets a waist ramp, found by bisection on
    /// the model, that lands it at this fraction of the region's lateral extent (one per
    /// seed; empty: the 1-d seeds on y = 0, the spec's).
    pub seed_lateral_fractions: Vec<f64>,
    /// Lowest-penalty entries a bracketing lookup searches.
    pub bracket_pool: usize,
    /// What the plants tell the learners about effort (for ablations; default: all of it).
    pub plant_effort: PlantEffort,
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
            gfi_paper: GfiConfig::paper(),
            gfi_ours: GfiConfig::default(),
            are_step_fraction: 0.05,
            rfi_arm_box: [0.0, 3.0],
            rfi_waist_box: [0.0, 1.0],
            seed_ramps: vec![-1.0, -1.5, -2.0],
            seed_elbow_ratio: 0.0,
            seed_lateral_fractions: vec![0.4, 0.2, 0.8],
            bracket_pool: 32,
            plant_effort: PlantEffort::Gradient,
            checkpoints: vec![10, 20, 50, 100, 200],
        }
    }

    /// The quick variant for CI and regression: 4 runs per cell, catch-up up to 20k.
    pub fn quick() -> Self {
        Self { runs: 4, catch_up_max: 20_000, ..Self::full() }
    }

    /// Checks every setting, including the learner configurations the runs will build (so
    /// that a bad setting fails before anything is written or learned). Each setting is
    /// checked against its own range before any relation to another, and an error names the
    /// setting that is wrong, why, and the other setting's value where two constrain each
    /// other.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |name: &'static str, value: f64, reason: String| {
            Err(ExperimentError::InvalidConfig { name, value, reason })
        };
        let max_entries = gfi_core::limits::MAX_ENTRIES as u64;
        let max_runs = 1usize << 20;
        if self.runs == 0 || self.runs > max_runs {
            return bad("runs", self.runs as f64, format!("must be from 1 to {max_runs}"));
        }
        // Own ranges first: a `tries` beyond the table's limit is blamed on `tries`, not on
        // the `catch_up_max` it also exceeds.
        let seeds = self.seed_ramps.len() as u64;
        if seeds >= max_entries {
            return bad(
                "seed_ramps",
                seeds as f64,
                format!("the number of ramps must be below the table size limit {max_entries}"),
            );
        }
        if self.tries > max_entries {
            return bad(
                "tries",
                self.tries as f64,
                format!(
                    "must be at most catch_up_max = {} and at most the table size limit \
                     {max_entries}",
                    self.catch_up_max
                ),
            );
        }
        if self.tries < seeds + 1 {
            return bad(
                "tries",
                self.tries as f64,
                format!(
                    "must be at least {}: the {seeds} teacher seeds of seed_ramps count as \
                     tries, and one try must be left to learn",
                    seeds + 1
                ),
            );
        }
        if self.catch_up_max > max_entries {
            return bad(
                "catch_up_max",
                self.catch_up_max as f64,
                format!("must be at most the table size limit {max_entries}"),
            );
        }
        if self.tries > self.catch_up_max {
            return bad(
                "tries",
                self.tries as f64,
                format!(
                    "must be at most catch_up_max = {} (the catch-up search's RFI runs start \
                     at tries)",
                    self.catch_up_max
                ),
            );
        }
        let max_pool = gfi_core::limits::MAX_COMBINATION_POOL;
        if self.bracket_pool == 0 || self.bracket_pool > max_pool {
            return bad(
                "bracket_pool",
                self.bracket_pool as f64,
                format!("must be from 1 to {max_pool}"),
            );
        }
        if !(self.are_step_fraction.is_finite() && self.are_step_fraction > 0.0) {
            return bad(
                "are_step_fraction",
                self.are_step_fraction,
                "must be finite and > 0".into(),
            );
        }
        for (name, [lo, hi]) in
            [("rfi_arm_box", self.rfi_arm_box), ("rfi_waist_box", self.rfi_waist_box)]
        {
            if let Some(&v) = [lo, hi].iter().find(|v| !v.is_finite()) {
                return bad(name, v, "both ends must be finite".into());
            }
            if lo > hi {
                return bad(
                    name,
                    lo,
                    format!("the lower end {lo} must not exceed the upper end {hi}"),
                );
            }
        }
        // The teacher seeds must be valid actions: every setpoint within ±v_max, the
        // shoulder's c · k/6 and the elbow's seed_elbow_ratio times that.
        let v_max = RigidConfig::default().v_max;
        if !self.seed_elbow_ratio.is_finite() {
            return bad("seed_elbow_ratio", self.seed_elbow_ratio, "must be finite".into());
        }
        if let Some(&c) = self.seed_ramps.iter().find(|c| !(c.is_finite() && c.abs() <= v_max)) {
            return bad(
                "seed_ramps",
                c,
                format!("every ramp must be finite and within ±v_max = {v_max} rad/s"),
            );
        }
        let ratio = self.seed_elbow_ratio.abs();
        if ratio > 1.0
            && let Some(&c) = self.seed_ramps.iter().find(|c| c.abs() * ratio > v_max)
        {
            return bad(
                "seed_elbow_ratio",
                self.seed_elbow_ratio,
                format!(
                    "the elbow ramp seed_elbow_ratio × seed_ramps = {} × {c} reaches {} rad/s, \
                     beyond v_max = {v_max} rad/s: |seed_elbow_ratio| must be at most {}",
                    self.seed_elbow_ratio,
                    self.seed_elbow_ratio * c,
                    v_max / c.abs()
                ),
            );
        }
        if let Some(&f) = self
            .seed_lateral_fractions
            .iter()
            .find(|f| !(f.is_finite() && (0.0..=1.0).contains(*f)))
        {
            return bad("seed_lateral_fractions", f, "every fraction must lie in [0, 1]".into());
        }
        if !self.seed_lateral_fractions.is_empty()
            && self.seed_lateral_fractions.len() != self.seed_ramps.len()
        {
            return bad(
                "seed_lateral_fractions",
                self.seed_lateral_fractions.len() as f64,
                format!(
                    "the number of fractions must be 0 or one per ramp of seed_ramps ({})",
                    self.seed_ramps.len()
                ),
            );
        }
        for (n, m, waist, region) in [
            (1, 12, false, Region::new(vec![0.0], vec![2500.0])),
            (2, 18, true, Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0])),
        ] {
            for gfi in [&self.gfi_paper, &self.gfi_ours] {
                let mut c = LearnerConfig::new(Method::Gfi(gfi.clone()), region.clone(), 0);
                c.validate(n, m)?;
                c.goal = GoalChoice::Frontier { axis: 0, step_fraction: self.are_step_fraction };
                c.validate(n, m)?;
            }
            let rfi = if waist { rfi_box::<18>(self, true)? } else { rfi_box::<12>(self, false)? };
            LearnerConfig::new(Method::Rfi(RfiConfig { sampling: rfi }), region, 0)
                .validate(n, m)?;
        }
        Ok(())
    }
}

/// What a plant tells the learner about effort before executing an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlantEffort {
    /// The predicted effort and its analytic gradient (the rigid throwers know both).
    Gradient,
    /// The predicted effort only (the local-linear source takes finite differences).
    Prediction,
    /// Nothing: the screen uses the nearest entry's effort and the local-linear source a
    /// linear fit of the stored efforts.
    None,
}

/// A plant with part of its effort model hidden ([`PlantEffort`]).
#[derive(Debug, Clone)]
pub(crate) struct Masked<P> {
    inner: P,
    effort: PlantEffort,
}

impl<const N: usize, const M: usize, P: Plant<N, M>> Plant<N, M> for Masked<P> {
    fn bounds(&self) -> ActionBounds {
        self.inner.bounds()
    }
    fn execute(&mut self, a: &[f64; M]) -> Result<gfi_core::Outcome<N>, gfi_core::PlantFailure> {
        self.inner.execute(a)
    }
    fn predicted_effort(&self, a: &[f64; M]) -> Option<f64> {
        (self.effort != PlantEffort::None).then(|| self.inner.predicted_effort(a)).flatten()
    }
    fn effort_gradient(&self, a: &[f64; M]) -> Option<[f64; M]> {
        (self.effort == PlantEffort::Gradient).then(|| self.inner.effort_gradient(a)).flatten()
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

/// One learner run: performance at each checkpoint under both scorings, and its parts at the
/// end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// The run's stream index.
    pub stream: u64,
    /// (executions, performance by best-entry lookup) at each checkpoint.
    pub curve: Vec<(u64, f64)>,
    /// (executions, performance by bracketing lookup, executed) at each checkpoint.
    pub curve_bracketed: Vec<(u64, f64)>,
    /// Final performance by best-entry lookup, error and effort parts.
    pub performance: gfi_core::Performance,
    /// Final performance by bracketing lookup, executed on the plant.
    pub bracketed: query::ExecutedPerformance,
    /// For the first run of each guided method: the best entry for every goal of the grid.
    pub answers: Vec<Answer>,
    /// For the first run of each guided method: the best entry's action for goals at 25, 50, 75
    /// and 100 % of the first task dimension's range.
    pub profiles: Vec<(f64, Vec<f64>)>,
}

/// The learners of a row, in the order of their stream indices' method field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Learners {
    /// GFI as the paper describes it, uniform goals (m = 0).
    GfiPaper,
    /// GFI as the paper describes it with its Automatic Range Expansion (m = 1).
    GfiPaperAre,
    /// Moore's learner (m = 2).
    Moore,
    /// Random fill-in (m = 3).
    Rfi,
    /// Our GFI (m = 4).
    GfiOurs,
}

impl Learners {
    /// Every learner, in stream order.
    pub const ALL: [Learners; 5] = [
        Learners::GfiPaper,
        Learners::GfiPaperAre,
        Learners::Moore,
        Learners::Rfi,
        Learners::GfiOurs,
    ];

    fn stream_field(self) -> u64 {
        match self {
            Learners::GfiPaper => 0,
            Learners::GfiPaperAre => 1,
            Learners::Moore => 2,
            Learners::Rfi => 3,
            Learners::GfiOurs => 4,
        }
    }

    /// The report's name.
    pub fn label(self) -> &'static str {
        match self {
            Learners::GfiPaper => "GFI paper",
            Learners::GfiPaperAre => "GFI paper + ARE",
            Learners::Moore => "Moore",
            Learners::Rfi => "RFI",
            Learners::GfiOurs => "GFI ours",
        }
    }
}

/// The cells of one learner under one scoring.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cells {
    /// GFI as the paper describes it (uniform goals).
    pub gfi_paper: Cell,
    /// GFI as the paper describes it with its ARE.
    pub gfi_paper_are: Cell,
    /// Our GFI.
    pub gfi_ours: Cell,
    /// Random fill-in.
    pub rfi: Cell,
    /// Moore's learner.
    pub moore: Cell,
}

impl Cells {
    /// The paper's "GFI": the better mean of GFI with and without its ARE.
    pub fn gfi_paper_best(&self) -> Cell {
        if self.gfi_paper_are.mean < self.gfi_paper.mean {
            self.gfi_paper_are
        } else {
            self.gfi_paper
        }
    }
}

/// One scoring of a row: cells, the RFI curve and the catch-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scoring {
    /// Final cells.
    pub cells: Cells,
    /// Mean RFI performance at each catch-up checkpoint (total executions).
    pub rfi_curve: Vec<(u64, f64)>,
    /// Additional RFI tries to equal the paper's GFI (the better of GFI paper with and without
    /// ARE), or `None` (over the max).
    pub catch_up: Option<u64>,
    /// Additional RFI tries to equal our GFI, or `None`.
    pub catch_up_ours: Option<u64>,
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
    /// The teacher seeds of this row (actions).
    pub seeds: Vec<Vec<f64>>,
    /// Where the teacher seeds land (mm).
    pub seed_landings: Vec<Vec<f64>>,
    /// Scored by best-entry lookup (the table's stored entries, as the paper's "performance").
    pub best_entry: Scoring,
    /// Scored by bracketing lookup, executed on the plant.
    pub bracketing: Scoring,
    /// Raw runs of each learner, in [`Learners::ALL`] order.
    pub runs: Vec<(Learners, Vec<Run>)>,
}

impl Row {
    /// The runs of one learner.
    pub fn runs_of(&self, l: Learners) -> &[Run] {
        self.runs.iter().find(|(k, _)| *k == l).map(|(_, r)| r.as_slice()).unwrap_or(&[])
    }
}

/// The whole table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2 {
    /// The configuration.
    pub config: Table2Config,
    /// The four rows.
    pub rows: Vec<Row>,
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

/// The 2-d teacher seeds (ours): each shoulder ramp of [`ramps`] with a waist ramp
/// v_k = w·k/6 whose amplitude w is found on the model (the smallest w ≥ 0 that reaches the
/// target, by a scan and bisection) so that the throw lands at `fraction` × `lateral` mm to the
/// side. Without fractions: the plain ramps (on y = 0).
pub(crate) fn seeds_2d(
    cfg: &Table2Config,
    plant: &Thrower2d,
    lateral: f64,
) -> Result<Vec<[f64; 18]>, ExperimentError> {
    let mut seeds = ramps::<18>(&cfg.seed_ramps, cfg.seed_elbow_ratio, true);
    if cfg.seed_lateral_fractions.is_empty() {
        return Ok(seeds);
    }
    let v_max = plant.config().v_max;
    for (seed, &fraction) in seeds.iter_mut().zip(&cfg.seed_lateral_fractions) {
        let target = fraction * lateral;
        let lands = |w: f64, s: &mut [f64; 18]| -> Result<f64, ExperimentError> {
            for k in 0..STEPS {
                s[k] = w * (k + 1) as f64 / STEPS as f64;
            }
            Ok(plant.throw(s)?.landing_mm[1])
        };
        // y(0) = 0 and y is not monotone in w over the whole box (the throw swings round), so
        // scan upwards for the first amplitude that reaches the target, then bisect there.
        let scan = v_max / 128.0;
        let mut hi = scan;
        while lands(hi, seed)? < target {
            hi += scan;
            if hi > v_max {
                return Err(ExperimentError::InvalidConfig {
                    name: "seed_lateral_fractions",
                    value: fraction,
                    reason: format!(
                        "no waist ramp within ±v_max = {v_max} rad/s lands this teacher seed \
                         {target} mm to the side"
                    ),
                });
            }
        }
        let mut lo = hi - scan;
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if lands(mid, seed)? < target { lo = mid } else { hi = mid }
        }
        lands(hi, seed)?;
    }
    Ok(seeds)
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

/// What a row's runs share.
struct RowSetup<'a, const N: usize, const A: usize, P> {
    index: usize,
    plant: &'a P,
    region: Region,
    grid: Vec<[f64; N]>,
    seeds: Vec<[f64; A]>,
    waist: bool,
}

impl<const N: usize, const A: usize, P: Plant<N, A> + Clone> RowSetup<'_, N, A, P> {
    fn run_one(
        &self,
        which: Learners,
        cfg: &Table2Config,
        stream: u64,
        checkpoints: &[u64],
        first: bool,
    ) -> Result<Run, ExperimentError> {
        let mut p = self.plant.clone();
        let method = match which {
            Learners::GfiPaper | Learners::GfiPaperAre => Method::Gfi(cfg.gfi_paper.clone()),
            Learners::GfiOurs => Method::Gfi(cfg.gfi_ours.clone()),
            Learners::Moore => Method::Moore(MooreConfig::default()),
            Learners::Rfi => Method::Rfi(RfiConfig { sampling: rfi_box::<A>(cfg, self.waist)? }),
        };
        let mut lc = LearnerConfig::new(method, self.region.clone(), cfg.master_seed);
        lc.stream_index = stream;
        if let Learners::GfiPaperAre = which {
            lc.goal = GoalChoice::Frontier { axis: 0, step_fraction: cfg.are_step_fraction };
        }
        let mut l = Learner::<N, A>::new(lc, p.bounds())?;
        l.seed(&mut p, &self.seeds)?;
        let penalty = Penalty::default();
        let mut curve = Vec::with_capacity(checkpoints.len());
        let mut curve_bracketed = Vec::with_capacity(checkpoints.len());
        for &c in checkpoints {
            if c > l.iteration() {
                l.run(&mut p, c - l.iteration())?;
            }
            curve.push((c, query::performance(l.table(), &self.grid, &penalty)?.penalty));
            let b = query::bracketed_performance(
                l.table(),
                &self.grid,
                &penalty,
                cfg.bracket_pool,
                &mut p,
            )?;
            curve_bracketed.push((c, b.performance.penalty));
        }
        let performance = query::performance(l.table(), &self.grid, &penalty)?;
        let bracketed = query::bracketed_performance(
            l.table(),
            &self.grid,
            &penalty,
            cfg.bracket_pool,
            &mut p,
        )?;
        let guided = !matches!(which, Learners::Rfi | Learners::Moore);
        let (mut answers, mut profiles) = (Vec::new(), Vec::new());
        if first && guided {
            for g in &self.grid {
                let b = query::best_entry(l.table(), g, &penalty)?;
                answers.push(Answer {
                    goal: g.to_vec(),
                    effort: l.table().entries()[b.index].effort,
                    error: b.error,
                });
            }
            for f in [0.25, 0.5, 0.75, 1.0] {
                let mut g = [0.0; N];
                g[0] = self.region.lower[0] + f * (self.region.upper[0] - self.region.lower[0]);
                let b = query::best_entry(l.table(), &g, &penalty)?;
                profiles.push((g[0], l.table().entries()[b.index].action.to_vec()));
            }
        }
        Ok(Run { stream, curve, curve_bracketed, performance, bracketed, answers, profiles })
    }
}

fn stream_of(row: usize, which: Learners, run: usize) -> u64 {
    ((row as u64) << 40) | (which.stream_field() << 32) | run as u64
}

fn scoring(
    runs: &[(Learners, Vec<Run>)],
    cfg: &Table2Config,
    catch: &[u64],
    curve_of: impl Fn(&Run) -> &[(u64, f64)],
) -> Scoring {
    let at = |runs: &[Run], c: u64| -> Vec<f64> {
        runs.iter()
            .filter_map(|r| curve_of(r).iter().find(|(k, _)| *k == c).map(|(_, v)| *v))
            .collect()
    };
    let of = |l: Learners| {
        let r = runs.iter().find(|(k, _)| *k == l).map(|(_, r)| r.as_slice()).unwrap_or(&[]);
        Cell::of(&at(r, cfg.tries))
    };
    let cells = Cells {
        gfi_paper: of(Learners::GfiPaper),
        gfi_paper_are: of(Learners::GfiPaperAre),
        gfi_ours: of(Learners::GfiOurs),
        rfi: of(Learners::Rfi),
        moore: of(Learners::Moore),
    };
    let rf =
        runs.iter().find(|(k, _)| *k == Learners::Rfi).map(|(_, r)| r.as_slice()).unwrap_or(&[]);
    let rfi_curve: Vec<(u64, f64)> =
        catch.iter().map(|&c| (c, Cell::of(&at(rf, c)).mean)).collect();
    let first_at =
        |target: f64| rfi_curve.iter().find(|(_, m)| *m <= target).map(|(c, _)| c - cfg.tries);
    Scoring {
        catch_up: first_at(cells.gfi_paper_best().mean),
        catch_up_ours: first_at(cells.gfi_ours.mean),
        cells,
        rfi_curve,
    }
}

fn row<const N: usize, const A: usize, P: Plant<N, A> + Clone + Sync>(
    task: &str,
    setup: &RowSetup<'_, N, A, P>,
    (opt, opt_curve): (f64, OptCurve),
    cfg: &Table2Config,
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
    let jobs: Vec<(Learners, usize)> =
        Learners::ALL.into_iter().flat_map(|w| (0..cfg.runs).map(move |r| (w, r))).collect();
    let flat = crate::runner::par_map(
        &jobs,
        |_, &(w, r)| {
            let checks = if let Learners::Rfi = w { &rfi_checks } else { &checkpoints };
            setup.run_one(w, cfg, stream_of(setup.index, w, r), checks, r == 0)
        },
        progress,
    )?;
    let runs: Vec<(Learners, Vec<Run>)> =
        Learners::ALL.iter().zip(flat.chunks(cfg.runs)).map(|(l, r)| (*l, r.to_vec())).collect();
    let mut plant = setup.plant.clone();
    let seed_landings = setup
        .seeds
        .iter()
        .enumerate()
        .map(|(i, s)| {
            plant.execute(s).map(|o| o.result.to_vec()).map_err(|e| {
                ExperimentError::InvalidConfig {
                    name: "seed_ramps",
                    value: cfg.seed_ramps.get(i).copied().unwrap_or(f64::NAN),
                    reason: format!(
                        "the teacher seed of this ramp fails on the plant: {}",
                        e.reason
                    ),
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Row {
        task: task.to_owned(),
        opt,
        opt_curve,
        grid_size: setup.grid.len(),
        seeds: setup.seeds.iter().map(|s| s.to_vec()).collect(),
        seed_landings,
        best_entry: scoring(&runs, cfg, &catch, |r| &r.curve),
        bracketing: scoring(&runs, cfg, &catch, |r| &r.curve_bracketed),
        runs,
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
            reason: format!(
                "the optimum search found no action for these goals of the {}-goal evaluation \
                 grid",
                grid.len()
            ),
        });
    }
    let curve = grid.iter().zip(&found).map(|(g, e)| (g.to_vec(), *e)).collect();
    Ok((found.iter().sum::<f64>() / found.len() as f64, curve))
}

/// Number of learner runs [`run`] performs (for a progress bar).
pub fn job_count(cfg: &Table2Config) -> u64 {
    4 * Learners::ALL.len() as u64 * cfg.runs as u64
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
                    let seeds = ramps::<12>(&cfg.seed_ramps, cfg.seed_elbow_ratio, false);
                    let plant = Masked { inner: t1.clone(), effort: cfg.plant_effort };
                    let setup =
                        RowSetup { index: i, plant: &plant, region, grid, seeds, waist: false };
                    row::<1, 12, _>(task, &setup, opt, cfg, progress)
                })
                .collect::<Result<Vec<Row>, ExperimentError>>()
        },
        || {
            let region = Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0]);
            let grid = query::grid(&region, [26, 13])?;
            let opt = mean_opt(&t2, &grid)?;
            let seeds = seeds_2d(cfg, &t2, region.upper[1] - region.lower[1])?;
            let plant = Masked { inner: t2.clone(), effort: cfg.plant_effort };
            let setup = RowSetup { index: 3, plant: &plant, region, grid, seeds, waist: true };
            row::<2, 18, _>("2d 2.5,1.2k", &setup, opt, cfg, progress)
        },
    );
    let mut rows = one_d?;
    rows.push(two_d?);
    Ok(Table2 { config: cfg.clone(), rows })
}
