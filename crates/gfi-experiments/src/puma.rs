//! The flexible PUMA of the paper's §3.2 and §4.2, in simulation on `thrower-flex`'s crude
//! model (the paper's) or its converged one ([`PumaModel`]; both side by side, with the crude
//! tables re-thrown on the converged model, in [`run_both`]): three
//! smooth forward teacher throws (found by bisection on the model), then 100 tries of GFI with
//! range expansion into a range not known in advance, of Moore's learner and of random fill-in;
//! the learned range by the paper's operation-mode test; the best monotone throw and a random
//! search's longest throw as references; which throws are whips and when the first appeared;
//! the stick's shape (the paper's Fig. 3); and the max-throw study of §4.2 (release at the end
//! of each 20 ms step with the ball held in the cup, over a sweep of the damping).
//!
//! Every job is a pure function of (master seed, its stream index), and results are collected
//! in job order ([`crate::runner::par_map`]), so the whole result is bit-identical at any
//! thread count — except the [`Timing`] section, which measures this machine.

mod both;
mod figures;
mod report;
pub mod strategy;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use gfi_core::query::BracketRule;
use gfi_core::rng::{GfiRng, stream, uniform};
use gfi_core::{
    GfiConfig, GoalChoice, InsideGoals, Learner, LearnerConfig, Method, MooreConfig, Origin,
    Penalty, Plant, Region, RfiConfig, Table, query,
};
use thrower_flex::{ACTION_DIM, AnyFlexThrower, Dissipation, FlexConfig, STEPS, ShapeFrame};

use crate::error::ExperimentError;
use crate::runner::par_map;
use crate::stats::{Cell, RangeScan, learned_range};

pub use both::{
    Both, BothConfig, BothTiming, ClassTransfer, LearnerTransfer, LongTransfer, Rethrown,
    RunTransfer, Transfer, TransferSummary, both_job_count, run_both, run_both_with_progress,
};
pub use report::{both_markdown, markdown, write_both_outputs, write_outputs};
pub use strategy::{Strategy, classify};

/// The flexible model the experiment throws on, of the segment count its [`PumaModel`] gives
/// (N = 3 for the paper's crude model, 16 for the converged one).
pub type Thrower = AnyFlexThrower;

/// A command: joints 3 and 5 × six setpoints (rad/s), joint-major.
pub type Command = [f64; ACTION_DIM];

/// A learner's table at the end of a run.
type LearnedTable = Table<1, ACTION_DIM>;

/// Throws a random-search or monotone-sampling job makes.
const CHUNK: usize = 500;

/// What the paper reports for the flexible PUMA (§3.2, §4.2, §4.3), for the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperPuma {
    /// The teacher throws' range (cm).
    pub teachers_cm: [f64; 2],
    /// GFI's learned range after 100 iterations (cm).
    pub gfi_range_cm: f64,
    /// Moore's algorithm's maximum distance (cm).
    pub moore_cm: f64,
    /// Where smooth forward acceleration saturated (cm, "approximately").
    pub monotone_cm: f64,
    /// Iterations of the learning run.
    pub iterations: u64,
    /// The first unusual local modifications (iterations) before the whip.
    pub first_modifications: [u64; 2],
    /// The best release time of the max-throw study (ms) and the motion's length (ms).
    pub best_release_ms: [f64; 2],
    /// The simulated and the real distance of the Fig. 3 throw (cm).
    pub fig3_cm: [f64; 2],
    /// 2000 simulated trials took this long on a SPARC 10 (minutes); 100 real ones the same.
    pub sim_2000_minutes: f64,
}

/// The paper's numbers.
pub const PAPER: PaperPuma = PaperPuma {
    teachers_cm: [143.0, 164.0],
    gfi_range_cm: 272.0,
    moore_cm: 211.0,
    monotone_cm: 210.0,
    iterations: 100,
    first_modifications: [15, 30],
    best_release_ms: [1043.0, 1200.0],
    fig3_cm: [247.0, 281.0],
    sim_2000_minutes: 45.0,
};

/// Which flexible model the experiment throws on (`PumaConfig::model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PumaModel {
    /// The paper's crude model, the paper's own simulation ([`FlexConfig::paper_crude`]: N = 3,
    /// variant P, Dormand–Prince).
    #[default]
    Crude,
    /// The converged model (ours, [`FlexConfig::converged`]: N = 16, variant C2k, Radau IIA):
    /// the same stick, ball, cup, arm and limits, discretised finely enough that its landings
    /// no longer move with N (`docs/thrower-flex.md`).
    Converged,
}

impl PumaModel {
    /// Both models, crude first.
    pub const ALL: [PumaModel; 2] = [PumaModel::Crude, PumaModel::Converged];

    /// The name in reports, file names and on the command line.
    pub fn label(self) -> &'static str {
        match self {
            PumaModel::Crude => "crude",
            PumaModel::Converged => "converged",
        }
    }

    /// The model's configuration before the experiment's horizon is applied.
    pub fn base(self) -> FlexConfig {
        match self {
            PumaModel::Crude => FlexConfig::paper_crude(),
            PumaModel::Converged => FlexConfig::converged(),
        }
    }

    /// The experiment's simulated time on this model (s): 2.5 s on the crude model (the paper's
    /// 2 s leaves its slowest teacher in the air, `docs/reproduction-puma.md`), the converged
    /// preset's own 3 s on the converged one.
    pub fn horizon(self) -> f64 {
        match self {
            PumaModel::Crude => 2.5,
            PumaModel::Converged => FlexConfig::converged().horizon,
        }
    }

    /// A sentence describing the model, for the reports.
    pub fn describe(self) -> &'static str {
        match self {
            PumaModel::Crude => {
                "the paper's crude model (`FlexConfig::paper_crude()`: N = 3, variant P, \
                 Dormand–Prince at 1e-6)"
            }
            PumaModel::Converged => {
                "the converged model (`FlexConfig::converged()`: N = 16, variant C2k, Radau IIA \
                 at 1e-5)"
            }
        }
    }

    /// Whether this is the crude model (the default, which a configuration file may omit).
    fn is_crude(&self) -> bool {
        *self == PumaModel::Crude
    }
}

/// What `gfi puma --model` runs: one model, or both side by side ([`run_both`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelChoice {
    /// One model.
    One(PumaModel),
    /// Both models, and the crude tables re-thrown on the converged model.
    Both,
}

impl std::str::FromStr for ModelChoice {
    type Err = ExperimentError;

    /// `crude`, `converged` or `both` (any case); anything else is an
    /// [`ExperimentError::InvalidSetting`] naming `model`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "crude" => Ok(ModelChoice::One(PumaModel::Crude)),
            "converged" => Ok(ModelChoice::One(PumaModel::Converged)),
            "both" => Ok(ModelChoice::Both),
            _ => Err(ExperimentError::InvalidSetting {
                name: "model",
                value: s.to_owned(),
                reason: "must be crude, converged or both".into(),
            }),
        }
    }
}

/// The thorough search for the best monotone throw: random monotone commands (each joint's
/// six setpoints drawn uniformly on [0, v_max] and sorted), plus a grid of constant profiles,
/// then a compass search from the best of them that keeps every command monotone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonotoneSearch {
    /// Random monotone commands.
    pub samples: usize,
    /// Compass searches, from the best samples.
    pub starts: usize,
    /// The first step, as a fraction of each joint's limit.
    pub initial_step: f64,
    /// The last step (the search halves the step down to it).
    pub final_step: f64,
    /// Throws a compass search may make.
    pub max_throws: usize,
}

