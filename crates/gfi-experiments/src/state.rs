//! What gfi's tools store beside the learner in a state, and what any tool reads from any
//! state, whatever its dimensions.
//!
//! Every state written by `gfi run` or `gfi plant` carries a [`StateInfo`] in the learner's
//! metadata (JSON): the command that started the run, the learner's name, and the rigid task
//! (`gfi run`) or the plant's whole hello (`gfi plant`: its name, action box, goal region and
//! units). `gfi evaluate`, `gfi inspect` and the resume checks read it through
//! [`gfi_core::StateView`], which decodes a state of any shape with the same checks as the
//! learner's own loader, so a state of any shape the learner can write is readable.

use std::path::Path;

use serde::{Deserialize, Serialize};

use gfi_core::{Method, Penalty, Performance, StateView};

use crate::error::ExperimentError;
use crate::persist::read_state;
use crate::protocol::Hello;
use crate::single::LearnerKind;

/// What gfi stores in a state's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateInfo {
    /// The command that started the run ("run", "plant"; "unknown" for a state without gfi's
    /// metadata, written through the library).
    pub command: String,
    /// The learner's command-line name (gfi, gfi-paper, gfi-paper-are, rfi, moore), or the
    /// method's family (gfi, rfi, moore) where the state does not say.
    pub learner: String,
    /// The rigid task's command-line name (`gfi run`).
    #[serde(default)]
    pub task: Option<String>,
    /// The plant's hello (`gfi plant`).
    #[serde(default)]
    pub hello: Option<Hello>,
}

/// The learner family of a method.
fn family(method: &Method) -> &'static str {
    match method {
        Method::Gfi(_) => "gfi",
        Method::Rfi(_) => "rfi",
        Method::Moore(_) => "moore",
    }
}

impl StateInfo {
    /// The metadata text.
    pub fn to_metadata(&self) -> Result<String, ExperimentError> {
        serde_json::to_string(self).map_err(|e| ExperimentError::Json(e.to_string()))
    }

    /// The info stored in `view`: `None` where the state has no metadata or metadata that is
    /// not gfi's (a library user's own).
    pub fn of(view: &StateView) -> Result<Option<Self>, ExperimentError> {
        Ok(view.metadata().and_then(|m| serde_json::from_str(m).ok()))
    }

    /// What can be said of a state without gfi's metadata.
    pub fn unknown(view: &StateView) -> Self {
        Self {
            command: "unknown".into(),
            learner: family(&view.config().method).into(),
            task: None,
            hello: None,
        }
    }

    /// The learner kind named, if it is one of the command line's.
    pub fn learner_kind(&self) -> Option<LearnerKind> {
        LearnerKind::parse(&self.learner)
    }
}

/// Reads and decodes the state at `path`, whatever its shape.
pub fn read_view(path: &Path) -> Result<StateView, ExperimentError> {
    Ok(StateView::from_bytes(&read_state(path)?)?)
}

/// The checks every command that resumes a state makes before it starts anything: `trials`
/// (executions in all) may not be fewer than the state holds, and a learner asked for must be
/// the one stored.
pub fn check_resume(
    view: &StateView,
    info: Option<&StateInfo>,
    learner: Option<LearnerKind>,
    trials: u64,
) -> Result<(), ExperimentError> {
    if trials < view.iteration() {
        return Err(ExperimentError::InvalidSetting {
            name: "trials",
            value: trials.to_string(),
            reason: format!(
                "the state already holds {} executions (trials counts them all)",
                view.iteration()
            ),
        });
    }
    if let Some(asked) = learner {
        let stored = match info {
            Some(i) => i.learner.clone(),
            None => family(&view.config().method).to_owned(),
        };
        let same = match LearnerKind::parse(&stored) {
            Some(k) => k == asked,
            // Only the family is known: compare families.
            None => family_of_kind(asked) == stored,
        };
        if !same {
            return Err(ExperimentError::StateMismatch {
                what: "the learner",
                stored,
                given: asked.name().into(),
                hint: "; a state goes on with the learner it was started with (leave out \
                       --learner, or start a new run)"
                    .into(),
            });
        }
    }
    Ok(())
}

fn family_of_kind(k: LearnerKind) -> &'static str {
    match k {
        LearnerKind::Gfi | LearnerKind::GfiPaper | LearnerKind::GfiPaperAre => "gfi",
        LearnerKind::Rfi => "rfi",
        LearnerKind::Moore => "moore",
    }
}

/// Evaluation grid counts for a region of `n` dimensions: the spec's 101 goals in 1-d and
/// 26 × 13 in 2-d; beyond, the same number per axis, about 20 000 goals in all.
pub fn grid_counts(n: usize) -> Vec<usize> {
    match n {
        1 => vec![101],
        2 => vec![26, 13],
        _ => {
            let per = (20_000f64.powf(1.0 / n as f64).floor() as usize).max(2);
            vec![per; n]
        }
    }
}

