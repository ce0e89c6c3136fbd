//! The planar reductions the throwers use.
//!
//! - [`PlanarArm`]: PUMA joints 2 and 3 (shoulder and elbow) in a vertical plane, optionally
//!   turned by joint 1 (the waist) for the 2-d thrower. Angles follow the rigid-thrower
//!   convention: the shoulder angle q_s is the upper arm's angle from the horizontal +x axis,
//!   counter-clockwise (up) positive, and equals PUMA q2; the elbow angle q_e is the forearm's
//!   angle relative to the upper arm, 0 when straight, and equals PUMA q3 + 90° (in the PUMA's
//!   standard DH the forearm points up at q3 = 0). The small a3 and the shoulder side offset d3
//!   are neglected (a planar arm).
//! - The flexible thrower's reduction is [`crate::Arm::planar_tool_state`] on the full PUMA with
//!   q1 = q4 = q6 fixed: joints 3 and 5 (and 2) act in the plane, and the approach angle is
//!   π/2 + q2 + q3 + q5 (checked against the Robotics Toolbox oracle).

use crate::error::PumaError;

/// A two-link arm in a vertical plane with a shoulder at height `shoulder_height`, optionally on
/// a waist that turns the plane about the vertical axis through the shoulder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarArm {
    /// Height of the shoulder axis above the floor (m).
    pub shoulder_height: f64,
    /// Upper arm length, shoulder to elbow (m).
    pub upper_arm: f64,
    /// Forearm length, elbow to the tool point (m).
    pub forearm: f64,
}

/// Hand position, velocity and acceleration in base coordinates (x forward, y left, z up; m,
/// m/s, m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandState {
    /// Position.
    pub position: [f64; 3],
    /// Velocity.
    pub velocity: [f64; 3],
    /// Acceleration.
    pub acceleration: [f64; 3],
}

impl PlanarArm {
    /// Checks the lengths: finite, arm lengths > 0.
    pub fn validate(&self) -> Result<(), PumaError> {
        for (name, v) in [("upper_arm", self.upper_arm), ("forearm", self.forearm)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PumaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be finite and > 0",
                });
            }
        }
        if !self.shoulder_height.is_finite() {
            return Err(PumaError::InvalidParameter {
                name: "shoulder_height",
                value: self.shoulder_height,
                reason: "must be finite",
            });
        }
        Ok(())
    }

    /// The hand in the arm's plane: (r, z) and their first and second time derivatives, from
    /// (q_s, q_e), their rates and accelerations. r is horizontal distance from the waist axis.
    #[inline]
    pub fn in_plane(
        &self,
        q: [f64; 2],
        qd: [f64; 2],
        qdd: [f64; 2],
    ) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (l1, l2) = (self.upper_arm, self.forearm);
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let w1 = qd[0];
        let w12 = qd[0] + qd[1];
        let a1 = qdd[0];
        let a12 = qdd[0] + qdd[1];
        let r = l1 * c1 + l2 * c12;
        let z = self.shoulder_height + l1 * s1 + l2 * s12;
        let rd = -l1 * s1 * w1 - l2 * s12 * w12;
        let zd = l1 * c1 * w1 + l2 * c12 * w12;
        let rdd = -l1 * (s1 * a1 + c1 * w1 * w1) - l2 * (s12 * a12 + c12 * w12 * w12);
        let zdd = l1 * (c1 * a1 - s1 * w1 * w1) + l2 * (c12 * a12 - s12 * w12 * w12);
        ([r, z], [rd, zd], [rdd, zdd])
    }

    /// The hand in base coordinates for joints (q_w, q_s, q_e) (waist, shoulder, elbow): the
    /// plane turned by q_w about the vertical axis. With q_w ≡ 0 this is the 1-d thrower.
    #[inline]
    pub fn hand(&self, q: [f64; 3], qd: [f64; 3], qdd: [f64; 3]) -> HandState {
        let ([r, z], [rd, zd], [rdd, zdd]) =
            self.in_plane([q[1], q[2]], [qd[1], qd[2]], [qdd[1], qdd[2]]);
        let (sw, cw) = q[0].sin_cos();
        let (w, a) = (qd[0], qdd[0]);
        // x = r cos q_w, y = r sin q_w.
        let x = r * cw;
        let y = r * sw;
        let xd = rd * cw - r * sw * w;
        let yd = rd * sw + r * cw * w;
        let xdd = rdd * cw - 2.0 * rd * sw * w - r * (cw * w * w + sw * a);
        let ydd = rdd * sw + 2.0 * rd * cw * w + r * (cw * a - sw * w * w);
        HandState { position: [x, y, z], velocity: [xd, yd, zd], acceleration: [xdd, ydd, zdd] }
    }
}
