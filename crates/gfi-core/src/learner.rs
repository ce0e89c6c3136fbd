//! The learners: Guided Table Fill In (GFI), Moore's SAB-style learner and random fill-in (RFI),
//! sharing one table, one query and one seeded random stream.

use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::goal::{GoalChoice, GoalPart, Region};
use crate::index::SearchScratch;
use crate::limits;
use crate::local_linear::{self, EffortModel, LinearEffort, LocalLinearConfig};
use crate::plant::{ActionBounds, Outcome, Plant, PlantFailure};
use crate::query::{BracketRule, Penalty, Scored, affine_weights, best_entries, bracket_into};
use crate::rng::{GfiRng, standard_normal, stream, uniform, weighted_index};
use crate::screen::{RunningMedian, log_p_below, log_p_within};
use crate::table::{ActionSearch, Entry, Origin, Table};

/// The units of the screen's tolerances and spreads and of the combinations' degeneracy
/// threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Units {
    /// In the plant's own units: result units for `tol`, `sigma0`, the result sensitivity floor
    /// and `degenerate_tol`; effort units for `effort_tol`, `effort_sigma0`, `goal_effort` and
    /// the effort sensitivity floor (the spec's defaults are for mm and (rad/s²)²).
    Absolute,
    /// Scale-free (ours): the result quantities are fractions of the desired region's width
    /// (its largest extent, where along the axis of a [`GoalChoice::OpenFrontier`] the
    /// explored width stands in; 1 if it has none), the effort quantities fractions of the running
    /// effort scale, the median effort of the table's successful entries (1 until one exists or
    /// while it is 0). Scaling a plant's results or efforts by any power of two then changes
    /// nothing the learner decides (tested bit for bit).
    Relative,
}

/// Parameters of the probability-of-success screen (see [`crate::screen`]). The `Default` is
/// the spec's proposal in absolute units (the paper's configuration and Moore's);
/// [`ScreenConfig::scale_free`] is ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScreenConfig {
    /// Result tolerance τ around the goal (default 10 result units).
    pub tol: f64,
    /// Base spread σ0 of the result model (default 1).
    pub sigma0: f64,
    /// Scale on the spread growth with action distance (default 1: the median sensitivity).
    pub spread_scale: f64,
    /// Whether effort is a screened dimension (GFI: yes; Moore's original: no).
    pub effort_dimension: bool,
    /// What the effort dimension asks of a candidate (default: the unattainable goal effort).
    pub effort_target: EffortTarget,
    /// The unattainable goal effort (default 0).
    pub goal_effort: f64,
    /// Effort tolerance τ_e (default 10).
    pub effort_tol: f64,
    /// Base spread σ0_e of the effort model (default 1).
    pub effort_sigma0: f64,
    /// Use the plant's predicted effort of the candidate as the effort mean when available
    /// (default); otherwise the nearest entry's effort.
    pub predicted_effort: bool,
    /// Floor of the sensitivities (default 1e-6).
    pub sensitivity_floor: f64,
    /// How the nearest stored action is searched (default: budgeted, which is exact on tables
    /// of up to about 1500 entries and logarithmic in cost beyond; ours).
    pub action_search: ActionSearch,
    /// The units of `tol`, `sigma0`, `goal_effort`, `effort_tol`, `effort_sigma0` and
    /// `sensitivity_floor` (default absolute).
    pub units: Units,
}

impl Default for ScreenConfig {
    fn default() -> Self {
        Self {
            tol: 10.0,
            sigma0: 1.0,
            spread_scale: 1.0,
            effort_dimension: true,
            effort_target: EffortTarget::Unattainable,
            goal_effort: 0.0,
            effort_tol: 10.0,
            effort_sigma0: 1.0,
            predicted_effort: true,
            sensitivity_floor: 1e-6,
            action_search: ActionSearch::default(),
            units: Units::Absolute,
        }
    }
}

impl ScreenConfig {
    /// Our scale-free screen: τ = 0.4 % and σ0 = 0.04 % of the region's width (10 and 1 mm on
    /// the 2.5 m task, the spec's values there), τ_e = 10 % and σ0_e = 1 % of the median
    /// effort, spreads 7 × the median sensitivities.
    pub fn scale_free() -> Self {
        Self {
            tol: 0.004,
            sigma0: 0.0004,
            spread_scale: 7.0,
            effort_tol: 0.1,
            effort_sigma0: 0.01,
            sensitivity_floor: 1e-9,
            units: Units::Relative,
            ..Self::default()
        }
    }
}

/// What the screen's effort dimension counts as success.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EffortTarget {
    /// An effort within `effort_tol` of the unattainable `goal_effort` (the spec's reading of
    /// the paper and Moore's: lower is always likelier to succeed, whatever the goal needs).
    Unattainable,
    /// An effort below the incumbent's: the lowest effort among the goal's lowest-penalty
    /// entries (GFI's combination pool) that reach it within `tol`. Where none does — a goal
    /// beyond what the table reaches — the effort dimension drops out and reaching the goal is
    /// success (ours: a long throw needs more effort than any short one, and should not be
    /// screened out for it).
    Incumbent,
    /// [`EffortTarget::Unattainable`] where some entry of the goal's pool reaches it within
    /// `tol`, nothing beyond: effort is pressed down where the table already reaches, and a
    /// goal beyond its reach is screened for reaching it only (ours).
    UnattainableWithinReach,
}

/// How the n + 1 members of a combination are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CombinationWeighting {
    /// Probability ∝ 1/(1 + rank)², rank by penalty for the current goal (the spec's reading
    /// of "the 'best' points having a higher probability"). Uses no goodness, so the table
    /// keeps none.
    PenaltyRank,
    /// Probability ∝ (p_good + 0.05)² (the literal "good" samples), within the same pool.
    Goodness,
    /// Probability ∝ (p_good + 0.05)² / (1 + rank)²: the best for the goal among the good.
    RankAndGoodness,
}

impl CombinationWeighting {
    /// Whether the weighting reads goodness (the table keeps goodness only then).
    pub fn uses_goodness(self) -> bool {
        !matches!(self, CombinationWeighting::PenaltyRank)
    }
}

/// `InvalidConfig` unless the count `n` is at least 1.
fn at_least_one(name: &'static str, n: usize) -> Result<(), GfiError> {
    if n == 0 {
        return Err(GfiError::InvalidConfig { name, value: 0.0, reason: "must be >= 1" });
    }
    Ok(())
}

/// `InvalidConfig` unless `v` is finite and positive.
fn finite_positive(name: &'static str, v: f64) -> Result<(), GfiError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(GfiError::InvalidConfig { name, value: v, reason: "must be finite and > 0" });
    }
    Ok(())
}

/// How GFI picks a goal inside the explored range ([`GoalPart::Inside`], drawn by
/// [`GoalChoice::OpenFrontier`]); goals from other parts are unaffected.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(deny_unknown_fields)]
pub enum InsideGoals {
    /// As every other goal: the hardest of `goal_candidates` draws.
    #[default]
    Hardest,
    /// Checks the operation-mode lookup where it is least sure, and mends where it misses
    /// (ours). Among `draws` uniform draws inside the range, the goal whose bracket
    /// ([`crate::query::bracketed_action_by`] with [`BracketRule::LeastSpread`] from the
    /// `combination_pool` lowest-penalty entries) spreads most, a goal without a bracket first,
    /// is the trial's goal, and the trial is the bracket's action itself, unscreened (origin
    /// `Combination`, one candidate). When it lands farther from the goal than `accuracy`,
    /// that goal is the learner's hole: the next inside goal is the hole, searched for as any
    /// goal. Every check is a counted trial and is stored.
    VerifyLookup {
        /// Goals drawn (≥ 1).
        draws: usize,
        /// The largest distance from the goal (result units, Euclidean) at which a check hits:
        /// the accuracy the table's user asks of the lookup. `None`: the screen's tolerance
        /// (`ScreenConfig::tol`, in its units).
        #[serde(default)]
        accuracy: Option<f64>,
    },
}

