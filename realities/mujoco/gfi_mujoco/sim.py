"""One throw on the MuJoCo model: the arm follows the schedule, the ball leaves the cup by
itself (contact only, nothing scripted) and lands when its lowest point reaches the floor.

The drive (ours). MuJoCo has no prescribed-motion joints, and a mocap body would move the
stick's root without giving it a velocity (the chain's world velocities, the contact with the
ball and the ball's release velocity would all be wrong), so joints 3 and 5 are real hinges
with a large armature A (1000 kg m^2: the stick's reaction, below 30 N m, cannot move them
noticeably) and a tracking loop per joint, all inside MuJoCo's step:

    torque = M_arm a_k + kp (q*_k - q) + kv (w_k - qdot),   kp = A wc^2, kv = 2 A wc,

with the schedule q*(t) sampled at the step times t_k, w_k = (q*_{k+1} - q*_k)/dt the velocity
that makes the semi-implicit Euler step land on q*_{k+1}, a_k = (w_k - w_{k-1})/dt, M_arm the
arms' 2 x 2 mass matrix at the start, and wc = 150 rad/s. MuJoCo's implicitfast integrator
treats kv implicitly, so without a disturbance the joints reproduce the samples exactly;
`tests/test_clamp_fixture.py` measures the remaining error of the clamp (micrometres).

The initial state is the static sag with the ball resting in the cup, found once by letting
the model settle with the arm held and the stick's dampers raised to critical damping of the
first mode (6 s), then zeroing every velocity.
"""

import math
import sys
from dataclasses import replace

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from . import model as mdl
from . import params as P
from . import puma

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS

# MuJoCo's warnings (an unstable step, which also resets the simulation, a full contact
# buffer) would go to standard output and to MUJOCO_LOG.TXT in the working directory; collect
# them instead: a throw during which one was raised is a failed throw.
WARNINGS = []


def _on_warning(message):
    WARNINGS.append(message)
    print(f"gfi-mujoco-reality: MuJoCo warning: {message}", file=sys.stderr, flush=True)


mujoco.set_mju_user_warning(_on_warning)


class ThrowError(RuntimeError):
    """A throw without a landing: the ball never left or never landed within the horizon, or
    the simulation diverged."""


def linear_model(cfg):
    """Mass and stiffness matrices (relative joint angles) of the straight stick clamped at
    the start pose, with the ball fixed in its cup, no gravity: MuJoCo's own M (mj_fullM) and
    the joint springs."""
    c = replace(cfg, ball_fixed=True, arm_fixed=True, gravity=0.0, contact=False, damping=False)
    m = mujoco.MjModel.from_xml_string(mdl.build_xml(c))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, mass, d.qM)
    stiff = np.diag([m.jnt_stiffness[m.dof_jntid[i]] for i in range(m.nv)])
    return mass, stiff


def modes(cfg):
    """Angular frequencies (rad/s, ascending) of the straight clamped stick with the ball."""
    mass, stiff = linear_model(cfg)
    chol = np.linalg.cholesky(mass)
    inv = np.linalg.inv(chol)
    w2 = np.linalg.eigvalsh(inv @ stiff @ inv.T)
    return np.sqrt(np.maximum(w2, 0.0))


