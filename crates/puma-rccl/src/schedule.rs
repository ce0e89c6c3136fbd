//! Joint-velocity schedules: k joints × S steps of length T, from rest to rest, interpolated into
//! positions, velocities, accelerations (and jerk) in closed form at any time.
//!
//! Setpoint v_{j,s} holds during step s, on [sT, (s+1)T]; before the first step and after the
//! last the joint is at rest (v_{j,−1} = v_{j,S} = 0). Around each step boundary t_b = bT,
//! b = 0..=S, the smooth interpolations blend the velocity over [t_b − τ, t_b + τ]:
//!
//! v(t) = v_{b−1} + (v_b − v_{b−1})·σ(u),   u = (t − t_b + τ)/(2τ) ∈ [0, 1],
//!
//! with σ(u) = 3u² − 2u³ ([`Interpolation::Cubic`], what Paul's transition polynomial, used by
//! RCCL, amounts to in velocity) or σ(u) = 10u³ − 15u⁴ + 6u⁵ ([`Interpolation::Quintic`],
//! continuous jerk). The blend is antisymmetric about t_b, so every blend moves the joint exactly
//! as far as the piecewise-constant profile does: the position at each boundary is
//! q0 + T·Σ_{s<b} v_s for every interpolation, and the motion spans [−τ, ST + τ] (the
//! piecewise-constant one spans [0, ST]).

use crate::arm::Arm;
use crate::error::PumaError;

/// How setpoints become a velocity profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interpolation {
    /// Each setpoint held for its whole step; velocity jumps at the boundaries (the rigid
    /// simulation's choice).
    PiecewiseConstant,
    /// Cubic smoothstep velocity blends of half-width `tau` (s): Paul's / RCCL's transition.
    /// Position C², acceleration continuous, jerk not.
    Cubic {
        /// Blend half-width τ (s), 0 < τ ≤ T/2.
        tau: f64,
    },
    /// Quintic velocity blends of half-width `tau` (s): jerk continuous. The default for the
    /// flexible model.
    Quintic {
        /// Blend half-width τ (s), 0 < τ ≤ T/2.
        tau: f64,
    },
}

impl Default for Interpolation {
    /// Quintic blends with τ = 50 ms.
    fn default() -> Self {
        Interpolation::Quintic { tau: 0.05 }
    }
}

/// Peak of σ′ over [0, 1]: 3/2 for the cubic, 15/8 for the quintic. The peak acceleration of a
/// blend is this times |Δv|/(2τ).
pub fn peak_blend_slope(interp: Interpolation) -> Option<f64> {
    match interp {
        Interpolation::PiecewiseConstant => None,
        Interpolation::Cubic { .. } => Some(1.5),
        Interpolation::Quintic { .. } => Some(15.0 / 8.0),
    }
}

/// σ, its integral from 0, and its first two derivatives at u.
#[inline]
fn blend(interp: Interpolation, u: f64) -> (f64, f64, f64, f64) {
    let u2 = u * u;
    let u3 = u2 * u;
    match interp {
        Interpolation::Cubic { .. } => {
            let s = 3.0 * u2 - 2.0 * u3;
            let i = u3 - 0.5 * u2 * u2;
            let d1 = 6.0 * u - 6.0 * u2;
            let d2 = 6.0 - 12.0 * u;
            (s, i, d1, d2)
        }
        Interpolation::Quintic { .. } => {
            let u4 = u2 * u2;
            let u5 = u4 * u;
            let s = 10.0 * u3 - 15.0 * u4 + 6.0 * u5;
            let i = 2.5 * u4 - 3.0 * u5 + u5 * u;
            let d1 = 30.0 * u2 - 60.0 * u3 + 30.0 * u4;
            let d2 = 60.0 * u - 180.0 * u2 + 120.0 * u3;
            (s, i, d1, d2)
        }
        Interpolation::PiecewiseConstant => (if u >= 0.5 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0),
    }
}

/// ∫₀¹ σ′(u)² du: 6/5 for the cubic, 10/7 for the quintic.
fn blend_energy(interp: Interpolation) -> Option<f64> {
    match interp {
        Interpolation::PiecewiseConstant => None,
        Interpolation::Cubic { .. } => Some(6.0 / 5.0),
        Interpolation::Quintic { .. } => Some(10.0 / 7.0),
    }
}

