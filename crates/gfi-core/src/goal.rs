//! Goal choice (step 3 of the paper's Fig. 2): uniform over a desired region, or Automatic
//! Range Expansion (goals just beyond the current capability).

use serde::{Deserialize, Serialize};

use crate::error::GfiError;
use crate::rng::{GfiRng, uniform, uniform01};
use crate::table::Table;

/// An axis-aligned box of task space: [lower_k, upper_k] per dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner.
    pub lower: Vec<f64>,
    /// Upper corner.
    pub upper: Vec<f64>,
}

impl Region {
    /// An interval (1-d) or box from two corners.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Self {
        Self { lower, upper }
    }

    /// Checks dimensions, finiteness, lower ≤ upper and a finite width along every dimension
    /// (a width that overflows would make uniform goals infinite or NaN).
    pub fn validate(&self, n: usize) -> Result<(), GfiError> {
        for (what, v) in [("region lower", &self.lower), ("region upper", &self.upper)] {
            if v.len() != n {
                return Err(GfiError::DimensionMismatch { what, expected: n, got: v.len() });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(GfiError::NonFinite { what, index: i, value: v[i] });
            }
        }
        for k in 0..n {
            if self.lower[k] > self.upper[k] {
                return Err(GfiError::InvalidConfig {
                    name: "region lower",
                    value: self.lower[k],
                    reason: "must not exceed the upper corner",
                });
            }
            if !(self.upper[k] - self.lower[k]).is_finite() {
                return Err(GfiError::InvalidConfig {
                    name: "region width",
                    value: self.upper[k] - self.lower[k],
                    reason: "must be finite",
                });
            }
        }
        Ok(())
    }

    /// Whether `p` lies in the region (a region of another dimension contains nothing).
    /// It takes a point of any length (`&[f64; N]` coerces), so that a state read without its
    /// dimensions as types ([`crate::StateView`]) is checked by the same test.
    pub fn contains(&self, p: &[f64]) -> bool {
        self.lower.len() == p.len()
            && self.upper.len() == p.len()
            && (0..p.len()).all(|k| p[k] >= self.lower[k] && p[k] <= self.upper[k])
    }

    /// The first component of `p` outside the region, as an error.
    pub fn check_goal<const N: usize>(&self, p: &[f64; N]) -> Result<(), GfiError> {
        self.validate(N)?;
        for k in 0..N {
            if !p[k].is_finite() {
                return Err(GfiError::NonFinite { what: "goal", index: k, value: p[k] });
            }
            if p[k] < self.lower[k] || p[k] > self.upper[k] {
                return Err(GfiError::GoalOutOfRange {
                    index: k,
                    value: p[k],
                    lower: self.lower[k],
                    upper: self.upper[k],
                });
            }
        }
        Ok(())
    }
}

/// The part of the task space a goal is drawn from ([`GoalChoice::draw_part`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalPart {
    /// A choice with a single part (all but [`GoalChoice::OpenFrontier`]).
    Whole,
    /// Just beyond the capability.
    Frontier,
    /// Inside the explored range.
    Inside,
}

/// How goals are chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum GoalChoice {
    /// Uniform over the desired region.
    Uniform,
    /// Automatic Range Expansion, the paper's reading ("it only attempts long throws that are
    /// slightly outside the robot's current capabilities"): with r_cur the current capability,
    /// the largest value of component `axis` among all results ([`Table::extent`]; the
    /// region's lower end before there is one), every goal lies on the frontier, that
    /// component uniform on [r_cur, min(upper, r_cur + step)], step = `step_fraction` · (upper
    /// − lower), until r_cur reaches the upper end (the range is covered); then goals are
    /// uniform over the region. The other dimensions stay uniform.
    Frontier {
        /// The expanding dimension (the throw distance: 0).
        axis: usize,
        /// Frontier width as a fraction of the region's extent along `axis`.
        step_fraction: f64,
    },
    /// Range expansion that spends goals inside the reach too (the spec's rule, ours): goals
    /// are uniform over the region with dimension `axis` cut to [lower, min(upper, r_cur +
    /// step)], step = `step_fraction` · (upper − lower), r_cur as for [`GoalChoice::Frontier`].
    RangeExpansion {
        /// The expanding dimension (the throw distance: 0).
        axis: usize,
        /// Expansion step as a fraction of the region's extent along `axis`.
        step_fraction: f64,
    },
    /// Range expansion for tasks whose range is not known in advance: the region's upper end
    /// along `axis` is ignored and the step is `step_fraction` · r_cur (at least `min_step`).
    OpenRangeExpansion {
        /// The expanding dimension.
        axis: usize,
        /// Step as a fraction of the current reach.
        step_fraction: f64,
        /// Smallest step.
        min_step: f64,
    },
    /// Automatic Range Expansion for a range not known in advance, read as a frontier (ours):
    /// with c the current capability, the largest value of component `axis` among all results
    /// ([`Table::extent`]; the region's lower end before there is one, or when it is larger),
    /// a goal lies on the frontier with probability `frontier_share`, that component uniform
    /// on [c, c + step] with step = max(`step_fraction` · |c|, `min_step`), and otherwise
    /// inside the explored range, uniform on [lower, c]. The region's upper end along `axis`
    /// is never consulted (the range is open); the other dimensions stay uniform over the
    /// region. Unlike [`GoalChoice::OpenRangeExpansion`], the frontier keeps a fixed share of
    /// the goals however wide the explored range has grown, and the capability counts every
    /// result, not only those inside the region. A screen in relative units
    /// ([`crate::Units::Relative`]) takes its result scale from the explored width, c − lower,
    /// since an open region has no width of its own.
    OpenFrontier {
        /// The expanding dimension (the throw distance: 0).
        axis: usize,
        /// Frontier width as a fraction of the capability.
        step_fraction: f64,
        /// Smallest frontier width (result units).
        min_step: f64,
        /// The probability that a goal lies on the frontier, in [0, 1].
        frontier_share: f64,
    },
}