/// Everything the experiment depends on (`gfi puma --print-config` prints it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PumaConfig {
    /// The model thrown on. Absent in a file: the crude model (so files and results written
    /// before the converged model existed still read, and the crude model's stay as they were).
    #[serde(default, skip_serializing_if = "PumaModel::is_crude")]
    pub model: PumaModel,
    /// Master seed.
    pub master_seed: u64,
    /// Independent runs per learner.
    pub runs: usize,
    /// Learning iterations after the teacher throws (the paper's 100).
    pub iterations: u64,
    /// The learning curve's learned range is measured every this many iterations.
    pub checkpoint_every: u64,
    /// The model's simulated time (s). The paper's (and the crude model's default) 2 s leaves
    /// the slowest teacher in the air: see `docs/reproduction-puma.md`
    /// ([`PumaModel::horizon`]).
    pub horizon: f64,
    /// Where the teacher throws land (mm): the paper's 143, 153 and 164 cm.
    pub teacher_targets: Vec<f64>,
    /// GFI as the paper describes it ([`GfiConfig::paper`]).
    pub gfi_paper: GfiConfig,
    /// Our GFI for a range not known in advance ([`GfiConfig::open_range`]: the default's
    /// effort screen asks only to beat the goal's incumbent), with inside goals that check the
    /// lookup ([`InsideGoals::VerifyLookup`], 32 draws, a miss beyond 10 mm, the full run's
    /// `accuracy`; a config file that changes `accuracy` should change this one too).
    pub gfi_ours: GfiConfig,
    /// A diagnostic GFI configuration run beside the others (default: ours without the
    /// effort dimension of the screen), or none.
    pub gfi_diagnostic: Option<GfiConfig>,
    /// Goal choice of GFI and Moore's learner: range expansion into an open range.
    pub goal: GoalChoice,
    /// The desired region's upper end (mm): unused by an open goal choice, except for the
    /// entries' in-range flag.
    pub region_upper: f64,
    /// The penalty (learning and the operation-mode lookup).
    pub penalty: Penalty,
    /// Lowest-penalty entries the bracketing lookup searches.
    pub lookup_pool: usize,
    /// How the bracketing lookup picks its partner among them.
    #[serde(default)]
    pub lookup_rule: BracketRule,
    /// A goal is hit when the operation-mode throw lands within this distance (mm): the
    /// paper's "2 cm screw".
    pub accuracy: f64,
    /// Spacing of the goals of the learned-range test (mm).
    pub grid_step: f64,
    /// The smallest reversal that counts in [`classify`], as a fraction of each joint's limit.
    pub min_reversal: f64,
    /// The search for the best monotone throw.
    pub monotone: MonotoneSearch,
    /// Random commands over the whole action box for the model's ceiling.
    pub random_search: usize,
    /// Compass searches over the whole action box from the longest random commands (with the
    /// monotone search's steps and budget); 0: the random search alone.
    #[serde(default)]
    pub ceiling_starts: usize,
    /// Damping ratios ζ₁ of the max-throw study (the model's default is 0.02).
    pub damping: Vec<f64>,
    /// GFI iterations of the timing run (the paper's 2000 simulated trials).
    pub timing_trials: u64,
    /// Trials in flight during learning (k workers, as `gfi plant --workers k` keeps them):
    /// before each trial the pending proposals are topped up to min(k, iterations left)
    /// ([`Learner::propose_batch`]) and the oldest is thrown and recorded. 1 (the default,
    /// left out of the printed configuration) is the paper's one trial at a time, to the bit.
    #[serde(default = "one_in_flight", skip_serializing_if = "is_one_in_flight")]
    pub in_flight: usize,
}

