//! The flexible meter-stick thrower of the GFI paper (its §4): a segmented elastica clamped to
//! the arm, cup contact, release and recapture, and the static sag found by Newton.

mod base;
mod chain;
mod error;
pub mod linear;
mod model;
mod params;
mod plant;
pub mod statics;
mod throw;
mod trig;

pub use base::{BaseMotion, BaseState, FixedBase, PumaBase, PumaSetup, UniformAcceleration};
pub use chain::{Chain, ChainState, Energy, Evaluation};
pub use error::{FlexError, Phase};
pub use model::ChainSpec;
pub use params::{CupFace, CupParams, Dissipation, MassModel, RecaptureRule, StickParams, Variant};
pub use throw::{
    ACTION_DIM, EVENT_LOG, EventKind, EventLog, FlexConfig, FlexThrower, STEPS, ShapeFrame,
    ThrowEvent, ThrowReport, ThrowStats,
};
