//! The crate's single error type.

/// Everything that can go wrong in `puma-rccl`. Each variant carries the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PumaError {
    /// A joint value (position, velocity or acceleration) handed to the kinematics is NaN or
    /// infinite.
    #[error("non-finite {what} for joint {joint}: {value}")]
    NonFiniteJoint {
        /// "position", "velocity" or "acceleration".
        what: &'static str,
        /// Joint index (0-based).
        joint: usize,
        /// The value.
        value: f64,
    },
    /// A velocity setpoint is NaN or infinite.
    #[error("non-finite setpoint for joint {joint}, step {step}: {value}")]
    NonFiniteSetpoint {
        /// Joint index (0-based, within the schedule).
        joint: usize,
        /// Step index (0-based).
        step: usize,
        /// The value.
        value: f64,
    },
    /// A velocity setpoint exceeds the joint's velocity limit.
    #[error("joint {joint}, step {step}: velocity {value} rad/s exceeds the limit {limit} rad/s")]
    VelocityLimit {
        /// Joint index.
        joint: usize,
        /// Step index.
        step: usize,
        /// The setpoint.
        value: f64,
        /// The limit (absolute value).
        limit: f64,
    },
    /// The trajectory leaves a joint's position range.
    #[error(
        "joint {joint} leaves its range [{min}, {max}] rad during step {step}: position {value} rad at t = {t} s"
    )]
    PositionLimit {
        /// Joint index.
        joint: usize,
        /// Step index during (or at the end of) which it happens.
        step: usize,
        /// Time.
        t: f64,
        /// The position.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// A schedule, model or option parameter is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
    /// Lengths do not fit together.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which quantity.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Supplied length.
        got: usize,
    },
    /// The continuous effort of a piecewise-constant profile is infinite (its accelerations are
    /// impulses); use the discrete effort.
    #[error("the continuous effort is infinite for piecewise-constant velocities")]
    InfiniteContinuousEffort,
}
