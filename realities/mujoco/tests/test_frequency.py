"""(1) The stick's first bending frequency in MuJoCo (clamped, ball fixed in the cup, no
gravity) against the Euler-Bernoulli cantilever with the ball as a tip body (mass M, moment of
inertia about the tip J = I_ball + M e^2, e the ball centre's distance from the stick's centre
line), from the closed-form frequency equation (tests/beam.py).

Tolerance: the hinged chain with a 2k clamp spring converges as 1/N^2; measured
f1/f1_EB - 1 = -0.35/N^2 (N = 4 ... 64: -2.2 % at N = 4, -0.137 % at N = 16, -0.0086 % at
N = 64), asserted |error| <= 0.4/N^2."""

import math

import mujoco
import numpy as np
import pytest
from mujoco import rollout

import beam
from gfi_mujoco import model as mdl
from gfi_mujoco import params as P
from gfi_mujoco import sim


def eb_first_frequency(cfg):
    e = mdl.cup_offset(cfg)
    j = P.BALL_INERTIA_FACTOR * cfg.ball_mass * cfg.ball_radius**2 + cfg.ball_mass * e * e
    return beam.frequencies(P.EI, P.MU, P.LENGTH, cfg.ball_mass, j)[0]


def test_the_closed_form_reproduces_the_tip_mass_table():
    import json
    import os

    from conftest import REPO

    with open(os.path.join(REPO, "fixtures", "flex_reference.json")) as f:
        ref = json.load(f)
    for row in ref["tip_mass_roots"]["rows"]:
        b1, b2 = beam.roots(row["r"], 0.0, 2)
        assert abs(b1 - row["beta1"]) < 1e-6 and abs(b2 - row["beta2"]) < 1e-6
    bare = beam.roots(0.0, 0.0, 5)
    assert np.allclose(bare, ref["euler_bernoulli"]["beta_l"], atol=1e-9)


def free_vibration_frequency(segments, timestep, duration=10.0):
    """Releases the stick from the static shape of a small tip load (tip deflection 3 mm) and
    measures the period of the tip's transverse displacement from its zero crossings."""
    cfg = P.Config(segments=segments, timestep=timestep, ball_fixed=True, arm_fixed=True,
                   gravity=0.0, damping=False, contact=False)
    m = mujoco.MjModel.from_xml_string(mdl.build_xml(cfg))
    d = mujoco.MjData(m)
    h = P.LENGTH / segments
    k = mdl.spring_constant(segments)
    x = h * np.arange(segments)  # the joints along the stick
    springs = np.array([2.0 * k] + [k] * (segments - 1))
    d.qpos[:] = 0.01 * (P.LENGTH - x) / springs  # 10 mN at the tip
    s0 = np.zeros(mujoco.mj_stateSize(m, sim.STATE_SPEC))
    mujoco.mj_getState(m, d, s0, sim.STATE_SPEC)
    states, _ = rollout.rollout(m, d, s0[None], np.zeros((1, int(duration / timestep), 0)))
    t = states[0][:, 0]
    w = states[0][:, 1 : 1 + segments] @ (P.LENGTH - x)  # tip deflection, small angles
    i = np.nonzero(np.sign(w[:-1]) != np.sign(w[1:]))[0]
    tz = t[i] - w[i] * (t[i + 1] - t[i]) / (w[i + 1] - w[i])
    n = np.arange(len(tz))
    half_period = np.polyfit(n, tz, 1)[0]
    assert len(tz) >= 15
    return math.pi / half_period  # rad/s


@pytest.mark.parametrize("segments", [4, 8, 16])
def test_the_free_vibration_has_the_beams_frequency(segments):
    cfg = P.Config(segments=segments)
    w_eb = eb_first_frequency(cfg)
    w = free_vibration_frequency(segments, 0.00025)
    w_lin = sim.modes(cfg)[0]
    # The simulated vibration has MuJoCo's linearised frequency (zero-crossing estimate) ...
    assert abs(w / w_lin - 1.0) < 1e-3
    # ... and the beam's, within the discretisation's 1/N^2.
    assert abs(w / w_eb - 1.0) <= 0.4 / segments**2 + 1e-3


def test_the_first_frequency_converges_as_one_over_n_squared():
    cfg = P.Config()
    w_eb = eb_first_frequency(cfg)
    errors = []
    for n in (4, 8, 16, 32, 64):
        w = sim.modes(P.Config(segments=n))[0]
        err = w / w_eb - 1.0
        assert abs(err) <= 0.4 / n**2, (n, err)
        errors.append(err)
    # Each doubling of N divides the error by about 4 (second order).
    for a, b in zip(errors, errors[1:]):
        assert 3.5 < a / b < 4.5
    # The default model: 16 segments, f1 within 0.16 % of the beam's 0.8705 Hz.
    assert abs(w_eb / (2 * math.pi) - 0.8705) < 1e-4


def test_the_damping_gives_the_first_mode_zeta1():
    """The dampers are tau_d times the springs, so the straight stick's first mode has
    zeta = omega_1 tau_d / 2 = 0.02 exactly (the Rust default); measured here from MuJoCo's
    matrices with the dampers (the quadratic eigenproblem)."""
    cfg = P.Config()
    mass, stiff = sim.linear_model(cfg)
    w1 = sim.modes(cfg)[0]
    tau_d = 2.0 * cfg.zeta1 / w1
    damp = tau_d * stiff
    nv = mass.shape[0]
    minv = np.linalg.inv(mass)
    a = np.block([[np.zeros((nv, nv)), np.eye(nv)], [-minv @ stiff, -minv @ damp]])
    lam = np.linalg.eigvals(a)
    lam = lam[np.imag(lam) > 0]
    first = lam[np.argmin(np.abs(lam))]
    zeta = -first.real / abs(first)
    assert abs(zeta - 0.02) < 1e-9
