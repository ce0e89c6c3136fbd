//! `puma-rccl`: the robot side of the GFI throwers.
//!
//! - [`Arm`]: serial arms in standard or modified Denavit–Hartenberg form, with the PUMA 560
//!   ([`puma560`], the Robotics Toolbox model) and PUMA 760 ([`puma760`]) as data; forward
//!   kinematics of every frame, the tool point's position, velocity and acceleration, and the
//!   tool in the arm's vertical plane (what the flexible stick's clamp needs).
//! - [`VelocitySchedule`]: k joints × S steps of joint-velocity setpoints (the paper's 2 × 6 ×
//!   200 ms), turned into positions, velocities, accelerations and jerk in closed form, piecewise
//!   constant or with RCCL-style smooth blends; joint-limit checks that reject or clip; the
//!   paper's effort (sum of squared joint accelerations) in discrete and continuous form.
//! - [`PlanarArm`]: the two-link vertical-plane arm (plus a waist) of the rigid throwers.
//!
//! ```
//! use puma_rccl::{Interpolation, VelocitySchedule};
//! // Two joints, six 200 ms steps, quintic blends of half-width 50 ms.
//! let v = [1.0, -0.5, 2.0, 2.5, -1.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let s = VelocitySchedule::paper_default(&[0.0, 0.0], &v, Interpolation::default())?;
//! assert!((s.final_position(0)? - 0.2 * 5.5).abs() < 1e-15);
//! let mid = s.joint_state(0, 0.3)?;
//! assert_eq!(mid.qd, -0.5);
//! # Ok::<(), puma_rccl::PumaError>(())
//! ```
//!
//! Units: metres, radians, seconds. Every public operation on bad input returns a
//! [`PumaError`]; none panics, and evaluating a schedule or the kinematics allocates nothing.

mod arm;
mod error;
mod planar;
mod schedule;

pub use arm::{
    Arm, DhConvention, DhLink, PUMA_VELOCITY_LIMITS, PlanarToolState, ToolState, puma560,
    puma560_no_pedestal, puma760,
};
pub use error::PumaError;
pub use planar::{HandState, PlanarArm};
pub use schedule::{
    Clipped, Interpolation, JointLimits, JointState, LimitPolicy, VelocitySchedule,
    peak_blend_slope,
};
