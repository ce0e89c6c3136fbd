//! One learner on one task, for the command-line tool: run it from scratch (checkpointing as
//! it goes), resume a saved state, or evaluate a saved table.

use std::path::Path;

use serde::Serialize;

use gfi_core::{
    GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Penalty, Performance, Plant, Region,
    query,
};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

use crate::error::ExperimentError;
use crate::persist::{load_learner, save_learner};
use crate::table2::{Table2Config, gfi_config, ramps, rfi_box};

/// The paper's four tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// 1-d, goals over [0, 2500] mm.
    OneD2500,
    /// 1-d, goals over [0, 5000] mm.
    OneD5000,
    /// 1-d, goals over [0, 10000] mm.
    OneD10000,
    /// 2-d, goals over [0, 2500] × [0, 1200] mm.
    TwoD,
}

impl Task {
    /// Parses "1d-2.5k", "1d-5k", "1d-10k" or "2d".
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "1d-2.5k" => Some(Task::OneD2500),
            "1d-5k" => Some(Task::OneD5000),
            "1d-10k" => Some(Task::OneD10000),
            "2d" => Some(Task::TwoD),
            _ => None,
        }
    }

    fn range(self) -> f64 {
        match self {
            Task::OneD2500 => 2500.0,
            Task::OneD5000 => 5000.0,
            Task::OneD10000 => 10000.0,
            Task::TwoD => 2500.0,
        }
    }
}

/// Which learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LearnerKind {
    /// GFI with uniform goals.
    Gfi,
    /// GFI with Automatic Range Expansion.
    GfiAre,
    /// Random fill-in.
    Rfi,
    /// Moore's learner.
    Moore,
}

impl LearnerKind {
    /// Parses "gfi", "gfi-are", "rfi" or "moore".
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "gfi" => Some(LearnerKind::Gfi),
            "gfi-are" => Some(LearnerKind::GfiAre),
            "rfi" => Some(LearnerKind::Rfi),
            "moore" => Some(LearnerKind::Moore),
            _ => None,
        }
    }
}

/// What a command reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Executions so far.
    pub iterations: u64,
    /// Entries in the table.
    pub entries: usize,
    /// Performance on the task's evaluation grid.
    pub performance: Performance,
}

fn config_for<const A: usize>(
    task: Task,
    kind: LearnerKind,
    seed: u64,
    t2: &Table2Config,
) -> LearnerConfig {
    let waist = task == Task::TwoD;
    let region = if waist {
        Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0])
    } else {
        Region::new(vec![0.0], vec![task.range()])
    };
    let method = match kind {
        LearnerKind::Gfi | LearnerKind::GfiAre => Method::Gfi(gfi_config(t2)),
        LearnerKind::Rfi => Method::Rfi(gfi_core::RfiConfig { sampling: rfi_box::<A>(t2, waist) }),
        LearnerKind::Moore => Method::Moore(MooreConfig::default()),
    };
    let mut c = LearnerConfig::new(method, region, seed);
    if kind == LearnerKind::GfiAre {
        c.goal = GoalChoice::RangeExpansion { axis: 0, step_fraction: t2.are_step_fraction };
    }
    c
}

fn grid_for<const N: usize>(region: &Region) -> Result<Vec<[f64; N]>, ExperimentError> {
    // The spec's grids: 101 goals in 1-d, 26 × 13 in 2-d.
    let counts: [usize; N] =
        std::array::from_fn(|k| if N == 1 { 101 } else { [26, 13, 13][k.min(2)] });
    Ok(query::grid(region, counts)?)
}

fn drive<const N: usize, const A: usize, P: Plant<N, A>>(
    learner: &mut Learner<N, A>,
    plant: &mut P,
    trials: u64,
    state: &Path,
    checkpoint_every: u64,
) -> Result<Summary, ExperimentError> {
    let target = trials;
    while learner.iteration() < target {
        let chunk = checkpoint_every.max(1).min(target - learner.iteration());
        learner.run(plant, chunk)?;
        save_learner(learner, state)?;
    }
    save_learner(learner, state)?;
    summarize(learner)
}

fn summarize<const N: usize, const A: usize>(
    learner: &Learner<N, A>,
) -> Result<Summary, ExperimentError> {
    let grid = grid_for::<N>(&learner.config().region)?;
    Ok(Summary {
        iterations: learner.iteration(),
        entries: learner.table().len(),
        performance: query::performance(learner.table(), &grid, &Penalty::default())?,
    })
}

/// Runs `kind` on `task` for `trials` executions (the 3 teacher seeds included), saving the
/// state to `state` every `checkpoint_every` executions and at the end.
pub fn run_new(
    task: Task,
    kind: LearnerKind,
    trials: u64,
    seed: u64,
    state: &Path,
    checkpoint_every: u64,
) -> Result<Summary, ExperimentError> {
    let t2 = Table2Config::full();
    if trials < t2.seed_ramps.len() as u64 {
        return Err(ExperimentError::InvalidConfig { name: "trials", value: trials as f64 });
    }
    if task == Task::TwoD {
        let mut plant = Thrower2d::new(RigidConfig::default())?;
        let mut l = Learner::<2, 18>::new(config_for::<18>(task, kind, seed, &t2), plant.bounds())?;
        l.seed(&mut plant, &ramps::<18>(&t2.seed_ramps, t2.seed_elbow_ratio, true))?;
        drive(&mut l, &mut plant, trials, state, checkpoint_every)
    } else {
        let mut plant = Thrower1d::new(RigidConfig::default())?;
        let mut l = Learner::<1, 12>::new(config_for::<12>(task, kind, seed, &t2), plant.bounds())?;
        l.seed(&mut plant, &ramps::<12>(&t2.seed_ramps, t2.seed_elbow_ratio, false))?;
        drive(&mut l, &mut plant, trials, state, checkpoint_every)
    }
}

/// Resumes a saved learner (1-d or 2-d) and runs it up to `trials` executions in all.
pub fn resume(
    state: &Path,
    trials: u64,
    checkpoint_every: u64,
) -> Result<Summary, ExperimentError> {
    match load_learner::<1, 12>(state) {
        Ok(mut l) => {
            let mut plant = Thrower1d::new(RigidConfig::default())?;
            drive(&mut l, &mut plant, trials, state, checkpoint_every)
        }
        Err(ExperimentError::Gfi(gfi_core::GfiError::DimensionMismatch { .. })) => {
            let mut l = load_learner::<2, 18>(state)?;
            let mut plant = Thrower2d::new(RigidConfig::default())?;
            drive(&mut l, &mut plant, trials, state, checkpoint_every)
        }
        Err(e) => Err(e),
    }
}

/// Evaluates a saved learner's table on its task grid.
pub fn evaluate(state: &Path) -> Result<Summary, ExperimentError> {
    match load_learner::<1, 12>(state) {
        Ok(l) => summarize(&l),
        Err(ExperimentError::Gfi(gfi_core::GfiError::DimensionMismatch { .. })) => {
            summarize(&load_learner::<2, 18>(state)?)
        }
        Err(e) => Err(e),
    }
}
