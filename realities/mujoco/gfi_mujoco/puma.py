"""The PUMA 760's joints 3 and 5 and the clamp they carry: a port of the Rust code.

- `Schedule`: puma-rccl's `VelocitySchedule` with quintic blends as thrower-flex compiles it
  (`CompiledSchedule::eval` in `crates/thrower-flex/src/base.rs`): setpoint v_{j,s} holds during
  step s on [sT, (s+1)T], the joint rests before and after, and around each boundary t_b = bT
  the velocity blends over [t_b - tau, t_b + tau] with sigma(u) = 10u^3 - 15u^4 + 6u^5.
- `limits`, `check_limits`: the travel window intersected with the arm's ranges, and the
  reject policy of `VelocitySchedule::enforce_limits` (velocities, then boundary positions).
- `effort`: puma-rccl's `discrete_effort`, sum_j sum_{b=0..6} ((v_b - v_{b-1})/T)^2.
- `clamp_state`: `PumaBase::evaluate`, the planar forward kinematics of the flange and the
  stick's clamp angle in the throw plane (x forward, y up, origin on the floor below the base
  axis): beta = q2 + q3 + pi/2, psi = beta + q5, flange
  p = (a2 cos q2, h + a2 sin q2) + d4 e(beta) + d6 e(psi) in (x_base, z), r = (-p_x, p_z),
  phi = pi + mount - psi.

The same operations in the same order as the Rust code, so the numbers agree to rounding
(`tests/test_clamp_fixture.py`: 1e-12 on `fixtures/clamp_trajectory.json`).
"""

import math

import numpy as np

from . import params as P


class LimitError(ValueError):
    """A command that leaves a joint's velocity limit or travel range (the reject policy)."""


def limits():
    """(q_min, q_max, v_max) of joints 3 and 5: the arm's ranges intersected with the travel
    window around the start, and the velocity limits (thrower-flex `FlexThrower::new`)."""
    start = (P.Q3_START, P.Q5_START)
    lo, hi = P.TRAVEL_WINDOW
    q_min = [max(P.ARM_RANGES[j][0], start[j] + lo) for j in range(2)]
    q_max = [min(P.ARM_RANGES[j][1], start[j] + hi) for j in range(2)]
    return q_min, q_max, list(P.VELOCITY_LIMITS)


def check_action(action):
    """The action as 12 floats; ValueError if it has another length or a non-finite entry."""
    a = [float(x) for x in action]
    if len(a) != P.ACTION_DIM:
        raise ValueError(f"an action needs {P.ACTION_DIM} numbers, got {len(a)}")
    for i, x in enumerate(a):
        if not math.isfinite(x):
            raise ValueError(f"action[{i}] is not finite ({x})")
    return a


def check_limits(action):
    """puma-rccl's `enforce_limits` with `LimitPolicy::Reject`: raises LimitError naming the
    PUMA joint, as thrower-flex refuses the command."""
    a = check_action(action)
    q_min, q_max, v_max = limits()
    start = (P.Q3_START, P.Q5_START)
    n = P.STEPS
    for j in range(2):
        puma = 3 if j == 0 else 5
        for s in range(n):
            v = a[j * n + s]
            if abs(v) > v_max[j]:
                raise LimitError(
                    f"PUMA joint {puma}: setpoint {v} rad/s in step {s} exceeds the velocity "
                    f"limit {v_max[j]} rad/s"
                )
        q = start[j]
        for s in range(n):
            end = q + P.STEP_TIME * a[j * n + s]
            if end < q_min[j] or end > q_max[j]:
                raise LimitError(
                    f"PUMA joint {puma}: leaves its range [{q_min[j]}, {q_max[j]}] rad during "
                    f"step {s}: position {end} rad at t = {(s + 1) * P.STEP_TIME} s"
                )
            q = end
    return a


def effort(action):
    """The paper's effort: puma-rccl's `discrete_effort` of the schedule, (rad/s^2)^2."""
    a = check_action(action)
    n = P.STEPS
    e = 0.0
    for j in range(2):
        for b in range(n + 1):
            after = a[j * n + b] if b < n else 0.0
            before = a[j * n + b - 1] if b > 0 else 0.0
            acc = (after - before) / P.STEP_TIME
            e += acc * acc
    return e


