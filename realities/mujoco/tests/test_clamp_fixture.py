"""(5) The Python port of the schedule, the forward kinematics, the limits and the effort
against thrower-flex's own numbers (fixtures/clamp_trajectory.json, made by the Rust code), and
the MuJoCo arm's clamp against the port during throws."""

import math

import mujoco
import numpy as np
import pytest

from gfi_mujoco import params as P
from gfi_mujoco import puma
from gfi_mujoco.sim import STATE_SPEC

CLAMP = ["rx", "ry", "vx", "vy", "ax", "ay", "phi", "phi_dot", "phi_ddot"]


def test_the_defaults_are_the_rust_defaults(clamp_fixture):
    d = clamp_fixture["defaults"]
    assert P.EI == d["stick_ei"] and P.MU == d["stick_mu"] and P.LENGTH == d["stick_length"]
    assert P.ZETA1 == d["stick_zeta1"]
    assert P.BALL_MASS == d["ball_mass"] and P.GRAVITY == d["gravity"]
    assert P.CUP_RADIUS == d["cup_radius"]
    assert P.STEP_TIME == d["step_time"] and P.TAU == d["tau"]
    assert list(P.VELOCITY_LIMITS) == d["velocity_limits"] == d["v_max"]
    assert list(P.TRAVEL_WINDOW) == d["travel_window"]
    q_min, q_max, v_max = puma.limits()
    assert q_min == d["q_min"] and q_max == d["q_max"] and v_max == d["v_max"]
    assert (P.SHOULDER_HEIGHT, P.Q2, P.Q3_START, P.Q5_START, P.MOUNT_ANGLE) == (
        d["shoulder_height"], d["q2"], d["q3"], d["q5"], d["mount_angle"])
    assert (P.A2, P.D3, P.D4, P.D6) == (d["a2"], d["d3"], d["d4"], d["d6"])


def test_the_schedule_and_the_clamp_are_thrower_flexs(clamp_fixture):
    t = np.array(clamp_fixture["times"])
    checked = 0
    for row in clamp_fixture["actions"]:
        if row["error"] is not None:
            continue
        s = puma.Schedule(row["action"])
        q, qd, qdd = s.eval(t)
        mine = np.vstack([q, qd, qdd])  # q3, q5, qd3, qd5, qdd3, qdd5
        rust = np.array(row["joints"]).T
        assert np.abs(mine - rust).max() <= 1e-12 * max(1.0, np.abs(rust).max()), row["name"]
        c = puma.clamp_at(s, t)
        mine = np.vstack([c["r"], c["v"], c["a"], c["phi"], c["phi_dot"], c["phi_ddot"]])
        rust = np.array(row["clamp"]).T
        for i, name in enumerate(CLAMP):
            scale = max(1.0, np.abs(rust[i]).max())
            assert np.abs(mine[i] - rust[i]).max() <= 1e-9 * scale, (row["name"], name)
        checked += 1
    assert checked >= 5


def test_the_effort_is_thrower_flexs(clamp_fixture):
    for row in clamp_fixture["actions"]:
        if row["effort"] is None:
            continue
        e = puma.effort(row["action"])
        assert abs(e - row["effort"]) <= 1e-9 * max(1.0, abs(row["effort"])), row["name"]


def test_refused_commands_are_refused_for_the_same_joint(clamp_fixture):
    refused = [r for r in clamp_fixture["actions"] if r["error"] is not None]
    assert len(refused) == 2
    for row in refused:
        with pytest.raises(puma.LimitError) as e:
            puma.check_limits(row["action"])
        # "PUMA joint 5: ..." in both.
        assert str(e.value).split(":")[0] == row["error"].split(":")[0]
    for row in clamp_fixture["actions"]:
        if row["error"] is None:
            puma.check_limits(row["action"])
    over = [0.0] * 12
    over[0] = 1.01 * P.VELOCITY_LIMITS[0]
    with pytest.raises(puma.LimitError):
        puma.check_limits(over)


def test_the_mujoco_clamp_follows_the_schedule(reality, clamp_fixture):
    """The arm's tracking loop: joints 3 and 5, the flange (the clamp point) and the clamp angle
    in MuJoCo against the port's closed form at every recorded step of two throws."""
    m, d = reality.m, reality.d
    flange = m.body("flange").id
    phi0 = puma.start_pose()["phi"]
    for name in ("ramp 1.0", "whip"):
        row = next(r for r in clamp_fixture["actions"] if r["name"] == name)
        r = reality.throw(row["action"], record=True)
        states = r["states"]
        t = states[:, 0]
        s = puma.Schedule(row["action"])
        q, _, _ = s.eval(t)
        assert np.abs(states[:, 1:3].T - q).max() < 1e-6  # rad
        c = puma.clamp_at(s, t)
        for i in range(0, len(t), 50):
            mujoco.mj_setState(m, d, states[i], STATE_SPEC)
            mujoco.mj_kinematics(m, d)
            p = d.xpos[flange]
            assert abs(p[0] - c["r"][0, i]) < 2e-6 and abs(p[2] - c["r"][1, i]) < 2e-6
            assert abs(p[1]) < 1e-12
            axis = d.xmat[flange].reshape(3, 3) @ np.array([math.cos(phi0), 0.0, math.sin(phi0)])
            dphi = math.atan2(axis[2], axis[0]) - c["phi"][i]
            assert abs(math.remainder(dphi, 2 * math.pi)) < 1e-6
        assert r["effort"] == puma.effort(row["action"])