fn one_in_flight() -> usize {
    1
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_one_in_flight(k: &usize) -> bool {
    *k == 1
}

impl PumaConfig {
    /// The full run: 20 runs of 100 iterations per learner, 100 000 random commands, a
    /// monotone search of 8000 samples and 8 compass searches, six damping values.
    pub fn full() -> Self {
        // Ours checks its lookup on inside goals and mends where it misses: on this model the
        // landing has kinks where the ball's release and recapture change, so a blend of two
        // stored throws can miss by far more than the 1 cm test allows. A check misses when it
        // misses by more than that accuracy.
        let accuracy = 10.0;
        let ours = GfiConfig {
            inside_goals: InsideGoals::VerifyLookup { draws: 32, accuracy: Some(accuracy) },
            ..GfiConfig::open_range()
        };
        let mut diagnostic = ours.clone();
        diagnostic.screen.effort_dimension = false;
        Self {
            model: PumaModel::Crude,
            master_seed: 1994,
            runs: 20,
            iterations: 100,
            checkpoint_every: 10,
            horizon: PumaModel::Crude.horizon(),
            teacher_targets: vec![1430.0, 1530.0, 1640.0],
            gfi_paper: GfiConfig::paper(),
            gfi_ours: ours,
            gfi_diagnostic: Some(diagnostic),
            goal: GoalChoice::OpenFrontier {
                axis: 0,
                step_fraction: 0.05,
                min_step: 50.0,
                frontier_share: 0.75,
            },
            region_upper: 10_000.0,
            penalty: Penalty::default(),
            lookup_pool: 32,
            lookup_rule: BracketRule::LeastSpread,
            accuracy,
            grid_step: 10.0,
            min_reversal: 0.1,
            monotone: MonotoneSearch {
                samples: 8000,
                starts: 8,
                initial_step: 0.25,
                final_step: 1.0 / 128.0,
                max_throws: 4000,
            },
            random_search: 100_000,
            ceiling_starts: 8,
            damping: vec![0.0, 0.005, 0.01, 0.02, 0.05, 0.1],
            timing_trials: 2000,
            in_flight: 1,
        }
    }

    /// The quick variant for CI and regression: 2 runs of 30 iterations, small searches, two
    /// damping values.
    pub fn quick() -> Self {
        Self {
            runs: 2,
            iterations: 30,
            monotone: MonotoneSearch {
                samples: 500,
                starts: 2,
                max_throws: 400,
                ..Self::full().monotone
            },
            random_search: 2000,
            ceiling_starts: 2,
            damping: vec![0.0, 0.02],
            timing_trials: 200,
            ..Self::full()
        }
    }

    /// The full run on `model`: [`PumaConfig::full`] on the crude model. On the converged
    /// model, whose throws cost 10 to 20 times the crude model's, the same learners (without
    /// the diagnostic), iterations, goal choice, lookup and learned-range test at the converged
    /// preset's horizon, with fewer runs (10), a learning curve every 25 iterations, smaller
    /// reference searches (20 000 random commands and 4 compass searches for the ceiling,
    /// 2000 monotone samples and 4 compass searches of at most 2000 throws each) and 200 timed
    /// trials.
    pub fn full_on(model: PumaModel) -> Self {
        let full = Self::full();
        match model {
            PumaModel::Crude => full,
            PumaModel::Converged => Self {
                model,
                horizon: model.horizon(),
                runs: 10,
                checkpoint_every: 25,
                gfi_diagnostic: None,
                monotone: MonotoneSearch {
                    samples: 2000,
                    starts: 4,
                    max_throws: 2000,
                    ..full.monotone
                },
                random_search: 20_000,
                ceiling_starts: 4,
                timing_trials: 200,
                ..full
            },
        }
    }

    /// The quick run on `model`: [`PumaConfig::quick`] on the crude model; on the converged
    /// model the same counts at the converged preset's horizon, without the diagnostic.
    pub fn quick_on(model: PumaModel) -> Self {
        let quick = Self::quick();
        match model {
            PumaModel::Crude => quick,
            PumaModel::Converged => {
                Self { model, horizon: model.horizon(), gfi_diagnostic: None, ..quick }
            }
        }
    }

    /// The learning region: from the shortest teacher target up to `region_upper`.
    fn region(&self) -> Region {
        Region::new(vec![self.shortest_target()], vec![self.region_upper])
    }

    fn shortest_target(&self) -> f64 {
        self.teacher_targets.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The model: [`PumaModel::base`] with this experiment's horizon.
    pub fn flex(&self) -> FlexConfig {
        FlexConfig { horizon: self.horizon, ..self.model.base() }
    }

    /// Checks every setting, including the learner configurations the runs will build, so that
    /// a bad setting fails before anything is written or learned. Each setting is checked
    /// against its own range before any relation to another, and an error names the setting
    /// that is wrong, why, and the other setting's value where two constrain each other.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |name: &'static str, value: f64, reason: String| {
            Err(ExperimentError::InvalidConfig { name, value, reason })
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let max_runs = 1usize << 16;
        if self.runs == 0 || self.runs > max_runs {
            return bad("runs", self.runs as f64, format!("must be from 1 to {max_runs}"));
        }
        if self.in_flight == 0 || self.in_flight > gfi_core::limits::MAX_PENDING {
            return bad(
                "in_flight",
                self.in_flight as f64,
                format!("must be from 1 to {}", gfi_core::limits::MAX_PENDING),
            );
        }
        let max_iterations = 1u64 << 20;
        if self.iterations == 0 || self.iterations > max_iterations {
            return bad(
                "iterations",
                self.iterations as f64,
                format!("must be from 1 to {max_iterations}"),
            );
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every", 0.0, "must be at least 1".into());
        }
        if self.teacher_targets.is_empty() || self.teacher_targets.len() > 64 {
            return bad(
                "teacher_targets",
                self.teacher_targets.len() as f64,
                "the number of targets must be from 1 to 64".into(),
            );
        }
        if let Some(&t) = self.teacher_targets.iter().find(|t| !positive(**t)) {
            return bad("teacher_targets", t, "every target must be finite and > 0 (mm)".into());
        }
        if !positive(self.region_upper) {
            return bad("region_upper", self.region_upper, "must be finite and > 0 (mm)".into());
        }
        if self.region_upper <= self.shortest_target() {
            return bad(
                "region_upper",
                self.region_upper,
                format!(
                    "must lie above the shortest of teacher_targets = {} mm (the region's \
                     lower end)",
                    self.shortest_target()
                ),
            );
        }
        for (name, v) in [("accuracy", self.accuracy), ("grid_step", self.grid_step)] {
            if !positive(v) {
                return bad(name, v, "must be finite and > 0 (mm)".into());
            }
        }
        if !(positive(self.min_reversal) && self.min_reversal <= 1.0) {
            return bad("min_reversal", self.min_reversal, "must lie in (0, 1]".into());
        }
        let max_pool = gfi_core::limits::MAX_COMBINATION_POOL;
        if self.lookup_pool == 0 || self.lookup_pool > max_pool {
            return bad(
                "lookup_pool",
                self.lookup_pool as f64,
                format!("must be from 1 to {max_pool}"),
            );
        }
        let m = &self.monotone;
        let max_samples = 1usize << 24;
        if m.samples == 0 || m.samples > max_samples {
            return bad(
                "monotone.samples",
                m.samples as f64,
                format!("must be from 1 to {max_samples}"),
            );
        }
        if m.starts == 0 {
            return bad("monotone.starts", 0.0, "must be at least 1".into());
        }
        if m.starts > m.samples {
            return bad(
                "monotone.starts",
                m.starts as f64,
                format!(
                    "must be at most monotone.samples = {} (the searches start from samples)",
                    m.samples
                ),
            );
        }
        if !(positive(m.initial_step) && m.initial_step <= 1.0) {
            return bad("monotone.initial_step", m.initial_step, "must lie in (0, 1]".into());
        }
        if !positive(m.final_step) {
            return bad("monotone.final_step", m.final_step, "must be finite and > 0".into());
        }
        if m.final_step > m.initial_step {
            return bad(
                "monotone.final_step",
                m.final_step,
                format!(
                    "must be at most monotone.initial_step = {} (the step is halved down to it)",
                    m.initial_step
                ),
            );
        }
        if m.max_throws == 0 {
            return bad("monotone.max_throws", 0.0, "must be at least 1".into());
        }
        if self.random_search == 0 || self.random_search > max_samples {
            return bad(
                "random_search",
                self.random_search as f64,
                format!("must be from 1 to {max_samples}"),
            );
        }
        if self.ceiling_starts > self.random_search {
            return bad(
                "ceiling_starts",
                self.ceiling_starts as f64,
                format!(
                    "must be at most random_search = {} (the searches start from its \
                     commands)",
                    self.random_search
                ),
            );
        }
        if self.damping.is_empty() || self.damping.len() > 64 {
            return bad(
                "damping",
                self.damping.len() as f64,
                "the number of damping ratios must be from 1 to 64".into(),
            );
        }
        if let Some(&z) = self.damping.iter().find(|z| !(z.is_finite() && **z >= 0.0 && **z < 1.0))
        {
            return bad("damping", z, "every damping ratio must lie in [0, 1)".into());
        }
        if self.timing_trials > 100_000 {
            return bad(
                "timing_trials",
                self.timing_trials as f64,
                "must be at most 100000".into(),
            );
        }
        // The model with this horizon, and every learner on it.
        self.flex().validate()?;
        let bounds = gfi_core::ActionBounds::uniform(ACTION_DIM, -1.0, 1.0)?;
        for l in PumaLearner::ALL {
            if let Some(method) = self.method(l, &bounds) {
                self.learner_config(l, method, 0).validate(1, ACTION_DIM)?;
            }
        }
        Ok(())
    }

    fn method(&self, l: PumaLearner, bounds: &gfi_core::ActionBounds) -> Option<Method> {
        Some(match l {
            PumaLearner::GfiPaper => Method::Gfi(self.gfi_paper.clone()),
            PumaLearner::GfiOurs => Method::Gfi(self.gfi_ours.clone()),
            PumaLearner::Moore => Method::Moore(MooreConfig::default()),
            PumaLearner::Rfi => Method::Rfi(RfiConfig::from_bounds(bounds)),
            PumaLearner::GfiDiagnostic => Method::Gfi(self.gfi_diagnostic.clone()?),
        })
    }

    fn learner_config(&self, l: PumaLearner, method: Method, run: usize) -> LearnerConfig {
        let mut c = LearnerConfig::new(method, self.region(), self.master_seed);
        c.stream_index = (l.stream_field() << 32) | run as u64;
        c.goal = self.goal.clone();
        c.penalty = self.penalty;
        c
    }

    /// The learners this configuration runs, in stream order.
    pub fn learners(&self) -> Vec<PumaLearner> {
        PumaLearner::ALL
            .into_iter()
            .filter(|l| *l != PumaLearner::GfiDiagnostic || self.gfi_diagnostic.is_some())
            .collect()
    }
}

/// The learners, in the order of their stream indices' method field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PumaLearner {
    /// GFI as the paper describes it (m = 0).
    GfiPaper,
    /// Our GFI (m = 1).
    GfiOurs,
    /// Moore's learner (m = 2).
    Moore,
    /// Random fill-in over the whole action box (m = 3).
    Rfi,
    /// The diagnostic GFI configuration (m = 4).
    GfiDiagnostic,
}

impl PumaLearner {
    /// Every learner, in stream order.
    pub const ALL: [PumaLearner; 5] = [
        PumaLearner::GfiPaper,
        PumaLearner::GfiOurs,
        PumaLearner::Moore,
        PumaLearner::Rfi,
        PumaLearner::GfiDiagnostic,
    ];

    fn stream_field(self) -> u64 {
        match self {
            PumaLearner::GfiPaper => 0,
            PumaLearner::GfiOurs => 1,
            PumaLearner::Moore => 2,
            PumaLearner::Rfi => 3,
            PumaLearner::GfiDiagnostic => 4,
        }
    }

    /// The report's name.
    pub fn label(self) -> &'static str {
        match self {
            PumaLearner::GfiPaper => "GFI paper",
            PumaLearner::GfiOurs => "GFI ours",
            PumaLearner::Moore => "Moore",
            PumaLearner::Rfi => "RFI",
            PumaLearner::GfiDiagnostic => "GFI ours, no effort screen",
        }
    }

    /// A short name for figure legends.
    pub fn short_label(self) -> &'static str {
        match self {
            PumaLearner::GfiDiagnostic => "ours − effort screen",
            other => other.label(),
        }
    }

    /// Whether this is one of the two GFI configurations the experiment is about.
    pub fn is_gfi(self) -> bool {
        matches!(self, PumaLearner::GfiPaper | PumaLearner::GfiOurs)
    }
}

/// A smooth forward ramp on both joints, v_k = a · v_max,j · (k + 1)/6: the paper's teachers
/// "smoothly accelerate both joints forward".
pub fn ramp(v_max: [f64; 2], amplitude: f64) -> Command {
    std::array::from_fn(|i| amplitude * v_max[i / STEPS] * ((i % STEPS) + 1) as f64 / STEPS as f64)
}

