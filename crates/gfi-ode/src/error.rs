//! The crate's single error type.

/// Everything that can go wrong in `gfi-ode`: bad options, a failed integration, a failed Newton
/// solve. Each variant carries the values that caused it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OdeError {
    /// An option is outside its valid range.
    #[error("invalid option {name} = {value}: {reason}")]
    InvalidOption {
        /// Name of the option.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A state, tolerance vector or buffer has the wrong length.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which quantity.
        what: &'static str,
        /// The dimension of the solver's workspace.
        expected: usize,
        /// The dimension supplied.
        got: usize,
    },
    /// The start or end time is NaN or infinite.
    #[error("non-finite time: t0 = {t0}, t_end = {t_end}")]
    NonFiniteTime {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// The initial state has a NaN or infinite component.
    #[error("non-finite initial state: component {index} = {value}")]
    NonFiniteState {
        /// Component index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The right-hand side returned a NaN or infinite value at the initial point.
    #[error("right-hand side is non-finite at t = {t}: component {index} = {value}")]
    NonFiniteDerivative {
        /// Time of evaluation.
        t: f64,
        /// Component index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The error estimate stayed NaN or infinite although the step was cut repeatedly.
    #[error("error norm is non-finite at t = {t} with h = {h:e} after {attempts} attempts")]
    NonFiniteErrorNorm {
        /// Time of the last accepted step.
        t: f64,
        /// Last step size tried.
        h: f64,
        /// Consecutive non-finite attempts.
        attempts: u32,
    },
    /// The step size fell below rounding level (Hairer's IDID = -3).
    #[error("step size {h:e} too small at t = {t}")]
    StepSizeTooSmall {
        /// Time of the last accepted step.
        t: f64,
        /// The step size.
        h: f64,
    },
    /// More than `max_steps` attempts were needed (Hairer's IDID = -2).
    #[error("more than {max_steps} steps needed; stopped at t = {t}")]
    TooManySteps {
        /// The limit.
        max_steps: u64,
        /// Time of the last accepted step.
        t: f64,
    },
    /// The stiffness test fired 15 times in a row in stop mode (Hairer's IDID = -4).
    #[error("problem seems to become stiff at t = {t} (h*lambda = {h_lambda})")]
    Stiff {
        /// Time of the last accepted step before the stop.
        t: f64,
        /// The last estimate of h times the dominant eigenvalue.
        h_lambda: f64,
    },
    /// The iteration matrix of the implicit integrator (I/(hγ) − J, or its complex partner) had an
    /// exact zero pivot this many times in the solve (Hairer's RADAU5 IDID = −4: 5 times).
    #[error("iteration matrix repeatedly singular ({count} times) at t = {t} with h = {h:e}")]
    SingularIterationMatrix {
        /// Time of the last accepted step.
        t: f64,
        /// The step size at the last failure.
        h: f64,
        /// How many LU factorisations failed in the solve.
        count: u32,
    },
    /// The simplified Newton iteration of the implicit integrator failed (diverged, or did not
    /// converge in its iteration limit) on this many attempts in a row, each after halving the
    /// step. Our guard; Hairer's RADAU5 halves until the step underflows.
    #[error("Newton iteration failed on {failures} attempts in a row at t = {t} (last h = {h:e})")]
    NewtonFailed {
        /// Time of the last accepted step.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// Consecutive failed attempts.
        failures: u32,
    },
    /// The Jacobian (analytic, or by finite differences) has a NaN or infinite entry.
    #[error("non-finite Jacobian at t = {t}: entry ({row}, {col}) = {value}")]
    NonFiniteJacobian {
        /// Time of evaluation.
        t: f64,
        /// Row (component of f).
        row: usize,
        /// Column (component of y).
        col: usize,
        /// Its value.
        value: f64,
    },
    /// The Jacobian is singular to working precision.
    #[error("singular Jacobian at Newton iteration {iteration} (smallest pivot {pivot:e})")]
    SingularJacobian {
        /// Iteration at which it was found.
        iteration: u32,
        /// The smallest pivot of the LU factorisation.
        pivot: f64,
    },
    /// The residual is NaN or infinite at the starting point.
    #[error("non-finite residual at the Newton starting point (component {index})")]
    NonFiniteResidual {
        /// Component index.
        index: usize,
    },
    /// The iterates left every sensible range (non-finite, or larger than the divergence limit).
    #[error("Newton diverged at iteration {iteration}: |x|_inf = {x_norm:e}")]
    NewtonDiverged {
        /// Iteration at which it was found.
        iteration: u32,
        /// Infinity norm of the iterate.
        x_norm: f64,
    },
    /// The damping factor fell below its minimum: usually a local minimum of |F|, not a root.
    #[error(
        "Newton damping failed at iteration {iteration} (lambda = {lambda:e}, |F|_inf = {residual_norm:e}, |J^T F|_inf = {gradient_norm:e}): likely a local minimum of |F|, not a root"
    )]
    DampingFailed {
        /// Iteration at which it was found.
        iteration: u32,
        /// The damping factor.
        lambda: f64,
        /// Infinity norm of the residual at the last iterate.
        residual_norm: f64,
        /// Infinity norm of J^T F at the last iterate.
        gradient_norm: f64,
        /// The last iterate.
        x: Vec<f64>,
    },
    /// The iteration limit was reached.
    #[error("Newton did not converge in {max_iter} iterations (|F|_inf = {residual_norm:e})")]
    NewtonNotConverged {
        /// The limit.
        max_iter: u32,
        /// Infinity norm of the residual at the last iterate.
        residual_norm: f64,
    },
}
