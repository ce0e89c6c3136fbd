//! `thrower-rigid`: the rigid 1-d and 2-d ball throwers of the GFI paper (its §3.1), in closed
//! form.
//!
//! The 1-d thrower is a two-link arm (PUMA shoulder and elbow) in a vertical plane driven by six
//! 200 ms steps of joint velocities (a 12-d action); the 2-d thrower adds a rotating base (an
//! 18-d action). The ball leaves at the end of the motion with the hand's velocity and flies
//! without drag to the floor. The result is the landing distance in mm (1-d, signed) or the
//! landing point (2-d); the effort is the sum of squared joint accelerations over the step
//! transitions, including the start from rest and the stop after release.
//!
//! Actions are joint-major in PUMA joint order: 1-d `[shoulder × 6, elbow × 6]`, 2-d
//! `[waist × 6, shoulder × 6, elbow × 6]`, in rad/s. Angles: the shoulder angle is the upper
//! arm's angle from the horizontal forward axis, up positive; from the 135° start (arm straight,
//! pointing up and back) **positive** velocities swing the arm back and under (underarm throws),
//! negative ones forward and over (overarm throws, the cheap short ones).
//!
//! ```
//! use thrower_rigid::{Thrower1d, RigidConfig};
//! let thrower = Thrower1d::new(RigidConfig::default())?;
//! // A shoulder-only overarm ramp.
//! let mut a = [0.0; 12];
//! for k in 0..6 { a[k] = -1.0 * (k + 1) as f64 / 6.0; }
//! let t = thrower.throw(&a)?;
//! assert!(t.landing_mm[0] > 900.0 && t.landing_mm[0] < 1100.0);
//! # Ok::<(), thrower_rigid::ThrowError>(())
//! ```

mod error;
mod model;
pub mod optimum;

use gfi_core::{ActionBounds, Outcome, Plant, PlantFailure};

pub use error::ThrowError;
pub use model::{RigidConfig, STEPS, Throw, ThrowGradient};

/// The 1-d thrower: shoulder and elbow, 12-d action, result = landing distance (mm).
#[derive(Debug, Clone, PartialEq)]
pub struct Thrower1d {
    config: RigidConfig,
    bounds: ActionBounds,
}

/// The 2-d thrower: waist, shoulder and elbow, 18-d action, result = landing point (mm).
#[derive(Debug, Clone, PartialEq)]
pub struct Thrower2d {
    config: RigidConfig,
    bounds: ActionBounds,
}

macro_rules! thrower_impl {
    ($ty:ident, $joints:expr, $a:expr, $n:expr) => {
        impl $ty {
            /// A thrower with `config` (checked).
            pub fn new(config: RigidConfig) -> Result<Self, ThrowError> {
                config.validate()?;
                // ±v_max with v_max finite and > 0 (just validated): always valid bounds.
                let bounds =
                    ActionBounds::uniform($a, -config.v_max, config.v_max).map_err(|_| {
                        ThrowError::InvalidConfig {
                            name: "v_max",
                            value: config.v_max,
                            reason: "must give valid action bounds",
                        }
                    })?;
                Ok(Self { config, bounds })
            }

            /// The model parameters.
            pub fn config(&self) -> &RigidConfig {
                &self.config
            }

            /// One throw: landing point, effort, release state.
            #[inline]
            pub fn throw(&self, action: &[f64; $a]) -> Result<Throw, ThrowError> {
                model::throw(&self.config, action, $joints, None)
            }

            /// One throw with the gradients of the landing point and the effort with respect to
            /// the action, in closed form.
            pub fn throw_with_gradient(
                &self,
                action: &[f64; $a],
            ) -> Result<ThrowGradient<$a>, ThrowError> {
                let mut dl = [[0.0; 18]; 2];
                let mut de = [0.0; 18];
                let throw = model::throw(&self.config, action, $joints, Some((&mut dl, &mut de)))?;
                Ok(ThrowGradient {
                    throw,
                    landing: [std::array::from_fn(|i| dl[0][i]), std::array::from_fn(|i| dl[1][i])],
                    effort: std::array::from_fn(|i| de[i]),
                })
            }

            /// The joint trajectory of `action` as a puma-rccl schedule (joints in action order).
            pub fn schedule(
                &self,
                action: &[f64; $a],
            ) -> Result<puma_rccl::VelocitySchedule, ThrowError> {
                model::schedule_of(&self.config, action, $joints)
            }
        }

        impl Plant<$n, $a> for $ty {
            fn bounds(&self) -> ActionBounds {
                self.bounds.clone()
            }
            fn execute(&mut self, action: &[f64; $a]) -> Result<Outcome<$n>, PlantFailure> {
                match self.throw(action) {
                    Ok(t) => Ok(Outcome {
                        result: std::array::from_fn(|k| t.landing_mm[k]),
                        effort: t.effort,
                    }),
                    Err(e) => Err(PlantFailure { reason: e.to_string() }),
                }
            }
            fn predicted_effort(&self, action: &[f64; $a]) -> Option<f64> {
                Some(model::effort_and_gradient(action, $joints, self.config.step_time, None))
            }
            fn effort_gradient(&self, action: &[f64; $a]) -> Option<[f64; $a]> {
                let mut g = [0.0; $a];
                model::effort_and_gradient(action, $joints, self.config.step_time, Some(&mut g));
                Some(g)
            }
        }
    };
}

thrower_impl!(Thrower1d, 2, 12, 1);
thrower_impl!(Thrower2d, 3, 18, 2);
