#!/usr/bin/env python3
"""Measurements of the MuJoCo reality for its README (one core, in process, no protocol):

- the time per throw at 16 segments over the comparison commands of compare.py;
- the teachers: the ramp amplitudes that land at 143, 153 and 164 cm, and their landings;
- the landings of a few commands against the number of segments and the cup's depth.

    python3 realities/mujoco/bench.py [--quick]
"""

import argparse
import importlib.util
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from gfi_mujoco import params as P  # noqa: E402
from gfi_mujoco import puma  # noqa: E402
from gfi_mujoco.sim import Reality, ThrowError  # noqa: E402

import gfi_mujoco_reality as plant  # noqa: E402

spec = importlib.util.spec_from_file_location("compare", os.path.join(HERE, "compare.py"))
compare = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare)


def landing(reality, action):
    try:
        return f"{reality.throw(action)['landing_mm']:.0f}"
    except (ThrowError, puma.LimitError):
        return "error"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="only the timing and the teachers")
    args = p.parse_args()
    t0 = time.perf_counter()
    reality = Reality(P.Config(timestep=plant.DEFAULT_TIMESTEP))
    print(f"set-up (modes, settling): {time.perf_counter() - t0:.2f} s")
    cmds = compare.commands({}, 6, 1994)
    times, steps = [], []
    for _ in range(2):
        for _, a in cmds:
            start = time.perf_counter()
            try:
                r = reality.throw(a)
                steps.append(r["steps"])
            except ThrowError:
                pass
            times.append(time.perf_counter() - start)
    dt_step = sum(times) / max(1, sum(steps))
    print(
        f"time per throw, 16 segments, dt 0.25 ms, {len(times)} throws: median "
        f"{1000 * statistics.median(times):.0f} ms, mean {1000 * statistics.mean(times):.0f} ms, "
        f"min {1000 * min(times):.0f} ms, max {1000 * max(times):.0f} ms; "
        f"{statistics.mean(steps):.0f} steps a throw, {1e6 * dt_step:.1f} us a step"
    )
    cache = {}
    for target in P.TEACHER_TARGETS:
        f, x = plant.teacher(reality, target, cache)
        print(f"teacher {target:.0f} mm: amplitude {f:.6f}, lands at {x:.2f} mm")
    print(f"teachers found with {len(cache)} throws")
    if args.quick:
        return
    probe = [
        ("ramp 0.45", puma.ramp(0.45)),
        ("ramp 0.6", puma.ramp(0.6)),
        ("ramp 0.75", puma.ramp(0.75)),
        ("ramp 1", puma.ramp(1.0)),
        ("monotone j3 1.0, j5 0.6", compare.profile([1.0] * 6, [0.6] * 6)),
    ]
    print("\n| segments | " + " | ".join(n for n, _ in probe) + " | ms a throw |")
    print("|---" * (len(probe) + 2) + "|")
    for n in (8, 12, 16, 24, 32):
        r = Reality(P.Config(segments=n, timestep=plant.DEFAULT_TIMESTEP))
        start = time.perf_counter()
        cells = [landing(r, a) for _, a in probe]
        ms = 1000 * (time.perf_counter() - start) / len(probe)
        print(f"| {n} | " + " | ".join(cells) + f" | {ms:.0f} |")
    print("\n| cup depth (cm) | " + " | ".join(n for n, _ in probe) + " |")
    print("|---" * (len(probe) + 1) + "|")
    for depth in (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04):
        try:
            r = Reality(P.Config(cup_depth=depth, timestep=plant.DEFAULT_TIMESTEP))
        except ValueError:
            print(f"| {100 * depth:g} | " + " | ".join("cannot hold the ball" for _ in probe) + " |")
            continue
        print(f"| {100 * depth:g} | " + " | ".join(landing(r, a) for _, a in probe) + " |")
    print(f"\nbench total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
