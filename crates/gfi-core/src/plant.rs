//! The plant interface: anything that executes an action and reports a task result and an
//! effort. gfi-core knows nothing else about it.

use serde::{Deserialize, Serialize};

use crate::error::GfiError;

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

/// Per-component bounds of the action space (closed intervals). Validated on construction
/// (and on deserialisation): at least one component, every bound finite, lower ≤ upper, both
/// lists of one length. So [`ActionBounds::clip`] cannot fail on the bounds themselves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "BoundsRecord", into = "BoundsRecord")]
pub struct ActionBounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The serialised form (the same two lists, so the encoding is unchanged); checked on the way
/// in. (A saved learner decodes its bounds in this form and validates them with
/// [`ActionBounds::new`], so that a bad bound gets a typed error naming it; postcard reports
/// only that a custom check failed.)
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BoundsRecord {
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
}

impl TryFrom<BoundsRecord> for ActionBounds {
    type Error = GfiError;
    fn try_from(r: BoundsRecord) -> Result<Self, GfiError> {
        ActionBounds::new(r.lower, r.upper)
    }
}

impl From<ActionBounds> for BoundsRecord {
    fn from(b: ActionBounds) -> Self {
        BoundsRecord { lower: b.lower, upper: b.upper }
    }
}

impl ActionBounds {
    /// Bounds from two corners: `DimensionMismatch` when the lengths differ, `InvalidConfig`
    /// when they are empty or lower > upper, `NonFinite` for a NaN or infinite bound.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, GfiError> {
        if lower.is_empty() {
            return Err(GfiError::InvalidConfig {
                name: "action dimension",
                value: 0.0,
                reason: "bounds need at least one component",
            });
        }
        if upper.len() != lower.len() {
            return Err(GfiError::DimensionMismatch {
                what: "upper action bounds",
                expected: lower.len(),
                got: upper.len(),
            });
        }
        for (what, v) in [("lower action bound", &lower), ("upper action bound", &upper)] {
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Err(GfiError::NonFinite { what, index, value: v[index] });
            }
        }
        if let Some(i) = (0..lower.len()).find(|&i| lower[i] > upper[i]) {
            return Err(GfiError::InvalidBounds { index: i, lower: lower[i], upper: upper[i] });
        }
        Ok(Self { lower, upper })
    }

    /// [0, 0] in each of max(m, 1) components: valid by construction (for stand-ins whose
    /// bounds nothing reads).
    pub(crate) fn zeros(m: usize) -> Self {
        Self { lower: vec![0.0; m.max(1)], upper: vec![0.0; m.max(1)] }
    }

    /// The same interval [lo, hi] for all `m` components (errors as [`ActionBounds::new`]).
    pub fn uniform(m: usize, lo: f64, hi: f64) -> Result<Self, GfiError> {
        Self::new(vec![lo; m], vec![hi; m])
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// `DimensionMismatch` unless the bounds have `m` components.
    pub fn check_dim(&self, m: usize, what: &'static str) -> Result<(), GfiError> {
        if self.dim() == m {
            Ok(())
        } else {
            Err(GfiError::DimensionMismatch { what, expected: m, got: self.dim() })
        }
    }

    /// Clips `a` into the bounds in place (a NaN component becomes the lower bound).
    /// `DimensionMismatch` when `M` is not the bounds' dimension.
    pub fn clip<const M: usize>(&self, a: &mut [f64; M]) -> Result<(), GfiError> {
        self.check_dim(M, "action to clip")?;
        self.clip_checked(a);
        Ok(())
    }

    /// [`ActionBounds::clip`] for callers that checked the dimension once (the learner):
    /// components beyond the bounds' dimension are left alone, so it cannot panic.
    pub(crate) fn clip_checked<const M: usize>(&self, a: &mut [f64; M]) {
        for ((x, lo), hi) in a.iter_mut().zip(&self.lower).zip(&self.upper) {
            // lo ≤ hi and both finite (checked on construction): `clamp` cannot panic. NaN
            // compares false both ways, so it is mapped to the lower bound explicitly.
            *x = if x.is_nan() { *lo } else { x.clamp(*lo, *hi) };
        }
    }

    /// Whether `a` lies inside the bounds (every component finite and within its interval).
    pub fn contains(&self, a: &[f64]) -> bool {
        a.len() == self.dim()
            && a.iter().zip(&self.lower).zip(&self.upper).all(|((x, lo), hi)| x >= lo && x <= hi)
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
    /// The gradient of the predicted effort with respect to the action, if known in closed
    /// form (the rigid throwers' effort is a quadratic of the action). Used by the
    /// local-linear candidate source's effort descent; without it, central finite differences
    /// of [`Plant::predicted_effort`] are used, and without that, a linear fit of the stored
    /// efforts.
    fn effort_gradient(&self, _action: &[f64; M]) -> Option<[f64; M]> {
        None
    }
}