/// How close to its target a teacher must land (mm) for the crossing to count as continuous.
pub const TEACHER_TOLERANCE_MM: f64 = 0.5;

/// One teacher throw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Teacher {
    /// Where it was aimed (mm).
    pub target: f64,
    /// The ramp's amplitude a (a fraction of both joints' limits).
    pub amplitude: f64,
    /// The command (rad/s).
    pub action: Vec<f64>,
    /// Where it lands (mm).
    pub landing: f64,
    /// Its effort.
    pub effort: f64,
    /// When the ball left the cup for good (s).
    pub release_time: f64,
    /// When it lands (s).
    pub landing_time: f64,
}

/// The teacher throws: for each target, the smallest ramp amplitude that lands there, found
/// by scanning the amplitude upwards in steps of 1/256 and bisecting the first step that
/// crosses the target (80 halvings); a crossing where the landing jumps (a change in the
/// number of releases) is passed over and the scan goes on. A target no ramp up to the
/// limits reaches is an error.
pub fn teachers<T: thrower_flex::FlexModel>(
    thrower: &mut T,
    targets: &[f64],
) -> Result<Vec<Teacher>, ExperimentError> {
    let v = thrower.config().velocity_limits;
    let land = |t: &mut T, a: f64| t.throw(&ramp(v, a)).map(|r| r.landing_mm).ok();
    let scan = 1.0 / 256.0;
    let mut out = Vec::with_capacity(targets.len());
    for &target in targets {
        let mut hi = 0.0;
        let found = loop {
            let lo = hi;
            hi += scan;
            if hi > 1.0 {
                break None;
            }
            if land(thrower, hi).is_none_or(|d| d < target) {
                continue;
            }
            let (mut a, mut b) = (lo, hi);
            for _ in 0..80 {
                let mid = 0.5 * (a + b);
                if land(thrower, mid).is_none_or(|d| d < target) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            // Continuous crossings end within the integrator's noise (a micrometre for the
            // paper's model, tenths of a millimetre for a stiff integration of a fine chain,
            // whose adaptive steps make the landing rough at that scale); a jump (a change in
            // the number of releases) moves it by centimetres.
            if land(thrower, b).is_some_and(|d| (d - target).abs() < TEACHER_TOLERANCE_MM) {
                break Some(b);
            }
        };
        let Some(amplitude) = found else {
            return Err(ExperimentError::InvalidConfig {
                name: "teacher_targets",
                value: target,
                reason: "no smooth forward ramp up to the velocity limits lands there (mm)".into(),
            });
        };
        let action = ramp(v, amplitude);
        let r = thrower.throw(&action)?;
        out.push(Teacher {
            target,
            amplitude,
            action: action.to_vec(),
            landing: r.landing_mm,
            effort: r.effort,
            release_time: r.final_release_time,
            landing_time: r.landing_time,
        });
    }
    Ok(out)
}

/// The operation-mode answer for `goal` executed on the model: the bracketing lookup
/// (`query::bracketed_action`: the lowest-penalty entry combined convexly with the
/// lowest-penalty entry on the other side of the goal), thrown.
fn operation_mode(
    table: &Table<1, ACTION_DIM>,
    goal: f64,
    cfg: &PumaConfig,
    bounds: &gfi_core::ActionBounds,
    thrower: &mut Thrower,
) -> Option<(f64, f64)> {
    let b = query::bracketed_action_by(
        table,
        &[goal],
        &cfg.penalty,
        cfg.lookup_pool,
        bounds,
        cfg.lookup_rule,
    )
    .ok()?;
    thrower.throw(&b.action).ok().map(|r| (r.landing_mm, r.effort))
}

/// The learned range of a table (see [`learned_range`]) from `start` (the shortest teacher
/// target), its operation-mode throws made on `thrower`; the scan stops a goal past the table's
/// farthest result, beyond which nothing can be bracketed.
fn scan_table(
    table: &Table<1, ACTION_DIM>,
    cfg: &PumaConfig,
    bounds: &gfi_core::ActionBounds,
    thrower: &mut Thrower,
    start: f64,
) -> RangeScan {
    let span = (table.extent(0) + cfg.accuracy - start).max(0.0);
    let max_goals = (span / cfg.grid_step).floor() as usize + 1;
    learned_range(start, cfg.grid_step, cfg.accuracy, max_goals, |g| {
        operation_mode(table, g, cfg, bounds, thrower)
    })
}

/// The milder measure: the share of the grid goals from `start` to `longest` (the table's
/// longest throw) whose operation-mode throw on `thrower` lands within the accuracy, contiguous
/// or not.
fn hit_share(
    table: &Table<1, ACTION_DIM>,
    cfg: &PumaConfig,
    bounds: &gfi_core::ActionBounds,
    thrower: &mut Thrower,
    start: f64,
    longest: f64,
) -> f64 {
    let n = ((longest - start) / cfg.grid_step).floor().max(0.0) as usize + 1;
    let hits = (0..n)
        .filter(|&k| {
            let g = start + k as f64 * cfg.grid_step;
            operation_mode(table, g, cfg, bounds, thrower)
                .is_some_and(|(d, _)| (d - g).abs() <= cfg.accuracy)
        })
        .count();
    hits as f64 / n as f64
}

/// One stored trial, as the report reads it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableEntry {
    /// The learning iteration that stored it (0 for the teachers).
    pub iteration: u64,
    /// How the action was produced.
    pub origin: Origin,
    /// Where it landed (mm); `None` for a failed throw.
    pub landing: Option<f64>,
    /// Its effort (`None` for a failed throw).
    pub effort: Option<f64>,
    /// Its class.
    pub strategy: Strategy,
}

/// A throw worth keeping whole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Throw {
    /// Where it lands (mm).
    pub landing: f64,
    /// The command (rad/s).
    pub action: Vec<f64>,
    /// Its class.
    pub strategy: Strategy,
    /// Its effort.
    pub effort: f64,
}

/// One learner run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerRun {
    /// The run's stream index.
    pub stream: u64,
    /// (iteration, learned range end (mm), or `None`) at every checkpoint, 0 = the teachers.
    pub curve: Vec<(u64, Option<f64>)>,
    /// The final learned range.
    pub range: RangeScan,
    /// Share of the grid goals from the shortest teacher target to the longest throw that
    /// the operation mode hits (a milder measure than the contiguous range).
    pub hit_share: f64,
    /// The longest throw in the table.
    pub longest: Throw,
    /// Its iteration and origin.
    pub longest_entry: (u64, Origin),
    /// Every stored trial.
    pub entries: Vec<TableEntry>,
}

impl LearnerRun {
    /// The first entry of class `s` (with a landing): its iteration, origin and landing.
    pub fn first(&self, s: Strategy) -> Option<&TableEntry> {
        self.entries.iter().find(|e| e.strategy == s && e.landing.is_some())
    }
}

/// One learner's runs and their summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerResult {
    /// Which learner.
    pub learner: PumaLearner,
    /// Its runs, in run order.
    pub runs: Vec<LearnerRun>,
    /// The summary over the runs.
    pub summary: Summary,
}

/// A learner's numbers over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The learned range's end (mm; a run without one counts as the shortest teacher target).
    pub range: Cell,
    /// Runs without any learned range (the shortest teacher's own goal missed).
    pub runs_without_range: usize,
    /// The longest throw in the table (mm).
    pub longest: Cell,
    /// The longest throw of all runs (mm).
    pub longest_max: f64,
    /// The hit share over [shortest teacher, longest throw].
    pub hit_share: Cell,
    /// Mean effort of the operation-mode throws over the learned range (runs with a range).
    pub effort: Cell,
    /// The learning curve: (iteration, the range's end over the runs).
    pub curve: Vec<(u64, Cell)>,
    /// Whips among the throws longer than the best monotone throw.
    pub beyond_monotone: Beyond,
    /// Whips among the throws longer than the teachers' ramp family reaches (the smooth
    /// forward accelerations the paper saw saturate).
    pub beyond_ramps: Beyond,
    /// Runs with any whip in the table.
    pub runs_with_whip: usize,
    /// The iteration at which the first whip entered the table, over the runs that have one.
    pub first_whip: Option<Cell>,
    /// The first whips' origins: (origin, runs).
    pub first_whip_origins: Vec<(Origin, usize)>,
    /// The first long whips' (longer than the best monotone) iteration, where there is one.
    pub first_long_whip: Option<Cell>,
    /// Stored throws by class (failures included): (class, count).
    pub strategies: Vec<(Strategy, usize)>,
    /// Failed throws, over all runs.
    pub failures: usize,
}

