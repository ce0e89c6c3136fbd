//! `gfi-core`: Guided Table Fill In (GFI), the learner of Schneider & Brown's "Efficient Search
//! for Robot Skill Learning", with its two baselines and crash-safe, bit-reproducible state.
//!
//! It knows no physics. A [`Plant`] executes an action in R^M and reports a task result in R^N
//! and an effort; the learner fills a [`Table`] of entries (p_act, p_res, p_eff, p_good) so that
//! every goal in a desired region is reached with little effort.
//!
//! One iteration of GFI (the paper's Fig. 2): goodness is kept up to date incrementally (step
//! 2); a goal is drawn uniformly or by Automatic Range Expansion ([`GoalChoice`], step 3);
//! candidates are random modifications of the lowest-penalty entry for the goal and affine
//! combinations of n + 1 good entries whose predicted result is the goal (step 4); each is scored
//! by Moore's probability of success with effort as an extra dimension ([`screen`], step 5); the
//! best is executed and stored (step 6). [`Method::Moore`] and [`Method::Rfi`] are the paper's
//! two comparisons.
//!
//! ```
//! use gfi_core::{ActionBounds, Learner, LearnerConfig, Method, GfiConfig, Outcome, Plant,
//!                PlantFailure, Region, query};
//! // A redundant plant: result = a0 + a1 + a2, effort = a0² + a1² + a2².
//! struct Sum;
//! impl Plant<1, 3> for Sum {
//!     fn bounds(&self) -> ActionBounds {
//!         ActionBounds::uniform(3, -10.0, 10.0).expect("constant, valid bounds")
//!     }
//!     fn execute(&mut self, a: &[f64; 3]) -> Result<Outcome<1>, PlantFailure> {
//!         Ok(Outcome { result: [a.iter().sum()], effort: a.iter().map(|v| v * v).sum() })
//!     }
//!     // Optional, and worth having: the effort of an action before it is run (here a
//!     // function of the action alone, as the throwers' sum of squared accelerations is).
//!     fn predicted_effort(&self, a: &[f64; 3]) -> Option<f64> {
//!         Some(a.iter().map(|v| v * v).sum())
//!     }
//!     // Optional too: its gradient (else finite differences of the prediction are used).
//!     fn effort_gradient(&self, a: &[f64; 3]) -> Option<[f64; 3]> {
//!         Some(a.map(|v| 2.0 * v))
//!     }
//! }
//! // Our learner (GfiConfig::default()); GfiConfig::paper() is the paper's algorithm.
//! let mut config = LearnerConfig::new(Method::Gfi(GfiConfig::default()),
//!                                     Region::new(vec![0.0], vec![10.0]), 7);
//! // The penalty weighs effort against error in the plant's units: here a unit of error is
//! // worth 100 of effort, so reaching a goal is worth its effort.
//! config.penalty.error_weight = 100.0;
//! let mut learner = Learner::<1, 3>::new(config, Sum.bounds())?;
//! learner.seed(&mut Sum, &[[1.0, 0.0, 0.0], [2.0, 1.0, 0.0]])?; // or seed_random
//! learner.run(&mut Sum, 60)?;
//! let best = query::best_entry(learner.table(), &[6.0], &learner.config().penalty)?;
//! // The least effort for 6 is 12 (2 + 2 + 2); the table's answer is close to it.
//! let entry = &learner.table().entries()[best.index];
//! assert!(best.error < 0.5 && entry.effort < 20.0, "{best:?} {entry:?}");
//! # Ok::<(), gfi_core::GfiError>(())
//! ```
//!
//! What `predicted_effort` is worth: the screen scores a candidate's effort exactly instead of
//! borrowing its nearest entry's, and the local-linear source descends the true effort. On the
//! paper's rigid throwers (Table 2, 200 tries, 20 runs) hiding it made our learner 11–17 % worse
//! (1.66 / 1.66 / 2.01 / 3.43 × Opt against 1.44 / 1.47 / 1.81 / 2.94) and the paper's
//! configuration 20–27 % worse; the analytic gradient instead of finite differences changed our
//! learner by under 2 % (`docs/reproduction.md`).
//!
//! Neighbour and penalty queries go through [`index::KdForest`], a dynamic k-d index that
//! answers independently of its shape and allocates nothing per query; in 12–18 action
//! dimensions the nearest-action search is budgeted by default ([`ActionSearch`]).
//!
//! Every random draw comes from one seed through ChaCha8 streams ([`rng::stream`]); the same
//! configuration gives the same bits. [`Learner::to_bytes`] / [`Learner::from_bytes`] save and
//! restore the whole state, with a version and a checksum; [`StateView::from_bytes`] reads a
//! state of any shape, with the same checks, to evaluate, inspect or export it.

mod error;
mod goal;
pub mod index;
mod learner;
pub mod limits;
pub mod local_linear;
mod persist;
mod plant;
pub mod query;
pub mod rng;
pub mod screen;
mod table;

pub use error::GfiError;
pub use goal::{GoalChoice, GoalPart, Region};
pub use learner::{
    CombinationWeighting, EffortTarget, GfiConfig, InsideGoals, Learner, LearnerConfig, Method,
    MooreConfig, Proposal, RfiConfig, ScreenConfig, StepReport, Units,
};
pub use local_linear::{LocalLinearConfig, TrustRadii};
pub use persist::{
    EntryView, FORMAT_VERSION, MAGIC, OLDEST_FORMAT_VERSION, StateHeader, StateView, peek_header,
};
pub use plant::{ActionBounds, Outcome, Plant, PlantFailure};
pub use query::{Penalty, Performance};
pub use table::{ActionSearch, Entry, Origin, Table};