/// Guided Table Fill In. `GfiConfig::default()` is our best learner; [`GfiConfig::paper`] is
/// the paper's algorithm with the spec's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GfiConfig {
    /// Random modifications of the best entry per iteration (paper 5, ours 2).
    pub local_candidates: usize,
    /// Their per-component standard deviation as a fraction of the bound width (default
    /// 0.025, i.e. 0.05·v_max for bounds ±v_max).
    pub local_sigma_fraction: f64,
    /// Interpolation/extrapolation candidates per iteration (paper 5, ours 2).
    pub combination_candidates: usize,
    /// How many of the lowest-penalty entries combinations are drawn from (default 32; under
    /// 1/(1+rank)² the ranks beyond hold under 2% of the weight).
    pub combination_pool: usize,
    /// How members are drawn.
    pub weighting: CombinationWeighting,
    /// Largest |λ| accepted (default 10: large extrapolations are kept).
    pub max_lambda: f64,
    /// Sets whose results span less than this (|det|^(1/n), in the screen's units) are
    /// degenerate (paper 1 result unit; ours 0.04 % of the region's width).
    pub degenerate_tol: f64,
    /// The screen.
    pub screen: ScreenConfig,
    /// The local-linear candidate source (ours; `None` in the paper's configuration).
    pub local_linear: Option<LocalLinearConfig>,
    /// Goals drawn per iteration; GFI aims at the one whose best entry has the largest penalty
    /// (ours: 3; the paper's single draw: 1).
    pub goal_candidates: usize,
    /// How goals inside the explored range are picked (ours; the paper and
    /// [`GfiConfig::default`]: [`InsideGoals::Hardest`]).
    #[serde(default)]
    pub inside_goals: InsideGoals,
}

impl Default for GfiConfig {
    /// Our best learner: the local-linear source with its null-space effort descent (4
    /// candidates), 2 local modifications and 2 combinations, the hardest of 3 goals, a
    /// scale-free screen with spreads 7 × the median sensitivities.
    fn default() -> Self {
        Self {
            local_candidates: 2,
            combination_candidates: 2,
            // Goodness would not change our learner's numbers (docs/reproduction.md), so it
            // is not kept.
            weighting: CombinationWeighting::PenaltyRank,
            degenerate_tol: 0.0004,
            screen: ScreenConfig::scale_free(),
            local_linear: Some(LocalLinearConfig::default()),
            goal_candidates: 3,
            ..Self::paper()
        }
    }
}

impl GfiConfig {
    /// The paper's algorithm with the spec's defaults: 5 local modifications, 5 combinations
    /// whose members are drawn by rank for the goal and by goodness (the paper's "'good'
    /// samples" with "the 'best' points having a higher probability"), the screen in absolute
    /// units (τ = 10, σ0 = 1, τ_e = 10, σ0_e = 1), one goal per iteration, no local-linear
    /// source.
    pub fn paper() -> Self {
        Self {
            local_candidates: 5,
            local_sigma_fraction: 0.025,
            combination_candidates: 5,
            combination_pool: 32,
            weighting: CombinationWeighting::RankAndGoodness,
            max_lambda: 10.0,
            degenerate_tol: 1.0,
            screen: ScreenConfig::default(),
            local_linear: None,
            goal_candidates: 1,
            inside_goals: InsideGoals::Hardest,
        }
    }

    /// Ours for a range not known in advance (range expansion into an open range, as on the
    /// flexible PUMA): [`GfiConfig::default`] with the screen's effort dimension asking only
    /// for less effort than the goal's incumbent ([`EffortTarget::Incumbent`]), so that a goal
    /// beyond the table's reach is screened for reaching it, and within reach for beating the
    /// effort the table has there. On a known region [`GfiConfig::default`] is better (it
    /// presses effort down harder); the measurements are in `docs/gfi-core.md`.
    pub fn open_range() -> Self {
        let mut c = Self::default();
        c.screen.effort_target = EffortTarget::Incumbent;
        c
    }

    /// Candidates one iteration generates at most.
    fn candidates_per_iteration(&self) -> Result<usize, GfiError> {
        let ll = self.local_linear.as_ref().map_or(0, |l| l.trust_radii.as_slice().len());
        limits::checked_sum(
            "candidates per iteration",
            &[self.local_candidates, self.combination_candidates, ll],
            limits::MAX_CANDIDATES,
        )
    }
}

/// Moore's SAB-style learner: nearest-result inverse model, local random changes of that entry
/// and uniform random candidates, the same screen without the effort dimension; no goodness, no
/// interpolation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MooreConfig {
    /// Local modifications per iteration (default 5).
    pub local_candidates: usize,
    /// Their spread as a fraction of the bound width (default 0.025).
    pub local_sigma_fraction: f64,
    /// Uniform candidates over the action bounds per iteration (default 5).
    pub uniform_candidates: usize,
    /// The screen (its `effort_dimension` is ignored: always off).
    pub screen: ScreenConfig,
}

impl Default for MooreConfig {
    fn default() -> Self {
        Self {
            local_candidates: 5,
            local_sigma_fraction: 0.025,
            uniform_candidates: 5,
            screen: ScreenConfig { effort_dimension: false, ..ScreenConfig::default() },
        }
    }
}

/// Random fill-in: actions uniform over a box (which may be smaller than the bounds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RfiConfig {
    /// The sampling box.
    pub sampling: ActionBounds,
}

impl RfiConfig {
    /// Random fill-in over the whole action box of a plant.
    pub fn from_bounds(bounds: &ActionBounds) -> Self {
        Self { sampling: bounds.clone() }
    }
}

/// Which learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// Guided Table Fill In.
    Gfi(GfiConfig),
    /// Moore's SAB-style learner.
    Moore(MooreConfig),
    /// Random fill-in.
    Rfi(RfiConfig),
}

/// Everything that defines a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    /// The learner.
    pub method: Method,
    /// The desired region of task space (goals, the in-range flag).
    pub region: Region,
    /// Goal choice.
    pub goal: GoalChoice,
    /// Goodness neighbourhood K (default 5).
    pub goodness_k: usize,
    /// Penalty.
    pub penalty: Penalty,
    /// Master seed.
    pub seed: u64,
    /// Index of this run's random stream under the master seed.
    pub stream_index: u64,
}

impl LearnerConfig {
    /// A configuration with the defaults for `method` over `region`.
    pub fn new(method: Method, region: Region, seed: u64) -> Self {
        Self {
            method,
            region,
            goal: GoalChoice::Uniform,
            goodness_k: 5,
            penalty: Penalty::default(),
            seed,
            stream_index: 0,
        }
    }

    /// Checks every parameter for an `n`-dimensional task and `m`-dimensional actions: ranges,
    /// finiteness, and every count against its bound in [`crate::limits`] (sums of counts are
    /// formed without wrapping).
    pub fn validate(&self, n: usize, m: usize) -> Result<(), GfiError> {
        at_least_one("task dimension", n)?;
        at_least_one("action dimension", m)?;
        self.region.validate(n)?;
        self.goal.validate(n)?;
        at_least_one("goodness_k", self.goodness_k)?;
        limits::at_most("goodness_k", self.goodness_k, limits::MAX_GOODNESS_K)?;
        self.penalty.validate()?;
        let screen_ok = |s: &ScreenConfig| -> Result<(), GfiError> {
            for (name, v) in [
                ("tol", s.tol),
                ("sigma0", s.sigma0),
                ("effort_tol", s.effort_tol),
                ("effort_sigma0", s.effort_sigma0),
                ("sensitivity_floor", s.sensitivity_floor),
            ] {
                finite_positive(name, v)?;
            }
            if !(s.spread_scale.is_finite() && s.spread_scale >= 0.0) {
                return Err(GfiError::InvalidConfig {
                    name: "spread_scale",
                    value: s.spread_scale,
                    reason: "must be >= 0",
                });
            }
            if let ActionSearch::Budgeted { leaves } = s.action_search {
                at_least_one("leaves", leaves)?;
                limits::at_most("search leaves", leaves, limits::MAX_SEARCH_LEAVES)?;
            }
            if !s.goal_effort.is_finite() {
                return Err(GfiError::InvalidConfig {
                    name: "goal_effort",
                    value: s.goal_effort,
                    reason: "must be finite",
                });
            }
            Ok(())
        };
        let sigma_ok = |f: f64| {
            if f.is_finite() && f > 0.0 {
                Ok(())
            } else {
                Err(GfiError::InvalidConfig {
                    name: "local_sigma_fraction",
                    value: f,
                    reason: "must be > 0",
                })
            }
        };
        match &self.method {
            Method::Gfi(g) => {
                screen_ok(&g.screen)?;
                sigma_ok(g.local_sigma_fraction)?;
                let total = g.candidates_per_iteration()?;
                if total == 0 {
                    return Err(GfiError::InvalidConfig {
                        name: "candidates",
                        value: 0.0,
                        reason: "need at least one",
                    });
                }
                at_least_one("goal_candidates", g.goal_candidates)?;
                limits::at_most("goal candidates", g.goal_candidates, limits::MAX_CANDIDATES)?;
                if let InsideGoals::VerifyLookup { draws, accuracy } = g.inside_goals {
                    if let Some(a) = accuracy {
                        finite_positive("lookup check accuracy", a)?;
                    }
                    at_least_one("inside goal draws", draws)?;
                    limits::at_most("inside goal draws", draws, limits::MAX_CANDIDATES)?;
                }
                if let Some(ll) = &g.local_linear {
                    at_least_one("local-linear neighbours", ll.neighbours)?;
                    limits::at_most(
                        "local-linear neighbours",
                        ll.neighbours,
                        limits::MAX_COMBINATION_POOL,
                    )?;
                    limits::at_most(
                        "local-linear effort iterations",
                        ll.effort_iterations,
                        limits::MAX_CANDIDATES,
                    )?;
                    finite_positive("local-linear ridge", ll.ridge)?;
                    for &r in ll.trust_radii.as_slice() {
                        finite_positive("local-linear trust radius", r)?;
                    }
                }
                limits::at_most(
                    "combination pool",
                    g.combination_pool,
                    limits::MAX_COMBINATION_POOL,
                )?;
                if !(g.max_lambda.is_finite() && g.max_lambda >= 1.0) {
                    return Err(GfiError::InvalidConfig {
                        name: "max_lambda",
                        value: g.max_lambda,
                        reason: "must be >= 1",
                    });
                }
                if !(g.degenerate_tol.is_finite() && g.degenerate_tol >= 0.0) {
                    return Err(GfiError::InvalidConfig {
                        name: "degenerate_tol",
                        value: g.degenerate_tol,
                        reason: "must be >= 0",
                    });
                }
            }
            Method::Moore(c) => {
                screen_ok(&c.screen)?;
                sigma_ok(c.local_sigma_fraction)?;
                let total = limits::checked_sum(
                    "candidates per iteration",
                    &[c.local_candidates, c.uniform_candidates],
                    limits::MAX_CANDIDATES,
                )?;
                if total == 0 {
                    return Err(GfiError::InvalidConfig {
                        name: "candidates",
                        value: 0.0,
                        reason: "need at least one",
                    });
                }
            }
            Method::Rfi(r) => r.sampling.check_dim(m, "sampling box")?,
        }
        Ok(())
    }
}

