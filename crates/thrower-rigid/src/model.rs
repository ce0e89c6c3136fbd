//! The rigid throwers: a two-link arm in a vertical plane (PUMA shoulder and elbow), optionally on
//! a waist, six steps of joint velocities, release at the end of the motion, drag-free flight.

use puma_rccl::{Interpolation, PlanarArm, VelocitySchedule};

use crate::error::ThrowError;

/// Steps per throw (the paper's six 200 ms steps).
pub const STEPS: usize = 6;

/// Model parameters. Defaults are the reference spec's proposals (ours, not the paper's, which
/// states only the structure): see `docs/thrower-rigid.md`.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidConfig {
    /// The arm: shoulder height 1.5 m, upper arm 0.65 m (PUMA 760 a2), forearm to ball 0.80 m.
    pub arm: PlanarArm,
    /// Start posture (q_w, q_s, q_e) at rest (rad): (0°, 135°, 0°), a straight arm pointing up
    /// and back.
    pub start: [f64; 3],
    /// Step length (s), 0.2.
    pub step_time: f64,
    /// Joint velocity limit (rad/s), 6 on every joint.
    pub v_max: f64,
    /// Gravity (m/s²), 9.81; must be ≥ 0.
    pub gravity: f64,
    /// Velocity profile; the spec's default is piecewise constant. With a blend of half-width τ
    /// the ball is released at S·T − τ, the last instant at the final setpoint.
    pub interpolation: Interpolation,
}

impl Default for RigidConfig {
    fn default() -> Self {
        Self {
            arm: PlanarArm { shoulder_height: 1.5, upper_arm: 0.65, forearm: 0.80 },
            start: [0.0, 135f64.to_radians(), 0.0],
            step_time: 0.2,
            v_max: 6.0,
            gravity: 9.81,
            interpolation: Interpolation::PiecewiseConstant,
        }
    }
}

impl RigidConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ThrowError> {
        self.arm.validate()?;
        let bad = |name, value, reason| Err(ThrowError::InvalidConfig { name, value, reason });
        if let Some(v) = self.start.iter().find(|v| !v.is_finite()) {
            return bad("start", *v, "must be finite");
        }
        if !(self.step_time.is_finite() && self.step_time > 0.0) {
            return bad("step_time", self.step_time, "must be finite and > 0");
        }
        if !(self.v_max.is_finite() && self.v_max > 0.0) {
            return bad("v_max", self.v_max, "must be finite and > 0");
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return bad("gravity", self.gravity, "must be finite and >= 0");
        }
        if let Interpolation::Cubic { tau } | Interpolation::Quintic { tau } = self.interpolation
            && !(tau > 0.0 && tau <= 0.5 * self.step_time)
        {
            return bad("tau", tau, "blend half-width must lie in (0, T/2]");
        }
        Ok(())
    }

    fn release_offset(&self) -> f64 {
        match self.interpolation {
            Interpolation::PiecewiseConstant => 0.0,
            Interpolation::Cubic { tau } | Interpolation::Quintic { tau } => tau,
        }
    }
}

/// What a throw produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Throw {
    /// Landing point on the floor (mm): x forward, y to the left of the zero-waist plane.
    pub landing_mm: [f64; 2],
    /// Effort, Σ_joints Σ_{transitions} ((v_k − v_{k−1})/T)² including the start from rest and
    /// the stop after release ((rad/s²)²).
    pub effort: f64,
    /// Hand position at release (m).
    pub release_position: [f64; 3],
    /// Hand velocity at release (m/s).
    pub release_velocity: [f64; 3],
    /// Flight time (s).
    pub flight_time: f64,
}

/// A throw with its gradients with respect to the action (joint-major, PUMA joint order).
#[derive(Debug, Clone, PartialEq)]
pub struct ThrowGradient<const A: usize> {
    /// The throw.
    pub throw: Throw,
    /// ∂ landing_mm[c] / ∂ action[i], for c = x, y.
    pub landing: [[f64; A]; 2],
    /// ∂ effort / ∂ action[i].
    pub effort: [f64; A],
}