/// The whips, and the reversals, among a learner's stored throws longer than a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Beyond {
    /// The threshold (mm).
    pub threshold: f64,
    /// Stored throws longer than it, over all runs.
    pub throws: usize,
    /// Whips among them.
    pub whips: usize,
    /// Runs with at least one such throw.
    pub runs_with_throw: usize,
    /// Runs with at least one such whip.
    pub runs_with_whip: usize,
    /// Reversals among them: whips and wind-ups, the throws with a backward motion that a
    /// forward one follows (with or without the whip's forward start).
    #[serde(default)]
    pub reversals: usize,
    /// Runs with at least one such reversal.
    #[serde(default)]
    pub runs_with_reversal: usize,
}

impl Beyond {
    fn of(runs: &[LearnerRun], threshold: f64) -> Self {
        let long = |e: &&TableEntry| e.landing.is_some_and(|d| d > threshold);
        let whip = |e: &&TableEntry| e.strategy == Strategy::Whip;
        let reversal = |e: &&TableEntry| matches!(e.strategy, Strategy::Whip | Strategy::WindUp);
        Self {
            threshold,
            throws: runs.iter().map(|r| r.entries.iter().filter(long).count()).sum(),
            whips: runs.iter().map(|r| r.entries.iter().filter(long).filter(whip).count()).sum(),
            runs_with_throw: runs.iter().filter(|r| r.entries.iter().any(|e| long(&e))).count(),
            runs_with_whip: runs
                .iter()
                .filter(|r| r.entries.iter().any(|e| long(&e) && whip(&e)))
                .count(),
            reversals: runs
                .iter()
                .map(|r| r.entries.iter().filter(long).filter(reversal).count())
                .sum(),
            runs_with_reversal: runs
                .iter()
                .filter(|r| r.entries.iter().any(|e| long(&e) && reversal(&e)))
                .count(),
        }
    }
}

/// A reference throw of a search: samples, then compass searches from the longest of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// The longest throw found.
    pub best: Throw,
    /// Commands thrown, samples and compass searches.
    pub thrown: usize,
    /// Samples that landed.
    pub landed: usize,
    /// The longest sample's landing (mm), before the compass searches.
    #[serde(default)]
    pub longest_sample: f64,
    /// Compass searches run.
    #[serde(default)]
    pub searches: usize,
}

/// The natural throw at one damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Natural {
    /// Where it lands (mm).
    pub landing: f64,
    /// The final release (s).
    pub release_time: f64,
    /// Releases.
    pub releases: u32,
}

/// One motion at one damping in the max-throw study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPoint {
    /// ζ₁.
    pub zeta: f64,
    /// The natural throw (release and recapture as modelled), or `None` when it failed.
    pub natural: Option<Natural>,
    /// The release time (s) of the longest held-ball throw.
    pub best_release_time: f64,
    /// Its landing (mm).
    pub best_landing: f64,
    /// (release time (s), landing (mm)) at every 20 ms output time.
    pub curve: Vec<(f64, f64)>,
}

/// The max-throw study of one motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaxThrow {
    /// What the motion is.
    pub motion: String,
    /// The command.
    pub action: Vec<f64>,
    /// One point per damping value.
    pub points: Vec<StudyPoint>,
}

/// The longest learned throw, drawn as the paper's Fig. 3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Longest {
    /// Whose table holds it.
    pub learner: PumaLearner,
    /// Which run.
    pub run: usize,
    /// The throw.
    pub throw: Throw,
    /// The iteration that stored it and how it was produced.
    pub entry: (u64, Origin),
    /// The final release (s).
    pub release_time: f64,
    /// The stick's nodes and the ball every 20 ms while the model integrates the stick.
    pub shape: Vec<ShapeFrame>,
    /// The ball every 20 ms from the start of the motion to the landing, then the landing
    /// point: (t, position) (m).
    pub ball_path: Vec<(f64, [f64; 2])>,
}

/// Wall-clock measurements (this machine; not reproducible, not compared by `regress`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Worker threads.
    pub threads: usize,
    /// Wall time of all learner runs, their learned-range tests included (s).
    pub learning_wall: f64,
    /// Per learner: the mean time of a run's learning iterations alone (s), the learned-range
    /// tests excluded.
    pub per_run: Vec<(PumaLearner, f64)>,
    /// Wall time of the reference searches (s).
    pub references_wall: f64,
    /// GFI iterations of the timing run.
    pub trials: u64,
    /// Their time on one thread: GFI ours, GFI paper (s).
    pub gfi_ours: f64,
    /// See `gfi_ours`.
    pub gfi_paper: f64,
}

/// Everything the experiment produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Puma {
    /// The configuration.
    pub config: PumaConfig,
    /// The model's configuration, as Rust prints it.
    pub model: String,
    /// The velocity limits of joints 3 and 5 (rad/s).
    pub velocity_limits: [f64; 2],
    /// The teacher throws.
    pub teachers: Vec<Teacher>,
    /// The teachers' ramp family: (amplitude, landing (mm), or `None` when the throw failed)
    /// for amplitudes 0.05, 0.06, …, 1 of the limits.
    pub ramp_family: Vec<(f64, Option<f64>)>,
    /// The best monotone throw.
    pub best_monotone: Reference,
    /// The model's ceiling: the longest throw of the random search over the whole action box,
    /// refined by compass searches inside the box (`ceiling_starts`).
    pub random_ceiling: Reference,
    /// Per learner, in stream order.
    pub learners: Vec<LearnerResult>,
    /// The longest throw of the two GFI configurations' tables.
    pub longest: Option<Longest>,
    /// The max-throw study: the teachers and the longest learned throw.
    pub max_throw: Vec<MaxThrow>,
    /// Wall-clock measurements.
    pub timing: Timing,
}

impl Puma {
    /// The longest throw of the teachers' ramp family (mm).
    pub fn ramp_family_max(&self) -> f64 {
        self.ramp_family.iter().filter_map(|r| r.1).fold(f64::NAN, f64::max)
    }

    /// The result of one learner.
    pub fn learner(&self, l: PumaLearner) -> Option<&LearnerResult> {
        self.learners.iter().find(|r| r.learner == l)
    }
}

fn origin_iteration(index: usize, teachers: usize) -> u64 {
    (index + 1).saturating_sub(teachers) as u64
}

