#!/usr/bin/env python3
"""gfi-mujoco-reality: the project's own MuJoCo reality of the flexible PUMA thrower.

A MuJoCo model of the PUMA 760's forearm and wrist (joints 3 and 5), the steel stick
(30 x 1.2 mm, L = 0.9 m, N hinged segments), an open cup with walls at its tip and a tennis
ball that leaves the cup by itself, behind gfi's plant protocol (version 1,
`docs/plant-protocol.md`) on standard input and output, exactly like the Rust stand-in
`gfi-reality` (`crates/flex-reality`): the same hello fields (task_dim 1, action_dim 12, the
action box = the velocity limits of joints 3 and 5, the goal region 1430-6000 mm, teacher seeds
= the smooth forward ramps that land at 143, 153 and 164 cm on this model, found by bisection
on the amplitude, units, name), one answer per trial: {"id", "result": [mm], "effort"} or
{"id", "error"}. Logs go to standard error.

    python3 realities/mujoco/gfi_mujoco_reality.py [--segments 16] [--cup-depth 0.015]
        [--timestep 0.00025] [--seed 1] [--noise-mm 0] [--ball-radius 0.0335]
        [--horizon 3.0] [--no-shortcut]

Driven by gfi:

    cargo run --release -p gfi-experiments --bin gfi -- plant --command python3 \\
        --arg realities/mujoco/gfi_mujoco_reality.py --trials 100 --out target/mujoco

The landing (result, mm) is the forward coordinate, from the robot's base axis along the throw,
of the ball's centre when its lowest point first reaches the floor; the effort is the paper's
sum of squared joint accelerations of the schedule (thrower-flex's `FlexThrower::effort`). The
camera noise (`--noise-mm`, default 0: this reality is a simulator) is Gaussian, seeded by the
seed and the trial's id, so the same trial measured again gives the same number.
"""

import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from gfi_mujoco import params as P  # noqa: E402
from gfi_mujoco import puma  # noqa: E402
from gfi_mujoco.sim import Reality, ThrowError  # noqa: E402

DEFAULT_TIMESTEP = 0.00025


def log(*args):
    print("gfi-mujoco-reality:", *args, file=sys.stderr, flush=True)


def landing_or_none(reality, action):
    try:
        return reality.throw(action)["landing_mm"]
    except (ThrowError, puma.LimitError):
        return None


