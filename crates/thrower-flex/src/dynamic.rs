//! The thrower at a number of segments chosen at run time: [`AnyFlexThrower`] holds a
//! [`FlexThrower`] of one of the [`SUPPORTED_SEGMENTS`] (each a const-generic instantiation, on
//! the stack and allocation-free like the fixed-N thrower) and forwards to it.

use crate::error::FlexError;
use crate::throw::{ACTION_DIM, FlexConfig, FlexThrower, HeldFrame, ThrowReport};

/// The segment counts a run-time thrower can be built with (every one is compiled in; the
/// convergence study of `docs/thrower-flex.md` uses them all). Others are an
/// [`FlexError::InvalidSegments`].
pub const SUPPORTED_SEGMENTS: [usize; 12] = [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64];

/// The largest supported segment count.
pub const MAX_SEGMENTS: usize = 64;

/// What every flexible thrower offers, whatever its N: the configuration and one throw. For
/// code written once over the fixed-N [`FlexThrower`] and the run-time [`AnyFlexThrower`] (the
/// experiments' searches and teachers).
pub trait FlexModel {
    /// The configuration.
    fn config(&self) -> &FlexConfig;
    /// One throw of `action`.
    fn throw(&mut self, action: &[f64; ACTION_DIM]) -> Result<ThrowReport, FlexError>;
}

impl<const N: usize> FlexModel for FlexThrower<N> {
    fn config(&self) -> &FlexConfig {
        FlexThrower::config(self)
    }
    fn throw(&mut self, action: &[f64; ACTION_DIM]) -> Result<ThrowReport, FlexError> {
        FlexThrower::throw(self, action)
    }
}

impl FlexModel for AnyFlexThrower {
    fn config(&self) -> &FlexConfig {
        AnyFlexThrower::config(self)
    }
    fn throw(&mut self, action: &[f64; ACTION_DIM]) -> Result<ThrowReport, FlexError> {
        AnyFlexThrower::throw(self, action)
    }
}

macro_rules! any_thrower {
    ($($n:literal => $v:ident),* $(,)?) => {
        /// A [`FlexThrower`] whose N is `config.stick.segments`, chosen at run time among
        /// [`SUPPORTED_SEGMENTS`].
        #[derive(Debug, Clone)]
        #[non_exhaustive]
        pub enum AnyFlexThrower {
            $(
                #[doc = concat!("N = ", stringify!($n), ".")]
                $v(Box<FlexThrower<$n>>),
            )*
        }

        impl AnyFlexThrower {
            /// Builds the thrower for `config.stick.segments` segments (see
            /// [`FlexThrower::new`] for what is checked).
            pub fn new(config: FlexConfig) -> Result<Self, FlexError> {
                match config.stick.segments {
                    $($n => Ok(Self::$v(Box::new(FlexThrower::<$n>::new(config)?))),)*
                    segments => Err(FlexError::InvalidSegments {
                        segments,
                        reason: "not among the supported segment counts \
                                 (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64)",
                    }),
                }
            }

            /// The number of segments N.
            pub fn segments(&self) -> usize {
                match self { $(Self::$v(_) => $n,)* }
            }

            /// The configuration.
            pub fn config(&self) -> &FlexConfig {
                match self { $(Self::$v(t) => t.config(),)* }
            }

            /// The action bounds (± the velocity limits).
            pub fn action_bounds(&self) -> &gfi_core::ActionBounds {
                match self { $(Self::$v(t) => t.action_bounds(),)* }
            }

            /// The limits of joints 3 and 5 in force ([`FlexThrower::limits`]).
            pub fn limits(&self) -> &puma_rccl::JointLimits {
                match self { $(Self::$v(t) => t.limits(),)* }
            }

            /// One throw ([`FlexThrower::throw`]).
            pub fn throw(&mut self, action: &[f64; ACTION_DIM]) -> Result<ThrowReport, FlexError> {
                match self { $(Self::$v(t) => t.throw(action),)* }
            }

            /// The paper's effort of `action` ([`FlexThrower::effort`]).
            pub fn effort(&self, action: &[f64; ACTION_DIM]) -> Result<f64, FlexError> {
                match self { $(Self::$v(t) => t.effort(action),)* }
            }

            /// The held-ball study ([`FlexThrower::held_ball`]).
            pub fn held_ball(&mut self, action: &[f64; ACTION_DIM]) -> Result<Vec<HeldFrame>, FlexError> {
                match self { $(Self::$v(t) => t.held_ball(action),)* }
            }

            /// The first `count` natural frequencies (Hz) of the stick at its start pose with
            /// the ball in the cup ([`crate::linear`]).
            pub fn frequencies(&self, count: usize) -> Result<Vec<f64>, FlexError> {
                match self { $(Self::$v(t) => t.frequencies(count),)* }
            }
        }
    };
}

any_thrower! {
    1 => N1, 2 => N2, 3 => N3, 4 => N4, 6 => N6, 8 => N8, 12 => N12, 16 => N16, 24 => N24,
    32 => N32, 48 => N48, 64 => N64,
}

macro_rules! forward_plant {
    ($($v:ident),*) => {
        impl gfi_core::Plant<1, ACTION_DIM> for AnyFlexThrower {
            fn bounds(&self) -> gfi_core::ActionBounds {
                self.action_bounds().clone()
            }
            fn execute(
                &mut self,
                action: &[f64; ACTION_DIM],
            ) -> Result<gfi_core::Outcome<1>, gfi_core::PlantFailure> {
                match self { $(Self::$v(t) => t.execute(action),)* }
            }
            fn predicted_effort(&self, action: &[f64; ACTION_DIM]) -> Option<f64> {
                match self { $(Self::$v(t) => t.predicted_effort(action),)* }
            }
            fn effort_gradient(&self, action: &[f64; ACTION_DIM]) -> Option<[f64; ACTION_DIM]> {
                match self { $(Self::$v(t) => t.effort_gradient(action),)* }
            }
        }
    };
}

forward_plant!(N1, N2, N3, N4, N6, N8, N12, N16, N24, N32, N48, N64);