/// Validates an action: finite, within ±v_max.
pub(crate) fn check_action(v: &[f64], v_max: f64) -> Result<(), ThrowError> {
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(ThrowError::NonFiniteAction { index: i, value: x });
        }
        if x.abs() > v_max {
            return Err(ThrowError::ActionOutOfRange { index: i, value: x, limit: v_max });
        }
    }
    Ok(())
}

/// Setpoint of joint `j` in step `k` of a joint-major action with `joints` joints (0 outside).
#[inline]
fn setpoint(v: &[f64], j: usize, k: isize) -> f64 {
    if k < 0 || k as usize >= STEPS { 0.0 } else { v[j * STEPS + k as usize] }
}

/// Discrete effort of a joint-major action and its gradient.
pub(crate) fn effort_and_gradient(
    v: &[f64],
    joints: usize,
    t: f64,
    grad: Option<&mut [f64]>,
) -> f64 {
    let mut e = 0.0;
    for j in 0..joints {
        for b in 0..=STEPS as isize {
            let a = (setpoint(v, j, b) - setpoint(v, j, b - 1)) / t;
            e += a * a;
        }
    }
    if let Some(g) = grad {
        let c = 2.0 / (t * t);
        for j in 0..joints {
            for k in 0..STEPS as isize {
                let here = setpoint(v, j, k) - setpoint(v, j, k - 1);
                let next = setpoint(v, j, k + 1) - setpoint(v, j, k);
                g[j * STEPS + k as usize] = c * (here - next);
            }
        }
    }
    e
}

/// The hand at release for joint positions q and velocities w (waist, shoulder, elbow), with
/// the partial derivatives of position and velocity with respect to q and w.
struct Release {
    p: [f64; 3],
    v: [f64; 3],
    dp_dq: [[f64; 3]; 3],
    dv_dq: [[f64; 3]; 3],
    dv_dw: [[f64; 3]; 3],
}

fn release_state(arm: &PlanarArm, q: [f64; 3], w: [f64; 3]) -> Release {
    let (l1, l2) = (arm.upper_arm, arm.forearm);
    let (sw, cw) = q[0].sin_cos();
    let (s1, c1) = q[1].sin_cos();
    let (s12, c12) = (q[1] + q[2]).sin_cos();
    let r = l1 * c1 + l2 * c12;
    let z = arm.shoulder_height + l1 * s1 + l2 * s12;
    // In-plane partials: r_s = ∂r/∂q_s, r_e = ∂r/∂q_e, z_s = r, z_e = l2 c12.
    let r_s = -l1 * s1 - l2 * s12;
    let r_e = -l2 * s12;
    let z_s = r;
    let z_e = l2 * c12;
    let (ww, ws, we) = (w[0], w[1], w[2]);
    let rd = r_s * ws + r_e * we;
    let zd = z_s * ws + z_e * we;
    // ∂ṙ/∂q and ∂ż/∂q.
    let rd_s = -r * ws - z_e * we;
    let rd_e = -z_e * (ws + we);
    let zd_s = rd;
    let zd_e = r_e * (ws + we);
    let x = r * cw;
    let y = r * sw;
    let xd = rd * cw - r * sw * ww;
    let yd = rd * sw + r * cw * ww;
    Release {
        p: [x, y, z],
        v: [xd, yd, zd],
        // Rows: x, y, z; columns: q_w, q_s, q_e.
        dp_dq: [[-y, r_s * cw, r_e * cw], [x, r_s * sw, r_e * sw], [0.0, z_s, z_e]],
        dv_dq: [
            [-yd, rd_s * cw - r_s * sw * ww, rd_e * cw - r_e * sw * ww],
            [xd, rd_s * sw + r_s * cw * ww, rd_e * sw + r_e * cw * ww],
            [0.0, zd_s, zd_e],
        ],
        dv_dw: [[-y, r_s * cw, r_e * cw], [x, r_s * sw, r_e * sw], [0.0, z_s, z_e]],
    }
}

