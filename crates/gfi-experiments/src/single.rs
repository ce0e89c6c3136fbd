//! One learner on one task, for the command-line tool: run it from scratch (checkpointing as
//! it goes), resume a saved state, or evaluate a saved table.
//!
//! Every argument is checked before anything is created on disk. A new run refuses to replace
//! an existing state unless told to (`force`). Checkpoints are numbered by executions in all,
//! the teacher seeds included: with `checkpoint_every = 50` the state is saved after 50, 100,
//! 150, … executions and at the end, whether the run started fresh or was resumed, so an
//! interrupted run loses at most `checkpoint_every` executions. Every save is atomic.

use std::path::{Path, PathBuf};

use serde::Serialize;

use gfi_core::{
    GoalChoice, Learner, LearnerConfig, Method, MooreConfig, Penalty, Performance, Plant, Region,
    StateView, limits, query,
};
use thrower_rigid::{RigidConfig, Thrower1d, Thrower2d};

use crate::error::ExperimentError;
use crate::lock::RunLock;
use crate::persist::{check_replaceable, prepare_output_dir, read_state, save_learner};
use crate::state::{StateInfo, check_resume};
use crate::table2::{Table2Config, ramps, rfi_box, seeds_2d};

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

    /// The command-line name ("1d-2.5k", …).
    pub fn name(self) -> &'static str {
        match self {
            Task::OneD2500 => "1d-2.5k",
            Task::OneD5000 => "1d-5k",
            Task::OneD10000 => "1d-10k",
            Task::TwoD => "2d",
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
    /// Our GFI ([`gfi_core::GfiConfig::default`]).
    Gfi,
    /// GFI as the paper describes it, uniform goals.
    GfiPaper,
    /// GFI as the paper describes it, with its Automatic Range Expansion.
    GfiPaperAre,
    /// Random fill-in.
    Rfi,
    /// Moore's learner.
    Moore,
}

impl LearnerKind {
    /// Parses "gfi", "gfi-paper", "gfi-paper-are", "rfi" or "moore".
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "gfi" => Some(LearnerKind::Gfi),
            "gfi-paper" => Some(LearnerKind::GfiPaper),
            "gfi-paper-are" => Some(LearnerKind::GfiPaperAre),
            "rfi" => Some(LearnerKind::Rfi),
            "moore" => Some(LearnerKind::Moore),
            _ => None,
        }
    }

    /// The command-line name, as [`LearnerKind::parse`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            LearnerKind::Gfi => "gfi",
            LearnerKind::GfiPaper => "gfi-paper",
            LearnerKind::GfiPaperAre => "gfi-paper-are",
            LearnerKind::Rfi => "rfi",
            LearnerKind::Moore => "moore",
        }
    }
}

/// What a command reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Executions so far (teacher seeds included).
    pub iterations: u64,
    /// Entries in the table.
    pub entries: usize,
    /// Performance on the task's evaluation grid.
    pub performance: Performance,
    /// Where the state was saved (run and resume).
    pub saved_to: Option<PathBuf>,
    /// Stale temporary files removed from the output directory before writing.
    pub removed_stale: Vec<PathBuf>,
}

/// A new run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The task.
    pub task: Task,
    /// The learner.
    pub learner: LearnerKind,
    /// Executions in all, the teacher seeds included.
    pub trials: u64,
    /// Master seed.
    pub seed: u64,
    /// The state file to write.
    pub state: PathBuf,
    /// Save every this many executions (counted from the start, seeds included).
    pub checkpoint_every: u64,
    /// Replace an existing state file.
    pub force: bool,
}

fn config_for<const A: usize>(
    task: Task,
    kind: LearnerKind,
    seed: u64,
    t2: &Table2Config,
) -> Result<LearnerConfig, ExperimentError> {
    let waist = task == Task::TwoD;
    let region = if waist {
        Region::new(vec![0.0, 0.0], vec![2500.0, 1200.0])
    } else {
        Region::new(vec![0.0], vec![task.range()])
    };
    let method = match kind {
        LearnerKind::Gfi => Method::Gfi(t2.gfi_ours.clone()),
        LearnerKind::GfiPaper | LearnerKind::GfiPaperAre => Method::Gfi(t2.gfi_paper.clone()),
        LearnerKind::Rfi => Method::Rfi(gfi_core::RfiConfig { sampling: rfi_box::<A>(t2, waist)? }),
        LearnerKind::Moore => Method::Moore(MooreConfig::default()),
    };
    let mut c = LearnerConfig::new(method, region, seed);
    if kind == LearnerKind::GfiPaperAre {
        c.goal = GoalChoice::Frontier { axis: 0, step_fraction: t2.are_step_fraction };
    }
    Ok(c)
}