/// What one iteration did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport<const N: usize, const M: usize> {
    /// Iterations completed, this one included (seeds count as iterations).
    pub iteration: u64,
    /// The proposal's id ([`Proposal::id`]; a seed's is its iteration). Equal to `iteration`
    /// unless several proposals were pending.
    pub id: u64,
    /// The goal (RFI and seeds have none).
    pub goal: Option<[f64; N]>,
    /// The action executed.
    pub action: [f64; M],
    /// How it was produced.
    pub origin: Origin,
    /// Its log probability of success, when screened.
    pub log_p: Option<f64>,
    /// Number of candidates screened.
    pub candidates: usize,
    /// The outcome; `None` when the plant failed.
    pub outcome: Option<Outcome<N>>,
}

/// A learner: the table, the random stream and the configuration.
#[derive(Debug, Clone)]
pub struct Learner<const N: usize, const M: usize> {
    pub(crate) config: LearnerConfig,
    pub(crate) bounds: ActionBounds,
    pub(crate) table: Table<N, M>,
    pub(crate) rng: GfiRng,
    pub(crate) iteration: u64,
    /// Running medians of |Δresult_k| / d (one per task dimension) and |Δeffort| / d.
    pub(crate) sensitivity: Vec<RunningMedian>,
    /// Running median of the successful entries' efforts (the scale-free screen's effort
    /// scale; derived from the entries, rebuilt on load).
    pub(crate) effort_median: RunningMedian,
    // Scratch, reused across iterations.
    /// Candidates: action, origin, and a stored entry near it (`usize::MAX`: none known).
    candidates: Vec<([f64; M], Origin, usize)>,
    pool: Vec<Scored>,
    weights: Vec<f64>,
    members: Vec<usize>,
    member_results: Vec<[f64; N]>,
    lambda: Vec<f64>,
    sens_scratch: Vec<f64>,
    /// The nearest stored action of each candidate, found by the screen.
    candidate_nearest: Vec<Option<(usize, f64)>>,
    search_scratch: SearchScratch,
    neighbours: Vec<(f64, u32)>,
    local_points: Vec<([f64; M], [f64; N], f64)>,
    /// The proposals waiting for their outcomes, in increasing id order (saved with the
    /// state).
    pub(crate) pending: Vec<Pending<N, M>>,
    /// A goal whose lookup check missed ([`InsideGoals::VerifyLookup`]): the next goal
    /// inside the range (saved with the state).
    pub(crate) hole: Option<[f64; N]>,
    /// The application's opaque text ([`Learner::set_metadata`]; saved with the state).
    pub(crate) metadata: Option<String>,
}

/// A trial proposed and not yet recorded: what [`Learner::propose`] and
/// [`Learner::propose_batch`] return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal<const N: usize, const M: usize> {
    /// The id to pass to [`Learner::record`]. Ids increase by one with every proposal; with one
    /// proposal pending at a time it is the number of executions the table will hold once
    /// this one is recorded (seeds included).
    pub id: u64,
    /// The action to execute.
    pub action: [f64; M],
    /// The goal it aims at (random fill-in has none).
    pub goal: Option<[f64; N]>,
    /// How it was produced.
    pub origin: Origin,
    /// Its log probability of success, when screened.
    pub log_p: Option<f64>,
    /// Number of candidates screened.
    pub candidates: usize,
    /// The stored entry the trial's candidates were built around (GFI: the goal's best entry
    /// not already the source of another pending proposal, when the pool has one; Moore: the
    /// entry nearest the goal), if any.
    pub source: Option<usize>,
}

/// The learner's record of a pending proposal: the proposal and the nearest stored action the
/// screen found for it (reused for the sensitivity sample when the outcome arrives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending<const N: usize, const M: usize> {
    pub(crate) id: u64,
    pub(crate) action: [f64; M],
    pub(crate) origin: Origin,
    pub(crate) goal: Option<[f64; N]>,
    pub(crate) log_p: Option<f64>,
    pub(crate) candidates: usize,
    /// `Some(x)`: the screen's answer x; `None`: search when the outcome arrives.
    pub(crate) nearest: Option<Option<(usize, f64)>>,
    /// Whether the trial checks the operation-mode lookup for `goal`
    /// ([`InsideGoals::VerifyLookup`]).
    pub(crate) checks_lookup: bool,
    /// The entry the candidates were built around ([`Proposal::source`]).
    pub(crate) source: Option<usize>,
    /// The screen's predicted effort of the action, when screened: what the learner believes
    /// the trial will cost while it is in flight (the goal choice of the next proposals).
    pub(crate) predicted_effort: Option<f64>,
}

impl<const N: usize, const M: usize> Pending<N, M> {
    fn public(&self) -> Proposal<N, M> {
        Proposal {
            id: self.id,
            action: self.action,
            goal: self.goal,
            origin: self.origin,
            log_p: self.log_p,
            candidates: self.candidates,
            source: self.source,
        }
    }
}

/// A stand-in plant with no effort model, for [`Learner::propose_blind`] (never executed).
struct NoModel<const N: usize, const M: usize>;

impl<const N: usize, const M: usize> Plant<N, M> for NoModel<N, M> {
    fn bounds(&self) -> ActionBounds {
        // Not consulted by a proposal; any valid bounds will do.
        ActionBounds::zeros(M)
    }
    fn execute(&mut self, _a: &[f64; M]) -> Result<Outcome<N>, PlantFailure> {
        Err(PlantFailure { reason: "no plant: the caller executes its proposals".into() })
    }
}

/// The plant's predicted effort around an anchor, in scaled action steps δ (a = a₀ + h ⊙ δ
/// with h the half-widths): the analytic gradient when the plant has one, else central finite
/// differences.
struct PlantEffort<'p, P, const N: usize, const M: usize> {
    plant: &'p P,
    a0: [f64; M],
    half: [f64; M],
}

impl<P, const N: usize, const M: usize> PlantEffort<'_, P, N, M> {
    fn action(&self, delta: &nalgebra::SVector<f64, M>) -> [f64; M] {
        std::array::from_fn(|i| self.a0[i] + self.half[i] * delta[i])
    }
}