/// Throws with `joints` driven joints (2: shoulder, elbow; 3: waist, shoulder, elbow) and
/// writes the gradient when asked. `v` is joint-major in that joint order.
pub(crate) fn throw(
    cfg: &RigidConfig,
    v: &[f64],
    joints: usize,
    gradient: Option<(&mut [[f64; 18]; 2], &mut [f64; 18])>,
) -> Result<Throw, ThrowError> {
    check_action(v, cfg.v_max)?;
    let t = cfg.step_time;
    let offset = joints == 2; // 1-d: no waist; joint j of the action is arm joint j + 1
    let arm_joint = |j: usize| if offset { j + 1 } else { j };
    // Joint positions at release: the piecewise-constant path, less τ·v_last for a blend.
    let tau = cfg.release_offset();
    let mut q = cfg.start;
    let mut w = [0.0; 3];
    for j in 0..joints {
        let mut sum = 0.0;
        for k in 0..STEPS {
            sum += v[j * STEPS + k];
        }
        let last = v[j * STEPS + STEPS - 1];
        q[arm_joint(j)] += t * sum - tau * last;
        w[arm_joint(j)] = last;
    }
    let rel = release_state(&cfg.arm, q, w);
    let [x0, y0, z0] = rel.p;
    let [vx, vy, vz] = rel.v;
    let g = cfg.gravity;
    let (tf, s) = if z0 <= 0.0 {
        // Released at or below the floor: lands where the hand is (spec).
        (0.0, f64::INFINITY)
    } else if g > 0.0 {
        let s = (vz * vz + 2.0 * g * z0).sqrt();
        ((vz + s) / g, s)
    } else if vz < 0.0 {
        (-z0 / vz, f64::INFINITY)
    } else {
        return Err(ThrowError::NeverLands { height: z0, vertical_speed: vz });
    };
    let landing_mm = [1000.0 * (x0 + vx * tf), 1000.0 * (y0 + vy * tf)];
    let mut eff_grad = [0.0; 18];
    let want = gradient.is_some();
    let effort = effort_and_gradient(
        v,
        joints,
        t,
        if want { Some(&mut eff_grad[..joints * STEPS]) } else { None },
    );
    if let Some((dl, de)) = gradient {
        // dt_f/dv_z and dt_f/dz0.
        let (dtf_dvz, dtf_dz) = if z0 <= 0.0 {
            (0.0, 0.0)
        } else if g > 0.0 {
            (tf / s, 1.0 / s)
        } else {
            (z0 / (vz * vz), -1.0 / vz)
        };
        for j in 0..joints {
            let aj = arm_joint(j);
            for k in 0..STEPS {
                let i = j * STEPS + k;
                // ∂q/∂v_{j,k} = T (− τ at the last step); ∂w/∂v_{j,k} = 1 at the last step.
                let dq = t - if k == STEPS - 1 { tau } else { 0.0 };
                let dw = if k == STEPS - 1 { 1.0 } else { 0.0 };
                let mut dp = [0.0; 3];
                let mut dv = [0.0; 3];
                for c in 0..3 {
                    dp[c] = rel.dp_dq[c][aj] * dq;
                    dv[c] = rel.dv_dq[c][aj] * dq + rel.dv_dw[c][aj] * dw;
                }
                let dtf = dtf_dvz * dv[2] + dtf_dz * dp[2];
                for c in 0..2 {
                    let vc = [vx, vy][c];
                    dl[c][i] = 1000.0 * (dp[c] + dv[c] * tf + vc * dtf);
                }
            }
        }
        de[..joints * STEPS].copy_from_slice(&eff_grad[..joints * STEPS]);
    }
    Ok(Throw {
        landing_mm,
        effort,
        release_position: rel.p,
        release_velocity: rel.v,
        flight_time: tf,
    })
}

/// The same throw through puma-rccl's general schedule (slower; used to cross-check the fast
/// path and for smooth profiles).
pub(crate) fn schedule_of(
    cfg: &RigidConfig,
    v: &[f64],
    joints: usize,
) -> Result<VelocitySchedule, ThrowError> {
    let start: Vec<f64> = if joints == 2 { cfg.start[1..].to_vec() } else { cfg.start.to_vec() };
    Ok(VelocitySchedule::new(&start, v, STEPS, cfg.step_time, cfg.interpolation)?)
}