fn grid_for<const N: usize>(region: &Region) -> Result<Vec<[f64; N]>, ExperimentError> {
    // The spec's grids: 101 goals in 1-d, 26 × 13 in 2-d.
    let spec = crate::state::grid_counts(N);
    let counts: [usize; N] = std::array::from_fn(|k| spec[k]);
    Ok(query::grid(region, counts)?)
}

/// The next checkpoint after `done` executions: the next multiple of `every`, or `target`.
fn next_checkpoint(done: u64, every: u64, target: u64) -> u64 {
    let next = (done / every).saturating_add(1).saturating_mul(every);
    next.min(target)
}

fn drive<const N: usize, const A: usize, P: Plant<N, A>>(
    learner: &mut Learner<N, A>,
    plant: &mut P,
    trials: u64,
    state: &Path,
    checkpoint_every: u64,
) -> Result<(), ExperimentError> {
    while learner.iteration() < trials {
        let next = next_checkpoint(learner.iteration(), checkpoint_every, trials);
        learner.run(plant, next - learner.iteration())?;
        save_learner(learner, state)?;
    }
    save_learner(learner, state)
}

fn summarize<const N: usize, const A: usize>(
    learner: &Learner<N, A>,
    saved_to: Option<PathBuf>,
    removed_stale: Vec<PathBuf>,
) -> Result<Summary, ExperimentError> {
    let grid = grid_for::<N>(&learner.config().region)?;
    Ok(Summary {
        iterations: learner.iteration(),
        entries: learner.table().len(),
        performance: query::performance(learner.table(), &grid, &Penalty::default())?,
        saved_to,
        removed_stale,
    })
}

