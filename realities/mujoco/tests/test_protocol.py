"""(4) The plant protocol (docs/plant-protocol.md, version 1): the program as a subprocess,
its hello, two trials, a line that is not JSON, a refused trial, a repeated trial, and the
shutdown (exit code 0)."""

import json
import os
import subprocess
import sys

import numpy as np

from conftest import ROOT
from gfi_mujoco import params as P
from gfi_mujoco import puma

PROGRAM = os.path.join(ROOT, "gfi_mujoco_reality.py")
# The stand-in gfi-reality's hello fields (crates/flex-reality/src/main.rs).
HELLO_FIELDS = {
    "protocol", "task_dim", "action_dim", "action_lower", "action_upper", "goal_lower",
    "goal_upper", "seeds", "units", "name", "limits",
}


def test_a_protocol_session():
    v = P.VELOCITY_LIMITS
    refused = [v[0]] * 6 + [v[1]] * 6  # joint 5 past its travel
    # Fixed ramps (the teachers are only known from the hello; their landings are checked in
    # the log below), a command past joint 5's travel, and the first trial again.
    trials = [
        {"id": 0, "action": puma.ramp(0.44)},
        {"id": 1, "action": puma.ramp(0.6)},
        {"id": 2, "action": refused},
        {"id": 3, "action": puma.ramp(0.44)},  # trial 0 again (a resumed run)
    ]
    lines = [json.dumps(t) for t in trials[:2]] + ["this is not json"]
    lines += [json.dumps(t) for t in trials[2:]]
    lines.append(json.dumps({"shutdown": True}))
    proc = subprocess.run(
        [sys.executable, PROGRAM, "--segments", "16"],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    out = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(out) == 5, proc.stdout
    hello, answers = out[0], out[1:]
    assert set(hello) == HELLO_FIELDS
    assert hello["protocol"] == 1 and hello["task_dim"] == 1 and hello["action_dim"] == 12
    upper = [v[0]] * 6 + [v[1]] * 6
    assert hello["action_upper"] == upper
    assert hello["action_lower"] == [-x for x in upper]
    assert hello["goal_lower"] == [1430.0] and hello["goal_upper"] == [6000.0]
    assert hello["units"] == {"result": "mm", "effort": "(rad/s^2)^2", "action": "rad/s"}
    assert "MuJoCo" in hello["name"]
    lim = hello["limits"]
    assert lim["joints"] == ["PUMA joint 3", "PUMA joint 5"]
    assert lim["velocity"] == [upper[0], upper[6]]
    assert lim["horizon_s"] == 3.0 and lim["step_s"] == 0.2
    assert all(lo < hi for lo, hi in zip(lim["travel_lower"], lim["travel_upper"]))
    seeds = hello["seeds"]
    assert len(seeds) == 3
    amplitudes = []
    for s in seeds:
        assert len(s) == 12 and all(-u <= x <= u for x, u in zip(s, upper))
        f = s[0] / (v[0] / 6.0)
        assert np.allclose(s, puma.ramp(f), rtol=1e-12, atol=0)  # a smooth forward ramp
        amplitudes.append(f)
    assert amplitudes == sorted(amplitudes) and 0.1 < amplitudes[0] and amplitudes[-1] < 0.75
    # The teachers' landings are logged: 143, 153 and 164 cm within 0.1 mm.
    logged = [line for line in proc.stderr.splitlines() if "teacher for" in line]
    assert len(logged) == 3
    for line, target in zip(logged, P.TEACHER_TARGETS):
        landed = float(line.split("lands at ")[1].split(" mm")[0])
        assert abs(landed - target) < 0.1
    # The answers, in order.
    assert [a["id"] for a in answers] == [0, 1, 2, 3]
    for a, t in zip(answers[:2], trials[:2]):
        assert set(a) == {"id", "result", "effort"}
        assert len(a["result"]) == 1 and np.isfinite(a["result"][0])
        assert abs(a["effort"] - puma.effort(t["action"])) <= 1e-12 * a["effort"]
    # ramp 0.44 lies between the teachers' amplitudes for 1430 and 1640 mm.
    assert amplitudes[0] < 0.44 < amplitudes[2]
    assert 1430.0 < answers[0]["result"][0] < 1640.0
    assert answers[1]["result"][0] > answers[0]["result"][0]
    assert set(answers[2]) == {"id", "error"} and "PUMA joint 5" in answers[2]["error"]
    assert "not JSON" in proc.stderr
    # The same command gives the same answer, bit for bit.
    assert answers[3]["result"] == answers[0]["result"]
    assert answers[3]["effort"] == answers[0]["effort"]


def test_camera_noise_is_seeded_by_the_seed_and_the_trial():
    sys.path.insert(0, ROOT)
    import gfi_mujoco_reality as g

    assert g.camera_noise(1, 7, 0.0) == 0.0
    a = g.camera_noise(1, 7, 3.0)
    assert a == g.camera_noise(1, 7, 3.0)
    assert a != g.camera_noise(1, 8, 3.0) and a != g.camera_noise(2, 7, 3.0)
    draws = np.array([g.camera_noise(1, i, 3.0) for i in range(2000)])
    assert abs(draws.std() - 3.0) < 0.2 and abs(draws.mean()) < 0.2


def test_bad_options_are_refused_before_the_hello():
    for args, code in ((["--segments", "0"], 2), (["--timestep", "0.01"], 2),
                       (["--noise-mm", "-1"], 2), (["--cup-depth", "0.003"], 1)):
        proc = subprocess.run([sys.executable, PROGRAM, *args], input="", capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == code, (args, proc.stderr)
        assert proc.stdout == "", args  # no hello
        assert proc.stderr.strip(), args
