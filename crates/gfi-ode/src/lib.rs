//! `gfi-ode`: a Dormand–Prince 5(4) integrator that behaves exactly like E. Hairer's DOPRI5, a
//! Radau IIA (order 5) integrator for stiff systems that behaves exactly like his RADAU5, and a
//! damped Newton–Raphson solver for small dense systems. It knows nothing of robots.
//!
//! # Integrator
//! [`Dopri5`] is a transcription of `dopri5.f`: the same tableau, operation order, error norm,
//! PI step-size controller with Lund stabilisation, starting-step heuristic (HINIT), dense
//! output (CONTD5), stiffness test and counters. Given the same right-hand side it takes the
//! same steps and, on x86-64 Linux, produces the same bits as Hairer's code.
//!
//! It runs on any [`State`]: fixed-size `[f64; N]` or `SVector<f64, N>` (no heap allocation at
//! all), or runtime-sized `Vec<f64>` or `DVector<f64>` (buffers allocated once, when the solver
//! is built). The right-hand side is any `FnMut(f64, &S, &mut S)`, statically dispatched.
//!
//! ```
//! use gfi_ode::{Dopri5, Dopri5Options};
//! // y'' = -y from (1, 0) to t = 1.
//! let mut solver = Dopri5::new(Dopri5Options::with_tolerance(1e-9), &[0.0; 2])?;
//! let mut y = [1.0, 0.0];
//! let out = solver.integrate(&mut |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
//!     dy[0] = y[1];
//!     dy[1] = -y[0];
//! }, 0.0, &mut y, 1.0)?;
//! assert!((y[0] - 1.0_f64.cos()).abs() < 1e-8);
//! assert_eq!(out.t, 1.0);
//! # Ok::<(), gfi_ode::OdeError>(())
//! ```
//!
//! [`Radau5`] is a transcription of Hairer's `radau5.f` for stiff systems (3-stage Radau IIA,
//! order 5, simplified Newton on the transformed system, Gustafsson's controller, dense output
//! CONTR5) with an analytic ([`WithJacobian`]) or finite-difference Jacobian. On the same
//! problems it takes Hairer's steps and returns his bits. It runs on any [`MatrixState`]: the
//! fixed-size states keep its matrices on the stack, the runtime-sized ones allocate them once.
//!
//! ```
//! use gfi_ode::{JacobianMut, Radau5, Radau5Options, WithJacobian};
//! // y' = -1000 (y - cos t): stiff, y follows cos t closely.
//! let mut solver = Radau5::new(Radau5Options::with_tolerance(1e-8), &[0.0; 1])?;
//! let mut y = [0.0];
//! let mut system = WithJacobian(
//!     |t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -1000.0 * (y[0] - t.cos()),
//!     |_t: f64, _y: &[f64; 1], j: &mut JacobianMut<'_>| j.set(0, 0, -1000.0),
//! );
//! let out = solver.integrate(&mut system, 0.0, &mut y, 10.0)?;
//! assert!((y[0] - 10.0_f64.cos()).abs() < 1e-3);
//! assert!(out.stats.naccpt < 200);
//! # Ok::<(), gfi_ode::OdeError>(())
//! ```
//!
//! Observers ([`Observer`]) see each accepted step of either integrator: [`OutputAt`] gives the state at requested
//! times by dense output, [`EventLocator`] finds zeros of event functions and stops or goes on.
//!
//! # Newton
//! [`newton::solve`] solves F(x) = 0 for fixed N with Deuflhard's affine-invariant damping (or
//! plain Newton), analytic or finite-difference Jacobians, and reports [`NewtonStats`].
//!
//! # Errors
//! Every failure is an [`OdeError`] carrying the values that caused it; no input panics.

mod dopri5;
mod error;
pub mod newton;
mod observe;
mod radau5;
mod state;

pub use dopri5::{Dopri5, Dopri5Options, OdeSystem, Outcome, Stats, StiffnessMode, Tolerance};
pub use error::OdeError;
pub use newton::{
    Damping, NewtonExit, NewtonOptions, NewtonSolution, NewtonStats, NonlinearSystem,
};
pub use observe::{
    Control, Dense, Direction, EventAction, EventFunctions, EventLocator, Observer, OutputAt, Step,
};
pub use radau5::{
    JacobianMut, RADAU5_CONSTANTS, Radau5, Radau5Options, Radau5Outcome, Radau5Stats, SecondOrder,
    StiffSystem, WithJacobian,
};
pub use state::{Buffer, MatrixState, State};