impl<const N: usize, const M: usize, P: Plant<N, M>> EffortModel<M> for PlantEffort<'_, P, N, M> {
    fn value(&mut self, delta: &nalgebra::SVector<f64, M>) -> Option<f64> {
        self.plant.predicted_effort(&self.action(delta)).filter(|e| e.is_finite())
    }
    fn value_and_gradient(
        &mut self,
        delta: &nalgebra::SVector<f64, M>,
    ) -> Option<(f64, nalgebra::SVector<f64, M>)> {
        let a = self.action(delta);
        let e = self.plant.predicted_effort(&a).filter(|e| e.is_finite())?;
        if let Some(g) = self.plant.effort_gradient(&a) {
            let g = nalgebra::SVector::<f64, M>::from_fn(|i, _| g[i] * self.half[i]);
            return g.iter().all(|v| v.is_finite()).then_some((e, g));
        }
        // Central differences in scaled units (a power of two, so the step is exact).
        let h = 1.0 / 65536.0;
        let mut g = nalgebra::SVector::<f64, M>::zeros();
        for i in 0..M {
            let (mut up, mut down) = (*delta, *delta);
            up[i] += h;
            down[i] -= h;
            g[i] = (self.value(&up)? - self.value(&down)?) / (2.0 * h);
        }
        Some((e, g))
    }
}

/// What [`Learner::new`] checks, for dimensions known at run time (a `Learner<N, M>` passes
/// `N` and `M`; a saved state of any shape its own, [`crate::StateView::from_bytes`]): bounds
/// of `m` components and the configuration valid for an `n`-dimensional task.
pub(crate) fn check_setup(
    config: &LearnerConfig,
    bounds: &ActionBounds,
    n: usize,
    m: usize,
) -> Result<(), GfiError> {
    bounds.check_dim(m, "action bounds")?;
    config.validate(n, m)
}

/// The screen's parameters in the plant's units for this iteration.
struct Effective {
    tol: f64,
    sigma0: f64,
    goal_effort: f64,
    effort_tol: f64,
    effort_sigma0: f64,
    degenerate_tol: f64,
    /// The goal's incumbent effort ([`EffortTarget::Incumbent`]), when some entry reaches it.
    incumbent: Option<f64>,
}

impl<const N: usize, const M: usize> Learner<N, M> {
    /// A learner with an empty table for a plant with `bounds`.
    pub fn new(config: LearnerConfig, bounds: ActionBounds) -> Result<Self, GfiError> {
        check_setup(&config, &bounds, N, M)?;
        let scale: [f64; M] = std::array::from_fn(|i| {
            let w = 0.5 * (bounds.upper()[i] - bounds.lower()[i]);
            if w > 0.0 { w } else { 1.0 }
        });
        let rng = stream(config.seed, "learner", config.stream_index);
        let (goodness, action_index) = match &config.method {
            Method::Gfi(g) => (g.weighting.uses_goodness(), true),
            Method::Moore(_) => (false, true),
            Method::Rfi(_) => (false, false),
        };
        Ok(Self {
            table: Table::new(config.goodness_k, scale, goodness, action_index),
            config,
            bounds,
            rng,
            iteration: 0,
            sensitivity: vec![RunningMedian::default(); N + 1],
            effort_median: RunningMedian::default(),
            candidates: Vec::new(),
            pool: Vec::new(),
            weights: Vec::new(),
            members: Vec::new(),
            member_results: Vec::new(),
            lambda: vec![0.0; N + 1],
            sens_scratch: Vec::with_capacity(N + 1),
            candidate_nearest: Vec::new(),
            search_scratch: SearchScratch::default(),
            neighbours: Vec::new(),
            local_points: Vec::new(),
            pending: Vec::new(),
            hole: None,
            metadata: None,
        })
    }

    /// Reserves room for `additional` more iterations, so that they do not reallocate the
    /// table's, the index's and the sensitivity medians' growing arrays (a clone has exactly the
    /// room it needs, and its first iteration would otherwise copy the whole entry list).
    /// `TooLarge` when the table would pass [`limits::MAX_ENTRIES`] or the memory cannot be
    /// had; nothing is aborted.
    pub fn reserve(&mut self, additional: usize) -> Result<(), GfiError> {
        let room = limits::MAX_ENTRIES.saturating_sub(self.table.len());
        limits::at_most("entries to reserve", additional, room)?;
        let too_large = || GfiError::TooLarge {
            what: "memory for the reserved entries",
            requested: additional as u128,
            limit: room as u128,
        };
        self.table.try_reserve(additional).map_err(|_| too_large())?;
        for m in self.sensitivity.iter_mut().chain([&mut self.effort_median]) {
            m.try_reserve(additional).map_err(|_| too_large())?;
        }
        self.search_scratch.try_reserve(4096).map_err(|_| too_large())?;
        Ok(())
    }

    /// The table.
    pub fn table(&self) -> &Table<N, M> {
        &self.table
    }

    /// The configuration.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }

    /// The action bounds.
    pub fn bounds(&self) -> &ActionBounds {
        &self.bounds
    }

    /// Iterations (executions) so far.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Sets the learner's metadata: an opaque text saved with the state and read back by
    /// [`Learner::from_bytes`] and [`crate::StateView::from_bytes`] (by convention JSON written
    /// by the application, such as the plant's hello with its region and units; gfi-core never
    /// interprets it and nothing the learner does depends on it). `None` removes it. More than
    /// [`limits::MAX_METADATA_BYTES`] bytes is `TooLarge` (carrying the length) and leaves the
    /// metadata as it was.
    pub fn set_metadata(&mut self, metadata: Option<String>) -> Result<(), GfiError> {
        crate::persist::check_metadata(metadata.as_deref())?;
        self.metadata = metadata;
        Ok(())
    }

    /// The learner's metadata ([`Learner::set_metadata`]), if any.
    pub fn metadata(&self) -> Option<&str> {
        self.metadata.as_deref()
    }

    /// The current sensitivity estimates s_k (task dimensions, then effort).
    pub fn sensitivities(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(N + 1);
        self.sensitivities_into(&mut out);
        out
    }

    fn sensitivities_into(&self, out: &mut Vec<f64>) {
        let floor = self.screen().map(|s| s.sensitivity_floor).unwrap_or(1e-6);
        let (rs, es) = self.scales();
        out.clear();
        out.extend(self.sensitivity.iter().enumerate().map(|(k, m)| {
            let f = floor * if k < N { rs } else { es };
            m.median().unwrap_or(f).max(f)
        }));
    }

    /// The result and effort scales of the screen's units: 1 and 1 for absolute units; the
    /// region's largest width (along the axis of an open frontier, the explored width instead)
    /// and the median stored effort for relative units (each 1 when it is 0 or unknown).
    fn scales(&self) -> (f64, f64) {
        let relative = self.screen().is_some_and(|s| s.units == Units::Relative);
        if !relative {
            return (1.0, 1.0);
        }
        let r = &self.config.region;
        // An open frontier has no region width along its axis: the explored one stands in.
        let open = match self.config.goal {
            GoalChoice::OpenFrontier { axis, .. } => Some(axis),
            _ => None,
        };
        let width = (0..N)
            .map(|k| {
                if open == Some(k) {
                    self.table.extent(k).max(r.lower[k]) - r.lower[k]
                } else {
                    r.upper[k] - r.lower[k]
                }
            })
            .fold(0.0, f64::max);
        let effort = self.effort_median.median().unwrap_or(0.0);
        (if width > 0.0 { width } else { 1.0 }, if effort > 0.0 { effort } else { 1.0 })
    }

    /// The lowest effort among the entries of the current pool (the goal's lowest-penalty
    /// entries) whose result is within `tol` of `goal` in every component, if any.
    fn incumbent_effort(&self, goal: &[f64; N], tol: f64) -> Option<f64> {
        let entries = self.table.entries();
        self.pool
            .iter()
            .filter_map(|s| {
                let e = &entries[s.index];
                let r = e.result?;
                (0..N).all(|k| (r[k] - goal[k]).abs() <= tol).then_some(e.effort)
            })
            .reduce(f64::min)
    }

    fn effective(&self, screen: &ScreenConfig, degenerate_tol: f64) -> Effective {
        let (rs, es) = self.scales();
        Effective {
            tol: screen.tol * rs,
            sigma0: screen.sigma0 * rs,
            goal_effort: screen.goal_effort * es,
            effort_tol: screen.effort_tol * es,
            effort_sigma0: screen.effort_sigma0 * es,
            degenerate_tol: degenerate_tol * rs,
            incumbent: None,
        }
    }

    fn screen(&self) -> Option<&ScreenConfig> {
        match &self.config.method {
            Method::Gfi(g) => Some(&g.screen),
            Method::Moore(m) => Some(&m.screen),
            Method::Rfi(_) => None,
        }
    }

    fn check_action(&self, a: &[f64; M]) -> Result<(), GfiError> {
        for i in 0..M {
            if !a[i].is_finite() {
                return Err(GfiError::NonFinite { what: "action", index: i, value: a[i] });
            }
            let (lower, upper) = (self.bounds.lower()[i], self.bounds.upper()[i]);
            if a[i] < lower || a[i] > upper {
                return Err(GfiError::ActionOutOfBounds { index: i, value: a[i], lower, upper });
            }
        }
        Ok(())
    }

