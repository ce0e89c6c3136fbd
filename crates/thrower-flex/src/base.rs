//! The clamp's motion: position r₀, velocity, acceleration, angle φ and its rates, in the
//! throw plane (x forward, y up, origin on the floor below the robot's base axis).
//!
//! [`PumaBase`] is the paper's: the PUMA 760 (puma-rccl's [`puma_rccl::puma760`] lengths) with
//! joints 1, 2, 4, 6 held and joints 3 and 5 driven by a [`VelocitySchedule`], the stick clamped
//! to the flange at a mount angle. Joints 2, 3 and 5 turn about axes normal to the arm's plane
//! (puma-rccl's planar reduction): with β = q₂ + q₃ + π/2 (the forearm) and ψ = β + q₅ (the
//! approach vector), both measured in the base frame from +x_base towards +z, the flange is at
//!
//! p = (a₂ cos q₂, h_s + a₂ sin q₂) + d₄ (cos β, sin β) + d₆ (cos ψ, sin ψ)  (x_base, z).
//!
//! Positive joint rates tilt the tool from +z towards −x_base, so the throw goes towards
//! −x_base: the throw plane's forward axis is x = −x_base, and angles in it are measured from
//! that axis towards up. The approach vector's angle there is π − ψ, and the stick's is
//! φ = π − ψ + φ_mount. The closed form is checked against puma-rccl's general
//! `Arm::planar_tool_state` in the tests.

use puma_rccl::{Arm, Interpolation, VelocitySchedule};

use crate::error::FlexError;
use crate::params::finite;
use crate::trig::sin_cos_array;

/// The clamp's state at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseState {
    /// Clamp position r₀ (m).
    pub r: [f64; 2],
    /// Its velocity (m/s).
    pub v: [f64; 2],
    /// Its acceleration (m/s²).
    pub a: [f64; 2],
    /// Clamp angle φ (rad, counter-clockwise from the forward axis).
    pub phi: f64,
    /// φ̇ (rad/s).
    pub phi_dot: f64,
    /// φ̈ (rad/s²).
    pub phi_ddot: f64,
    /// cos φ.
    pub cos_phi: f64,
    /// sin φ.
    pub sin_phi: f64,
}

impl BaseState {
    /// A clamp at rest at `r` with angle `phi`.
    pub fn at_rest(r: [f64; 2], phi: f64) -> Self {
        let (s, c) = phi.sin_cos();
        Self {
            r,
            v: [0.0; 2],
            a: [0.0; 2],
            phi,
            phi_dot: 0.0,
            phi_ddot: 0.0,
            cos_phi: c,
            sin_phi: s,
        }
    }

    pub(crate) fn nan() -> Self {
        let n = f64::NAN;
        Self {
            r: [n; 2],
            v: [n; 2],
            a: [n; 2],
            phi: n,
            phi_dot: n,
            phi_ddot: n,
            cos_phi: n,
            sin_phi: n,
        }
    }
}

/// A prescribed clamp motion.
pub trait BaseMotion {
    /// The clamp's state at time `t` (s).
    fn state(&self, t: f64) -> BaseState;
    /// A time from which on the clamp is at rest for good, if there is one (lets a throw stop
    /// integrating once the ball can provably not be recaptured).
    fn at_rest_from(&self) -> Option<f64> {
        None
    }
}

/// A clamp at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedBase(pub BaseState);

impl FixedBase {
    /// At `r`, angle `phi`.
    pub fn new(r: [f64; 2], phi: f64) -> Self {
        Self(BaseState::at_rest(r, phi))
    }
}

impl BaseMotion for FixedBase {
    #[inline(always)]
    fn state(&self, _t: f64) -> BaseState {
        self.0
    }
    fn at_rest_from(&self) -> Option<f64> {
        Some(f64::NEG_INFINITY)
    }
}

/// A clamp translating with constant acceleration `a` from `r0` at rest at t = 0, at a fixed
/// angle: equivalent to extra gravity −a (notes §8.9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformAcceleration {
    /// Position at t = 0 (m).
    pub r0: [f64; 2],
    /// Acceleration (m/s²).
    pub a: [f64; 2],
    /// Clamp angle (rad).
    pub phi: f64,
}

