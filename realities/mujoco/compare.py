#!/usr/bin/env python3
"""Throws the same commands on several protocol plants and prints their landings side by side.

    python3 realities/mujoco/compare.py \\
        --plant "MuJoCo=python3 realities/mujoco/gfi_mujoco_reality.py" \\
        --plant "stand-in=target/release/gfi-reality --noise-mm 0"

Each plant is started once (its hello read, its teachers kept), then every command is sent to
every plant as a trial of the plant protocol (docs/plant-protocol.md). The commands: ramps
v_k = f v_max (k + 1)/6 on both joints, every plant's teachers, forward-backward-forward
profiles (whips), the best monotone profile of thrower-flex's qualitative study, and random
forward-biased commands (uniform in [-0.25, 1] v_max, seeded), and with --commands the commands
of a JSON file (e.g. the "commands" of `gfi flex-convergence`'s results.json: the crude model's
teachers, best monotone throw, ceiling and learned throws; a command equal to one already in the
set is not thrown twice). Prints a Markdown table (mm), each command's class (monotone, whip,
wind-up, other: gfi's `puma::classify` with the minimum reversal 0.1 of the limit), the
statistics of every pair of plants over the commands both land (median and 90th percentile of
|Δ| in cm, Spearman's rank correlation) and the time each plant took per trial.

    python3 realities/mujoco/compare.py --ramps 0.3,0.4,0.45,0.5,0.55,0.6,0.75,0.9,1 \
        --commands target/flex-convergence/results.json \
        --plant "converged=target/release/gfi serve --plant flex --preset converged" \
        --plant "crude=target/release/gfi serve --plant flex --horizon 3" \
        --plant "stand-in=target/release/gfi-reality --noise-mm 0" \
        --plant "MuJoCo=/tmp/mjvenv/bin/python realities/mujoco/gfi_mujoco_reality.py" \
        --json target/agreement.json --markdown target/agreement.md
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


RAMPS = (0.3, 0.4, 0.5, 0.6, 0.75, 1.0)


def classify(action, min_reversal=0.1):
    """gfi's puma::classify: whip (some joint forward, back, forward), wind-up (some joint back
    first, then forward), monotone (both joints forward only, never slowing by more than the
    threshold), other."""
    def joint(v, r):
        pattern = []
        for x in v:
            m = 1 if x >= r else (-1 if x <= -r else 0)
            if m != 0 and (not pattern or pattern[-1] != m):
                pattern.append(m)
        if any(pattern[i:i + 3] == [1, -1, 1] for i in range(len(pattern) - 2)):
            return "whip"
        if pattern and pattern[0] == -1 and 1 in pattern:
            return "wind-up"
        prev = 0.0
        for x in v:
            if x <= -r or prev - x > r:
                return "other"
            prev = x
        return "monotone"

    classes = [joint(action[6 * j:6 * j + 6], min_reversal * V[j]) for j in range(2)]
    if "whip" in classes:
        return "whip"
    if "wind-up" in classes:
        return "wind-up"
    return "monotone" if all(c == "monotone" for c in classes) else "other"


def load_commands(path):
    """(label, action) pairs from a JSON file: a list of {"label", "action"} or an object with
    such a list under "commands"."""
    with open(path) as f:
        data = json.load(f)
    items = data["commands"] if isinstance(data, dict) else data
    return [(c["label"], [float(x) for x in c["action"]]) for c in items]


def commands(hellos, randoms, seed, ramps=RAMPS, extra=()):
    out = [(f"ramp {f:g}", ramp(f)) for f in ramps]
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
    for label, action in extra:
        if all(action != a for _, a in out):
            out.append((label, action))
    return out


def spearman(a, b):
    """Spearman's rank correlation (average ranks for ties)."""
    def ranks(x):
        x = np.asarray(x, dtype=float)
        order = np.argsort(x, kind="stable")
        r = np.empty(len(x))
        i = 0
        while i < len(x):
            j = i
            while j + 1 < len(x) and x[order[j + 1]] == x[order[i]]:
                j += 1
            r[order[i:j + 1]] = 0.5 * (i + j)
            i = j + 1
        return r
    if len(a) < 2:
        return float("nan")
    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


def pair_stats(rows, a, b, only=None):
    """Over the commands both plants land (and, with `only`, of that class): count, median and
    90th percentile of |a - b| (cm), rank correlation, and how many only one of them lands."""
    both = [(r[a], r[b]) for r in rows
            if r[a] is not None and r[b] is not None and (only is None or r["class"] == only)]
    one = sum(1 for r in rows if (r[a] is None) != (r[b] is None)
              and (only is None or r["class"] == only))
    if not both:
        return {"n": 0, "one_only": one}
    d = np.abs(np.array([x - y for x, y in both])) / 10.0
    return {
        "n": len(both),
        "one_only": one,
        "median_cm": float(np.median(d)),
        "p90_cm": float(np.percentile(d, 90)),
        "max_cm": float(d.max()),
        "rank_correlation": spearman([x for x, _ in both], [y for _, y in both]),
    }


