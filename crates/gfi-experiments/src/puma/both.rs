//! The experiment on both models, side by side (`gfi puma --model both`, the default of
//! `cargo xtask reproduce-puma`): the whole experiment on the paper's crude model and on the
//! converged one, each a pure function of its own configuration (so each side is bit-identical
//! to a run of that model alone), and then the crude model's learned tables on the converged
//! model — how much of what was learned in the paper's simulation survives a model whose
//! landings no longer move with N:
//!
//! - every entry of every crude table re-thrown on the converged model, and how many land
//!   within the experiment's accuracy of their recorded landing;
//! - the crude table as learned (its crude landings) in operation mode on the converged model:
//!   the learned range that survives, and the milder share of goals still hit;
//! - the crude table's actions relabelled by their converged landings (a table of the
//!   converged model that the crude model's learning explored): its learned range;
//! - the crude model's long throws (beyond its best monotone throw): how many still throw
//!   beyond the converged model's best monotone throw, whips and reversals among them.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use gfi_core::{Learner, Plant};

use super::{
    ACTION_DIM, Command, LearnedTable, LearnerRun, Puma, PumaConfig, PumaLearner, PumaModel,
    Strategy, Thrower, hit_share, job_count, run_keeping_tables, scan_table,
};
use crate::error::ExperimentError;
use crate::runner::par_map;
use crate::stats::{Cell, RangeScan};

/// Both runs (`gfi puma --model both --print-config` prints it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BothConfig {
    /// The run on the crude model (its `model` must be crude). Its accuracy, grid, penalty and
    /// lookup are also those of the crude tables' operation mode on the converged model.
    pub crude: PumaConfig,
    /// The run on the converged model (its `model` must be converged).
    pub converged: PumaConfig,
}

impl BothConfig {
    /// The full runs: [`PumaConfig::full_on`] of each model.
    pub fn full() -> Self {
        Self {
            crude: PumaConfig::full_on(PumaModel::Crude),
            converged: PumaConfig::full_on(PumaModel::Converged),
        }
    }

    /// The quick runs: [`PumaConfig::quick_on`] of each model.
    pub fn quick() -> Self {
        Self {
            crude: PumaConfig::quick_on(PumaModel::Crude),
            converged: PumaConfig::quick_on(PumaModel::Converged),
        }
    }

    /// Each run's configuration, in the order crude, converged.
    pub fn runs_mut(&mut self) -> [&mut PumaConfig; 2] {
        [&mut self.crude, &mut self.converged]
    }

    /// Checks both runs ([`PumaConfig::validate`]) and that each holds its own model.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        for (name, cfg, model) in [
            ("crude.model", &self.crude, PumaModel::Crude),
            ("converged.model", &self.converged, PumaModel::Converged),
        ] {
            if cfg.model != model {
                return Err(ExperimentError::InvalidConfig {
                    name,
                    value: f64::NAN,
                    reason: format!(
                        "is {:?}: this run of the comparison is the {} model's ({:?})",
                        cfg.model,
                        model.label(),
                        model
                    ),
                });
            }
            cfg.validate()?;
        }
        Ok(())
    }
}

/// A reference command of the crude run (a teacher, its best monotone throw, its ceiling)
/// thrown on the converged model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rethrown {
    /// What it is.
    pub label: String,
    /// Its class.
    pub strategy: Strategy,
    /// Its landing on the crude model (mm).
    pub crude: f64,
    /// Its landing on the converged model (mm), or `None` when the throw failed there.
    pub converged: Option<f64>,
}

/// One crude run's table on the converged model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunTransfer {
    /// Every entry's landing on the converged model, in table order (`None`: it failed there).
    pub landings: Vec<Option<f64>>,
    /// Entries that landed on the crude model and land on the converged one within the
    /// accuracy of their recorded landing.
    pub survived: usize,
    /// The crude table as learned, its operation mode thrown on the converged model: the
    /// learned range from the shortest teacher target.
    pub range: RangeScan,
    /// The share of the grid goals up to the crude table's longest throw that its operation
    /// mode hits on the converged model.
    pub hit_share: f64,
    /// Where the relabelled table's range starts (mm): the shortest teacher's landing on the
    /// converged model (`None` when no teacher lands there).
    pub relabelled_start: Option<f64>,
    /// The relabelled table (the crude table's actions with their converged landings): its
    /// learned range on the converged model from `relabelled_start`.
    pub relabelled_range: RangeScan,
    /// The relabelled table's longest throw (mm).
    pub relabelled_longest: f64,
}

