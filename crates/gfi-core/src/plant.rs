//! The plant interface: anything that executes an action and reports a task result and an
//! effort. gfi-core knows nothing else about it.

use serde::{Deserialize, Serialize};

/// What one execution produced: the task result (a point in R^N) and the control effort.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<const N: usize> {
    /// Task result, p_res.
    pub result: [f64; N],
    /// Control effort, p_eff.
    pub effort: f64,
}

/// An execution that produced no result (the ball never landed, a limit was hit, …). It is
/// stored in the table as a failed entry.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlantFailure {
    /// What went wrong, in the plant's words.
    pub reason: String,
}

/// Per-component bounds of the action space (closed intervals).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionBounds {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

impl ActionBounds {
    /// The same interval [lo, hi] for all `m` components.
    pub fn uniform(m: usize, lo: f64, hi: f64) -> Self {
        Self { lower: vec![lo; m], upper: vec![hi; m] }
    }

    /// Clips `a` into the bounds in place.
    pub fn clip<const M: usize>(&self, a: &mut [f64; M]) {
        for i in 0..M {
            a[i] = a[i].clamp(self.lower[i], self.upper[i]);
        }
    }
}

/// A system to learn on: maps an action in R^M to a result in R^N and an effort.
pub trait Plant<const N: usize, const M: usize> {
    /// The action bounds (every candidate is clipped into them).
    fn bounds(&self) -> ActionBounds;
    /// Executes `action` once.
    fn execute(&mut self, action: &[f64; M]) -> Result<Outcome<N>, PlantFailure>;
    /// The effort of `action` if it is known without executing it (the rigid throwers' effort is
    /// a function of the action alone). Used by the probability-of-success screen.
    fn predicted_effort(&self, _action: &[f64; M]) -> Option<f64> {
        None
    }
}