fn check_counts(trials: u64, checkpoint_every: u64, least: u64) -> Result<(), ExperimentError> {
    if trials < least {
        return Err(ExperimentError::InvalidSetting {
            name: "trials",
            value: trials.to_string(),
            reason: format!("must be at least {least} (the teacher seeds count as executions)"),
        });
    }
    if trials > limits::MAX_ENTRIES as u64 {
        return Err(ExperimentError::InvalidSetting {
            name: "trials",
            value: trials.to_string(),
            reason: format!("must be at most {} (a table's size limit)", limits::MAX_ENTRIES),
        });
    }
    if checkpoint_every == 0 {
        return Err(ExperimentError::InvalidSetting {
            name: "checkpoint-every",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    Ok(())
}

/// The directory a state file goes in (`.` for a bare name).
pub(crate) fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The metadata of a `gfi run` state.
fn run_info(task: Task, kind: LearnerKind) -> Result<String, ExperimentError> {
    StateInfo {
        command: "run".into(),
        learner: kind.name().into(),
        task: Some(task.name().into()),
        hello: None,
    }
    .to_metadata()
}

/// Prepares the directory of the state file `state` and takes the state's lock.
fn prepare_state_dir(state: &Path) -> Result<(RunLock, Vec<PathBuf>), ExperimentError> {
    let removed = prepare_output_dir(&parent_dir(state))?;
    Ok((RunLock::acquire_state(state)?, removed))
}

/// Runs `opts.learner` on `opts.task` for `opts.trials` executions (the 3 teacher seeds
/// included), saving the state to `opts.state` at every checkpoint and at the end.
pub fn run_new(opts: &RunOptions) -> Result<Summary, ExperimentError> {
    let t2 = Table2Config::full();
    check_counts(opts.trials, opts.checkpoint_every, t2.seed_ramps.len() as u64)?;
    check_replaceable(&opts.state, opts.force)?;
    let (task, kind, seed) = (opts.task, opts.learner, opts.seed);
    // Everything is checked and built before the first file is touched.
    if task == Task::TwoD {
        let mut plant = Thrower2d::new(RigidConfig::default())?;
        let mut l =
            Learner::<2, 18>::new(config_for::<18>(task, kind, seed, &t2)?, plant.bounds())?;
        l.set_metadata(Some(run_info(task, kind)?))?;
        let (_lock, removed) = prepare_state_dir(&opts.state)?;
        let seeds = seeds_2d(&t2, &plant, 1200.0)?;
        l.seed(&mut plant, &seeds)?;
        drive(&mut l, &mut plant, opts.trials, &opts.state, opts.checkpoint_every)?;
        summarize(&l, Some(opts.state.clone()), removed)
    } else {
        let mut plant = Thrower1d::new(RigidConfig::default())?;
        let mut l =
            Learner::<1, 12>::new(config_for::<12>(task, kind, seed, &t2)?, plant.bounds())?;
        l.set_metadata(Some(run_info(task, kind)?))?;
        let (_lock, removed) = prepare_state_dir(&opts.state)?;
        l.seed(&mut plant, &ramps::<12>(&t2.seed_ramps, t2.seed_elbow_ratio, false))?;
        drive(&mut l, &mut plant, opts.trials, &opts.state, opts.checkpoint_every)?;
        summarize(&l, Some(opts.state.clone()), removed)
    }
}

/// The shapes of the rigid tasks, which `resume` can go on with: (task dimension, action
/// dimension).
const SHAPES: [(usize, usize); 2] = [(1, 12), (2, 18)];

fn resume_as<const N: usize, const A: usize, P: Plant<N, A>>(
    bytes: &[u8],
    mut plant: P,
    output: &Path,
    trials: u64,
    checkpoint_every: u64,
) -> Result<Summary, ExperimentError> {
    let mut l = Learner::<N, A>::from_bytes(bytes)?;
    let (_lock, removed) = prepare_state_dir(output)?;
    drive(&mut l, &mut plant, trials, output, checkpoint_every)?;
    summarize(&l, Some(output.to_path_buf()), removed)
}

/// What `resume` is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct ResumeOptions {
    /// The saved state.
    pub input: PathBuf,
    /// Where to save (`None`: back to `input`).
    pub output: Option<PathBuf>,
    /// Executions in all, the ones already in the state included.
    pub trials: u64,
    /// Save every this many executions (counted from the start, seeds included).
    pub checkpoint_every: u64,
    /// Replace an existing regular file at `output`.
    pub force: bool,
    /// The learner the caller expects the state to hold (`None`: whatever it holds).
    pub learner: Option<LearnerKind>,
}

/// Resumes the learner saved at `input` and runs it up to `trials` executions in all, saving
/// to `output` (`None`: back to `input`). The input is replaced only by an atomic rename of a
/// durable new state, so it survives any crash intact or fully updated. A different `output`
/// that exists is replaced only with `force`, and only if it is a regular file. Before anything
/// runs, the state is checked against the request: a state of `gfi plant` is refused (its plant
/// is another process: resume it with `gfi plant`), as are fewer `trials` than the state holds
/// and a learner other than the stored one.
pub fn resume(opts: &ResumeOptions) -> Result<Summary, ExperimentError> {
    let (input, trials, checkpoint_every) =
        (opts.input.as_path(), opts.trials, opts.checkpoint_every);
    check_counts(trials, checkpoint_every, 0)?;
    let output = opts.output.as_deref().unwrap_or(input);
    // Resuming in place replaces the input, which must be a regular file.
    check_replaceable(output, output == input || opts.force)?;
    let bytes = read_state(input)?;
    let view = StateView::from_bytes(&bytes)?;
    let info = StateInfo::of(&view)?;
    if let Some(i) = info.as_ref().filter(|i| i.command == "plant") {
        return Err(ExperimentError::StateMismatch {
            what: "the plant",
            stored: format!(
                "the protocol plant `{}`",
                i.hello.as_ref().map_or("?", |h| h.name.as_str())
            ),
            given: "a rigid thrower".into(),
            hint: "; resume a state of gfi plant with gfi plant (the same --out)".into(),
        });
    }
    // A state gfi's metadata describes but that names no rigid task (started from Python, or
    // by another tool) was learned on some other plant: never resume it on a rigid thrower.
    if let Some(i) = info.as_ref().filter(|i| i.task.is_none() && i.command != "unknown") {
        return Err(ExperimentError::StateMismatch {
            what: "the plant",
            stored: format!("no rigid task (the state was started by `{}`)", i.command),
            given: "a rigid thrower".into(),
            hint: "; gfi resume goes on only with the rigid task a state of gfi run names \
                   (go on where the state was started, e.g. in Python)"
                .into(),
        });
    }
    let shape = (view.task_dim(), view.action_dim());
    if !SHAPES.contains(&shape) {
        return Err(ExperimentError::UnsupportedShape { task_dim: shape.0, action_dim: shape.1 });
    }
    check_resume(&view, info.as_ref(), opts.learner, trials)?;
    match shape {
        (1, 12) => resume_as::<1, 12, _>(
            &bytes,
            Thrower1d::new(RigidConfig::default())?,
            output,
            trials,
            checkpoint_every,
        ),
        _ => resume_as::<2, 18, _>(
            &bytes,
            Thrower2d::new(RigidConfig::default())?,
            output,
            trials,
            checkpoint_every,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::next_checkpoint;

    #[test]
    fn checkpoints_fall_on_multiples_of_the_interval_counting_the_seeds() {
        let mut done = 3; // the teacher seeds
        let mut saves = Vec::new();
        while done < 120 {
            done = next_checkpoint(done, 50, 120);
            saves.push(done);
        }
        assert_eq!(saves, vec![50, 100, 120]);
        assert_eq!(next_checkpoint(100, 50, 1000), 150);
        assert_eq!(next_checkpoint(u64::MAX - 1, u64::MAX, u64::MAX), u64::MAX);
    }
}
