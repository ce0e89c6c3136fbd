//! `thrower-flex`: the flexible meter-stick thrower of the GFI paper (its §4) — a PUMA 760
//! swinging a segmented elastica with a cup, the ball released when the cup stops pushing it,
//! caught again when it falls back through the cup, landing in closed form.
//!
//! - The model ([`ChainSpec`] for any N, [`Chain`] on the stack for a const N): N rigid segments
//!   joined by torsional springs N·EI/L, variants [`Variant::P`] (the paper's: segment 1 rigid
//!   with the robot), [`Variant::C`] and [`Variant::C2k`], rods or lumped masses, Rayleigh
//!   dissipation ∝ N, gravity, the ball as a point mass in the cup, on a moving clamp
//!   ([`BaseMotion`]: the PUMA 760 of puma-rccl in [`PumaBase`]).
//! - The paper's algorithm ([`FlexThrower`]): the static sag by Newton ([`statics`]), gfi-ode's
//!   Dormand–Prince with the ball attached, release as an event on the contact force, ballistic
//!   flight, recapture as an event at the cup bottom (the paper's reset or a plastic impact),
//!   the event rules of the reference notes §9, and a [`ThrowReport`].
//! - Small oscillations and buckling as generalized symmetric eigenproblems with faer
//!   ([`linear`]).
//! - [`FlexThrower`] is a `gfi_core::Plant<1, 12>`: joints 3 and 5 × six 200 ms setpoints →
//!   the landing distance in mm, and the paper's effort (sum of squared joint accelerations).
//!
//! ```
//! use thrower_flex::{FlexConfig, FlexThrower};
//! // The paper's model: N = 3, variant P, at the reference notes' defaults.
//! let mut thrower = FlexThrower::<3>::new(FlexConfig::default())?;
//! // Both joints accelerate smoothly forward to their velocity limits.
//! let v = thrower.config().velocity_limits;
//! let ramp: [f64; 12] = std::array::from_fn(|i| v[i / 6] * ((i % 6) + 1) as f64 / 6.0);
//! let report = thrower.throw(&ramp)?;
//! assert!(report.landing_mm > 2000.0 && report.landing_mm < 2500.0);
//! assert_eq!(report.releases, report.recaptures + 1);
//! # Ok::<(), thrower_flex::FlexError>(())
//! ```
//!
//! Units: metres, kilograms, seconds, radians; landing distances in mm. Every failure is a
//! [`FlexError`] carrying the offending values; no input panics, and a throw at a fixed N
//! allocates nothing. Details, validation and measurements: `docs/thrower-flex.md`.

mod base;
mod chain;
mod dynamic;
mod error;
pub mod linear;
mod model;
mod params;
mod plant;
pub mod statics;
mod throw;
mod trig;

pub use base::{BaseMotion, BaseState, FixedBase, PumaBase, PumaSetup, UniformAcceleration};
pub use chain::{BallMode, Chain, ChainState, Energy, Evaluation, RECURSIVE_FROM, SlideState};
pub use dynamic::{AnyFlexThrower, FlexModel, MAX_SEGMENTS, SUPPORTED_SEGMENTS};
pub use error::{FlexError, Phase};
pub use model::ChainSpec;
pub use params::{
    Clamp, CupFace, CupParams, Dissipation, MassModel, RecaptureRule, StickParams, Variant,
};
pub use throw::{
    ACTION_DIM, CONVERGED_SEGMENTS, EVENT_LOG, EventKind, EventLog, FlexConfig, FlexThrower,
    HeldFrame, Integrator, JacobianKind, STEPS, ShapeFrame, ThrowEvent, ThrowReport, ThrowStats,
    ballistic_landing, ballistic_landing_at,
};
