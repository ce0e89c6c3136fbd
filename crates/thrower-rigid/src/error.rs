//! The crate's single error type.

use puma_rccl::PumaError;

/// Everything that can go wrong in `thrower-rigid`. Each variant carries the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ThrowError {
    /// A model parameter is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidConfig {
        /// Parameter name.
        name: &'static str,
        /// The value.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
    /// An action component is NaN or infinite.
    #[error("action component {index} is not finite: {value}")]
    NonFiniteAction {
        /// Component index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An action component exceeds the joint velocity limit.
    #[error("action component {index} = {value} rad/s exceeds the velocity limit {limit} rad/s")]
    ActionOutOfRange {
        /// Component index.
        index: usize,
        /// The value.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// Without gravity, a ball released above the floor and not moving down never lands.
    #[error(
        "the ball never reaches the floor (released at {height} m, vertical speed {vertical_speed} m/s)"
    )]
    NeverLands {
        /// Release height (m).
        height: f64,
        /// Vertical release speed (m/s).
        vertical_speed: f64,
    },
    /// No start of the optimiser reached the goal: it lies outside the reachable set (or the
    /// solver failed on it).
    #[error("goal {goal:?} mm not reached by any of {starts} optimiser starts")]
    Unreachable {
        /// The goal (mm).
        goal: Vec<f64>,
        /// Starts tried.
        starts: usize,
    },
    /// An error of the arm and trajectory layer.
    #[error(transparent)]
    Puma(#[from] PumaError),
}