/// One joint's state at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// Position (rad).
    pub q: f64,
    /// Velocity (rad/s).
    pub qd: f64,
    /// Acceleration (rad/s²); 0 inside steps of a piecewise-constant profile (its accelerations
    /// are impulses at the boundaries).
    pub qdd: f64,
    /// Jerk (rad/s³); `None` where it is not defined (the cubic's blend ends, piecewise
    /// constant).
    pub jerk: Option<f64>,
}

/// What to do with setpoints or positions outside the joint limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitPolicy {
    /// Fail with a typed error naming the joint, step and value.
    Reject,
    /// Clip velocity setpoints to ±v_max; reduce a step's setpoint so that the position at its
    /// end lands on the range limit. Report every change.
    Clip,
}

/// A change made by [`LimitPolicy::Clip`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clipped {
    /// Joint index within the schedule.
    pub joint: usize,
    /// Step index.
    pub step: usize,
    /// Setpoint before (rad/s).
    pub from: f64,
    /// Setpoint after (rad/s).
    pub to: f64,
    /// Whether a velocity (`true`) or a position (`false`) limit caused it.
    pub velocity_limit: bool,
}

/// Joint limits of the joints a schedule drives.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    /// Lower position limits (rad).
    pub q_min: Vec<f64>,
    /// Upper position limits (rad).
    pub q_max: Vec<f64>,
    /// Velocity limits (rad/s).
    pub v_max: Vec<f64>,
}

impl JointLimits {
    /// The limits of joints `joints` (0-based indices) of `arm`.
    pub fn of_arm<const N: usize>(arm: &Arm<N>, joints: &[usize]) -> Result<Self, PumaError> {
        let mut l = JointLimits { q_min: vec![], q_max: vec![], v_max: vec![] };
        for &j in joints {
            let link = arm.links.get(j).ok_or(PumaError::DimensionMismatch {
                what: "joint index",
                expected: N,
                got: j,
            })?;
            l.q_min.push(link.q_min);
            l.q_max.push(link.q_max);
            l.v_max.push(link.v_max);
        }
        Ok(l)
    }
}

/// A velocity schedule: `joints` × `steps` setpoints of `step_time` each, from a start posture
/// at rest, ending at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocitySchedule {
    joints: usize,
    steps: usize,
    step_time: f64,
    interpolation: Interpolation,
    start: Vec<f64>,
    /// Setpoints, joint-major: v[j * steps + s].
    setpoints: Vec<f64>,
    /// Position at each boundary, joint-major: q0 + T·Σ_{s<b} v_s, b = 0..=steps.
    boundary: Vec<f64>,
}