impl BaseMotion for UniformAcceleration {
    fn state(&self, t: f64) -> BaseState {
        let mut s = BaseState::at_rest(self.r0, self.phi);
        for i in 0..2 {
            s.r[i] = self.r0[i] + 0.5 * self.a[i] * t * t;
            s.v[i] = self.a[i] * t;
            s.a[i] = self.a[i];
        }
        s
    }
}

/// Where the PUMA stands and how the stick is mounted (joints 1, 4 and 6 at 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PumaSetup {
    /// Height of the shoulder axis above the floor (m), 1.12 (the notes' prototype).
    pub shoulder_height: f64,
    /// Joint 2 (shoulder), held (rad): 90°, the upper arm vertical.
    pub q2: f64,
    /// Joint 3 (elbow) at the start (rad): −90°, the forearm vertical (notes §9).
    pub q3: f64,
    /// Joint 5 (wrist bend) at the start (rad): +45° (notes §9).
    pub q5: f64,
    /// Angle of the stick from the approach vector (rad): 90° (notes §9: a 0° mount would need
    /// q₅ outside its range for the 45°-up-and-back start).
    pub mount_angle: f64,
}

impl Default for PumaSetup {
    fn default() -> Self {
        Self {
            shoulder_height: 1.12,
            q2: 90f64.to_radians(),
            q3: -90f64.to_radians(),
            q5: 45f64.to_radians(),
            mount_angle: 90f64.to_radians(),
        }
    }
}

impl PumaSetup {
    /// Checks every value is finite.
    pub fn validate(&self) -> Result<(), FlexError> {
        finite("shoulder height", self.shoulder_height)?;
        finite("q2", self.q2)?;
        finite("q3", self.q3)?;
        finite("q5", self.q5)?;
        finite("mount angle", self.mount_angle)
    }

    /// The six joint angles at the start (joints 1, 4, 6 at 0).
    pub fn joints(&self) -> [f64; 6] {
        [0.0, self.q2, self.q3, 0.0, self.q5, 0.0]
    }
}

/// Most steps a [`PumaBase`] schedule may have (the paper's is 6).
pub(crate) const MAX_SCHEDULE_STEPS: usize = 16;

/// A two-joint [`VelocitySchedule`] prepared for fast evaluation: the same closed form as
/// puma-rccl's (blend σ, its integral and slope; boundary positions q₀ + T·Σv summed the same
/// way), with the per-boundary constants precomputed and one boundary lookup shared by both
/// joints. Agrees with `VelocitySchedule::state_into` to rounding (tested).
#[derive(Debug, Clone, Copy, PartialEq)]
struct CompiledSchedule {
    /// 0: piecewise constant, 1: cubic, 2: quintic.
    kind: u8,
    steps: usize,
    t_step: f64,
    inv_t: f64,
    tau: f64,
    w: f64,
    inv_w: f64,
    t_lo: f64,
    t_hi: f64,
    /// Boundary positions q₀ + T·Σ_{s<b} v_s, b = 0..=steps.
    bnd: [[f64; MAX_SCHEDULE_STEPS + 1]; 2],
    /// Setpoints v_s (0 outside the steps): index s + 1, s = −1..=steps.
    v: [[f64; MAX_SCHEDULE_STEPS + 2]; 2],
}

impl CompiledSchedule {
    fn new(s: &VelocitySchedule) -> Result<Self, FlexError> {
        let steps = s.steps();
        if steps > MAX_SCHEDULE_STEPS || s.joints() != 2 {
            return Err(FlexError::DimensionMismatch {
                what: "schedule steps",
                expected: MAX_SCHEDULE_STEPS,
                got: steps,
            });
        }
        let (kind, tau) = match s.interpolation() {
            Interpolation::PiecewiseConstant => (0, 0.0),
            Interpolation::Cubic { tau } => (1, tau),
            Interpolation::Quintic { tau } => (2, tau),
        };
        let t_step = s.step_time();
        let (t_lo, t_hi) = s.span();
        let mut c = Self {
            kind,
            steps,
            t_step,
            inv_t: 1.0 / t_step,
            tau,
            w: 2.0 * tau,
            inv_w: if tau > 0.0 { 1.0 / (2.0 * tau) } else { 0.0 },
            t_lo,
            t_hi,
            bnd: [[0.0; MAX_SCHEDULE_STEPS + 1]; 2],
            v: [[0.0; MAX_SCHEDULE_STEPS + 2]; 2],
        };
        let sp = s.setpoints();
        for j in 0..2 {
            let q0 = s.start()[j];
            let mut sum = 0.0;
            c.bnd[j][0] = q0;
            for k in 0..steps {
                let v = sp[j * steps + k];
                c.v[j][k + 1] = v;
                sum += v;
                c.bnd[j][k + 1] = q0 + t_step * sum;
            }
        }
        Ok(c)
    }