/// One learner run: the teachers, `iterations` steps with the learned range at every
/// checkpoint, then the final table's numbers. Returns the run, the seconds spent in the
/// learning steps alone and the final table.
fn learner_run(
    cfg: &PumaConfig,
    which: PumaLearner,
    run: usize,
    proto: &Thrower,
    teachers: &[Command],
) -> Result<(LearnerRun, f64, LearnedTable), ExperimentError> {
    let mut t = proto.clone();
    let bounds = t.bounds();
    let v = t.config().velocity_limits;
    let method = cfg.method(which, &bounds).ok_or_else(|| ExperimentError::InvalidConfig {
        name: "gfi_diagnostic",
        value: f64::NAN,
        reason: "is null: this learner is not configured".into(),
    })?;
    let lc = cfg.learner_config(which, method, run);
    let stream = lc.stream_index;
    let mut l = Learner::<1, ACTION_DIM>::new(lc, bounds.clone())?;
    l.seed(&mut t, teachers)?;
    let from = cfg.shortest_target();
    let mut range = scan_table(l.table(), cfg, &bounds, &mut t, from);
    let mut curve = vec![(0, range.end)];
    let mut seconds = 0.0;
    for it in 1..=cfg.iterations {
        let start = Instant::now();
        if cfg.in_flight == 1 {
            l.step(&mut t)?;
        } else {
            // k in flight, equally fast workers: the oldest answers first.
            let left = cfg.iterations - it + 1;
            let want = usize::try_from(left).map_or(cfg.in_flight, |l| l.min(cfg.in_flight));
            if l.pending_count() < want {
                l.propose_batch(&t, want - l.pending_count())?;
            }
            let Some(p) = l.pending() else {
                return Err(gfi_core::GfiError::InvalidConfig {
                    name: "in_flight",
                    value: cfg.in_flight as f64,
                    reason: "internal error: no proposal pending after asking",
                }
                .into());
            };
            let outcome = t.execute(&p.action);
            l.record(p.id, outcome)?;
        }
        seconds += start.elapsed().as_secs_f64();
        if it % cfg.checkpoint_every == 0 || it == cfg.iterations {
            range = scan_table(l.table(), cfg, &bounds, &mut t, from);
            curve.push((it, range.end));
        }
    }
    // The last checkpoint is the final table's: its scan is the learned range.
    let table = l.table();
    let n_teachers = teachers.len();
    let entries: Vec<TableEntry> = table
        .entries()
        .iter()
        .enumerate()
        .map(|(i, e)| TableEntry {
            iteration: origin_iteration(i, n_teachers),
            origin: e.origin,
            landing: e.result.map(|r| r[0]),
            effort: e.result.map(|_| e.effort),
            strategy: classify(&e.action, v, cfg.min_reversal),
        })
        .collect();
    // The longest throw (the first of equals).
    let (mut best, mut best_i) = (f64::NEG_INFINITY, 0);
    for (i, e) in table.entries().iter().enumerate() {
        if let Some(r) = e.result
            && r[0] > best
        {
            (best, best_i) = (r[0], i);
        }
    }
    let e = &table.entries()[best_i];
    let longest = Throw {
        landing: best,
        action: e.action.to_vec(),
        strategy: classify(&e.action, v, cfg.min_reversal),
        effort: e.effort,
    };
    // The milder measure: every grid goal up to the longest throw.
    let hit_share = hit_share(table, cfg, &bounds, &mut t, from, best);
    Ok((
        LearnerRun {
            stream,
            curve,
            range,
            hit_share,
            longest,
            longest_entry: (origin_iteration(best_i, n_teachers), e.origin),
            entries,
        },
        seconds,
        table.clone(),
    ))
}

/// The longest throw among `candidates`, the first of equals.
fn longest_of(candidates: impl IntoIterator<Item = (f64, Command)>) -> Option<(f64, Command)> {
    let mut best: Option<(f64, Command)> = None;
    for (d, a) in candidates {
        if best.as_ref().is_none_or(|b| d > b.0) {
            best = Some((d, a));
        }
    }
    best
}

/// A chunk of the random search: `count` commands uniform over the action box from the
/// chunk's own stream; the chunk's landed throws, longest first, at most `keep` (≥ 1) of them,
/// and the number landed.
fn random_chunk(
    cfg: &PumaConfig,
    chunk: usize,
    count: usize,
    keep: usize,
    proto: &Thrower,
) -> (Vec<(f64, Command)>, usize) {
    let mut t = proto.clone();
    let v = t.config().velocity_limits;
    let mut rng = stream(cfg.master_seed, "puma random search", chunk as u64);
    let mut landed: Vec<(f64, Command)> = (0..count)
        .filter_map(|_| {
            let a: Command =
                std::array::from_fn(|i| uniform(&mut rng, -v[i / STEPS], v[i / STEPS]));
            Some((t.throw(&a).ok()?.landing_mm, a))
        })
        .collect();
    let count = landed.len();
    keep_longest(&mut landed, keep.max(1));
    (landed, count)
}

/// Keeps the `keep` longest throws, longest first; equal landings keep their order (a stable
/// sort).
fn keep_longest(throws: &mut Vec<(f64, Command)>, keep: usize) {
    throws.sort_by(|x, y| y.0.total_cmp(&x.0));
    throws.truncate(keep);
}

/// A random monotone command: each joint's setpoints uniform on [0, v_max], sorted.
fn random_monotone(rng: &mut GfiRng, v: [f64; 2]) -> Command {
    let mut a: Command = std::array::from_fn(|i| uniform(rng, 0.0, v[i / STEPS]));
    for j in 0..2 {
        a[j * STEPS..(j + 1) * STEPS].sort_by(f64::total_cmp);
    }
    a
}

/// The constant profiles of a 5 × 5 grid of fractions of the limits (monotone, and the best
/// family of the flexible thrower's own study).
fn constant_profiles(v: [f64; 2]) -> Vec<Command> {
    let levels = [0.2, 0.4, 0.6, 0.8, 1.0];
    let mut out = Vec::new();
    for a in levels {
        for b in levels {
            out.push(std::array::from_fn(|i| if i < STEPS { a * v[0] } else { b * v[1] }));
        }
    }
    out
}

/// A chunk of monotone samples (chunk 0 also throws the constant profiles): the chunk's
/// landed throws, longest first, at most `keep` of them; the commands thrown and landed.
fn monotone_chunk(
    cfg: &PumaConfig,
    chunk: usize,
    count: usize,
    keep: usize,
    proto: &Thrower,
) -> (Vec<(f64, Command)>, usize, usize) {
    let mut t = proto.clone();
    let v = t.config().velocity_limits;
    let mut rng = stream(cfg.master_seed, "puma monotone search", chunk as u64);
    let mut commands: Vec<Command> = if chunk == 0 { constant_profiles(v) } else { Vec::new() };
    commands.extend((0..count).map(|_| random_monotone(&mut rng, v)));
    let thrown = commands.len();
    let mut landed: Vec<(f64, Command)> =
        commands.into_iter().filter_map(|a| t.throw(&a).ok().map(|r| (r.landing_mm, a))).collect();
    let count = landed.len();
    keep_longest(&mut landed, keep);
    (landed, thrown, count)
}

/// A compass search from `start` that keeps every command `admissible`: moves of one setpoint by ±h·v_max, and of a setpoint with all the later ones of its
/// joint (which keeps a monotone command's order), in a fixed order; the first move that throws
/// farther is taken; when none does, h halves, down to `final_step`. Stops after `max_throws`
/// throws. Steps and budget are the monotone search's.
fn compass_search(
    cfg: &PumaConfig,
    start: (f64, Command),
    admissible: &(dyn Fn(&Command) -> bool + Sync),
    proto: &Thrower,
) -> (f64, Command, usize) {
    let mut t = proto.clone();
    let v = t.config().velocity_limits;
    let m = &cfg.monotone;
    let (mut best, mut a) = start;
    let mut h = m.initial_step;
    let mut throws = 0usize;
    while h >= m.final_step && throws < m.max_throws {
        let mut improved = false;
        'moves: for j in 0..2 {
            for k in 0..STEPS {
                for suffix in [false, true] {
                    for sign in [1.0, -1.0] {
                        let mut b = a;
                        let end = if suffix { STEPS } else { k + 1 };
                        for x in &mut b[j * STEPS + k..j * STEPS + end] {
                            *x += sign * h * v[j];
                        }
                        if !admissible(&b) {
                            continue;
                        }
                        throws += 1;
                        if let Ok(r) = t.throw(&b)
                            && r.landing_mm > best
                        {
                            (best, a) = (r.landing_mm, b);
                            improved = true;
                            break 'moves;
                        }
                        if throws >= m.max_throws {
                            break 'moves;
                        }
                    }
                }
            }
        }
        if !improved {
            h *= 0.5;
        }
    }
    (best, a, throws)
}

fn throw_of(t: &mut Thrower, d: f64, a: Command, min_reversal: f64) -> Throw {
    let v = t.config().velocity_limits;
    Throw {
        landing: d,
        action: a.to_vec(),
        strategy: classify(&a, v, min_reversal),
        effort: t.effort(&a).unwrap_or(f64::NAN),
    }
}