/// Per class of command: how the crude tables' entries of that class moved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClassTransfer {
    /// The class.
    pub strategy: Strategy,
    /// Entries of it that landed on the crude model, over all runs.
    pub landed: usize,
    /// Of those, the ones within the accuracy of their recorded landing on the converged model.
    pub survived: usize,
    /// Of those that landed on both, the median |converged − crude| (mm).
    pub median_move: f64,
}

/// The crude model's long throws on the converged model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LongTransfer {
    /// The crude model's best monotone throw (mm): a throw beyond it is long there.
    pub crude_threshold: f64,
    /// The converged model's best monotone throw (mm).
    pub converged_threshold: f64,
    /// Stored throws beyond the crude threshold, over all runs.
    pub throws: usize,
    /// Of those, the ones that throw beyond the converged threshold on the converged model.
    pub still_beyond: usize,
    /// Whips among the long throws.
    pub whips: usize,
    /// Of those, the ones still beyond on the converged model.
    pub whips_still_beyond: usize,
    /// Reversals (whips and wind-ups) among the long throws.
    pub reversals: usize,
    /// Of those, the ones still beyond on the converged model.
    pub reversals_still_beyond: usize,
    /// Runs with a long throw still beyond on the converged model.
    pub runs_still_beyond: usize,
}

/// One learner's crude tables on the converged model, summarised over the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferSummary {
    /// Entries that landed on the crude model, over all runs.
    pub landed: usize,
    /// Of those, the ones within the accuracy of their recorded landing on the converged model.
    pub survived: usize,
    /// Of those, the ones whose throw fails on the converged model.
    pub failed: usize,
    /// |converged − crude| over the entries that land on both (mm).
    pub moves: Cell,
    /// Per class.
    pub by_class: Vec<ClassTransfer>,
    /// The surviving learned range's end (mm; a run without one counts as the shortest
    /// teacher target).
    pub range: Cell,
    /// Runs whose crude table keeps any learned range on the converged model.
    pub runs_with_range: usize,
    /// The share of goals still hit.
    pub hit_share: Cell,
    /// The relabelled table's learned range's end (mm; a run without one counts as its start).
    pub relabelled_range: Cell,
    /// The relabelled range's length, end − start (mm; 0 for a run without one).
    pub relabelled_length: Cell,
    /// Runs whose relabelled table has a learned range.
    pub relabelled_runs_with_range: usize,
    /// The relabelled table's longest throw (mm).
    pub relabelled_longest: Cell,
    /// The long throws.
    pub long: LongTransfer,
}

/// One learner's crude tables on the converged model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerTransfer {
    /// Which learner.
    pub learner: PumaLearner,
    /// Per run, in run order.
    pub runs: Vec<RunTransfer>,
    /// The summary.
    pub summary: TransferSummary,
}

/// The crude run's tables and references on the converged model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transfer {
    /// A re-thrown entry survives within this distance of its recorded landing (mm): the crude
    /// run's accuracy.
    pub tolerance: f64,
    /// The crude run's teachers, best monotone throw and ceiling on the converged model.
    pub references: Vec<Rethrown>,
    /// Per learner, in the crude run's order.
    pub learners: Vec<LearnerTransfer>,
}

impl Transfer {
    /// The transfer of one learner.
    pub fn learner(&self, l: PumaLearner) -> Option<&LearnerTransfer> {
        self.learners.iter().find(|r| r.learner == l)
    }
}

/// Wall-clock measurements of a comparison (this machine; not reproducible).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BothTiming {
    /// Worker threads.
    pub threads: usize,
    /// The crude run (s).
    pub crude_wall: f64,
    /// The converged run (s).
    pub converged_wall: f64,
    /// The transfer (s).
    pub transfer_wall: f64,
}

/// Everything a comparison produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Both {
    /// The configuration.
    pub config: BothConfig,
    /// The crude run.
    pub crude: Puma,
    /// The converged run.
    pub converged: Puma,
    /// The crude run on the converged model.
    pub transfer: Transfer,
    /// Wall-clock measurements.
    pub timing: BothTiming,
}

impl Both {
    /// The run on `model`.
    pub fn of(&self, model: PumaModel) -> &Puma {
        match model {
            PumaModel::Crude => &self.crude,
            PumaModel::Converged => &self.converged,
        }
    }
}