impl VelocitySchedule {
    /// Builds a schedule. `setpoints` is joint-major (`setpoints[j * steps + s]`), in rad/s.
    pub fn new(
        start: &[f64],
        setpoints: &[f64],
        steps: usize,
        step_time: f64,
        interpolation: Interpolation,
    ) -> Result<Self, PumaError> {
        let joints = start.len();
        if steps == 0 {
            return Err(PumaError::InvalidParameter {
                name: "steps",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        if setpoints.len() != joints * steps {
            return Err(PumaError::DimensionMismatch {
                what: "setpoints",
                expected: joints * steps,
                got: setpoints.len(),
            });
        }
        if !(step_time.is_finite() && step_time > 0.0) {
            return Err(PumaError::InvalidParameter {
                name: "step_time",
                value: step_time,
                reason: "must be finite and > 0",
            });
        }
        if let Interpolation::Cubic { tau } | Interpolation::Quintic { tau } = interpolation
            && !(tau > 0.0 && tau <= 0.5 * step_time)
        {
            return Err(PumaError::InvalidParameter {
                name: "tau",
                value: tau,
                reason: "blend half-width must lie in (0, T/2]",
            });
        }
        if let Some(j) = start.iter().position(|v| !v.is_finite()) {
            return Err(PumaError::NonFiniteJoint { what: "position", joint: j, value: start[j] });
        }
        if let Some(i) = setpoints.iter().position(|v| !v.is_finite()) {
            return Err(PumaError::NonFiniteSetpoint {
                joint: i / steps,
                step: i % steps,
                value: setpoints[i],
            });
        }
        let mut s = Self {
            joints,
            steps,
            step_time,
            interpolation,
            start: start.to_vec(),
            setpoints: setpoints.to_vec(),
            boundary: vec![0.0; joints * (steps + 1)],
        };
        s.update_boundaries();
        Ok(s)
    }

    /// The paper's default: 6 steps of 200 ms.
    pub fn paper_default(
        start: &[f64],
        setpoints: &[f64],
        interpolation: Interpolation,
    ) -> Result<Self, PumaError> {
        Self::new(start, setpoints, 6, 0.2, interpolation)
    }

    /// Replaces the setpoints of this schedule (same joints, steps, step time and
    /// interpolation) without allocating, so one schedule can be reused for many commands.
    /// `setpoints` is joint-major, as in [`VelocitySchedule::new`], and is checked the same way
    /// (length, finiteness); on an error the schedule is unchanged. The result equals
    /// `VelocitySchedule::new` with the same arguments, bit for bit.
    pub fn set_setpoints(&mut self, setpoints: &[f64]) -> Result<(), PumaError> {
        if setpoints.len() != self.joints * self.steps {
            return Err(PumaError::DimensionMismatch {
                what: "setpoints",
                expected: self.joints * self.steps,
                got: setpoints.len(),
            });
        }
        if let Some(i) = setpoints.iter().position(|v| !v.is_finite()) {
            return Err(PumaError::NonFiniteSetpoint {
                joint: i / self.steps,
                step: i % self.steps,
                value: setpoints[i],
            });
        }
        self.setpoints.copy_from_slice(setpoints);
        self.update_boundaries();
        Ok(())
    }

    fn update_boundaries(&mut self) {
        let (n, t) = (self.steps, self.step_time);
        for j in 0..self.joints {
            let mut sum = 0.0;
            self.boundary[j * (n + 1)] = self.start[j];
            for s in 0..n {
                sum += self.setpoints[j * n + s];
                self.boundary[j * (n + 1) + s + 1] = self.start[j] + t * sum;
            }
        }
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.joints
    }
    /// Number of steps.
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Step length T (s).
    pub fn step_time(&self) -> f64 {
        self.step_time
    }
    /// The interpolation.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }
    /// The start posture.
    pub fn start(&self) -> &[f64] {
        &self.start
    }
    /// Every (name, length) pair must have one entry per joint.
    fn check_lengths(&self, lengths: &[(&'static str, usize)]) -> Result<(), PumaError> {
        match lengths.iter().find(|(_, len)| *len != self.joints) {
            Some(&(what, got)) => {
                Err(PumaError::DimensionMismatch { what, expected: self.joints, got })
            }
            None => Ok(()),
        }
    }

    fn check_joint(&self, j: usize) -> Result<(), PumaError> {
        if j < self.joints {
            Ok(())
        } else {
            Err(PumaError::DimensionMismatch { what: "joint index", expected: self.joints, got: j })
        }
    }

    /// Setpoint of joint `j` during step `s` (0 outside the steps).
    pub fn setpoint(&self, j: usize, s: isize) -> Result<f64, PumaError> {
        self.check_joint(j)?;
        Ok(self.sp(j, s))
    }

    #[inline]
    fn sp(&self, j: usize, s: isize) -> f64 {
        if s < 0 || s as usize >= self.steps {
            0.0
        } else {
            self.setpoints[j * self.steps + s as usize]
        }
    }
    /// All setpoints, joint-major.
    pub fn setpoints(&self) -> &[f64] {
        &self.setpoints
    }
    /// The final position of joint `j`: q0 + T·Σ v (the same for every interpolation).
    pub fn final_position(&self, j: usize) -> Result<f64, PumaError> {
        self.check_joint(j)?;
        Ok(self.boundary[j * (self.steps + 1) + self.steps])
    }

    fn tau(&self) -> f64 {
        match self.interpolation {
            Interpolation::PiecewiseConstant => 0.0,
            Interpolation::Cubic { tau } | Interpolation::Quintic { tau } => tau,
        }
    }

    /// When the motion starts and ends (s): [0, ST] piecewise constant, [−τ, ST + τ] blended.
    pub fn span(&self) -> (f64, f64) {
        let tau = self.tau();
        (-tau, self.steps as f64 * self.step_time + tau)
    }

    /// State of joint `j` (< [`VelocitySchedule::joints`]) at time `t`, in closed form. No
    /// allocation. Before the motion the joint rests at its start, after it at its final
    /// position.
    pub fn joint_state(&self, j: usize, t: f64) -> Result<JointState, PumaError> {
        self.check_joint(j)?;
        Ok(self.state(j, t))
    }

    #[inline]
    fn state(&self, j: usize, t: f64) -> JointState {
        let n = self.steps;
        let big_t = self.step_time;
        let tau = self.tau();
        let bnd = &self.boundary[j * (n + 1)..(j + 1) * (n + 1)];
        let rest = |q| JointState { q, qd: 0.0, qdd: 0.0, jerk: Some(0.0) };
        // Before the motion (and for a NaN time, which `state_into` rejects): at rest.
        if t.is_nan() || t <= -tau {
            return rest(bnd[0]);
        }
        let t_end = n as f64 * big_t;
        if t >= t_end + tau {
            return rest(bnd[n]);
        }
        // Nearest boundary b and, for the blends, whether t lies inside its blend.
        let b = ((t / big_t).round().max(0.0) as usize).min(n);
        let tb = b as f64 * big_t;
        let v_before = self.sp(j, b as isize - 1);
        let v_after = self.sp(j, b as isize);
        let pwc = matches!(self.interpolation, Interpolation::PiecewiseConstant);
        if !pwc && (t - tb).abs() < tau {
            let u = (t - tb + tau) / (2.0 * tau);
            let dv = v_after - v_before;
            let (s, i, d1, d2) = blend(self.interpolation, u);
            let w = 2.0 * tau;
            let q0 = bnd[b] - tau * v_before;
            let jerk = match self.interpolation {
                Interpolation::Quintic { .. } => Some(dv * d2 / (w * w)),
                _ => Some(dv * d2 / (w * w)).filter(|_| u > 0.0 && u < 1.0),
            };
            return JointState {
                q: q0 + w * (v_before * u + dv * i),
                qd: v_before + dv * s,
                qdd: dv * d1 / w,
                jerk,
            };
        }
        // Constant velocity inside step s.
        let s = ((t / big_t).floor().max(0.0) as usize).min(n - 1);
        let v = self.sp(j, s as isize);
        let q = bnd[s] + v * (t - s as f64 * big_t);
        JointState { q, qd: v, qdd: 0.0, jerk: if pwc { None } else { Some(0.0) } }
    }

    /// Positions, velocities and accelerations of all joints at `t`, into the given slices
    /// (each of length [`VelocitySchedule::joints`]). No allocation.
    pub fn state_into(
        &self,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<(), PumaError> {
        if !t.is_finite() {
            return Err(PumaError::InvalidParameter {
                name: "t",
                value: t,
                reason: "must be finite",
            });
        }
        self.check_lengths(&[("q", q.len()), ("qd", qd.len()), ("qdd", qdd.len())])?;
        for j in 0..self.joints {
            let s = self.state(j, t);
            q[j] = s.q;
            qd[j] = s.qd;
            qdd[j] = s.qdd;
        }
        Ok(())
    }

    /// The paper's effort in its discrete form, used by the rigid simulation: the sum over
    /// joints and step transitions (rest → v_0, …, v_{S−1} → rest) of ((v_s − v_{s−1})/T)².
    /// Units (rad/s²)².
    pub fn discrete_effort(&self) -> f64 {
        let mut e = 0.0;
        for j in 0..self.joints {
            for b in 0..=self.steps {
                let a = (self.sp(j, b as isize) - self.sp(j, b as isize - 1)) / self.step_time;
                e += a * a;
            }
        }
        e
    }

    /// The continuous effort ∫ Σ_j q̈_j² dt of a blended profile, in closed form: each blend
    /// contributes Δv²·c/(2τ) with c = ∫₀¹σ′² = 6/5 (cubic) or 10/7 (quintic). Units rad²/s³.
    /// Per transition it equals the discrete term times c·T²/(2τ).
    pub fn continuous_effort(&self) -> Result<f64, PumaError> {
        let c = blend_energy(self.interpolation).ok_or(PumaError::InfiniteContinuousEffort)?;
        let w = 2.0 * self.tau();
        let mut e = 0.0;
        for j in 0..self.joints {
            for b in 0..=self.steps {
                let dv = self.sp(j, b as isize) - self.sp(j, b as isize - 1);
                e += dv * dv * c / w;
            }
        }
        Ok(e)
    }

    /// Checks the schedule against `limits` (one entry per schedule joint). With
    /// [`LimitPolicy::Clip`] the setpoints are changed in place and every change is returned;
    /// with [`LimitPolicy::Reject`] the first violation is an error.
    ///
    /// Positions are checked at the step boundaries, which suffices for every interpolation:
    /// between boundaries the piecewise-constant path is linear, and a blend's velocity moves
    /// monotonically from v_{b−1} to v_b, so its position is concave or convex between the
    /// blend's end points, which lie on the piecewise-constant path. Every position therefore
    /// lies in the range of the boundary positions (a proptest checks it). Clipping a position
    /// reduces the setpoint of the step that crosses the limit so that the step ends on it.
    pub fn enforce_limits(
        &mut self,
        limits: &JointLimits,
        policy: LimitPolicy,
    ) -> Result<Vec<Clipped>, PumaError> {
        let mut clipped = Vec::new();
        self.enforce_limits_with(limits, policy, |c| clipped.push(c))?;
        Ok(clipped)
    }

    /// [`VelocitySchedule::enforce_limits`] without the record: returns how many setpoints
    /// were changed and allocates nothing (the same checks and changes, bit for bit).
    pub fn enforce_limits_counted(
        &mut self,
        limits: &JointLimits,
        policy: LimitPolicy,
    ) -> Result<usize, PumaError> {
        let mut count = 0;
        self.enforce_limits_with(limits, policy, |_| count += 1)?;
        Ok(count)
    }

    fn enforce_limits_with(
        &mut self,
        limits: &JointLimits,
        policy: LimitPolicy,
        mut record: impl FnMut(Clipped),
    ) -> Result<(), PumaError> {
        self.check_lengths(&[
            ("q_min", limits.q_min.len()),
            ("q_max", limits.q_max.len()),
            ("v_max", limits.v_max.len()),
        ])?;
        let n = self.steps;
        for j in 0..self.joints {
            let vmax = limits.v_max[j];
            for s in 0..n {
                let v = self.setpoints[j * n + s];
                if v.abs() > vmax {
                    match policy {
                        LimitPolicy::Reject => {
                            return Err(PumaError::VelocityLimit {
                                joint: j,
                                step: s,
                                value: v,
                                limit: vmax,
                            });
                        }
                        LimitPolicy::Clip => {
                            let to = vmax.copysign(v);
                            self.setpoints[j * n + s] = to;
                            record(Clipped {
                                joint: j,
                                step: s,
                                from: v,
                                to,
                                velocity_limit: true,
                            });
                        }
                    }
                }
            }
            let (lo, hi) = (limits.q_min[j], limits.q_max[j]);
            let q0 = self.start[j];
            if q0 < lo || q0 > hi {
                return Err(PumaError::PositionLimit {
                    joint: j,
                    step: 0,
                    t: 0.0,
                    value: q0,
                    min: lo,
                    max: hi,
                });
            }
            let mut q = q0;
            for s in 0..n {
                let v = self.setpoints[j * n + s];
                let end = q + self.step_time * v;
                if end < lo || end > hi {
                    let t = (s + 1) as f64 * self.step_time;
                    match policy {
                        LimitPolicy::Reject => {
                            return Err(PumaError::PositionLimit {
                                joint: j,
                                step: s,
                                t,
                                value: end,
                                min: lo,
                                max: hi,
                            });
                        }
                        LimitPolicy::Clip => {
                            let target = end.clamp(lo, hi);
                            let to = (target - q) / self.step_time;
                            self.setpoints[j * n + s] = to;
                            record(Clipped {
                                joint: j,
                                step: s,
                                from: v,
                                to,
                                velocity_limit: false,
                            });
                            q = target;
                            continue;
                        }
                    }
                }
                q = end;
            }
        }
        self.update_boundaries();
        Ok(())
    }
}