class Schedule:
    """Joints 3 and 5 following the 12 setpoints (joint-major), quintic blends of half-width tau."""

    def __init__(self, action, start=(P.Q3_START, P.Q5_START), step_time=P.STEP_TIME, tau=P.TAU):
        a = check_action(action)
        self.n = n = P.STEPS
        self.t_step = step_time
        self.inv_t = 1.0 / step_time
        self.tau = tau
        self.w = 2.0 * tau
        self.inv_w = 1.0 / (2.0 * tau)
        self.t_lo = -tau
        self.t_hi = n * step_time + tau
        # Boundary positions q0 + T * sum_{s<b} v_s, summed as the Rust code does.
        self.bnd = np.zeros((2, n + 1))
        # Setpoints with zeros before and after: index s + 1, s = -1..=n.
        self.v = np.zeros((2, n + 2))
        for j in range(2):
            total = 0.0
            self.bnd[j, 0] = start[j]
            for k in range(n):
                vk = a[j * n + k]
                self.v[j, k + 1] = vk
                total += vk
                self.bnd[j, k + 1] = start[j] + step_time * total

    def span(self):
        """When the motion starts and ends (s): [-tau, 6T + tau]."""
        return self.t_lo, self.t_hi

    def eval(self, t):
        """q, qd, qdd of both joints at the times `t` (array): arrays of shape (2, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = self.n
        q = np.empty((2, t.size))
        qd = np.zeros((2, t.size))
        qdd = np.zeros((2, t.size))
        before = t <= self.t_lo
        after = t >= self.t_hi
        inside = ~(before | after)
        q[:, before] = self.bnd[:, [0]]
        q[:, after] = self.bnd[:, [n]]
        ti = t[inside]
        x = ti * self.inv_t
        # Nearest boundary (x + 1/2 > 0 inside the motion, so truncation is floor).
        b = np.minimum(np.floor(x + 0.5).astype(int), n)
        tb = b * self.t_step
        blend = np.abs(ti - tb) < self.tau
        # Constant velocity inside step s.
        s = np.minimum(np.floor(np.maximum(x, 0.0)).astype(int), n - 1)
        dt = ti - s * self.t_step
        qi = np.empty((2, ti.size))
        qdi = np.empty((2, ti.size))
        qddi = np.zeros((2, ti.size))
        for j in range(2):
            vs = self.v[j, s + 1]
            qi[j] = self.bnd[j, s] + vs * dt
            qdi[j] = vs
        if blend.any():
            bb = b[blend]
            u = (ti[blend] - tb[blend] + self.tau) * self.inv_w
            u2 = u * u
            u3 = u2 * u
            u4 = u2 * u2
            u5 = u4 * u
            sg = 10.0 * u3 - 15.0 * u4 + 6.0 * u5
            ig = 2.5 * u4 - 3.0 * u5 + u5 * u
            d1 = 30.0 * u2 - 60.0 * u3 + 30.0 * u4
            for j in range(2):
                vb = self.v[j, bb]
                dv = self.v[j, bb + 1] - vb
                q0 = self.bnd[j, bb] - self.tau * vb
                qi[j, blend] = q0 + self.w * (vb * u + dv * ig)
                qdi[j, blend] = vb + dv * sg
                qddi[j, blend] = dv * d1 * self.inv_w
        q[:, inside] = qi
        qd[:, inside] = qdi
        qdd[:, inside] = qddi
        return q, qd, qdd


def clamp_state(q, qd, qdd):
    """`PumaBase::evaluate`: the clamp in the throw plane from joints 3 and 5.

    q, qd, qdd: arrays (2, n) of joint 3 and 5 positions, rates and accelerations. Returns a
    dict of arrays: r (2, n), v (2, n), a (2, n), phi, phi_dot, phi_ddot (n,).
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    qdd = np.asarray(qdd, dtype=float)
    s2, c2 = math.sin(P.Q2), math.cos(P.Q2)
    elbow = (P.A2 * c2, P.SHOULDER_HEIGHT + P.A2 * s2)
    beta = P.Q2 + q[0] + math.pi / 2.0
    psi = beta + q[1]
    bd, bdd = qd[0], qdd[0]
    pd, pdd = qd[0] + qd[1], qdd[0] + qdd[1]
    sb, cb = np.sin(beta), np.cos(beta)
    sp, cp = np.sin(psi), np.cos(psi)
    d4, d6 = P.D4, P.D6
    px = elbow[0] + d4 * cb + d6 * cp
    pz = elbow[1] + d4 * sb + d6 * sp
    vx = -d4 * sb * bd - d6 * sp * pd
    vz = d4 * cb * bd + d6 * cp * pd
    ax = -d4 * (cb * (bd * bd) + sb * bdd) - d6 * (cp * (pd * pd) + sp * pdd)
    az = d4 * (cb * bdd - sb * (bd * bd)) + d6 * (cp * pdd - sp * (pd * pd))
    return {
        "r": np.array([-px, pz]),
        "v": np.array([-vx, vz]),
        "a": np.array([-ax, az]),
        "phi": math.pi + P.MOUNT_ANGLE - psi,
        "phi_dot": -pd,
        "phi_ddot": -pdd,
    }


def clamp_at(schedule, t):
    """`PumaBase::state`: the clamp at the times `t` (before and after the motion at rest)."""
    q, qd, qdd = schedule.eval(t)
    return clamp_state(q, qd, qdd)


def start_pose():
    """Elbow, wrist and flange positions (throw plane) and the forearm, approach and stick
    angles at the start posture (q3, q5 at their start values)."""
    s2, c2 = math.sin(P.Q2), math.cos(P.Q2)
    elbow = (-(P.A2 * c2), P.SHOULDER_HEIGHT + P.A2 * s2)
    beta = P.Q2 + P.Q3_START + math.pi / 2.0
    psi = beta + P.Q5_START
    forearm = math.pi - beta  # angle in the throw plane, from +x towards up
    approach = math.pi - psi
    wrist = (elbow[0] + P.D4 * math.cos(forearm), elbow[1] + P.D4 * math.sin(forearm))
    flange = (wrist[0] + P.D6 * math.cos(approach), wrist[1] + P.D6 * math.sin(approach))
    return {
        "elbow": elbow,
        "wrist": wrist,
        "flange": flange,
        "forearm": forearm,
        "approach": approach,
        "phi": math.pi + P.MOUNT_ANGLE - psi,
    }


def ramp(f):
    """The teacher family of gfi-reality: v_k = f v_max (k + 1)/6 on both joints."""
    v = P.VELOCITY_LIMITS
    return [f * v[i // 6] * ((i % 6) + 1) / 6.0 for i in range(P.ACTION_DIM)]