/// Jobs [`run_both_with_progress`] reports progress for: both runs' and one per crude run
/// re-thrown, plus one for the references.
pub fn both_job_count(cfg: &BothConfig) -> u64 {
    let transfer = cfg.crude.learners().len() * cfg.crude.runs + 1;
    job_count(&cfg.crude) + job_count(&cfg.converged) + transfer as u64
}

/// Runs the comparison.
pub fn run_both(cfg: &BothConfig) -> Result<Both, ExperimentError> {
    run_both_with_progress(cfg, &|| {})
}

/// Runs the comparison, calling `progress` after each of the [`both_job_count`] jobs (from
/// worker threads, in any order; the results do not depend on it).
pub fn run_both_with_progress(
    cfg: &BothConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Both, ExperimentError> {
    cfg.validate()?;
    let start = Instant::now();
    let (crude, tables) = run_keeping_tables(&cfg.crude, progress)?;
    let crude_wall = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let (converged, _) = run_keeping_tables(&cfg.converged, progress)?;
    let converged_wall = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let transfer = transfer(&cfg.crude, &crude, &tables, &cfg.converged, &converged, progress)?;
    let transfer_wall = start.elapsed().as_secs_f64();
    Ok(Both {
        config: cfg.clone(),
        crude,
        converged,
        transfer,
        timing: BothTiming {
            threads: rayon::current_num_threads(),
            crude_wall,
            converged_wall,
            transfer_wall,
        },
    })
}

/// The crude run (`crude`, with its final `tables`, per learner per run) on the model of
/// `converged_cfg`, whose own run `converged` gives the converged model's best monotone throw.
fn transfer(
    crude_cfg: &PumaConfig,
    crude: &Puma,
    tables: &[Vec<LearnedTable>],
    converged_cfg: &PumaConfig,
    converged: &Puma,
    progress: &(dyn Fn() + Sync),
) -> Result<Transfer, ExperimentError> {
    let proto = Thrower::new(converged_cfg.flex())?;
    let mut jobs: Vec<(usize, usize)> = Vec::new();
    for (li, runs) in tables.iter().enumerate() {
        jobs.extend((0..runs.len()).map(|r| (li, r)));
    }
    let n_teachers = crude.teachers.len();
    let done = par_map(
        &jobs,
        |_, &(li, r)| {
            let learner = crude.learners.get(li).map(|x| x.learner).ok_or_else(|| {
                ExperimentError::InvalidConfig {
                    name: "runs",
                    value: li as f64,
                    reason: "a table without its learner (a defect of the transfer)".into(),
                }
            })?;
            transfer_run(crude_cfg, learner, r, &tables[li][r], &proto, n_teachers)
        },
        progress,
    )?;
    // The references: the teachers, the best monotone throw and the ceiling.
    let mut t = proto.clone();
    let mut rethrow = |label: String, strategy: Strategy, action: &[f64], crude: f64| {
        let a: Command = std::array::from_fn(|i| action.get(i).copied().unwrap_or(f64::NAN));
        Rethrown { label, strategy, crude, converged: t.throw(&a).ok().map(|r| r.landing_mm) }
    };
    let mut references: Vec<Rethrown> = crude
        .teachers
        .iter()
        .map(|x| {
            rethrow(format!("teacher {:.0} mm", x.target), Strategy::Monotone, &x.action, x.landing)
        })
        .collect();
    for (label, r) in [("best monotone", &crude.best_monotone), ("ceiling", &crude.random_ceiling)]
    {
        references.push(rethrow(label.into(), r.best.strategy, &r.best.action, r.best.landing));
    }
    progress();
    let thresholds = (crude.best_monotone.best.landing, converged.best_monotone.best.landing);
    let mut learners = Vec::with_capacity(crude.learners.len());
    let mut done = done.into_iter();
    for res in &crude.learners {
        let runs: Vec<RunTransfer> = done.by_ref().take(res.runs.len()).collect();
        let summary = summarise(crude_cfg, &res.runs, &runs, thresholds);
        learners.push(LearnerTransfer { learner: res.learner, runs, summary });
    }
    Ok(Transfer { tolerance: crude_cfg.accuracy, references, learners })
}

/// One crude table on the converged model (`proto`): in operation mode as learned, then every
/// action re-thrown into a table of the same learner's kind (the relabelled table) and that
/// table in operation mode.
fn transfer_run(
    crude_cfg: &PumaConfig,
    learner: PumaLearner,
    run: usize,
    table: &LearnedTable,
    proto: &Thrower,
    n_teachers: usize,
) -> Result<RunTransfer, ExperimentError> {
    let mut t = proto.clone();
    let bounds = t.bounds();
    let from = crude_cfg.shortest_target();
    let range = scan_table(table, crude_cfg, &bounds, &mut t, from);
    let hit_share = hit_share(table, crude_cfg, &bounds, &mut t, from, table.extent(0));
    // The relabelled table: the same learner's table upkeep, seeded with every action.
    let method =
        crude_cfg.method(learner, &bounds).ok_or_else(|| ExperimentError::InvalidConfig {
            name: "gfi_diagnostic",
            value: f64::NAN,
            reason: "is null: this learner is not configured".into(),
        })?;
    let lc = crude_cfg.learner_config(learner, method, run);
    let mut l = Learner::<1, ACTION_DIM>::new(lc, bounds.clone())?;
    let actions: Vec<Command> = table.entries().iter().map(|e| e.action).collect();
    l.seed(&mut t, &actions)?;
    let relabelled = l.table();
    let landings: Vec<Option<f64>> =
        relabelled.entries().iter().map(|e| e.result.map(|r| r[0])).collect();
    let survived = table
        .entries()
        .iter()
        .zip(&landings)
        .filter(|(e, c)| match (e.result, c) {
            (Some(r), Some(c)) => (c - r[0]).abs() <= crude_cfg.accuracy,
            _ => false,
        })
        .count();
    let relabelled_start = landings.iter().take(n_teachers).flatten().copied().reduce(f64::min);
    let relabelled_range = match relabelled_start {
        Some(s) => scan_table(relabelled, crude_cfg, &bounds, &mut t, s),
        None => RangeScan { end: None, goals: 0, mean_effort: None },
    };
    Ok(RunTransfer {
        landings,
        survived,
        range,
        hit_share,
        relabelled_start,
        relabelled_range,
        relabelled_longest: relabelled.extent(0),
    })
}

/// An entry that landed on the crude model: its class, its crude landing and its converged
/// landing (`None`: it failed there).
type Landed = (Strategy, f64, Option<f64>);

fn summarise(
    crude_cfg: &PumaConfig,
    recorded: &[LearnerRun],
    runs: &[RunTransfer],
    (crude_threshold, converged_threshold): (f64, f64),
) -> TransferSummary {
    let tol = crude_cfg.accuracy;
    // (class, crude landing, converged landing) of every entry that landed on the crude model.
    let pairs = |r: &LearnerRun, x: &RunTransfer| -> Vec<Landed> {
        r.entries
            .iter()
            .zip(&x.landings)
            .filter_map(|(e, c)| e.landing.map(|d| (e.strategy, d, *c)))
            .collect()
    };
    let all: Vec<Vec<Landed>> = recorded.iter().zip(runs).map(|(r, x)| pairs(r, x)).collect();
    let flat = || all.iter().flatten();
    let moves: Vec<f64> = flat().filter_map(|(_, d, c)| c.map(|c| (c - d).abs())).collect();
    let by_class = Strategy::ALL
        .iter()
        .map(|&s| {
            let of: Vec<&Landed> = flat().filter(|p| p.0 == s).collect();
            let m: Vec<f64> = of.iter().filter_map(|(_, d, c)| c.map(|c| (c - d).abs())).collect();
            ClassTransfer {
                strategy: s,
                landed: of.len(),
                survived: of
                    .iter()
                    .filter(|(_, d, c)| c.is_some_and(|c| (c - d).abs() <= tol))
                    .count(),
                median_move: Cell::of(&m).median,
            }
        })
        .collect();
    let from = crude_cfg.shortest_target();
    let long = |p: &&Landed| p.1 > crude_threshold;
    let beyond = |p: &&Landed| p.2.is_some_and(|c| c > converged_threshold);
    let reversal = |p: &&Landed| matches!(p.0, Strategy::Whip | Strategy::WindUp);
    let whip = |p: &&Landed| p.0 == Strategy::Whip;
    let count = |f: &dyn Fn(&&Landed) -> bool| flat().filter(long).filter(|p| f(p)).count();
    let relabelled_end: Vec<f64> = runs
        .iter()
        .map(|x| x.relabelled_range.end.or(x.relabelled_start).unwrap_or(from))
        .collect();
    let relabelled_length: Vec<f64> = runs
        .iter()
        .map(|x| match (x.relabelled_range.end, x.relabelled_start) {
            (Some(e), Some(s)) => e - s,
            _ => 0.0,
        })
        .collect();
    TransferSummary {
        landed: flat().count(),
        survived: flat().filter(|(_, d, c)| c.is_some_and(|c| (c - d).abs() <= tol)).count(),
        failed: flat().filter(|p| p.2.is_none()).count(),
        moves: Cell::of(&moves),
        by_class,
        range: Cell::of(&runs.iter().map(|x| x.range.end.unwrap_or(from)).collect::<Vec<_>>()),
        runs_with_range: runs.iter().filter(|x| x.range.end.is_some()).count(),
        hit_share: Cell::of(&runs.iter().map(|x| x.hit_share).collect::<Vec<_>>()),
        relabelled_range: Cell::of(&relabelled_end),
        relabelled_length: Cell::of(&relabelled_length),
        relabelled_runs_with_range: runs
            .iter()
            .filter(|x| x.relabelled_range.end.is_some())
            .count(),
        relabelled_longest: Cell::of(
            &runs.iter().map(|x| x.relabelled_longest).collect::<Vec<_>>(),
        ),
        long: LongTransfer {
            crude_threshold,
            converged_threshold,
            throws: count(&|_| true),
            still_beyond: count(&|p| beyond(p)),
            whips: count(&|p| whip(p)),
            whips_still_beyond: count(&|p| whip(p) && beyond(p)),
            reversals: count(&|p| reversal(p)),
            reversals_still_beyond: count(&|p| reversal(p) && beyond(p)),
            runs_still_beyond: all
                .iter()
                .filter(|run| run.iter().any(|p| long(&p) && beyond(&p)))
                .count(),
        },
    }
}

#[cfg(test)]
mod tests {
    //! The transfer against the model thrown directly: a small crude table (GFI ours, a few
    //! iterations) re-thrown through the transfer lands, entry by entry, where a
    //! `FlexThrower<16>` built from `FlexConfig::converged()` throws the same command, and the
    //! transfer's counts are those of its landings.

    use thrower_flex::{CONVERGED_SEGMENTS, FlexConfig, FlexThrower};

    use super::super::{learner_run, teachers};
    use super::*;

    #[test]
    fn a_rethrown_entry_lands_where_the_converged_model_throws_it() {
        let mut crude = PumaConfig::quick();
        crude.iterations = 4;
        crude.checkpoint_every = 4;
        let mut proto = Thrower::new(crude.flex()).expect("crude model");
        let seeds: Vec<Command> = teachers(&mut proto, &crude.teacher_targets)
            .expect("teachers")
            .iter()
            .map(|t| std::array::from_fn(|i| t.action[i]))
            .collect();
        let (run, _, table) =
            learner_run(&crude, PumaLearner::GfiOurs, 0, &proto, &seeds).expect("crude run");
        let converged = Thrower::new(PumaConfig::quick_on(PumaModel::Converged).flex())
            .expect("converged model");
        let x = transfer_run(&crude, PumaLearner::GfiOurs, 0, &table, &converged, seeds.len())
            .expect("transfer");

        // The converged model from outside the experiment: its preset at its own horizon.
        let mut direct =
            FlexThrower::<CONVERGED_SEGMENTS>::new(FlexConfig::converged()).expect("model");
        assert_eq!(x.landings.len(), table.len());
        assert_eq!(run.entries.len(), table.len());
        let mut survived = 0;
        for (i, (e, got)) in table.entries().iter().zip(&x.landings).enumerate() {
            let want = direct.throw(&e.action).ok().map(|r| r.landing_mm);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "entry {i}");
            if let (Some(r), Some(c)) = (e.result, want) {
                survived += usize::from((c - r[0]).abs() <= crude.accuracy);
            }
        }
        assert_eq!(x.survived, survived);
        // The relabelled table starts at its shortest teacher's converged landing.
        let start =
            x.landings[..seeds.len()].iter().flatten().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(x.relabelled_start.map(f64::to_bits), Some(start.to_bits()));
        let longest = x.landings.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(x.relabelled_longest.to_bits(), longest.to_bits());
        // A range, where there is one, starts at the shortest teacher target.
        assert_eq!(x.range.end.is_some(), x.range.goals > 0);
        assert!((0.0..=1.0).contains(&x.hit_share));
    }
}