    /// The next trial as a seed: no goal, no screen.
    fn seed_trial(&self, action: [f64; M]) -> Pending<N, M> {
        Pending {
            id: self.iteration + 1,
            action,
            origin: Origin::Seed,
            goal: None,
            log_p: None,
            candidates: 0,
            nearest: None,
            checks_lookup: false,
            source: None,
            predicted_effort: None,
        }
    }

    /// `ProposalPending` (with the oldest pending id) while any proposal is pending: the
    /// refusal of every call that executes or stores a trial of its own.
    fn none_pending(&self) -> Result<(), GfiError> {
        match self.pending.first() {
            Some(p) => Err(GfiError::ProposalPending { id: p.id }),
            None => Ok(()),
        }
    }

    /// The id the next proposal gets: one more than the last issued. Every proposal adds one to
    /// `iteration + pending`, every record moves one from pending to the iterations, and seeds
    /// (stored only while nothing is pending) add one to the iterations, so ids are issued in
    /// increasing order and never twice; with one proposal pending at a time it is
    /// `iteration + 1`.
    fn next_id(&self) -> u64 {
        self.iteration + self.pending.len() as u64 + 1
    }

    /// Executes a seed action and stores the trial.
    fn execute_seed<P: Plant<N, M>>(
        &mut self,
        plant: &mut P,
        action: [f64; M],
    ) -> Result<StepReport<N, M>, GfiError> {
        // Checked before the plant runs, so no trial is executed that cannot be stored.
        limits::at_most("table entries", self.table.len() + 1, limits::MAX_ENTRIES)?;
        let p = self.seed_trial(action);
        let outcome = plant.execute(&action);
        self.store(&p, outcome)
    }

    /// Checks an outcome as a plant reported it: a failure is stored as one; NaN or infinite
    /// results or efforts and negative efforts are errors (a plant bug, not a failure).
    fn check_outcome(
        outcome: Result<Outcome<N>, PlantFailure>,
    ) -> Result<Option<Outcome<N>>, GfiError> {
        match outcome {
            Ok(o) => {
                if let Some(i) = o.result.iter().position(|v| !v.is_finite()) {
                    return Err(GfiError::NonFiniteOutcome {
                        what: "result",
                        index: i,
                        value: o.result[i],
                    });
                }
                if !o.effort.is_finite() {
                    return Err(GfiError::NonFiniteOutcome {
                        what: "effort",
                        index: 0,
                        value: o.effort,
                    });
                }
                // `!(x >= 0)` would also catch NaN, handled above; −0.0 is accepted.
                if o.effort < 0.0 {
                    return Err(GfiError::NegativeEffort { value: o.effort });
                }
                Ok(Some(o))
            }
            Err(_) => Ok(None),
        }
    }

    /// Stores the outcome of the trial `p` (the second half of an iteration).
    fn store(
        &mut self,
        p: &Pending<N, M>,
        outcome: Result<Outcome<N>, PlantFailure>,
    ) -> Result<StepReport<N, M>, GfiError> {
        let outcome = Self::check_outcome(outcome)?;
        let action = p.action;
        if p.checks_lookup
            && let Some(g) = p.goal
        {
            let tol = match &self.config.method {
                Method::Gfi(GfiConfig {
                    inside_goals: InsideGoals::VerifyLookup { accuracy: Some(a), .. },
                    ..
                }) => *a,
                _ => self.screen().map_or(0.0, |s| self.effective(s, 0.0).tol),
            };
            let hit = outcome.as_ref().is_some_and(|o| crate::table::dist(&o.result, &g) <= tol);
            self.hole = (!hit).then_some(g);
        }
        if let Some(o) = &outcome {
            // Sensitivities against the nearest stored action, before this entry is added.
            let search = self.screen().map(|s| s.action_search).unwrap_or_default();
            let nearest = match p.nearest {
                Some(known) => known,
                None => self.table.nearest_action(&action, search, &mut self.search_scratch),
            };
            if let Some((j, d)) = nearest
                && d > 0.0
                && let Some(rj) = self.table.entries()[j].result
            {
                for k in 0..N {
                    self.sensitivity[k].push((o.result[k] - rj[k]).abs() / d);
                }
                self.sensitivity[N].push((o.effort - self.table.entries()[j].effort).abs() / d);
            }
            self.effort_median.push(o.effort);
        }
        let entry = Entry {
            action,
            result: outcome.map(|o| o.result),
            effort: outcome.map(|o| o.effort).unwrap_or(f64::INFINITY),
            goodness: 0.0,
            in_range: outcome.is_some_and(|o| self.config.region.contains(&o.result)),
            origin: p.origin,
        };
        self.table.push(entry);
        self.iteration += 1;
        Ok(StepReport {
            iteration: self.iteration,
            id: p.id,
            goal: p.goal,
            action,
            origin: p.origin,
            log_p: p.log_p,
            candidates: p.candidates,
            outcome,
        })
    }

    /// Executes the given seed actions (teacher or model throws) and stores them; they count
    /// as iterations, as in the paper's "200 tries".
    pub fn seed<P: Plant<N, M>>(
        &mut self,
        plant: &mut P,
        actions: &[[f64; M]],
    ) -> Result<(), GfiError> {
        for a in actions {
            self.check_action(a)?;
        }
        self.none_pending()?;
        for a in actions {
            self.execute_seed(plant, *a)?;
        }
        Ok(())
    }

    /// Seeds the table with `n` actions drawn uniformly over the bounds from the learner's own
    /// random stream (the paper's "random choice is a worst case, but possible"), for a plant
    /// without a teacher. They count as iterations and are stored as seeds.
    pub fn seed_random<P: Plant<N, M>>(&mut self, plant: &mut P, n: usize) -> Result<(), GfiError> {
        limits::at_most("random seeds", self.table.len().saturating_add(n), limits::MAX_ENTRIES)?;
        self.none_pending()?;
        for _ in 0..n {
            let a = self.uniform_action();
            self.execute_seed(plant, a)?;
        }
        Ok(())
    }

    /// An action drawn uniformly over the bounds from the learner's random stream (what
    /// [`Learner::seed_random`] executes), for a caller that runs its seeds itself and records
    /// them with [`Learner::record_seed`].
    pub fn uniform_action(&mut self) -> [f64; M] {
        std::array::from_fn(|i| {
            uniform(&mut self.rng, self.bounds.lower()[i], self.bounds.upper()[i])
        })
    }

    /// Stores a seed that the caller executed itself (ask/tell for teacher actions): the
    /// action must be inside the bounds, no proposal may be pending, and the outcome is
    /// checked as [`Learner::record`] checks it.
    pub fn record_seed(
        &mut self,
        action: [f64; M],
        outcome: Result<Outcome<N>, PlantFailure>,
    ) -> Result<StepReport<N, M>, GfiError> {
        self.check_action(&action)?;
        self.none_pending()?;
        limits::at_most("table entries", self.table.len() + 1, limits::MAX_ENTRIES)?;
        let p = self.seed_trial(action);
        self.store(&p, outcome)
    }

    /// One iteration of the configured learner: choose a goal, generate and screen
    /// candidates, execute the best one, store the result (the paper's steps 2–6). The same
    /// as [`Learner::propose`], executing the proposal on `plant`, and [`Learner::record`].
    pub fn step<P: Plant<N, M>>(&mut self, plant: &mut P) -> Result<StepReport<N, M>, GfiError> {
        let p = self.propose(plant)?;
        let outcome = plant.execute(&p.action);
        self.record(p.id, outcome)
    }

    /// The next trial, for a caller that executes it itself (ask/tell, as in pycma, pyribs or
    /// Optuna): the action to run, with its goal, its origin and an id to give back to
    /// [`Learner::record`] with the outcome. `model` supplies only the effort prediction and
    /// its gradient, if it has them (its `execute` is not called); [`Learner::propose_blind`]
    /// needs none. A proposal stays pending until it is recorded, and it is part of the saved
    /// state: asking again returns the same proposal (so a crash between propose and record
    /// neither loses nor duplicates a trial). With several proposals pending
    /// ([`Learner::propose_batch`]) it returns the oldest.
    pub fn propose<P: Plant<N, M>>(&mut self, model: &P) -> Result<Proposal<N, M>, GfiError> {
        if let Some(p) = self.pending.first() {
            return Ok(p.public());
        }
        self.propose_new(model)
    }

    /// [`Learner::propose`] for a caller with no effort model at all: the screen uses the
    /// nearest entry's effort and the local-linear source a linear fit of the stored efforts.
    pub fn propose_blind(&mut self) -> Result<Proposal<N, M>, GfiError> {
        self.propose(&NoModel::<N, M>)
    }