/// One motion of the max-throw study at damping ζ₁ = `zeta`.
fn study_point(
    cfg: &PumaConfig,
    action: &Command,
    zeta: f64,
) -> Result<StudyPoint, ExperimentError> {
    let mut flex = cfg.flex();
    flex.stick.dissipation = Dissipation::FirstModeRatio { zeta };
    let mut t = Thrower::new(flex)?;
    let natural = t.throw(action).ok().map(|r| Natural {
        landing: r.landing_mm,
        release_time: r.final_release_time,
        releases: r.releases,
    });
    let frames = t.held_ball(action)?;
    let curve: Vec<(f64, f64)> = frames.iter().map(|f| (f.t, f.landing_mm)).collect();
    let (best_release_time, best_landing) = curve
        .iter()
        .copied()
        .fold((f64::NAN, f64::NEG_INFINITY), |b, p| if p.1 > b.1 { p } else { b });
    Ok(StudyPoint { zeta, natural, best_release_time, best_landing, curve })
}

fn summarise(runs: &[LearnerRun], cfg: &PumaConfig, best_monotone: f64, ramps_max: f64) -> Summary {
    let start = cfg.shortest_target();
    let range = Cell::of(&runs.iter().map(|r| r.range.end.unwrap_or(start)).collect::<Vec<_>>());
    let effort: Vec<f64> = runs.iter().filter_map(|r| r.range.mean_effort).collect();
    let curve = runs
        .first()
        .map(|r0| {
            r0.curve
                .iter()
                .enumerate()
                .map(|(i, (it, _))| {
                    let v: Vec<f64> = runs
                        .iter()
                        .filter_map(|r| r.curve.get(i))
                        .map(|c| c.1.unwrap_or(start))
                        .collect();
                    (*it, Cell::of(&v))
                })
                .collect()
        })
        .unwrap_or_default();
    let is_whip = |e: &&TableEntry| e.strategy == Strategy::Whip;
    let long = |e: &&TableEntry| e.landing.is_some_and(|d| d > best_monotone);
    let firsts: Vec<&TableEntry> = runs.iter().filter_map(|r| r.first(Strategy::Whip)).collect();
    let first_long: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.entries.iter().filter(long).find(is_whip).map(|e| e.iteration as f64))
        .collect();
    let mut origins: Vec<(Origin, usize)> = Vec::new();
    for e in &firsts {
        match origins.iter_mut().find(|(o, _)| *o == e.origin) {
            Some((_, n)) => *n += 1,
            None => origins.push((e.origin, 1)),
        }
    }
    let strategies = Strategy::ALL
        .iter()
        .map(|s| {
            (*s, runs.iter().map(|r| r.entries.iter().filter(|e| e.strategy == *s).count()).sum())
        })
        .collect();
    Summary {
        range,
        runs_without_range: runs.iter().filter(|r| r.range.end.is_none()).count(),
        longest: Cell::of(&runs.iter().map(|r| r.longest.landing).collect::<Vec<_>>()),
        longest_max: runs.iter().map(|r| r.longest.landing).fold(f64::NEG_INFINITY, f64::max),
        hit_share: Cell::of(&runs.iter().map(|r| r.hit_share).collect::<Vec<_>>()),
        effort: Cell::of(&effort),
        curve,
        beyond_monotone: Beyond::of(runs, best_monotone),
        beyond_ramps: Beyond::of(runs, ramps_max),
        runs_with_whip: firsts.len(),
        first_whip: (!firsts.is_empty())
            .then(|| Cell::of(&firsts.iter().map(|e| e.iteration as f64).collect::<Vec<_>>())),
        first_whip_origins: origins,
        first_long_whip: (!first_long.is_empty()).then(|| Cell::of(&first_long)),
        strategies,
        failures: runs
            .iter()
            .map(|r| r.entries.iter().filter(|e| e.landing.is_none()).count())
            .sum(),
    }
}

/// Jobs [`run_with_progress`] reports progress for.
pub fn job_count(cfg: &PumaConfig) -> u64 {
    let learners = cfg.learners().len() * cfg.runs;
    let random = cfg.random_search.div_ceil(CHUNK);
    let monotone = cfg.monotone.samples.div_ceil(CHUNK);
    let study = (cfg.teacher_targets.len() + 1) * cfg.damping.len();
    (learners + random + monotone + cfg.monotone.starts + cfg.ceiling_starts + study + 1) as u64
}

/// Runs the experiment.
pub fn run(cfg: &PumaConfig) -> Result<Puma, ExperimentError> {
    run_with_progress(cfg, &|| {})
}

