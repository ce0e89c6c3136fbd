"""Wall-clock speedup of learn(plant, trials, workers=k) with a plant that sleeps a fixed time
a trial (a stand-in for a simulator in another process or a robot: the GIL is free while it
waits). Not a test: the numbers depend on the machine.

    python python/examples/workers_speedup.py [trials] [sleep_ms] [repeats]
"""

import statistics
import sys
import time

import gfi


def main():
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    sleep = (float(sys.argv[2]) if len(sys.argv) > 2 else 50.0) / 1000.0
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    thrower = gfi.plants.RigidThrower()

    def plant(action):
        time.sleep(sleep)
        return thrower(action)

    print(f"{trials} trials, a plant sleeping {sleep * 1000:.0f} ms a trial, "
          f"median of {repeats} runs")
    print("| k | wall (s) | trials/s | speedup | speedup / k |")
    print("|---|---|---|---|---|")
    base = None
    for k in (1, 2, 4, 8, 16):
        walls = []
        for _ in range(repeats):
            learner = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), seed=1)
            teacher = thrower.teacher_actions()
            learner.seed(teacher, *thrower.evaluate(teacher))
            start = time.perf_counter()
            learner.learn(plant, trials, workers=k)
            walls.append(time.perf_counter() - start)
            assert learner.iterations == trials + 3 and learner.pending is None
        wall = statistics.median(walls)
        base = base or wall
        print(f"| {k} | {wall:.2f} | {trials / wall:.1f} | {base / wall:.2f} | "
              f"{base / wall / k:.2f} |")


if __name__ == "__main__":
    main()