    /// `k` new trials beside those already pending, for a caller that runs several at once
    /// (k workers, robots or simulators): each is made as [`Learner::propose`] makes one, with
    /// the proposals already pending treated as in flight, so that they differ (see
    /// `docs/gfi-core.md`, *Batches*). Their ids are consecutive; record them with
    /// [`Learner::record`] in any order. A caller that keeps k trials running asks for
    /// `k - pending_count()` after each record. With nothing pending, `propose_batch(model, 1)`
    /// is [`Learner::propose`], to the bit (so k = 1 workers are [`Learner::step`]). All
    /// pending proposals are saved with the state.
    ///
    /// `k` = 0 is `InvalidConfig`; more than [`limits::MAX_PENDING`] pending in all, or a
    /// table that would pass [`limits::MAX_ENTRIES`] once every pending trial is recorded, is
    /// `TooLarge`. On any error nothing changes (no proposal is added and the random stream is
    /// where it was).
    ///
    /// ```
    /// use gfi_core::{ActionBounds, GfiConfig, Learner, LearnerConfig, Method, Outcome, Plant,
    ///                PlantFailure, Region};
    /// struct Sum;
    /// impl Plant<1, 3> for Sum {
    ///     fn bounds(&self) -> ActionBounds {
    ///         ActionBounds::uniform(3, -10.0, 10.0).expect("constant, valid bounds")
    ///     }
    ///     fn execute(&mut self, a: &[f64; 3]) -> Result<Outcome<1>, PlantFailure> {
    ///         Ok(Outcome { result: [a.iter().sum()], effort: a.iter().map(|v| v * v).sum() })
    ///     }
    /// }
    /// let config = LearnerConfig::new(Method::Gfi(GfiConfig::default()),
    ///                                 Region::new(vec![0.0], vec![10.0]), 7);
    /// let mut learner = Learner::<1, 3>::new(config, Sum.bounds())?;
    /// learner.seed(&mut Sum, &[[1.0, 0.0, 0.0], [2.0, 1.0, 0.0]])?;
    /// // Four workers: four trials out, and a new one for each answer, whichever comes back.
    /// let mut out = learner.propose_batch_blind(4)?;
    /// while learner.iteration() < 40 {
    ///     let trial = out.swap_remove(out.len() / 2);
    ///     learner.record(trial.id, Sum.execute(&trial.action))?;
    ///     out.extend(learner.propose_batch_blind(1)?);
    /// }
    /// assert_eq!(learner.pending_proposals().len(), 4);
    /// # Ok::<(), gfi_core::GfiError>(())
    /// ```
    pub fn propose_batch<P: Plant<N, M>>(
        &mut self,
        model: &P,
        k: usize,
    ) -> Result<Vec<Proposal<N, M>>, GfiError> {
        if k == 0 {
            return Err(GfiError::InvalidConfig {
                name: "batch size",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        let total = limits::checked_sum(
            "pending proposals",
            &[self.pending.len(), k],
            limits::MAX_PENDING,
        )?;
        limits::checked_sum("table entries", &[self.table.len(), total], limits::MAX_ENTRIES)?;
        let (rng, hole, before) = (self.rng.clone(), self.hole, self.pending.len());
        let mut out = Vec::with_capacity(k);
        for _ in 0..k {
            match self.propose_new(model) {
                Ok(p) => out.push(p),
                Err(e) => {
                    self.pending.truncate(before);
                    (self.rng, self.hole) = (rng, hole);
                    return Err(e);
                }
            }
        }
        Ok(out)
    }

    /// [`Learner::propose_batch`] for a caller with no effort model at all (as
    /// [`Learner::propose_blind`]).
    pub fn propose_batch_blind(&mut self, k: usize) -> Result<Vec<Proposal<N, M>>, GfiError> {
        self.propose_batch(&NoModel::<N, M>, k)
    }

    /// One new proposal beside those pending, added to them. On an error nothing changes.
    fn propose_new<P: Plant<N, M>>(&mut self, model: &P) -> Result<Proposal<N, M>, GfiError> {
        limits::at_most("pending proposals", self.pending.len() + 1, limits::MAX_PENDING)?;
        limits::at_most(
            "table entries",
            self.table.len() + self.pending.len() + 1,
            limits::MAX_ENTRIES,
        )?;
        let (rng, hole) = (self.rng.clone(), self.hole);
        let made = match &self.config.method {
            Method::Rfi(r) => {
                let a: [f64; M] = std::array::from_fn(|i| {
                    uniform(&mut self.rng, r.sampling.lower()[i], r.sampling.upper()[i])
                });
                let mut a = a;
                self.bounds.clip_checked(&mut a);
                Ok(Pending {
                    id: self.next_id(),
                    action: a,
                    origin: Origin::Random,
                    goal: None,
                    log_p: None,
                    candidates: 0,
                    nearest: None,
                    checks_lookup: false,
                    source: None,
                    predicted_effort: None,
                })
            }
            Method::Gfi(_) | Method::Moore(_) => self.guided_proposal(model, None),
        };
        match made {
            Ok(pending) => {
                let public = pending.public();
                self.pending.push(pending);
                Ok(public)
            }
            Err(e) => {
                (self.rng, self.hole) = (rng, hole);
                Err(e)
            }
        }
    }

    /// The oldest proposal waiting for its outcome, if any.
    pub fn pending(&self) -> Option<Proposal<N, M>> {
        self.pending.first().map(Pending::public)
    }

    /// Every proposal waiting for its outcome, oldest first (increasing ids).
    pub fn pending_proposals(&self) -> Vec<Proposal<N, M>> {
        self.pending.iter().map(Pending::public).collect()
    }

    /// The pending proposal `id`, if it is pending.
    pub fn pending_proposal(&self, id: u64) -> Option<Proposal<N, M>> {
        self.pending_index(id).ok().map(|i| self.pending[i].public())
    }

    /// How many proposals wait for their outcomes.
    pub fn pending_count(&self) -> usize {
        self.pending.len()
    }

    /// Where proposal `id` is in the pending list (ids increase along it).
    fn pending_index(&self, id: u64) -> Result<usize, usize> {
        self.pending.binary_search_by_key(&id, |p| p.id)
    }

    /// Stores the outcome of pending proposal `id` (the plant's result and effort, or its
    /// failure, which is stored as a failed entry); with several pending, in any order.
    /// `UnknownProposal` for an id never issued (carrying the oldest pending id, if any),
    /// `AlreadyRecorded` for an issued id that is no longer pending (its outcome is stored),
    /// `StaleProposal` for id 0, which no proposal has; a NaN, infinite or negative outcome is
    /// an error and leaves the proposal pending (record the failure instead, or retry the
    /// trial). A refusal changes nothing.
    pub fn record(
        &mut self,
        id: u64,
        outcome: Result<Outcome<N>, PlantFailure>,
    ) -> Result<StepReport<N, M>, GfiError> {
        let Ok(i) = self.pending_index(id) else {
            // Issued ids run from 1 to the last issued, `next_id() - 1`; seeds' ids are the
            // iterations they were stored at, all below every pending id.
            let oldest = self.pending.first().map(|p| p.id);
            return Err(if id >= self.next_id() || (id == 0 && oldest.is_none()) {
                GfiError::UnknownProposal { id, pending: oldest }
            } else if id == 0 {
                GfiError::StaleProposal { id, pending: oldest.unwrap_or(0) }
            } else {
                GfiError::AlreadyRecorded { id }
            });
        };
        let p = self.pending[i];
        let report = self.store(&p, outcome)?;
        self.pending.remove(i);
        Ok(report)
    }

    /// Runs `iterations` steps.
    pub fn run<P: Plant<N, M>>(&mut self, plant: &mut P, iterations: u64) -> Result<(), GfiError> {
        for _ in 0..iterations {
            self.step(plant)?;
        }
        Ok(())
    }

    /// One GFI or Moore iteration for a goal the caller chose: goal choice is pluggable by
    /// computing the goal outside (from the table, for instance) and calling this instead of
    /// [`Learner::step`]. The configured [`GoalChoice`] is not consulted and draws nothing from
    /// the random stream. A non-finite goal is `GfiError::NonFinite`; random fill-in has no
    /// goal (`GfiError::InvalidConfig`). The goal is not stored: a caller that needs resumable
    /// runs saves what its own rule needs.
    pub fn step_towards<P: Plant<N, M>>(
        &mut self,
        plant: &mut P,
        goal: [f64; N],
    ) -> Result<StepReport<N, M>, GfiError> {
        if let Some(index) = goal.iter().position(|v| !v.is_finite()) {
            return Err(GfiError::NonFinite { what: "goal", index, value: goal[index] });
        }
        if let Method::Rfi(_) = self.config.method {
            return Err(GfiError::InvalidConfig {
                name: "method",
                value: 0.0,
                reason: "random fill-in takes no goal",
            });
        }
        self.none_pending()?;
        limits::at_most("table entries", self.table.len() + 1, limits::MAX_ENTRIES)?;
        let p = self.guided_proposal(plant, Some(goal))?;
        let outcome = plant.execute(&p.action);
        self.store(&p, outcome)
    }

    /// The goal of a guided iteration: one draw of the configured goal choice, or for GFI with
    /// `goal_candidates` = k > 1 the hardest of k draws from one part of the task space
    /// ([`GoalChoice::draw_part`], drawn once), the one whose best entry has the largest
    /// penalty (ours). With [`InsideGoals::VerifyLookup`] an inside goal is the hole, or the
    /// goal whose lookup to check, returned with the bracket's action to execute.
    fn choose_goal(&mut self) -> Result<([f64; N], Option<[f64; M]>), GfiError> {
        let k = match &self.config.method {
            Method::Gfi(g) => g.goal_candidates.max(1),
            _ => 1,
        };
        let (region, goal_choice) = (&self.config.region, &self.config.goal);
        let part = goal_choice.draw_part(&mut self.rng);
        if let (GoalPart::Inside, Method::Gfi(g)) = (part, &self.config.method)
            && let InsideGoals::VerifyLookup { draws, .. } = g.inside_goals
        {
            if let Some(h) = self.hole.take() {
                return Ok((h, None));
            }
            let pool = g.combination_pool;
            let mut chosen: Option<([f64; N], [f64; M], f64)> = None;
            for _ in 0..draws {
                let goal = goal_choice.choose_in(part, region, &self.table, &mut self.rng)?;
                let b = bracket_into(
                    &self.table,
                    &goal,
                    &self.config.penalty,
                    pool,
                    &self.bounds,
                    BracketRule::LeastSpread,
                    &mut self.pool,
                )?;
                let spread = if b.bracketed { b.spread } else { f64::INFINITY };
                if chosen.is_none_or(|(_, _, s)| spread > s) {
                    chosen = Some((goal, b.action, spread));
                }
            }
            if let Some((goal, action, _)) = chosen {
                return Ok((goal, Some(action)));
            }
        }
        let mut chosen = goal_choice.choose_in(part, region, &self.table, &mut self.rng)?;
        if k == 1 {
            return Ok((chosen, None));
        }
        let penalty = self.config.penalty;
        best_entries(&self.table, &chosen, &penalty, 1, &mut self.pool);
        let mut hardest = self.pool.first().map_or(f64::INFINITY, |s| s.penalty);
        hardest = hardest.min(self.believed_penalty(&chosen));
        for _ in 1..k {
            let g = goal_choice.choose_in(part, region, &self.table, &mut self.rng)?;
            best_entries(&self.table, &g, &penalty, 1, &mut self.pool);
            let p = self.pool.first().map_or(f64::INFINITY, |s| s.penalty);
            let p = p.min(self.believed_penalty(&g));
            if p > hardest {
                (chosen, hardest) = (g, p);
            }
        }
        Ok((chosen, None))
    }

    /// The lowest penalty for `goal` the pending proposals are believed to bring (+∞ with none
    /// pending): each is taken to land on its own goal with the effort the screen predicted
    /// for it, so that a goal next to one in flight is no longer the hardest (the goal choice
    /// of [`Learner::propose_batch`]; a proposal without a goal or a prediction brings none).
    fn believed_penalty(&self, goal: &[f64; N]) -> f64 {
        let penalty = &self.config.penalty;
        self.pending
            .iter()
            .filter_map(|p| {
                let (g, e) = (p.goal?, p.predicted_effort?);
                Some(penalty.of(e, crate::table::dist(goal, &g)))
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The trial of a GFI or Moore iteration towards `goal`, or towards the configured goal
    /// choice's (steps 2–5; `plant` is asked only for effort predictions).
    fn guided_proposal<P: Plant<N, M>>(
        &mut self,
        plant: &P,
        goal: Option<[f64; N]>,
    ) -> Result<Pending<N, M>, GfiError> {
        if self.table.successes() == 0 {
            return Err(GfiError::EmptyTable);
        }
        let goal = match goal {
            Some(g) => g,
            None => {
                let (g, verify) = self.choose_goal()?;
                if let Some(action) = verify {
                    return Ok(Pending {
                        id: self.next_id(),
                        action,
                        origin: Origin::Combination,
                        goal: Some(g),
                        log_p: None,
                        candidates: 1,
                        nearest: None,
                        checks_lookup: true,
                        source: None,
                        predicted_effort: None,
                    });
                }
                g
            }
        };
        let penalty = self.config.penalty;
        let mut candidates = std::mem::take(&mut self.candidates);
        candidates.clear();
        let widths: [f64; M] =
            std::array::from_fn(|i| self.bounds.upper()[i] - self.bounds.lower()[i]);
        // A copy of plain data (no heap): the configuration stays readable while `self` changes.
        let method = self.config.method.clone();
        let screen = match &method {
            Method::Gfi(g) => g.screen.clone(),
            Method::Moore(c) => ScreenConfig { effort_dimension: false, ..c.screen.clone() },
            Method::Rfi(_) => ScreenConfig::default(),
        };
        let degenerate_tol = if let Method::Gfi(g) = &method { g.degenerate_tol } else { 0.0 };
        let mut eff = self.effective(&screen, degenerate_tol);
        let mut source = None;
        match &method {
            Method::Gfi(g) => {
                best_entries(
                    &self.table,
                    &goal,
                    &penalty,
                    g.combination_pool.max(N + 1),
                    &mut self.pool,
                );
                let best = self.source_entry();
                source = Some(best);
                if screen.effort_target != EffortTarget::Unattainable {
                    eff.incumbent = self.incumbent_effort(&goal, eff.tol);
                }
                self.local_modifications(
                    best,
                    g.local_candidates,
                    g.local_sigma_fraction,
                    &widths,
                    &mut candidates,
                );
                self.combinations(g, &goal, eff.degenerate_tol, &mut candidates);
                if let Some(ll) = &g.local_linear {
                    self.local_linear(plant, ll, best, &goal, &mut candidates);
                }
            }
            Method::Moore(c) => {
                let (best, _) = self.table.nearest_result(&goal).ok_or(GfiError::EmptyTable)?;
                source = Some(best);
                self.local_modifications(
                    best,
                    c.local_candidates,
                    c.local_sigma_fraction,
                    &widths,
                    &mut candidates,
                );
                for _ in 0..c.uniform_candidates {
                    let a: [f64; M] = std::array::from_fn(|i| {
                        uniform(&mut self.rng, self.bounds.lower()[i], self.bounds.upper()[i])
                    });
                    candidates.push((a, Origin::Uniform, usize::MAX));
                }
            }
            Method::Rfi(_) => {}
        }
        let mut sens = std::mem::take(&mut self.sens_scratch);
        self.sensitivities_into(&mut sens);
        // (candidate, log p, predicted penalty, predicted effort)
        let mut best: Option<(usize, f64, f64, f64)> = None;
        let mut fallback: Option<(usize, f64)> = None; // lowest predicted effort
        let mut nearest = std::mem::take(&mut self.candidate_nearest);
        nearest.clear();
        let mut scratch = std::mem::take(&mut self.search_scratch);
        for (ci, (a, _, hint)) in candidates.iter().enumerate() {
            let (log_p, pred_pen, pred_eff, nn) =
                self.score(plant, a, *hint, &goal, &screen, &eff, &sens, &penalty, &mut scratch);
            nearest.push(nn);
            if fallback.is_none_or(|(_, e)| pred_eff < e) {
                fallback = Some((ci, pred_eff));
            }
            if log_p == f64::NEG_INFINITY {
                continue;
            }
            let better = match best {
                None => true,
                Some((_, lp, pp, _)) => {
                    log_p > lp || (log_p.total_cmp(&lp).is_eq() && pred_pen < pp)
                }
            };
            if better {
                best = Some((ci, log_p, pred_pen, pred_eff));
            }
        }
        self.search_scratch = scratch;
        let count = candidates.len();
        let (chosen, log_p, predicted_effort) = match (best, fallback) {
            (Some((ci, lp, _, pe)), _) => (ci, lp, pe),
            (None, Some((ci, pe))) => (ci, f64::NEG_INFINITY, pe),
            (None, None) => {
                self.candidates = candidates;
                self.sens_scratch = sens;
                self.candidate_nearest = nearest;
                return Err(GfiError::EmptyTable);
            }
        };
        let (action, origin, _) = candidates[chosen];
        let known = nearest[chosen];
        let predicted_effort = Some(predicted_effort).filter(|e| e.is_finite());
        self.candidates = candidates;
        self.sens_scratch = sens;
        self.candidate_nearest = nearest;
        Ok(Pending {
            id: self.next_id(),
            action,
            origin,
            goal: Some(goal),
            log_p: Some(log_p),
            candidates: count,
            nearest: Some(known),
            checks_lookup: false,
            source,
            predicted_effort,
        })
    }

    /// The entry GFI's local candidates are built around, with the pool of the goal's
    /// lowest-penalty entries in `self.pool`: the goal's best entry, unless it is the source of
    /// a pending proposal (in flight); then the best entry of the pool that is not, where the
    /// pool has one.
    fn source_entry(&self) -> usize {
        let in_flight = |i: usize| self.pending.iter().any(|p| p.source == Some(i));
        let first = self.pool[0].index;
        if self.pending.is_empty() || !in_flight(first) {
            return first;
        }
        self.pool.iter().map(|s| s.index).find(|&i| !in_flight(i)).unwrap_or(first)
    }

    /// The local-linear candidates (see [`crate::local_linear`]): one per trust radius, from
    /// the anchor `base` towards `goal` with the effort lowered in the model's null space.
    fn local_linear<P: Plant<N, M>>(
        &mut self,
        plant: &P,
        ll: &LocalLinearConfig,
        base: usize,
        goal: &[f64; N],
        out: &mut Vec<([f64; M], Origin, usize)>,
    ) {
        let entries = self.table.entries();
        let anchor = &entries[base];
        let (Some(r0), a0) = (anchor.result, anchor.action) else { return };
        let e0 = anchor.effort;
        let mut nbrs = std::mem::take(&mut self.neighbours);
        let search = self.screen().map(|s| s.action_search).unwrap_or_default();
        let mut scratch = std::mem::take(&mut self.search_scratch);
        self.table.nearest_actions(
            &a0,
            ll.neighbours,
            base as u32,
            search,
            &mut scratch,
            &mut nbrs,
        );
        self.search_scratch = scratch;
        let mut points = std::mem::take(&mut self.local_points);
        points.clear();
        for &(_, j) in &nbrs {
            let e = &entries[j as usize];
            if let Some(r) = e.result {
                points.push((self.table.scaled(&e.action), r, e.effort));
            }
        }
        let u0 = self.table.scaled(&a0);
        let model = local_linear::fit::<N, M>(&u0, &r0, e0, &points, ll.ridge);
        self.neighbours = nbrs;
        self.local_points = points;
        let Some(model) = model else { return };
        let Some(step) = model.goal_step(goal) else { return };
        let half = self.table.action_scale();
        let to_action = |delta: &nalgebra::SVector<f64, M>| -> [f64; M] {
            std::array::from_fn(|i| a0[i] + half[i] * delta[i])
        };
        let predicts = plant.predicted_effort(&a0).is_some();
        for &fraction in ll.trust_radii.as_slice() {
            // Half-widths are the scaled unit, so the bound width is 2.
            let radius = 2.0 * fraction;
            let len = step.norm();
            let delta = if !(len.is_finite()) {
                continue;
            } else if len >= radius {
                step * (radius / len)
            } else if predicts {
                let mut model_effort = PlantEffort::<P, N, M> { plant, a0, half };
                local_linear::descend(&model, step, radius, ll.effort_iterations, &mut model_effort)
            } else {
                let mut linear = LinearEffort { e0, c: model.c };
                local_linear::descend(&model, step, radius, ll.effort_iterations, &mut linear)
            };
            let mut a = to_action(&delta);
            if a.iter().any(|v| !v.is_finite()) {
                continue;
            }
            self.bounds.clip_checked(&mut a);
            out.push((a, Origin::LocalLinear, base));
        }
    }

    fn local_modifications(
        &mut self,
        base: usize,
        count: usize,
        sigma_fraction: f64,
        widths: &[f64; M],
        out: &mut Vec<([f64; M], Origin, usize)>,
    ) {
        let a0 = self.table.entries()[base].action;
        for _ in 0..count {
            let mut a = a0;
            for i in 0..M {
                a[i] += sigma_fraction * widths[i] * standard_normal(&mut self.rng);
            }
            self.bounds.clip_checked(&mut a);
            out.push((a, Origin::LocalModification, base));
        }
    }

    fn combinations(
        &mut self,
        g: &GfiConfig,
        goal: &[f64; N],
        degenerate_tol: f64,
        out: &mut Vec<([f64; M], Origin, usize)>,
    ) {
        let pool_len = self.pool.len();
        if pool_len < N + 1 {
            return;
        }
        for _ in 0..g.combination_candidates {
            self.weights.clear();
            for (rank, s) in self.pool.iter().enumerate() {
                let w = match g.weighting {
                    CombinationWeighting::PenaltyRank => {
                        1.0 / ((1.0 + rank as f64) * (1.0 + rank as f64))
                    }
                    CombinationWeighting::Goodness => {
                        let p = self.table.entries()[s.index].goodness + 0.05;
                        p * p
                    }
                    CombinationWeighting::RankAndGoodness => {
                        let p = self.table.entries()[s.index].goodness + 0.05;
                        p * p / ((1.0 + rank as f64) * (1.0 + rank as f64))
                    }
                };
                self.weights.push(w);
            }
            self.members.clear();
            for _ in 0..=N {
                let Some(i) = weighted_index(&mut self.rng, &self.weights) else { break };
                self.weights[i] = 0.0;
                self.members.push(self.pool[i].index);
            }
            if self.members.len() != N + 1 {
                continue;
            }
            self.member_results.clear();
            let entries = self.table.entries();
            for &i in &self.members {
                if let Some(r) = entries[i].result {
                    self.member_results.push(r);
                }
            }
            if affine_weights(
                &self.member_results,
                goal,
                degenerate_tol,
                g.max_lambda,
                &mut self.lambda,
            )
            .is_none()
            {
                continue;
            }
            let mut a = [0.0; M];
            for (l, &i) in self.lambda.iter().zip(&self.members) {
                for c in 0..M {
                    a[c] += l * entries[i].action[c];
                }
            }
            self.bounds.clip_checked(&mut a);
            out.push((a, Origin::Combination, self.members[0]));
        }
    }

    /// Log probability of success, predicted penalty and predicted effort of candidate `a`, and
    /// its nearest stored action (entry, scaled distance).
    fn score<P: Plant<N, M>>(
        &self,
        plant: &P,
        a: &[f64; M],
        hint: usize,
        goal: &[f64; N],
        screen: &ScreenConfig,
        eff: &Effective,
        sens: &[f64],
        penalty: &Penalty,
        scratch: &mut SearchScratch,
    ) -> (f64, f64, f64, Option<(usize, f64)>) {
        let nearest = if hint == usize::MAX {
            self.table.nearest_action(a, screen.action_search, scratch)
        } else {
            self.table.nearest_action_near(a, hint, screen.action_search, scratch)
        };
        let Some((nn, d)) = nearest else {
            return (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY, None);
        };
        let e = &self.table.entries()[nn];
        let Some(mu) = e.result else {
            return (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY, nearest);
        };
        let mut log_p = 0.0;
        let mut err2 = 0.0;
        for k in 0..N {
            let sigma = eff.sigma0 + screen.spread_scale * sens[k] * d;
            log_p += log_p_within(goal[k], eff.tol, mu[k], sigma);
            let dk = mu[k] - goal[k];
            err2 += dk * dk;
        }
        let mu_e = if screen.predicted_effort {
            plant.predicted_effort(a).unwrap_or(e.effort)
        } else {
            e.effort
        };
        if screen.effort_dimension {
            let sigma = eff.effort_sigma0 + screen.spread_scale * sens[N] * d;
            match (screen.effort_target, eff.incumbent) {
                (EffortTarget::Unattainable, _) => {
                    log_p += log_p_within(eff.goal_effort, eff.effort_tol, mu_e, sigma);
                }
                (EffortTarget::Incumbent, Some(limit)) => {
                    log_p += log_p_below(limit, mu_e, sigma);
                }
                (EffortTarget::UnattainableWithinReach, Some(_)) => {
                    log_p += log_p_within(eff.goal_effort, eff.effort_tol, mu_e, sigma);
                }
                (EffortTarget::Incumbent | EffortTarget::UnattainableWithinReach, None) => {}
            }
        }
        (log_p, penalty.of(mu_e, err2.sqrt()), mu_e, nearest)
    }
}
