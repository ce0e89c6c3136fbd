//! Learners whose dimensions are known only at run time.
//!
//! `gfi_core::Learner<N, M>` is const-generic. Python chooses N (1–3) and M (1–64) at run time,
//! so every pair is instantiated once, behind the object-safe trait [`Shaped`] (one vtable per
//! shape), and [`dispatch`] picks the instantiation for (n, m). Each instantiation is the core's
//! own learner, so a Python learner behaves and saves exactly as a Rust `Learner<N, M>` (and as
//! the `gfi` tool's) does.
//!
//! Padding M to a few sizes would build faster but is not exact: a local modification draws one
//! normal deviate per action component (and Moore's uniform candidates one uniform each), so
//! extra components shift the random stream, and the saved state would carry the padded M
//! (see `docs/python.md`).

use std::any::Any;

use gfi_core::query::{self, BracketRule};
use gfi_core::{
    ActionBounds, GfiError, Learner, LearnerConfig, Origin, Outcome, Penalty, Performance,
    PlantFailure, Proposal,
};

/// The largest task (result) dimension the package learns.
pub(crate) const MAX_TASK_DIM: usize = 3;
/// The largest action dimension the package learns.
pub(crate) const MAX_ACTION_DIM: usize = 64;
/// The most proposals the core holds pending at once.
pub(crate) const MAX_PENDING: usize = gfi_core::limits::MAX_PENDING;

/// A proposal with its vectors as `Vec`s.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Asked {
    /// The id to tell its outcome with.
    pub(crate) id: u64,
    /// The action to execute (M values).
    pub(crate) action: Vec<f64>,
    /// The goal it aims at (N values; random fill-in and seeds have none).
    pub(crate) goal: Option<Vec<f64>>,
    /// How it was produced.
    pub(crate) origin: Origin,
    /// The table entry (index) its local candidates were built around, if any.
    pub(crate) source: Option<usize>,
}

impl<const N: usize, const M: usize> From<Proposal<N, M>> for Asked {
    fn from(p: Proposal<N, M>) -> Self {
        Asked {
            id: p.id,
            action: p.action.to_vec(),
            goal: p.goal.map(|g| g.to_vec()),
            origin: p.origin,
            source: p.source,
        }
    }
}

/// An outcome as the caller tells it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Told<'a> {
    /// The plant's result (N values) and effort.
    Success {
        /// The result.
        result: &'a [f64],
        /// The effort.
        effort: f64,
    },
    /// The plant failed (stored as a failed entry).
    Failure(&'a str),
}

/// The operation-mode lookup rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rule {
    /// The lowest-penalty entry's action.
    Best,
    /// A convex blend bracketing the goal, from the `pool` lowest-penalty entries.
    Bracketing {
        /// Entries searched for partners.
        pool: usize,
    },
}

/// The table as flat columns (row-major).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Columns {
    /// n × M actions.
    pub(crate) actions: Vec<f64>,
    /// n × N results (NaN for a failure).
    pub(crate) results: Vec<f64>,
    /// n efforts (+∞ for a failure).
    pub(crate) efforts: Vec<f64>,
    /// n origins.
    pub(crate) origins: Vec<Origin>,
    /// n in-range flags.
    pub(crate) in_range: Vec<bool>,
    /// n goodness values.
    pub(crate) goodness: Vec<f64>,
}

