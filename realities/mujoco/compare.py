#!/usr/bin/env python3
"""Throws the same commands on several protocol plants and prints their landings side by side.

    python3 realities/mujoco/compare.py \\
        --plant "MuJoCo=python3 realities/mujoco/gfi_mujoco_reality.py" \\
        --plant "stand-in=target/release/gfi-reality --noise-mm 0"

Each plant is started once (its hello read, its teachers kept), then every command is sent to
every plant as a trial of the plant protocol (docs/plant-protocol.md). The commands: ramps
v_k = f v_max (k + 1)/6 on both joints, every plant's teachers, forward-backward-forward
profiles (whips), the best monotone profile of thrower-flex's qualitative study, and random
forward-biased commands (uniform in [-0.25, 1] v_max, seeded). Prints a Markdown table (mm) and
the time each plant took per trial.
"""

import argparse
import json
import shlex
import subprocess
import sys
import time

import numpy as np

V = (0.8726646259971648, 1.1344640137963142)  # the velocity limits of joints 3 and 5


def ramp(f):
    return [f * V[i // 6] * ((i % 6) + 1) / 6.0 for i in range(12)]


def profile(p3, p5):
    return [p3[i] * V[0] for i in range(6)] + [p5[i] * V[1] for i in range(6)]


def commands(hellos, randoms, seed):
    out = [(f"ramp {f:g}", ramp(f)) for f in (0.3, 0.4, 0.5, 0.6, 0.75, 1.0)]
    for name, h in hellos.items():
        for target, s in zip((143, 153, 164), h.get("seeds", [])):
            out.append((f"{name} teacher {target} cm", s))
    out += [
        ("monotone: j3 1.0, j5 0.6", profile([1.0] * 6, [0.6] * 6)),
        ("whip 0.4/-1/1", profile([0.4, -1, 1, 1, 1, 1], [0.4, -1, 1, 1, 1, 1])),
        ("whip (fixture)", profile([0.4, -1, 1, 1, 1, 1], [0.4, -1, 1, 1, 0.6, 0.3])),
        ("wind-up -0.5/1", profile([-0.5, -0.5, 0.2, 1, 1, 0.8], [-0.3, -0.2, 0.6, 0.9, 0.4, 0.1])),
        ("mixed (fixture)", profile([-0.3, 0.7, -0.2, 0.9, 0.1, -0.5],
                                    [0.25, -0.6, 0.8, -0.1, 0.55, 0.2])),
    ]
    rng = np.random.default_rng(seed)
    for i in range(randoms):
        u = rng.uniform(-0.25, 1.0, 12)
        out.append((f"random {i}", [float(u[k]) * V[k // 6] for k in range(12)]))
    return out


class Plant:
    def __init__(self, command):
        self.proc = subprocess.Popen(
            shlex.split(command), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        self.hello = json.loads(self.proc.stdout.readline())
        self.next_id = 0
        self.seconds = 0.0
        self.trials = 0

    def throw(self, action):
        start = time.perf_counter()
        self.proc.stdin.write(json.dumps({"id": self.next_id, "action": action}) + "\n")
        self.proc.stdin.flush()
        reply = json.loads(self.proc.stdout.readline())
        assert reply["id"] == self.next_id
        self.next_id += 1
        self.seconds += time.perf_counter() - start
        self.trials += 1
        return reply

    def close(self):
        self.proc.stdin.write(json.dumps({"shutdown": True}) + "\n")
        self.proc.stdin.close()
        return self.proc.wait(timeout=300)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--plant", action="append", required=True, help="NAME=COMMAND")
    p.add_argument("--randoms", type=int, default=6)
    p.add_argument("--seed", type=int, default=1994)
    p.add_argument("--json", help="also write the table as JSON to this file")
    args = p.parse_args()
    plants = {}
    for spec in args.plant:
        name, command = spec.split("=", 1)
        start = time.perf_counter()
        plants[name] = Plant(command)
        print(f"{name}: hello after {time.perf_counter() - start:.1f} s: "
              f"{plants[name].hello.get('name')}", file=sys.stderr)
    rows = []
    for label, action in commands({n: pl.hello for n, pl in plants.items()}, args.randoms,
                                  args.seed):
        row = {"command": label, "action": action}
        for name, pl in plants.items():
            r = pl.throw(action)
            row[name] = r["result"][0] if "result" in r else None
            row[name + " error"] = r.get("error")
            row["effort"] = r.get("effort", row.get("effort"))
        rows.append(row)
    names = list(plants)
    head = "| command | effort | " + " | ".join(names)
    if len(names) == 2:
        head += f" | {names[0]} − {names[1]}"
    print(head + " |")
    print("|" + "---|" * (len(names) + 2 + (len(names) == 2)))
    for row in rows:
        cells = []
        for n in names:
            cells.append("error" if row[n] is None else f"{row[n]:.0f}")
        line = f"| {row['command']} | {row['effort']:.1f} | " + " | ".join(cells)
        if len(names) == 2:
            a, b = row[names[0]], row[names[1]]
            line += " | " + ("–" if a is None or b is None else f"{a - b:+.0f}")
        print(line + " |")
    for name, pl in plants.items():
        print(f"{name}: {1000 * pl.seconds / max(1, pl.trials):.0f} ms per trial "
              f"({pl.trials} trials)", file=sys.stderr)
        pl.close()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