def markdown(rows, names, seconds):
    lines = []
    head = "| command | class | effort | " + " | ".join(names)
    if len(names) >= 2:
        head += f" | {names[0]} − {names[-1]}"
    lines.append(head + " |")
    lines.append("|" + "---|" * (len(names) + 3 + (len(names) >= 2)))
    for row in rows:
        cells = ["error" if row[n] is None else f"{row[n]:.0f}" for n in names]
        eff = "–" if row["effort"] is None else f"{row['effort']:.1f}"
        line = f"| {row['command']} | {row['class']} | {eff} | " + " | ".join(cells)
        if len(names) >= 2:
            a, b = row[names[0]], row[names[-1]]
            line += " | " + ("–" if a is None or b is None else f"{a - b:+.0f}")
        lines.append(line + " |")
    lines.append("")
    lines.append("| pair | commands both land | only one lands | median abs Δ (cm) "
                 "| p90 abs Δ (cm) | max abs Δ (cm) | rank correlation |")
    lines.append("|---|---|---|---|---|---|---|")
    stats = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            st = pair_stats(rows, a, b)
            stats[f"{a} vs {b}"] = st
            if st["n"] == 0:
                lines.append(f"| {a} vs {b} | 0 | {st['one_only']} | – | – | – | – |")
                continue
            lines.append(f"| {a} vs {b} | {st['n']} | {st['one_only']} | {st['median_cm']:.1f} "
                         f"| {st['p90_cm']:.1f} | {st['max_cm']:.1f} "
                         f"| {st['rank_correlation']:.2f} |")
    if len(names) >= 2:
        a, b = names[0], names[-1]
        lines.append("")
        lines.append(f"{a} vs {b} by class of command:")
        lines.append("")
        lines.append("| class | commands both land | only one lands | median abs Δ (cm) "
                     "| p90 abs Δ (cm) | max abs Δ (cm) | rank correlation |")
        lines.append("|---|---|---|---|---|---|---|")
        for cls in ("monotone", "whip", "wind-up", "other"):
            st = pair_stats(rows, a, b, only=cls)
            stats[f"{a} vs {b}, {cls}"] = st
            if st["n"] == 0:
                lines.append(f"| {cls} | 0 | {st['one_only']} | – | – | – | – |")
                continue
            lines.append(f"| {cls} | {st['n']} | {st['one_only']} | {st['median_cm']:.1f} "
                         f"| {st['p90_cm']:.1f} | {st['max_cm']:.1f} "
                         f"| {st['rank_correlation']:.2f} |")
    lines.append("")
    for n in names:
        lines.append(f"- {n}: {1000 * seconds[n]:.0f} ms per trial")
    return "\n".join(lines) + "\n", stats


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
    p.add_argument("--ramps", default=",".join(f"{f:g}" for f in RAMPS),
                   help="ramp amplitudes, comma-separated fractions of the limits")
    p.add_argument("--commands", help="also throw the commands of this JSON file")
    p.add_argument("--json", help="also write the rows and statistics as JSON to this file")
    p.add_argument("--markdown", help="also write the table and statistics to this file")
    args = p.parse_args()
    ramps = [float(f) for f in args.ramps.split(",") if f]
    extra = load_commands(args.commands) if args.commands else []
    plants = {}
    for spec in args.plant:
        name, command = spec.split("=", 1)
        start = time.perf_counter()
        plants[name] = Plant(command)
        print(f"{name}: hello after {time.perf_counter() - start:.1f} s: "
              f"{plants[name].hello.get('name')}", file=sys.stderr)
    rows = []
    for label, action in commands({n: pl.hello for n, pl in plants.items()}, args.randoms,
                                  args.seed, ramps, extra):
        row = {"command": label, "class": classify(action), "action": action, "effort": None}
        for name, pl in plants.items():
            r = pl.throw(action)
            row[name] = r["result"][0] if "result" in r else None
            row[name + " error"] = r.get("error")
            if row["effort"] is None:
                row["effort"] = r.get("effort")
        rows.append(row)
    names = list(plants)
    seconds = {n: pl.seconds / max(1, pl.trials) for n, pl in plants.items()}
    text, stats = markdown(rows, names, seconds)
    print(text, end="")
    for name, pl in plants.items():
        print(f"{name}: {1000 * seconds[name]:.0f} ms per trial ({pl.trials} trials)",
              file=sys.stderr)
        pl.close()
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "statistics": stats,
                       "plants": {n: pl.hello.get("name") for n, pl in plants.items()},
                       "ms_per_trial": {n: 1000 * t for n, t in seconds.items()}}, f, indent=1)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
