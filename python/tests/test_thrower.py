"""The rigid thrower binding against the closed form of the throw, written out here."""

import math

import numpy as np
import pytest

import gfi


def straight_arm_throw(omega, v_max=6.0):
    """A shoulder turning at a constant omega for 1.2 s, the elbow straight (the 1-d thrower's
    arm: shoulder at 1.5 m, 0.65 + 0.80 m to the ball, from 135°), the ball released at the end
    and flying without drag: the landing distance (mm) and the effort (the start from rest and
    the stop, (omega / 0.2)² each)."""
    length, height, g = 0.65 + 0.80, 1.5, 9.81
    q = math.radians(135.0) + 1.2 * omega
    x0, z0 = length * math.cos(q), height + length * math.sin(q)
    vx, vz = -length * omega * math.sin(q), length * omega * math.cos(q)
    t = (vz + math.sqrt(vz * vz + 2.0 * g * z0)) / g
    return 1000.0 * (x0 + vx * t), 2.0 * (omega / 0.2) ** 2


@pytest.mark.parametrize("omega", [-2.0, -1.0, -0.5, 0.0, 0.3, 1.0])
def test_a_constant_shoulder_lands_where_the_closed_form_says(thrower, omega):
    action = np.zeros(12)
    action[:6] = omega
    result, effort = thrower(action)
    landing, expected_effort = straight_arm_throw(omega)
    assert result[0] == pytest.approx(landing, abs=1e-9)
    assert effort == pytest.approx(expected_effort, rel=1e-12)
    assert thrower.predicted_effort(action) == effort


def test_the_teacher_ramps_are_gfi_runs():
    thrower = gfi.plants.RigidThrower()
    teacher = thrower.teacher_actions()
    assert teacher.shape == (3, 12)
    for row, c in zip(teacher, (-1.0, -1.5, -2.0)):
        assert list(row[:6]) == [c * k / 6 for k in range(1, 7)] and not row[6:].any()
    two = gfi.plants.RigidThrower(2)
    assert two.teacher_actions().shape == (3, 18) and not two.teacher_actions()[:, :6].any()
    results, efforts = two.evaluate(two.teacher_actions())
    assert results.shape == (3, 2) and np.all(results[:, 1] == 0.0)
    # The 2-d thrower with its waist at rest throws as the 1-d one.
    one, _ = thrower.evaluate(teacher)
    assert np.array_equal(results[:, :1], one)


def test_the_2d_thrower_learns(thrower):
    two = gfi.plants.RigidThrower(2)
    learner = gfi.Learner(bounds=two.bounds, region=([0.0, 0.0], [2500.0, 1200.0]), seed=2)
    teacher = two.teacher_actions()
    learner.seed(teacher, *two.evaluate(teacher))
    learner.learn(two, 40)
    assert learner.iterations == 43 and learner.task_dim == 2
    assert learner.lookup([[1500.0, 100.0]]).shape == (1, 18)