def teacher(reality, target, cache, lo=0.1, hi=0.75, tol=1e-6, close_mm=0.1):
    """The ramp amplitude f whose ramp lands at `target` mm, by bisection on [0.1, 0.75] as
    gfi-reality does (a ramp that does not land counts as below every target); stops when the
    bracket is narrower than `tol` or a landing is within `close_mm` of the target."""

    def land(f):
        if f not in cache:
            x = landing_or_none(reality, puma.ramp(f))
            cache[f] = -math.inf if x is None else x
        return cache[f]

    a, b = land(lo), land(hi)
    if not (a < target < b):
        raise RuntimeError(f"no ramp lands at {target} mm (the family spans {a:.0f}-{b:.0f} mm)")
    # Start from the tightest bracket the earlier teachers' throws give.
    hi = min(f for f, x in cache.items() if x >= target)
    lo = max(f for f, x in cache.items() if x < target and f < hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        x = land(mid)
        if abs(x - target) < close_mm:
            return mid, x
        if x < target:
            lo = mid
        else:
            hi = mid
    mid = 0.5 * (lo + hi)
    return mid, land(mid)


def hello(reality, noise_mm):
    cfg = reality.cfg
    cache = {}
    seeds = []
    for target in P.TEACHER_TARGETS:
        f, x = teacher(reality, target, cache)
        log(f"teacher for {target:.0f} mm: ramp amplitude {f:.9f} lands at {x:.2f} mm")
        seeds.append(puma.ramp(f))
    v = P.VELOCITY_LIMITS
    upper = [v[0]] * P.STEPS + [v[1]] * P.STEPS
    return {
        "protocol": 1,
        "task_dim": 1,
        "action_dim": P.ACTION_DIM,
        "action_lower": [-x for x in upper],
        "action_upper": upper,
        "goal_lower": [P.GOAL[0]],
        "goal_upper": [P.GOAL[1]],
        "seeds": seeds,
        "units": {"result": "mm", "effort": "(rad/s^2)^2", "action": "rad/s"},
        "name": (
            f"MuJoCo reality (N = {cfg.segments} hinged segments, cup {cfg.cup_depth * 100:g} cm "
            f"deep, ball r = {cfg.ball_radius * 1000:g} mm, dt = {cfg.timestep * 1000:g} ms, "
            f"camera σ = {noise_mm:g} mm)"
        ),
        # The limits every flexible plant of the project declares (docs/plant-protocol.md).
        "limits": limits_of(cfg),
    }


def limits_of(cfg):
    """The hello's optional `limits`: joints, velocity limits, travel window, horizon, step."""
    q_min, q_max, v_max = puma.limits()
    return {
        "joints": ["PUMA joint 3", "PUMA joint 5"],
        "velocity": list(v_max),
        "travel_lower": list(q_min),
        "travel_upper": list(q_max),
        "horizon_s": cfg.horizon,
        "step_s": P.STEP_TIME,
    }


def camera_noise(seed, trial_id, noise_mm):
    if noise_mm == 0.0:
        return 0.0
    rng = np.random.default_rng([seed, trial_id])
    return noise_mm * float(rng.standard_normal())


def answer(reality, msg, seed, noise_mm):
    trial_id = msg.get("id")
    if not isinstance(trial_id, int) or isinstance(trial_id, bool) or trial_id < 0:
        raise ValueError("a trial needs an integer id")
    action = msg.get("action")
    if not isinstance(action, list):
        return {"id": trial_id, "error": "a trial needs an action"}
    try:
        a = puma.check_action(action)
    except (TypeError, ValueError) as e:
        return {"id": trial_id, "error": str(e)}
    try:
        r = reality.throw(a)
    except (ThrowError, puma.LimitError) as e:
        return {"id": trial_id, "error": str(e)}
    result = r["landing_mm"] + camera_noise(seed, trial_id, noise_mm)
    if not (math.isfinite(result) and math.isfinite(r["effort"])):
        return {"id": trial_id, "error": f"non-finite result {result} mm, effort {r['effort']}"}
    return {"id": trial_id, "result": [result], "effort": r["effort"]}


PROTOCOL = None  # the protocol's output: the original standard output


def write(obj):
    PROTOCOL.write(json.dumps(obj, allow_nan=False) + "\n")
    PROTOCOL.flush()


def keep_stdout_for_the_protocol():
    """Moves file descriptor 1 to a private one for the protocol and points 1 at standard
    error, so that nothing else (a C library's printf) can ever write into the protocol."""
    global PROTOCOL
    sys.stdout.flush()
    fd = os.dup(1)
    os.dup2(2, 1)
    PROTOCOL = os.fdopen(fd, "w", encoding="utf-8")
    sys.stdout = sys.stderr


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="The project's MuJoCo reality of the flexible PUMA thrower (plant protocol v1)."
    )
    p.add_argument("--segments", type=int, default=16, help="stick segments (default 16)")
    p.add_argument("--cup-depth", type=float, default=P.CUP_DEPTH,
                   help="cup wall height above the bottom, m (default 0.015; 0: a flat face)")
    p.add_argument("--timestep", type=float, default=DEFAULT_TIMESTEP,
                   help="MuJoCo time step, s (default 0.00025)")
    p.add_argument("--seed", type=int, default=1, help="seed of the camera noise (default 1)")
    p.add_argument("--noise-mm", type=float, default=0.0,
                   help="camera noise sigma, mm (default 0)")
    p.add_argument("--ball-radius", type=float, default=P.BALL_RADIUS,
                   help="ball radius, m (default 0.0335)")
    p.add_argument("--horizon", type=float, default=P.HORIZON,
                   help="simulated time from the start of the motion, s (default 3)")
    p.add_argument("--no-shortcut", action="store_true",
                   help="integrate the flight to the floor even once nothing can touch the ball")
    args = p.parse_args(argv)
    if not (math.isfinite(args.noise_mm) and args.noise_mm >= 0.0):
        p.error("--noise-mm must be finite and >= 0")
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    keep_stdout_for_the_protocol()
    cfg = P.Config(
        segments=args.segments,
        cup_depth=args.cup_depth,
        timestep=args.timestep,
        ball_radius=args.ball_radius,
        horizon=args.horizon,
    )
    try:
        cfg.validate()
    except ValueError as e:
        log(e)
        return 2
    start = time.perf_counter()
    try:
        reality = Reality(cfg, shortcut=not args.no_shortcut)
    except ValueError as e:
        log(e)
        return 1
    log(
        f"model ready in {time.perf_counter() - start:.2f} s: f1 = {reality.omega[0] / (2 * math.pi):.4f} Hz, "
        f"tau_d = {reality.tau_d * 1000:.3f} ms, ball at rest {reality.rest_contacts} contacts"
    )
    try:
        h = hello(reality, args.noise_mm)
    except RuntimeError as e:
        log(e)
        return 1
    log(f"hello after {time.perf_counter() - start:.1f} s")
    write(h)
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            msg = json.loads(line)
        except json.JSONDecodeError as e:
            log(f"ignoring a line that is not JSON ({e})")
            continue
        if not isinstance(msg, dict):
            log("ignoring a line that is not a JSON object")
            continue
        if msg.get("shutdown") is True:
            return 0
        try:
            reply = answer(reality, msg, args.seed, args.noise_mm)
        except ValueError as e:
            reply = {"id": msg.get("id") if isinstance(msg.get("id"), int) else 0, "error": str(e)}
        write(reply)
    return 0


if __name__ == "__main__":
    sys.exit(main())