class Reality:
    """The MuJoCo model of the thrower, ready to throw (settled once at construction)."""

    def __init__(self, cfg=None, shortcut=True):
        self.cfg = cfg = cfg or P.Config()
        cfg.validate()
        if cfg.arm_fixed or cfg.ball_fixed or not cfg.contact:
            raise ValueError("a throwing reality needs the arm, a free ball and contact")
        self.shortcut = shortcut
        self.omega = modes(cfg)
        # Retardation time giving the first mode the damping ratio zeta1 (zeta_n = w_n tau/2).
        self.tau_d = 2.0 * cfg.zeta1 / self.omega[0]
        self.xml = mdl.build_xml(cfg, tau_d=self.tau_d)
        self.m = mujoco.MjModel.from_xml_string(self.xml)
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.j3 = m.joint("j3").dofadr[0]
        self.j5 = m.joint("j5").dofadr[0]
        self.qadr = (m.joint("j3").qposadr[0], m.joint("j5").qposadr[0])
        self.kp = cfg.arm_armature * cfg.arm_bandwidth**2
        self.kv = 2.0 * cfg.arm_armature * cfg.arm_bandwidth
        self.ball_body = m.body("ball").id
        self.ball_qadr = m.joint("ball").qposadr[0]
        self.ball_vadr = m.joint("ball").dofadr[0]
        self.clamp_body = m.body("seg0").id
        self.tip_body = m.body(f"seg{cfg.segments - 1}").id
        self._settle()

    # -- set-up ------------------------------------------------------------------------------

    def _hold_ctrl(self):
        return np.array([self.kp * P.Q3_START, self.kp * P.Q5_START])

    def _settle(self):
        cfg = self.cfg
        k = mdl.spring_constant(cfg.segments)
        tau_settle = 2.0 / self.omega[0]  # critical damping of the first mode
        hold = self._hold_ctrl()

        def raise_damping(m):
            damping = m.dof_damping.copy()
            for i in range(cfg.segments):
                dof = m.joint(f"hinge{i}").dofadr[0]
                m.dof_damping[dof] = (2.0 if i == 0 else 1.0) * k * tau_settle
            return damping

        # 1. The sag with the ball welded into the cup: gravity grows from 0 to g over 3 s
        # (quasi-statically), then 3 s more, critically damped.
        fixed = mujoco.MjModel.from_xml_string(
            mdl.build_xml(replace(cfg, ball_fixed=True), tau_d=self.tau_d)
        )
        fd = mujoco.MjData(fixed)
        raise_damping(fixed)
        dt = fixed.opt.timestep
        ramp = int(round(3.0 / dt))
        fd.ctrl[:] = hold
        g = cfg.gravity
        for i in range(2 * ramp):
            fixed.opt.gravity[2] = -g * min(1.0, (i + 1) / ramp)
            mujoco.mj_step(fixed, fd)
        # 2. The free ball put on the cup bottom where the welded one was (10 um above it),
        # then 4 s more with full gravity: it rolls against the lower wall and the stick
        # settles under it.
        m, d = self.m, self.d
        mujoco.mj_resetData(m, d)
        n_arm_stick = fixed.nq
        d.qpos[:n_arm_stick] = fd.qpos
        tip = fixed.body(f"seg{cfg.segments - 1}").id
        normal = -fd.xmat[tip].reshape(3, 3)[:, 2]  # the cup axis n: the tip frame's -z
        qa = self.ball_qadr
        d.qpos[qa : qa + 3] = fd.xpos[fixed.body("ball").id] + 1e-5 * normal
        d.qpos[qa + 3 : qa + 7] = (1.0, 0.0, 0.0, 0.0)
        damping = raise_damping(m)
        d.ctrl[:] = hold
        for _ in range(int(round(4.0 / m.opt.timestep))):
            mujoco.mj_step(m, d)
        m.dof_damping[:] = damping
        if WARNINGS:
            what = WARNINGS[-1]
            WARNINGS.clear()
            raise ValueError(f"the model is unstable at this time step ({what}): use a smaller one")
        d.qvel[:] = 0.0
        d.time = -P.TAU
        mujoco.mj_forward(m, d)
        self.settled_speed = float(np.abs(d.qacc).max())
        self.state0 = np.zeros(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, d, self.state0, STATE_SPEC)
        self.warm0 = d.qacc_warmstart.copy()
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, mass, d.qM)
        idx = [self.j3, self.j5]
        self.m_arm = mass[np.ix_(idx, idx)]
        self.rest_ball = d.xpos[self.ball_body].copy()
        self.rest_tip = d.xpos[self.tip_body].copy()
        self.rest_contacts = int(d.ncon)
        cup = self.cup_coordinates(self.state0[None])[0]
        if cup[2] > 1e-3 or math.hypot(cup[0], cup[1]) > cfg.cup_radius:
            raise ValueError(
                f"the cup (depth {cfg.cup_depth} m) cannot hold the ball at the start pose: "
                f"it rolled out while settling"
            )
        mujoco.mj_setState(m, d, self.state0, STATE_SPEC)
        mujoco.mj_forward(m, d)

    # -- one throw ---------------------------------------------------------------------------

    def controls(self, schedule, nsteps):
        """The drive's controls for the steps k = 0..nsteps-1 from t_0 = -tau."""
        dt = self.m.opt.timestep
        t = -P.TAU + dt * np.arange(nsteps + 1)
        q, _, _ = schedule.eval(t)
        w = np.diff(q, axis=1) / dt  # (2, nsteps)
        w_prev = np.concatenate([np.zeros((2, 1)), w[:, :-1]], axis=1)
        a = (w - w_prev) / dt
        ff = self.m_arm @ a
        return (ff + self.kp * q[:, :-1] + self.kv * w).T.copy()

    def throw(self, action, record=False, chunk=0.1):
        """Throws `action` (12 setpoints, rad/s; checked against the limits). Returns a dict:
        landing_mm (forward coordinate of the ball's centre when its lowest point reaches the
        floor, interpolated within the step), landing_time (s, schedule clock), effort, steps
        (MuJoCo steps simulated), shortcut (whether the last part of the flight was closed
        form), and with `record` the MuJoCo states of every step (rows of the FULLPHYSICS
        state: time, qpos, qvel). Runs in chunks of `chunk` seconds (mujoco.rollout). Raises
        puma.LimitError for a refused command and ThrowError for a throw without a landing."""
        a = puma.check_limits(action)
        effort = puma.effort(a)
        schedule = puma.Schedule(a)
        m, d = self.m, self.d
        dt = m.opt.timestep
        total = int(math.ceil(self.cfg.horizon / dt))
        ctrl = self.controls(schedule, total)
        mujoco.mj_setState(m, d, self.state0, STATE_SPEC)
        d.qacc_warmstart[:] = self.warm0
        WARNINGS.clear()
        per = max(1, int(round(chunk / dt)))
        state = self.state0
        warm = self.warm0
        k = 0
        r = self.cfg.ball_radius
        qa = self.ball_qadr
        prev = state[1 + qa : 1 + qa + 3]  # time is the first entry of the state
        prev_t = -P.TAU
        frames = [] if record else None
        t_end_motion = schedule.span()[1]
        while k < total:
            n = min(per, total - k)
            states, _ = mj_rollout.rollout(
                m, d, state[None], ctrl[None, k : k + n], initial_warmstart=warm[None]
            )
            states = states[0]
            if WARNINGS or not np.all(np.isfinite(states)):
                what = WARNINGS[-1] if WARNINGS else "a non-finite state"
                WARNINGS.clear()
                raise ThrowError(f"the simulation failed after t = {prev_t:.3f} s: {what}")
            ball = states[:, 1 + qa : 1 + qa + 3]
            times = states[:, 0]
            if record:
                frames.append(states.copy())
            below = np.nonzero(ball[:, 2] <= r)[0]
            if below.size:
                i = below[0]
                p0 = prev if i == 0 else ball[i - 1]
                t0 = prev_t if i == 0 else times[i - 1]
                p1, t1 = ball[i], times[i]
                f = (p0[2] - r) / (p0[2] - p1[2])
                x = p0[0] + f * (p1[0] - p0[0])
                return self._report(1000.0 * x, t0 + f * (t1 - t0), effort, k + i + 1, frames)
            k += n
            state = states[-1].copy()
            warm = d.qacc_warmstart.copy()
            prev, prev_t = ball[-1], times[-1]
            if self.shortcut and prev_t >= t_end_motion:
                landed = self._clear_landing(state)
                if landed is not None:
                    x, t_land = landed
                    return self._report(1000.0 * x, t_land, effort, k, frames, shortcut=True)
        in_cup = np.linalg.norm(prev - self._tip_of(state)) < self.cfg.cup_radius + 2 * r
        where = "still in the cup" if in_cup else f"at height {prev[2]:.3f} m"
        raise ThrowError(
            f"the ball did not land within the horizon ({self.cfg.horizon} s): {where}"
        )

    def cup_coordinates(self, states):
        """For recorded states (rows of `throw(..., record=True)["states"]`): the ball's centre
        in the cup's frame, (along the stick from the cup's centre, lateral, height above the
        cup bottom along n, minus the ball radius): the last column is the gap between the ball
        and the bottom plane (0 when it rests on the bottom)."""
        m, d = self.m, self.d
        h = P.LENGTH / self.cfg.segments
        bottom = 0.5 * P.THICKNESS + P.CUP_WALL
        out = np.empty((len(states), 3))
        for i, st in enumerate(states):
            mujoco.mj_setState(m, d, st, STATE_SPEC)
            mujoco.mj_kinematics(m, d)
            rot = d.xmat[self.tip_body].reshape(3, 3)
            rel = rot.T @ (d.xpos[self.ball_body] - d.xpos[self.tip_body])
            out[i] = (rel[0] - h, rel[1], -rel[2] - bottom - self.cfg.ball_radius)
        return out

    def contact_history(self, states, gap=5e-4):
        """Releases and recaptures seen in recorded states: the ball counts as out of the cup
        while its gap to the bottom plane exceeds `gap` (m) or its centre is outside the rim.
        Returns (times of leaving, times
        of coming back)."""
        c = self.cup_coordinates(states)
        out = (c[:, 2] > gap) | (np.hypot(c[:, 0], c[:, 1]) > self.cfg.cup_radius)
        t = states[:, 0]
        leave = t[1:][out[1:] & ~out[:-1]]
        back = t[1:][~out[1:] & out[:-1]]
        return leave, back

    def _tip_of(self, state):
        m, d = self.m, self.d
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_kinematics(m, d)
        return d.xpos[self.tip_body].copy()

    def _clear_landing(self, state):
        """Once the arm is at rest: if the ball is in free flight farther from the clamp than
        the stick and cup reach and moving away, nothing can touch it again, and its landing
        is the closed-form flight from its MuJoCo state (as thrower-flex's stop_when_clear).
        Returns (x, t) or None."""
        m, d = self.m, self.d
        mujoco.mj_setState(m, d, state, STATE_SPEC)
        mujoco.mj_kinematics(m, d)
        clamp = d.xpos[self.clamp_body]
        qa, va = self.ball_qadr, self.ball_vadr
        p = state[1 + qa : 1 + qa + 3]
        v = state[1 + m.nq + va : 1 + m.nq + va + 3]
        reach = P.LENGTH + self.cfg.cup_radius + 2.0 * P.CUP_WALL + 2.0 * self.cfg.ball_radius
        # Ahead of everything the stick can reach and moving forward: the horizontal distance
        # only grows in the flight, so nothing can touch the ball before the floor.
        if p[0] - clamp[0] <= reach or v[0] <= 0.0:
            return None
        g = self.cfg.gravity
        height = p[2] - self.cfg.ball_radius
        if height <= 0.0:
            return None
        vz = v[2]
        # The free joint's velocity is the linear velocity in the world frame.
        tf = (vz + math.sqrt(vz * vz + 2.0 * g * height)) / g
        return p[0] + v[0] * tf, state[0] + tf

    def _report(self, landing_mm, t_land, effort, steps, frames, shortcut=False):
        out = {
            "landing_mm": float(landing_mm),
            "landing_time": float(t_land),
            "effort": float(effort),
            "steps": int(steps),
            "shortcut": shortcut,
        }
        if frames is not None:
            out["states"] = np.concatenate(frames) if frames else np.zeros((0, self.state0.size))
        return out
