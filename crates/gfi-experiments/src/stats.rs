//! What the experiments share: the statistics cell of a quantity over runs, and the learned
//! range of the paper's operation-mode test. Every experiment (Table 2, the tails, the PUMA,
//! sim-to-real) uses these; none defines its own.

use serde::{Deserialize, Serialize};

/// Mean and spread of one cell over its runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Mean.
    pub mean: f64,
    /// Lower quartile.
    pub q25: f64,
    /// Median.
    pub median: f64,
    /// Upper quartile.
    pub q75: f64,
}

impl Cell {
    /// Summary of `values` (quartiles by linear interpolation).
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            if v.is_empty() {
                return f64::NAN;
            }
            let x = p * (v.len() - 1) as f64;
            let (i, f) = (x.floor() as usize, x - x.floor());
            if i + 1 < v.len() { v[i] * (1.0 - f) + v[i + 1] * f } else { v[i] }
        };
        let mean = if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        Self { mean, q25: q(0.25), median: q(0.5), q75: q(0.75) }
    }
}

/// The learned range of the paper's operation-mode test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RangeScan {
    /// The largest goal d such that every goal of the grid from the start to d was hit;
    /// `None` when the first goal was missed.
    pub end: Option<f64>,
    /// Goals hit before the first miss.
    pub goals: usize,
    /// Mean effort of the operation-mode throws over those goals.
    pub mean_effort: Option<f64>,
}

/// The learned range: goals `start`, `start` + `step`, … are tried in order with `lands`
/// (the operation-mode action for the goal, executed: its landing and effort, or `None` when
/// it failed) until one misses by more than `accuracy`, or `max_goals` were hit.
pub fn learned_range(
    start: f64,
    step: f64,
    accuracy: f64,
    max_goals: usize,
    mut lands: impl FnMut(f64) -> Option<(f64, f64)>,
) -> RangeScan {
    let (mut goals, mut effort) = (0usize, 0.0);
    while goals < max_goals {
        let goal = start + goals as f64 * step;
        match lands(goal) {
            Some((d, e)) if (d - goal).abs() <= accuracy => {
                goals += 1;
                effort += e;
            }
            _ => break,
        }
    }
    RangeScan {
        end: (goals > 0).then(|| start + (goals - 1) as f64 * step),
        goals,
        mean_effort: (goals > 0).then(|| effort / goals as f64),
    }
}
