"""States shared with the ``gfi`` tool, both ways, checked against the tool's own numbers."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import gfi
from conftest import REPO, seeded


def run(gfi_bin, *args):
    out = subprocess.run([gfi_bin, *args], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, (args, out.stdout, out.stderr)
    return out.stdout


def evaluate(gfi_bin, path):
    return json.loads(run(gfi_bin, "evaluate", "--state", str(path), "--json"))


def inspect(gfi_bin, path):
    lines = [json.loads(line) for line in run(gfi_bin, "inspect", "--state", str(path)).splitlines()]
    assert lines[0]["kind"] == "state"
    return lines[0], lines[1:]


def assert_table_is(learner, entries):
    t = learner.table()
    assert len(entries) == learner.iterations
    for i, e in enumerate(entries):
        assert e["index"] == i
        assert e["action"] == list(t["actions"][i])
        if e["result"] is None:
            assert np.all(np.isnan(t["results"][i])) and math.isinf(t["efforts"][i])
        else:
            assert e["result"] == list(t["results"][i]) and e["effort"] == t["efforts"][i]
        assert e["in_range"] == bool(t["in_range"][i])
        kebab = "".join("-" + c.lower() if c.isupper() else c for c in e["origin"]).lstrip("-")
        assert kebab == t["origins"][i]


def test_a_python_state_is_read_by_gfi_evaluate_and_inspect(tmp_path, gfi_bin, thrower):
    learner = seeded(seed=5)
    learner.learn(callable_thrower(thrower), 40)
    learner.ask()  # a pending proposal is part of the state
    path = tmp_path / "learner.gfi"
    learner.save(path)
    ev = evaluate(gfi_bin, path)
    assert (ev["task_dim"], ev["action_dim"], ev["iterations"]) == (1, 12, 43)
    assert ev["pending"] == 44
    assert ev["info"] == {"command": "python", "learner": "gfi", "task": None, "hello": None}
    # The tool's evaluation over its grid is the learner's, to the bit.
    assert ev["performance"] == learner.performance()
    assert ev["grid"] == [101]
    header, entries = inspect(gfi_bin, path)
    assert header["config"] == learner.config
    assert header["action_lower"] == list(learner.bounds[0])
    assert_table_is(learner, entries)


def test_a_python_state_with_several_pending_is_read_by_the_tool(tmp_path, gfi_bin, thrower):
    learner = seeded(seed=5)
    learner.learn(callable_thrower(thrower), 20, workers=4)
    batch = learner.ask(4)
    learner.tell(batch.ids[2], *thrower(batch.actions[2]))  # out of order: 24, 25, 27 pending
    path = tmp_path / "learner.gfi"
    learner.save(path)
    ev = evaluate(gfi_bin, path)
    assert (ev["iterations"], ev["pending"]) == (24, 24)  # the tool names the oldest
    assert ev["performance"] == learner.performance()
    _, entries = inspect(gfi_bin, path)
    assert_table_is(learner, entries)


def callable_thrower(thrower):
    """The thrower as a plain Python callable (no effort model for the learner)."""
    return lambda action: thrower(action)


@pytest.mark.parametrize("method", ["gfi", "gfi-paper", "gfi-paper-are", "moore", "rfi"])
def test_learning_on_the_native_thrower_is_gfi_run_to_the_bit(tmp_path, gfi_bin, method):
    run(gfi_bin, "run", "--task", "1d-2.5k", "--learner", method, "--seed", "3", "--trials", "60",
        "--out", str(tmp_path / "cli"))
    cli = gfi.Learner.load(tmp_path / "cli" / "learner.gfi")
    assert cli.method == method and cli.iterations == 60
    thrower = gfi.plants.RigidThrower()
    ours = seeded(method=method, seed=3)
    if method == "rfi":
        # gfi run samples random fill-in from a box of its own (Table 2's); take the tool's.
        ours = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), method="rfi",
                           seed=3, sampling=cli.config["method"]["Rfi"]["sampling"])
        teacher = thrower.teacher_actions()
        ours.seed(teacher, *thrower.evaluate(teacher))
    assert ours.config == cli.config
    ours.learn(thrower, 57)
    for key, column in cli.table().items():
        assert np.array_equal(ours.table()[key], column, equal_nan=key != "origins"), key
    assert ours.performance() == evaluate(gfi_bin, tmp_path / "cli" / "learner.gfi")["performance"]


def test_a_gfi_run_state_goes_on_in_python_as_gfi_resume_goes_on(tmp_path, gfi_bin, thrower):
    state = tmp_path / "cli" / "learner.gfi"
    run(gfi_bin, "run", "--task", "1d-2.5k", "--seed", "2", "--trials", "50", "--out",
        str(tmp_path / "cli"))
    header, entries = inspect(gfi_bin, state)
    learner = gfi.Learner.load(state)
    assert learner.method == "gfi" and json.loads(learner.metadata)["task"] == "1d-2.5k"
    assert learner.performance() == evaluate(gfi_bin, state)["performance"]
    assert_table_is(learner, entries)
    # The thrower binding gives every stored outcome, to the bit.
    results, efforts = thrower.evaluate(learner.table()["actions"])
    assert np.array_equal(results, learner.table()["results"])
    assert np.array_equal(efforts, learner.table()["efforts"])
    # 50 more trials in Python are the tool's 50 more, metadata and all.
    learner.learn(thrower, 50)
    run(gfi_bin, "resume", "--state", str(state), "--trials", "100")
    assert learner.to_bytes() == state.read_bytes()
    # And a state Python went on with is resumed by the tool.
    learner.save(tmp_path / "py.gfi")
    run(gfi_bin, "resume", "--state", str(tmp_path / "py.gfi"), "--trials", "120")
    learner.learn(thrower, 20)
    assert learner.to_bytes() == (tmp_path / "py.gfi").read_bytes()


def test_a_gfi_plant_state_goes_on_in_python_and_back(tmp_path, gfi_bin):
    toy = REPO / "examples" / "plant-protocol" / "toy_plant.py"
    out = tmp_path / "toy"
    args = ["plant", "--command", sys.executable, "--arg", str(toy), "--out", str(out)]
    run(gfi_bin, *args, "--trials", "30")
    state = out / "learner.gfi"
    learner = gfi.Learner.load(state)
    info = json.loads(learner.metadata)
    assert (learner.task_dim, learner.action_dim, learner.method) == (1, 4, "gfi")
    assert info["command"] == "plant" and info["hello"]["name"] == "toy thrower"
    assert learner.performance() == evaluate(gfi_bin, state)["performance"]
    _, entries = inspect(gfi_bin, state)
    assert_table_is(learner, entries)

    # Ten trials in Python through ask/tell with the toy's own map, then the tool goes on.
    sys.path.insert(0, str(toy.parent))
    try:
        import toy_plant
    finally:
        sys.path.pop(0)
    for _ in range(10):
        batch = learner.ask()
        distance, effort = toy_plant.throw(list(batch.actions[0]))
        learner.tell(batch.ids, [distance], [effort])
    learner.save(state)
    run(gfi_bin, *args, "--trials", "45")
    back = gfi.Learner.load(state)
    assert back.iterations == 45
    assert back.table()["actions"][:40].tolist() == learner.table()["actions"].tolist()
    # The tool's 5 trials are what Python's learner proposes blind, as the tool does.
    for _ in range(5):
        batch = learner.ask()
        distance, effort = toy_plant.throw(list(batch.actions[0]))
        learner.tell(batch.ids, [distance], [effort])
    assert learner.to_bytes() == back.to_bytes()


def test_a_python_state_of_the_toy_shape_is_resumed_by_gfi_plant(tmp_path, gfi_bin):
    """A state written from Python, with its own metadata, is learned on by ``gfi plant``."""
    toy = REPO / "examples" / "plant-protocol" / "toy_plant.py"
    sys.path.insert(0, str(toy.parent))
    try:
        import toy_plant
    finally:
        sys.path.pop(0)
    hello = toy_plant.HELLO
    learner = gfi.Learner(bounds=(hello["action_lower"], hello["action_upper"]),
                          region=(hello["goal_lower"], hello["goal_upper"]), seed=1)
    seeds = np.array(hello["seeds"])
    outcomes = [toy_plant.throw(list(s)) for s in seeds]
    learner.seed(seeds, [[d] for d, _ in outcomes], [e for _, e in outcomes])
    learner.learn(lambda a: ([toy_plant.throw(list(a))[0]], toy_plant.throw(list(a))[1]), 7)
    out = tmp_path / "toy"
    out.mkdir()
    learner.save(out / "learner.gfi")
    run(gfi_bin, "plant", "--command", sys.executable, "--arg", str(toy), "--out", str(out),
        "--trials", "20", "--accept-new-plant")
    back = gfi.Learner.load(out / "learner.gfi")
    assert back.iterations == 20
    assert back.table()["actions"][:10].tolist() == learner.table()["actions"].tolist()
