//! What kind of throw a command is: the paper's smooth forward acceleration (monotone), its
//! learned "whip" (forward, backward, forward), the backward-first wind-up the authors had
//! expected, or something else.
//!
//! A command is 6 joint-velocity setpoints for each of joints 3 and 5, starting from rest. With
//! r_j = `min_reversal` · v_max,j the smallest velocity that counts as a motion of joint j, each
//! setpoint is forward (v ≥ r_j), backward (v ≤ −r_j) or neither, and a joint's motion is the
//! sequence of its forward and backward setpoints with the neither ones dropped:
//!
//! - **whip**: some joint goes forward, then backward, then forward again (the pattern
//!   forward–backward–forward, in that order, possibly with other setpoints between);
//! - **wind-up**: otherwise, some joint's first motion is backward and a forward one follows;
//! - **monotone**: otherwise, neither joint ever slows down by more than r_j from one setpoint to
//!   the next (the robot starting from rest) nor moves backward: the smooth forward
//!   acceleration of the paper's teachers, up to small dips;
//! - **other**: everything else (forward dips larger than r_j, backward-only motions, a late
//!   reversal that does not come forward again).

use serde::{Deserialize, Serialize};
use thrower_flex::{ACTION_DIM, STEPS};

/// The classes of [`classify`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Strategy {
    /// Both joints forward only, never slowing by more than the minimum reversal.
    Monotone,
    /// Some joint forward, backward, then forward again (the paper's learned whip).
    Whip,
    /// Some joint backward first, then forward (the wind-up the paper's authors expected).
    WindUp,
    /// Anything else.
    Other,
}

impl Strategy {
    /// Every class, in report order.
    pub const ALL: [Strategy; 4] =
        [Strategy::Monotone, Strategy::Whip, Strategy::WindUp, Strategy::Other];

    /// The report's name.
    pub fn label(self) -> &'static str {
        match self {
            Strategy::Monotone => "monotone",
            Strategy::Whip => "whip",
            Strategy::WindUp => "wind-up",
            Strategy::Other => "other",
        }
    }
}

/// The sign of a setpoint against the threshold r: +1 forward, −1 backward, 0 neither.
fn motion(v: f64, r: f64) -> i8 {
    if v >= r {
        1
    } else if v <= -r {
        -1
    } else {
        0
    }
}

/// The class of one joint's six setpoints `v` with threshold `r` (> 0).
fn joint(v: &[f64], r: f64) -> Strategy {
    // The motions in order, repeats merged: e.g. [+, −, +].
    let mut pattern: Vec<i8> = Vec::with_capacity(STEPS);
    for &x in v {
        let m = motion(x, r);
        if m != 0 && pattern.last() != Some(&m) {
            pattern.push(m);
        }
    }
    let forward_back_forward = pattern.windows(3).any(|w| w == [1, -1, 1]);
    if forward_back_forward {
        return Strategy::Whip;
    }
    if pattern.first() == Some(&-1) && pattern.contains(&1) {
        return Strategy::WindUp;
    }
    let mut prev = 0.0;
    for &x in v {
        if x <= -r || prev - x > r {
            return Strategy::Other;
        }
        prev = x;
    }
    Strategy::Monotone
}

/// The class of a command (joint-major: joint 3 × 6, joint 5 × 6, rad/s) for velocity limits
/// `v_max` (rad/s) and the minimum reversal `min_reversal` as a fraction of each limit (> 0).
/// Whip takes precedence over wind-up, wind-up over monotone: a command is monotone only if
/// both joints are.
pub fn classify(action: &[f64; ACTION_DIM], v_max: [f64; 2], min_reversal: f64) -> Strategy {
    let classes =
        [0, 1].map(|j| joint(&action[j * STEPS..(j + 1) * STEPS], min_reversal * v_max[j]));
    if classes.contains(&Strategy::Whip) {
        Strategy::Whip
    } else if classes.contains(&Strategy::WindUp) {
        Strategy::WindUp
    } else if classes.iter().all(|c| *c == Strategy::Monotone) {
        Strategy::Monotone
    } else {
        Strategy::Other
    }
}

/// Whether a command is monotone in the strict sense of the reference search: both joints'
/// setpoints non-negative and non-decreasing (from rest), within the limits.
pub fn is_strictly_monotone(action: &[f64; ACTION_DIM], v_max: [f64; 2]) -> bool {
    (0..2).all(|j| {
        let v = &action[j * STEPS..(j + 1) * STEPS];
        v[0] >= 0.0 && v.windows(2).all(|w| w[1] >= w[0]) && v[STEPS - 1] <= v_max[j]
    })
}