/// What `gfi evaluate` reports of any state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Task (result) dimension.
    pub task_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// Executions so far.
    pub iterations: u64,
    /// Entries in the table.
    pub entries: usize,
    /// Successful entries (those with a result).
    pub successes: usize,
    /// Whether a proposal is pending (asked, not yet answered).
    pub pending: Option<u64>,
    /// The grid's counts per axis over the learner's desired region.
    pub grid: Vec<usize>,
    /// Best-entry performance over the grid with the default penalty (`None`: the table has
    /// no successful entry yet).
    pub performance: Option<Performance>,
    /// The unit of results, as the plant's hello or the task names it ("" if unknown).
    pub result_unit: String,
    /// The unit of effort ("" if unknown).
    pub effort_unit: String,
    /// What gfi stored in the state.
    pub info: StateInfo,
}

/// Evaluates any state: the learner's table over an evenly spaced grid of its desired region
/// (see [`grid_counts`]).
pub fn evaluate(view: &StateView) -> Result<Evaluation, ExperimentError> {
    let info = StateInfo::of(view)?.unwrap_or_else(|| StateInfo::unknown(view));
    let counts = grid_counts(view.task_dim());
    let grid = view.grid(&counts)?;
    let performance = if view.successes() == 0 {
        None
    } else {
        Some(view.performance(&grid, &Penalty::default())?)
    };
    let (result_unit, effort_unit) = match (&info.hello, &info.task) {
        (Some(h), _) => (h.units.result.clone(), h.units.effort.clone()),
        (None, Some(_)) => ("mm".to_owned(), "(rad/s^2)^2".to_owned()),
        (None, None) => (String::new(), String::new()),
    };
    Ok(Evaluation {
        task_dim: view.task_dim(),
        action_dim: view.action_dim(),
        iterations: view.iteration(),
        entries: view.entries().len(),
        successes: view.successes(),
        pending: view.pending_id(),
        grid: counts,
        performance,
        result_unit,
        effort_unit,
        info,
    })
}

/// The header line of `gfi inspect`.
#[derive(Serialize)]
struct InspectHeader<'a> {
    kind: &'static str,
    format_version: u32,
    task_dim: usize,
    action_dim: usize,
    iterations: u64,
    entries: usize,
    pending: Option<u64>,
    region_lower: &'a [f64],
    region_upper: &'a [f64],
    action_lower: &'a [f64],
    action_upper: &'a [f64],
    info: &'a StateInfo,
    config: &'a gfi_core::LearnerConfig,
}

/// One entry line of `gfi inspect`.
#[derive(Serialize)]
struct InspectEntry<'a> {
    kind: &'static str,
    index: usize,
    action: &'a [f64],
    /// `null` for a failed trial.
    result: Option<&'a [f64]>,
    /// `null` for a failed trial (whose effort is infinite, which JSON cannot carry).
    effort: Option<f64>,
    in_range: bool,
    origin: gfi_core::Origin,
}

/// The table as JSON lines: a header object (`"kind": "state"`: dimensions, counts, the
/// desired region, the action box, what gfi stored, the learner's configuration), then one
/// object per entry in execution order (`"kind": "entry"`: index, action, result, effort,
/// in-range flag, origin; a failed trial has `null` result and effort).
pub fn inspect_lines(view: &StateView) -> Result<Vec<String>, ExperimentError> {
    let info = StateInfo::of(view)?.unwrap_or_else(|| StateInfo::unknown(view));
    let mut lines = Vec::with_capacity(view.entries().len() + 1);
    lines.push(line(&InspectHeader {
        kind: "state",
        format_version: gfi_core::FORMAT_VERSION,
        task_dim: view.task_dim(),
        action_dim: view.action_dim(),
        iterations: view.iteration(),
        entries: view.entries().len(),
        pending: view.pending_id(),
        region_lower: &view.config().region.lower,
        region_upper: &view.config().region.upper,
        action_lower: view.bounds().lower(),
        action_upper: view.bounds().upper(),
        info: &info,
        config: view.config(),
    })?);
    for (index, e) in view.entries().iter().enumerate() {
        lines.push(line(&InspectEntry {
            kind: "entry",
            index,
            action: &e.action,
            result: e.result.as_deref(),
            effort: e.effort.is_finite().then_some(e.effort),
            in_range: e.in_range,
            origin: e.origin,
        })?);
    }
    Ok(lines)
}

/// One value as one JSON line.
fn line<T: Serialize>(value: &T) -> Result<String, ExperimentError> {
    serde_json::to_string(value).map_err(|e| ExperimentError::Json(e.to_string()))
}