    /// q, q̇, q̈ of both joints at t.
    #[inline(always)]
    fn eval(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let n = self.steps;
        if t.is_nan() || t <= self.t_lo {
            return ([self.bnd[0][0], self.bnd[1][0]], [0.0; 2], [0.0; 2]);
        }
        if t >= self.t_hi {
            return ([self.bnd[0][n], self.bnd[1][n]], [0.0; 2], [0.0; 2]);
        }
        let x = t * self.inv_t;
        if self.kind != 0 {
            // Nearest boundary (x + ½ > 0 here, so truncation is floor).
            let b = ((x + 0.5) as usize).min(n);
            let tb = b as f64 * self.t_step;
            if (t - tb).abs() < self.tau {
                let u = (t - tb + self.tau) * self.inv_w;
                let u2 = u * u;
                let u3 = u2 * u;
                let (sg, ig, d1) = if self.kind == 2 {
                    let u4 = u2 * u2;
                    let u5 = u4 * u;
                    (
                        10.0 * u3 - 15.0 * u4 + 6.0 * u5,
                        2.5 * u4 - 3.0 * u5 + u5 * u,
                        30.0 * u2 - 60.0 * u3 + 30.0 * u4,
                    )
                } else {
                    (3.0 * u2 - 2.0 * u3, u3 - 0.5 * u2 * u2, 6.0 * u - 6.0 * u2)
                };
                let mut q = [0.0; 2];
                let mut qd = [0.0; 2];
                let mut qdd = [0.0; 2];
                for j in 0..2 {
                    let vb = self.v[j][b];
                    let dv = self.v[j][b + 1] - vb;
                    let q0 = self.bnd[j][b] - self.tau * vb;
                    q[j] = q0 + self.w * (vb * u + dv * ig);
                    qd[j] = vb + dv * sg;
                    qdd[j] = dv * d1 * self.inv_w;
                }
                return (q, qd, qdd);
            }
        }
        let s = (x.max(0.0) as usize).min(n - 1);
        let dt = t - s as f64 * self.t_step;
        let mut q = [0.0; 2];
        let mut qd = [0.0; 2];
        for j in 0..2 {
            let v = self.v[j][s + 1];
            q[j] = self.bnd[j][s] + v * dt;
            qd[j] = v;
        }
        (q, qd, [0.0; 2])
    }
}

/// The PUMA 760 driving the clamp through a two-joint schedule (joints 3 and 5, in that order).
#[derive(Debug, Clone, PartialEq)]
pub struct PumaBase {
    schedule: VelocitySchedule,
    compiled: CompiledSchedule,
    setup: PumaSetup,
    /// Elbow position (x_base, z).
    elbow: [f64; 2],
    d4: f64,
    d6: f64,
    /// Lateral offset of the arm's plane from the base axis (m).
    lateral: f64,
    /// cos and sin of π + φ_mount.
    cm: f64,
    sm: f64,
    span: (f64, f64),
    rest_before: BaseState,
    rest_after: BaseState,
}

