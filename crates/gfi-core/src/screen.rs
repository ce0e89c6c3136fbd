//! Moore's probability-of-success screen, as reconstructed for GFI (Moore's thesis was not
//! available; the formula below is ours, following the paper's description).
//!
//! For a candidate action a, let a_nn be the nearest stored action (scaled distance d) and
//! p_res,nn its result. Each task dimension k is modelled as Y_k ~ N(p_res,nn,k, σ_k²) with a
//! spread that grows with the distance, σ_k = σ0 + s_k·d, and scores
//! P_k = Φ((g_k + τ − μ_k)/σ_k) − Φ((g_k − τ − μ_k)/σ_k): the probability of landing within τ of
//! the goal. Effort is one more dimension with an unattainable goal effort g_e (default 0),
//! tolerance τ_e, spread σ_e = σ0_e + s_e·d and mean the candidate's own effort when the plant
//! can predict it (else the neighbour's). P = Π_k P_k · P_e, computed in log space.
//! The sensitivities s are running medians of |Δresult|/d and |Δeffort|/d between each new
//! entry and its nearest stored action at insertion time, floored at 1e-6.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use serde::{Deserialize, Serialize};

/// log Q(x) = log P(Z > x) for a standard normal Z, accurate far into the tail.
fn log_q(x: f64) -> f64 {
    if x < 30.0 {
        (0.5 * libm::erfc(x / std::f64::consts::SQRT_2)).ln()
    } else {
        // Asymptotic series: Q(x) ≈ φ(x)/x · (1 − 1/x² + 3/x⁴).
        let x2 = x * x;
        -0.5 * x2 - (x * (2.0 * std::f64::consts::PI).sqrt()).ln()
            + (1.0 - 1.0 / x2 + 3.0 / (x2 * x2)).ln()
    }
}

/// log(Φ(b) − Φ(a)) for a < b, without cancellation in either tail.
pub fn log_interval_probability(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() || a >= b {
        return f64::NEG_INFINITY;
    }
    if a > 0.0 {
        // Both in the upper tail: Q(a) − Q(b).
        let (la, lb) = (log_q(a), log_q(b));
        la + (-(lb - la).exp()).ln_1p()
    } else if b < 0.0 {
        log_interval_probability(-b, -a)
    } else {
        // Straddles 0: 1 − Q(b) − Q(−a), no cancellation.
        let qb = 0.5 * libm::erfc(b / std::f64::consts::SQRT_2);
        let qa = 0.5 * libm::erfc(-a / std::f64::consts::SQRT_2);
        (1.0 - qb - qa).ln()
    }
}

/// The log probability that N(mu, sigma²) falls below `limit`: log Φ((limit − mu)/sigma),
/// without cancellation in either tail.
#[inline]
pub fn log_p_below(limit: f64, mu: f64, sigma: f64) -> f64 {
    let z = (limit - mu) / sigma;
    if z.is_nan() {
        f64::NEG_INFINITY
    } else if z < 0.0 {
        log_q(-z)
    } else {
        (-0.5 * libm::erfc(z / std::f64::consts::SQRT_2)).ln_1p()
    }
}

/// The log probability that N(mu, sigma²) lands within `tol` of `goal`.
#[inline]
pub fn log_p_within(goal: f64, tol: f64, mu: f64, sigma: f64) -> f64 {
    log_interval_probability((goal - tol - mu) / sigma, (goal + tol - mu) / sigma)
}

/// A running median of non-negative values (two heaps), O(log n) per insertion.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunningMedian {
    /// Every value inserted, in order (kept for persistence; the heaps are derived).
    values: Vec<f64>,
    #[serde(skip)]
    low: BinaryHeap<u64>,
    #[serde(skip)]
    high: BinaryHeap<Reverse<u64>>,
}

impl RunningMedian {
    /// Adds a value (non-negative, finite; others are ignored).
    pub fn push(&mut self, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            return;
        }
        // −0.0 + 0.0 = +0.0: the heaps order bit patterns, in which −0.0 sorts above every
        // positive number.
        let v = v + 0.0;
        self.values.push(v);
        self.insert(v);
    }

    /// Reserves room for `additional` more values (fails, rather than aborting, when the
    /// memory cannot be had).
    pub fn try_reserve(
        &mut self,
        additional: usize,
    ) -> Result<(), std::collections::TryReserveError> {
        self.values.try_reserve(additional)?;
        self.low.try_reserve(additional)?;
        self.high.try_reserve(additional)
    }

    /// Appends a value without the checks of [`RunningMedian::push`] (to craft invalid states
    /// in tests).
    #[cfg(test)]
    pub(crate) fn push_raw(&mut self, v: f64) {
        self.values.push(v);
    }

    /// The values in insertion order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    fn insert(&mut self, v: f64) {
        let b = v.to_bits();
        match self.low.peek() {
            Some(&top) if b > top => self.high.push(Reverse(b)),
            _ => self.low.push(b),
        }
        if self.low.len() > self.high.len() + 1 {
            if let Some(x) = self.low.pop() {
                self.high.push(Reverse(x));
            }
        } else if self.high.len() > self.low.len()
            && let Some(Reverse(x)) = self.high.pop()
        {
            self.low.push(x);
        }
    }

    /// Rebuilds the heaps after deserialisation.
    pub(crate) fn rebuild(&mut self) {
        self.low.clear();
        self.high.clear();
        for i in 0..self.values.len() {
            let v = self.values[i];
            self.insert(v);
        }
    }

    /// The median (lower median for an even count), or `None` when empty.
    pub fn median(&self) -> Option<f64> {
        self.low.peek().map(|b| f64::from_bits(*b))
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether no value was added.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}