/// What the bindings do with a learner of any shape. Vectors are slices of the learner's
/// lengths (checked: a wrong length is `DimensionMismatch`, never a panic).
pub(crate) trait Shaped: Send + Sync + 'static {
    /// N.
    fn task_dim(&self) -> usize;
    /// M.
    fn action_dim(&self) -> usize;
    /// A copy (for undoing a multi-step change that failed half-way).
    fn clone_box(&self) -> Box<dyn Shaped>;
    /// The configuration.
    fn config(&self) -> &LearnerConfig;
    /// The action bounds.
    fn bounds(&self) -> &ActionBounds;
    /// Executions so far.
    fn iteration(&self) -> u64;
    /// Successful entries.
    fn successes(&self) -> usize;
    /// The metadata text.
    fn metadata(&self) -> Option<&str>;
    /// Sets the metadata text.
    fn set_metadata(&mut self, metadata: Option<String>) -> Result<(), GfiError>;
    /// The pending proposals, oldest first (increasing ids).
    fn pending(&self) -> Vec<Asked>;
    /// How many proposals are pending.
    fn pending_count(&self) -> usize;
    /// `k` new proposals beside those pending, without an effort model (the core's
    /// `propose_batch_blind`: with nothing pending, `k` = 1 is `propose_blind`, to the bit).
    /// `k` = 0 is `InvalidConfig`, more than `MAX_PENDING` pending in all `TooLarge`; on an
    /// error nothing changes.
    fn ask(&mut self, k: usize) -> Result<Vec<Asked>, GfiError>;
    /// Stores the outcome of pending proposal `id` (any pending id, in any order).
    fn record(&mut self, id: u64, told: Told<'_>) -> Result<(), GfiError>;
    /// Stores a seed the caller executed.
    fn record_seed(&mut self, action: &[f64], told: Told<'_>) -> Result<(), GfiError>;
    /// The whole state as bytes.
    fn to_bytes(&self) -> Result<Vec<u8>, GfiError>;
    /// The table's columns.
    fn columns(&self) -> Columns;
    /// The action for each goal of `goals` (g × N, flat), appended to `out` (g × M, flat).
    fn lookup(
        &self,
        goals: &[f64],
        rule: Rule,
        penalty: &Penalty,
        out: &mut Vec<f64>,
    ) -> Result<(), GfiError>;
    /// Best-entry performance over `goals` (g × N, flat).
    fn performance(&self, goals: &[f64], penalty: &Penalty) -> Result<Performance, GfiError>;
    /// The learner itself, for a plant that exists only at one shape.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

/// `v` as an array of length `L`, or `DimensionMismatch` naming `what`.
fn array<const L: usize>(v: &[f64], what: &'static str) -> Result<[f64; L], GfiError> {
    v.try_into().map_err(|_| GfiError::DimensionMismatch { what, expected: L, got: v.len() })
}

fn outcome<const N: usize>(told: Told<'_>) -> Result<Result<Outcome<N>, PlantFailure>, GfiError> {
    Ok(match told {
        Told::Success { result, effort } => {
            Ok(Outcome { result: array::<N>(result, "result")?, effort })
        }
        Told::Failure(reason) => Err(PlantFailure { reason: reason.to_owned() }),
    })
}

/// `flat` cut into rows of `L`, or `DimensionMismatch` when its length is no multiple of `L`.
fn rows<const L: usize>(flat: &[f64], what: &'static str) -> Result<Vec<[f64; L]>, GfiError> {
    if !flat.len().is_multiple_of(L) {
        return Err(GfiError::DimensionMismatch { what, expected: L, got: flat.len() % L });
    }
    flat.chunks_exact(L).map(|c| array::<L>(c, what)).collect()
}

impl<const N: usize, const M: usize> Shaped for Learner<N, M> {
    fn task_dim(&self) -> usize {
        N
    }
    fn action_dim(&self) -> usize {
        M
    }
    fn clone_box(&self) -> Box<dyn Shaped> {
        Box::new(self.clone())
    }
    fn config(&self) -> &LearnerConfig {
        Learner::config(self)
    }
    fn bounds(&self) -> &ActionBounds {
        Learner::bounds(self)
    }
    fn iteration(&self) -> u64 {
        Learner::iteration(self)
    }
    fn successes(&self) -> usize {
        self.table().successes()
    }
    fn metadata(&self) -> Option<&str> {
        Learner::metadata(self)
    }
    fn set_metadata(&mut self, metadata: Option<String>) -> Result<(), GfiError> {
        Learner::set_metadata(self, metadata)
    }
    fn pending(&self) -> Vec<Asked> {
        self.pending_proposals().into_iter().map(Asked::from).collect()
    }
    fn pending_count(&self) -> usize {
        Learner::pending_count(self)
    }
    fn ask(&mut self, k: usize) -> Result<Vec<Asked>, GfiError> {
        Ok(self.propose_batch_blind(k)?.into_iter().map(Asked::from).collect())
    }
    fn record(&mut self, id: u64, told: Told<'_>) -> Result<(), GfiError> {
        Learner::record(self, id, outcome::<N>(told)?).map(drop)
    }
    fn record_seed(&mut self, action: &[f64], told: Told<'_>) -> Result<(), GfiError> {
        Learner::record_seed(self, array::<M>(action, "seed action")?, outcome::<N>(told)?)
            .map(drop)
    }
    fn to_bytes(&self) -> Result<Vec<u8>, GfiError> {
        Learner::to_bytes(self)
    }
    fn columns(&self) -> Columns {
        let entries = self.table().entries();
        let n = entries.len();
        let mut c = Columns {
            actions: Vec::with_capacity(n * M),
            results: Vec::with_capacity(n * N),
            efforts: Vec::with_capacity(n),
            origins: Vec::with_capacity(n),
            in_range: Vec::with_capacity(n),
            goodness: Vec::with_capacity(n),
        };
        for e in entries {
            c.actions.extend_from_slice(&e.action);
            c.results.extend_from_slice(&e.result.unwrap_or([f64::NAN; N]));
            c.efforts.push(e.effort);
            c.origins.push(e.origin);
            c.in_range.push(e.in_range);
            c.goodness.push(e.goodness);
        }
        c
    }
    fn lookup(
        &self,
        goals: &[f64],
        rule: Rule,
        penalty: &Penalty,
        out: &mut Vec<f64>,
    ) -> Result<(), GfiError> {
        let goals = rows::<N>(goals, "goal")?;
        out.reserve(goals.len() * M);
        for g in &goals {
            let action = match rule {
                Rule::Best => {
                    let best = query::best_entry(self.table(), g, penalty)?;
                    self.table().entries()[best.index].action
                }
                Rule::Bracketing { pool } => {
                    if self.table().successes() == 0 {
                        return Err(GfiError::EmptyTable);
                    }
                    query::bracketed_action_by(
                        self.table(),
                        g,
                        penalty,
                        pool,
                        Learner::bounds(self),
                        BracketRule::LeastPenalty,
                    )?
                    .action
                }
            };
            out.extend_from_slice(&action);
        }
        Ok(())
    }
    fn performance(&self, goals: &[f64], penalty: &Penalty) -> Result<Performance, GfiError> {
        let goals = rows::<N>(goals, "goal")?;
        query::performance(self.table(), &goals, penalty)
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// Something to do with a learner of the shape `(N, M)`, chosen at run time by [`dispatch`].
pub(crate) trait Visit {
    /// What it gives.
    type Out;
    /// Does it at the shape `(N, M)`.
    fn visit<const N: usize, const M: usize>(self) -> Self::Out;
}

/// A new learner (the checks of [`Learner::new`]).
pub(crate) struct New {
    /// The configuration.
    pub(crate) config: LearnerConfig,
    /// The action bounds.
    pub(crate) bounds: ActionBounds,
}

impl Visit for New {
    type Out = Result<Box<dyn Shaped>, GfiError>;
    fn visit<const N: usize, const M: usize>(self) -> Self::Out {
        Ok(Box::new(Learner::<N, M>::new(self.config, self.bounds)?))
    }
}

/// A learner decoded from a saved state (the checks of [`Learner::from_bytes`]).
pub(crate) struct FromBytes<'a>(pub(crate) &'a [u8]);

impl Visit for FromBytes<'_> {
    type Out = Result<Box<dyn Shaped>, GfiError>;
    fn visit<const N: usize, const M: usize>(self) -> Self::Out {
        Ok(Box::new(Learner::<N, M>::from_bytes(self.0)?))
    }
}

/// One match arm per action dimension for task dimension `$n`.
macro_rules! arms {
    ($n:literal, $m:expr, $v:expr; $($mm:literal)*) => {
        match $m {
            $($mm => Some($v.visit::<$n, $mm>()),)*
            _ => None,
        }
    };
}

/// Every action dimension 1..=64 (must match [`MAX_ACTION_DIM`]).
macro_rules! all_m {
    ($n:literal, $m:expr, $v:expr) => {
        arms!($n, $m, $v;
            1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31
            32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59
            60 61 62 63 64)
    };
}

/// `visitor` at the shape `(n, m)`; `None` outside 1..=[`MAX_TASK_DIM`] ×
/// 1..=[`MAX_ACTION_DIM`].
pub(crate) fn dispatch<V: Visit>(n: usize, m: usize, visitor: V) -> Option<V::Out> {
    match n {
        1 => all_m!(1, m, visitor),
        2 => all_m!(2, m, visitor),
        3 => all_m!(3, m, visitor),
        _ => None,
    }
}