impl PumaBase {
    /// The arm `arm` (a PUMA in puma-rccl's standard-DH layout, e.g. `puma760()`) standing as
    /// `setup`, with `schedule` (2 joints: 3 and 5, starting at `setup.q3`, `setup.q5`).
    pub fn new(
        arm: &Arm<6>,
        setup: PumaSetup,
        schedule: VelocitySchedule,
    ) -> Result<Self, FlexError> {
        setup.validate()?;
        arm.validate()?;
        if schedule.joints() != 2 {
            return Err(FlexError::DimensionMismatch {
                what: "schedule joints (3 and 5)",
                expected: 2,
                got: schedule.joints(),
            });
        }
        let a2 = arm.links[1].a;
        let (s2, c2) = setup.q2.sin_cos();
        let (sm, cm) = (std::f64::consts::PI + setup.mount_angle).sin_cos();
        let compiled = CompiledSchedule::new(&schedule)?;
        let mut b = Self {
            compiled,
            elbow: [a2 * c2, setup.shoulder_height + a2 * s2],
            d4: arm.links[3].d,
            d6: arm.tool.z,
            lateral: arm.links[2].d,
            cm,
            sm,
            span: schedule.span(),
            schedule,
            setup,
            rest_before: BaseState::nan(),
            rest_after: BaseState::nan(),
        };
        b.update_rest();
        Ok(b)
    }

    fn update_rest(&mut self) {
        let (t0, t1) = self.span;
        self.rest_before = self.evaluate(t0 - 1.0);
        self.rest_after = self.evaluate(t1 + 1.0);
    }

    /// The schedule.
    pub fn schedule(&self) -> &VelocitySchedule {
        &self.schedule
    }

    /// The schedule, for replacing its setpoints in place; call [`PumaBase::refresh`] after.
    pub(crate) fn schedule_mut(&mut self) -> &mut VelocitySchedule {
        &mut self.schedule
    }

    /// Recomputes the cached rest states after the schedule changed (no allocation).
    pub(crate) fn refresh(&mut self) {
        self.span = self.schedule.span();
        // Same joints, steps and interpolation as at construction: cannot fail.
        if let Ok(c) = CompiledSchedule::new(&self.schedule) {
            self.compiled = c;
        }
        self.update_rest();
    }

    /// Joint 3 and 5 positions, velocities and accelerations at `t` from the prepared schedule
    /// (equal to puma-rccl's `VelocitySchedule::state_into` to rounding).
    pub fn joints_at(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        self.compiled.eval(t)
    }

    /// The arm's set-up.
    pub fn setup(&self) -> &PumaSetup {
        &self.setup
    }

    /// Lateral offset of the throw plane from the base axis (m): the shoulder offset d₃.
    pub fn lateral_offset(&self) -> f64 {
        self.lateral
    }

    /// When the motion starts and ends (s).
    pub fn span(&self) -> (f64, f64) {
        self.span
    }

    #[inline(always)]
    fn evaluate(&self, t: f64) -> BaseState {
        if !t.is_finite() {
            return BaseState::nan();
        }
        let (q, qd, qdd) = self.compiled.eval(t);
        let beta = self.setup.q2 + q[0] + std::f64::consts::FRAC_PI_2;
        let psi = beta + q[1];
        let (bd, bdd) = (qd[0], qdd[0]);
        let (pd, pdd) = (qd[0] + qd[1], qdd[0] + qdd[1]);
        let ([sb, sp], [cb, cp]) = sin_cos_array(&[beta, psi]);
        let (d4, d6) = (self.d4, self.d6);
        let px = self.elbow[0] + d4 * cb + d6 * cp;
        let pz = self.elbow[1] + d4 * sb + d6 * sp;
        let vx = -d4 * sb * bd - d6 * sp * pd;
        let vz = d4 * cb * bd + d6 * cp * pd;
        let ax = -d4 * (cb * (bd * bd) + sb * bdd) - d6 * (cp * (pd * pd) + sp * pdd);
        let az = d4 * (cb * bdd - sb * (bd * bd)) + d6 * (cp * pdd - sp * (pd * pd));
        BaseState {
            r: [-px, pz],
            v: [-vx, vz],
            a: [-ax, az],
            phi: std::f64::consts::PI + self.setup.mount_angle - psi,
            phi_dot: -pd,
            phi_ddot: -pdd,
            cos_phi: self.cm * cp + self.sm * sp,
            sin_phi: self.sm * cp - self.cm * sp,
        }
    }
}

impl BaseMotion for PumaBase {
    #[inline(always)]
    fn state(&self, t: f64) -> BaseState {
        if t <= self.span.0 {
            self.rest_before
        } else if t >= self.span.1 {
            self.rest_after
        } else {
            self.evaluate(t)
        }
    }
    fn at_rest_from(&self) -> Option<f64> {
        Some(self.span.1)
    }
}