/// Runs the experiment, calling `progress` after each of the [`job_count`] jobs (from worker
/// threads, in any order; the results do not depend on it).
pub fn run_with_progress(
    cfg: &PumaConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Puma, ExperimentError> {
    run_keeping_tables(cfg, progress).map(|(p, _)| p)
}

/// [`run_with_progress`], also returning every run's final table: per learner (in
/// [`Puma::learners`]' order), per run.
fn run_keeping_tables(
    cfg: &PumaConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<(Puma, Vec<Vec<LearnedTable>>), ExperimentError> {
    cfg.validate()?;
    let mut proto = Thrower::new(cfg.flex())?;
    let v = proto.config().velocity_limits;
    let teachers = teachers(&mut proto, &cfg.teacher_targets)?;
    let ramp_family: Vec<(f64, Option<f64>)> = (5..=100)
        .map(|i| {
            let a = f64::from(i) / 100.0;
            (a, proto.throw(&ramp(v, a)).ok().map(|r| r.landing_mm))
        })
        .collect();
    let ramps_max = ramp_family
        .iter()
        .filter_map(|r: &(f64, Option<f64>)| r.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let seeds: Vec<Command> =
        teachers.iter().map(|t| std::array::from_fn(|i| t.action[i])).collect();

    // The learner runs.
    let learners = cfg.learners();
    let jobs: Vec<(PumaLearner, usize)> =
        learners.iter().flat_map(|&l| (0..cfg.runs).map(move |r| (l, r))).collect();
    let start = Instant::now();
    let done = par_map(&jobs, |_, &(l, r)| learner_run(cfg, l, r, &proto, &seeds), progress)?;
    let learning_wall = start.elapsed().as_secs_f64();

    // The references: random search, monotone samples, then compass searches from the best.
    let start = Instant::now();
    let chunks = |n: usize| -> Vec<(usize, usize)> {
        (0..n.div_ceil(CHUNK)).map(|c| (c, CHUNK.min(n - c * CHUNK))).collect()
    };
    let random = par_map(
        &chunks(cfg.random_search),
        |_, &(c, n)| Ok(random_chunk(cfg, c, n, cfg.ceiling_starts, &proto)),
        progress,
    )?;
    let keep = cfg.monotone.starts;
    let samples = par_map(
        &chunks(cfg.monotone.samples),
        |_, &(c, n)| Ok(monotone_chunk(cfg, c, n, keep, &proto)),
        progress,
    )?;
    let monotone_thrown: usize = samples.iter().map(|s| s.1).sum();
    let monotone_landed: usize = samples.iter().map(|s| s.2).sum();
    let mut pool: Vec<(f64, Command)> = samples.into_iter().flat_map(|s| s.0).collect();
    keep_longest(&mut pool, keep);
    let monotone = |a: &Command| strategy::is_strictly_monotone(a, v);
    let searched = par_map(&pool, |_, s| Ok(compass_search(cfg, *s, &monotone, &proto)), progress)?;
    let random_landed: usize = random.iter().map(|r| r.1).sum();
    let mut best_random: Vec<(f64, Command)> = random.into_iter().flat_map(|r| r.0).collect();
    keep_longest(&mut best_random, cfg.ceiling_starts.max(1));
    let action_box = proto.bounds();
    let in_box = |a: &Command| action_box.contains(a);
    let refined: Vec<(f64, Command, usize)> = if cfg.ceiling_starts == 0 {
        best_random.iter().map(|&(d, a)| (d, a, 0)).collect()
    } else {
        par_map(&best_random, |_, s| Ok(compass_search(cfg, *s, &in_box, &proto)), progress)?
    };
    let references_wall = start.elapsed().as_secs_f64();
    let (mono_d, mono_a) =
        longest_of(searched.iter().map(|(d, a, _)| (*d, *a))).ok_or_else(|| {
            ExperimentError::InvalidConfig {
                name: "monotone.samples",
                value: cfg.monotone.samples as f64,
                reason: "none of the monotone commands of the search landed".into(),
            }
        })?;
    let best_monotone = Reference {
        best: throw_of(&mut proto, mono_d, mono_a, cfg.min_reversal),
        thrown: monotone_thrown + searched.iter().map(|s| s.2).sum::<usize>(),
        landed: monotone_landed,
        longest_sample: pool.first().map_or(f64::NAN, |s| s.0),
        searches: searched.len(),
    };
    let (rand_d, rand_a) =
        longest_of(refined.iter().map(|(d, a, _)| (*d, *a))).ok_or_else(|| {
            ExperimentError::InvalidConfig {
                name: "random_search",
                value: cfg.random_search as f64,
                reason: "none of its commands landed".into(),
            }
        })?;
    let random_ceiling = Reference {
        best: throw_of(&mut proto, rand_d, rand_a, cfg.min_reversal),
        thrown: cfg.random_search + refined.iter().map(|s| s.2).sum::<usize>(),
        landed: random_landed,
        longest_sample: best_random.first().map_or(f64::NAN, |s| s.0),
        searches: if cfg.ceiling_starts == 0 { 0 } else { refined.len() },
    };

    // Per learner.
    let mut results = Vec::with_capacity(learners.len());
    let mut per_run = Vec::with_capacity(learners.len());
    let mut tables = Vec::with_capacity(learners.len());
    for (l, chunk) in learners.iter().zip(done.chunks(cfg.runs)) {
        let runs: Vec<LearnerRun> = chunk.iter().map(|(r, _, _)| r.clone()).collect();
        per_run.push((*l, chunk.iter().map(|(_, s, _)| s).sum::<f64>() / chunk.len() as f64));
        tables.push(chunk.iter().map(|(_, _, t)| t.clone()).collect());
        let summary = summarise(&runs, cfg, best_monotone.best.landing, ramps_max);
        results.push(LearnerResult { learner: *l, runs, summary });
    }

    // The longest learned throw of the two GFI configurations, with its shape.
    let mut longest: Option<(PumaLearner, usize, &LearnerRun)> = None;
    for res in results.iter().filter(|r| r.learner.is_gfi()) {
        for (i, r) in res.runs.iter().enumerate() {
            if longest.is_none_or(|(_, _, b)| r.longest.landing > b.longest.landing) {
                longest = Some((res.learner, i, r));
            }
        }
    }
    let longest = match longest {
        Some((learner, run, r)) => {
            let mut shaped = Thrower::new(FlexConfig { record_shape: true, ..cfg.flex() })?;
            let a: Command = std::array::from_fn(|i| r.longest.action[i]);
            let report = shaped.throw(&a)?;
            let shape: Vec<ShapeFrame> =
                report.shape.into_iter().filter(|f| f.t <= report.landing_time).collect();
            // The stick's integration may stop once the ball is provably clear of it; the
            // flight from the final release goes on in closed form.
            let mut ball_path: Vec<(f64, [f64; 2])> = shape.iter().map(|f| (f.t, f.ball)).collect();
            let g = cfg.flex().gravity;
            let (p0, v0, t0) =
                (report.release_position, report.release_velocity, report.final_release_time);
            let dt = cfg.flex().output_interval;
            let mut k = ball_path.len();
            let first = shape.first().map_or(t0, |f| f.t);
            loop {
                let t = first + k as f64 * dt;
                if t >= report.landing_time {
                    break;
                }
                let s = t - t0;
                ball_path.push((t, [p0[0] + v0[0] * s, p0[1] + v0[1] * s - 0.5 * g * s * s]));
                k += 1;
            }
            let (land, t_land) = thrower_flex::ballistic_landing(p0, v0, t0, g);
            ball_path.push((t_land, land));
            Some(Longest {
                learner,
                run,
                throw: r.longest.clone(),
                entry: r.longest_entry,
                release_time: report.final_release_time,
                shape,
                ball_path,
            })
        }
        None => None,
    };

    // The max-throw study: the teachers and the longest learned throw, every damping value.
    let mut motions: Vec<(String, Command)> = teachers
        .iter()
        .zip(&seeds)
        .map(|(t, a)| (format!("teacher {:.0} mm", t.target), *a))
        .collect();
    if let Some(l) = &longest {
        motions.push((
            format!("longest learned ({}, {:.0} mm)", l.learner.label(), l.throw.landing),
            std::array::from_fn(|i| l.throw.action[i]),
        ));
    }
    let study_jobs: Vec<(usize, f64)> =
        (0..motions.len()).flat_map(|m| cfg.damping.iter().map(move |&z| (m, z))).collect();
    let points = par_map(&study_jobs, |_, &(m, z)| study_point(cfg, &motions[m].1, z), progress)?;
    let max_throw = motions
        .iter()
        .zip(points.chunks(cfg.damping.len()))
        .map(|((name, a), p)| MaxThrow {
            motion: name.clone(),
            action: a.to_vec(),
            points: p.to_vec(),
        })
        .collect();

    // Timing: GFI's trials on one thread, as the paper's 2000 simulated trials.
    let time = |gfi: &GfiConfig| -> Result<f64, ExperimentError> {
        let mut t = proto.clone();
        let lc = cfg.learner_config(PumaLearner::GfiOurs, Method::Gfi(gfi.clone()), 0);
        let mut l = Learner::<1, ACTION_DIM>::new(lc, t.bounds())?;
        l.seed(&mut t, &seeds)?;
        let start = Instant::now();
        l.run(&mut t, cfg.timing_trials)?;
        Ok(start.elapsed().as_secs_f64())
    };
    let gfi_ours = time(&cfg.gfi_ours)?;
    let gfi_paper = time(&cfg.gfi_paper)?;
    progress();

    let puma = Puma {
        config: cfg.clone(),
        model: format!("{:?}", cfg.flex()),
        velocity_limits: v,
        teachers,
        ramp_family,
        best_monotone,
        random_ceiling,
        learners: results,
        longest,
        max_throw,
        timing: Timing {
            threads: rayon::current_num_threads(),
            learning_wall,
            per_run,
            references_wall,
            trials: cfg.timing_trials,
            gfi_ours,
            gfi_paper,
        },
    };
    Ok((puma, tables))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_of(entries: &[(Option<f64>, Strategy)]) -> LearnerRun {
        LearnerRun {
            stream: 0,
            curve: Vec::new(),
            range: RangeScan { end: None, goals: 0, mean_effort: None },
            hit_share: 0.0,
            longest: Throw {
                landing: 0.0,
                action: Vec::new(),
                strategy: Strategy::Monotone,
                effort: 0.0,
            },
            longest_entry: (0, Origin::Seed),
            entries: entries
                .iter()
                .map(|&(landing, strategy)| TableEntry {
                    iteration: 1,
                    origin: Origin::LocalModification,
                    landing,
                    effort: landing.map(|_| 1.0),
                    strategy,
                })
                .collect(),
        }
    }

    /// Counted by hand: throws strictly beyond the threshold, whips among them, and reversals
    /// (whips and wind-ups); a failed throw and a throw at the threshold are not beyond it.
    #[test]
    fn beyond_counts_whips_and_reversals_past_the_threshold() {
        use Strategy::{Monotone, Other, Whip, WindUp};
        let runs = [
            run_of(&[(Some(90.0), Whip), (Some(120.0), WindUp), (Some(130.0), Monotone)]),
            run_of(&[(Some(101.0), Whip), (Some(150.0), Whip), (None, Whip)]),
            run_of(&[(Some(100.0), Whip), (Some(110.0), Other)]),
            run_of(&[(Some(50.0), WindUp)]),
        ];
        let b = Beyond::of(&runs, 100.0);
        assert_eq!(
            (b.throws, b.whips, b.reversals, b.runs_with_throw, b.runs_with_whip),
            (5, 2, 3, 3, 1)
        );
        assert_eq!(b.runs_with_reversal, 2);
    }
}