impl GoalChoice {
    /// Checks the parameters for an `n`-dimensional task.
    pub fn validate(&self, n: usize) -> Result<(), GfiError> {
        let (axis, f) = match self {
            GoalChoice::Uniform => return Ok(()),
            GoalChoice::RangeExpansion { axis, step_fraction }
            | GoalChoice::Frontier { axis, step_fraction } => (*axis, *step_fraction),
            GoalChoice::OpenRangeExpansion { axis, step_fraction, min_step } => {
                if !(min_step.is_finite() && *min_step >= 0.0) {
                    return Err(GfiError::InvalidConfig {
                        name: "min_step",
                        value: *min_step,
                        reason: "must be >= 0",
                    });
                }
                (*axis, *step_fraction)
            }
            GoalChoice::OpenFrontier { axis, step_fraction, min_step, frontier_share } => {
                if !(min_step.is_finite() && *min_step >= 0.0) {
                    return Err(GfiError::InvalidConfig {
                        name: "min_step",
                        value: *min_step,
                        reason: "must be >= 0",
                    });
                }
                if !(0.0..=1.0).contains(frontier_share) {
                    return Err(GfiError::InvalidConfig {
                        name: "frontier_share",
                        value: *frontier_share,
                        reason: "must lie in [0, 1]",
                    });
                }
                (*axis, *step_fraction)
            }
        };
        if axis >= n {
            return Err(GfiError::DimensionMismatch {
                what: "expansion axis",
                expected: n,
                got: axis,
            });
        }
        if !(f.is_finite() && f > 0.0) {
            return Err(GfiError::InvalidConfig {
                name: "step_fraction",
                value: f,
                reason: "must be > 0",
            });
        }
        Ok(())
    }

    /// Draws a goal: [`GoalChoice::draw_part`], then [`GoalChoice::choose_in`].
    pub fn choose<const N: usize, const M: usize>(
        &self,
        region: &Region,
        table: &Table<N, M>,
        rng: &mut GfiRng,
    ) -> Result<[f64; N], GfiError> {
        let part = self.draw_part(rng);
        self.choose_in(part, region, table, rng)
    }

    /// Draws which part of the task space a goal comes from: for
    /// [`GoalChoice::OpenFrontier`] one draw decides frontier (probability `frontier_share`)
    /// or inside, whatever the share, so that the stream does not depend on it; the other
    /// choices have one part and draw nothing. A learner that draws several goals and aims at
    /// the hardest draws the part once, so that the share holds for the goals it aims at.
    pub fn draw_part(&self, rng: &mut GfiRng) -> GoalPart {
        match self {
            GoalChoice::OpenFrontier { frontier_share, .. } => {
                if uniform01(rng) < *frontier_share {
                    GoalPart::Frontier
                } else {
                    GoalPart::Inside
                }
            }
            _ => GoalPart::Whole,
        }
    }

    /// Draws a goal from `part` (see [`GoalChoice::draw_part`]; a part that does not apply to
    /// this choice, such as [`GoalPart::Whole`] for [`GoalChoice::OpenFrontier`], draws as the
    /// frontier).
    pub fn choose_in<const N: usize, const M: usize>(
        &self,
        part: GoalPart,
        region: &Region,
        table: &Table<N, M>,
        rng: &mut GfiRng,
    ) -> Result<[f64; N], GfiError> {
        region.validate(N)?;
        self.validate(N)?;
        let mut hi: [f64; N] = std::array::from_fn(|k| region.upper[k]);
        let mut lo: [f64; N] = std::array::from_fn(|k| region.lower[k]);
        let reach = |axis: usize| table.reach(axis);
        match self {
            GoalChoice::Uniform => {}
            GoalChoice::Frontier { axis, step_fraction } => {
                let (l, u) = (region.lower[*axis], region.upper[*axis]);
                let r = table.extent(*axis).max(l);
                if r < u {
                    lo[*axis] = r;
                    hi[*axis] = u.min(r + step_fraction * (u - l));
                }
            }
            GoalChoice::RangeExpansion { axis, step_fraction } => {
                let lo = region.lower[*axis];
                let r = reach(*axis).max(lo);
                hi[*axis] = region.upper[*axis].min(r + step_fraction * (region.upper[*axis] - lo));
            }
            GoalChoice::OpenRangeExpansion { axis, step_fraction, min_step } => {
                let lo = region.lower[*axis];
                let r = reach(*axis).max(lo);
                hi[*axis] = r + (step_fraction * r.abs()).max(*min_step);
            }
            GoalChoice::OpenFrontier { axis, step_fraction, min_step, .. } => {
                let l = region.lower[*axis];
                let c = table.extent(*axis).max(l);
                if part == GoalPart::Inside {
                    hi[*axis] = c;
                } else {
                    lo[*axis] = c;
                    hi[*axis] = c + (step_fraction * c.abs()).max(*min_step);
                }
            }
        }
        Ok(std::array::from_fn(|k| uniform(rng, lo[k], hi[k])))
    }
}
