"""The API on the rigid 1-d thrower and on a plant with a known optimum."""

import math
import pickle

import numpy as np
import pytest

import gfi
from conftest import seeded, sum_plant


def test_ask_tell_on_the_thrower(thrower, learner):
    assert (learner.task_dim, learner.action_dim, learner.iterations) == (1, 12, 3)
    for _ in range(30):
        batch = learner.ask()
        assert len(batch) == 1
        assert batch.ids.dtype == np.int64 and batch.ids.shape == (1,)
        assert batch.actions.shape == (1, 12) and batch.goals.shape == (1, 1)
        assert batch.ids[0] == learner.iterations + 1
        assert 0.0 <= batch.goals[0, 0] <= 2500.0
        assert batch.origins[0] in ("local-modification", "combination", "local-linear")
        lower, upper = thrower.bounds
        assert np.all(batch.actions >= lower) and np.all(batch.actions <= upper)
        result, effort = thrower(batch.actions[0])
        learner.tell(batch.ids, result[None, :], [effort])
    assert learner.iterations == 33
    assert learner.pending is None
    # A 1-d task takes a vector of results, and a scalar id.
    batch = learner.ask()
    result, effort = thrower(batch.actions[0])
    learner.tell(int(batch.ids[0]), result, effort)
    assert learner.iterations == 34


def test_a_batch_is_read_only_and_asking_again_adds_a_proposal(learner):
    batch = learner.ask()
    with pytest.raises(ValueError):
        batch.actions[0, 0] = 0.0
    with pytest.raises(ValueError):
        batch.sources[0] = 0
    again = learner.ask()
    assert again.ids[0] == batch.ids[0] + 1
    assert not np.array_equal(again.actions, batch.actions)
    assert learner.pending is not None and learner.pending.ids.tolist() == [4, 5]
    assert np.array_equal(learner.pending.actions[0], batch.actions[0])
    learner.tell_failure(again.ids, "the camera lost the ball")
    learner.tell_failure(batch.ids, "the camera lost the ball")
    assert learner.pending is None
    table = learner.table()
    assert math.isnan(table["results"][-1, 0]) and math.isinf(table["efforts"][-1])


def test_the_table_as_numpy_arrays(learner, thrower):
    learner.learn(thrower, 10)
    t = learner.table()
    assert set(t) == {"actions", "results", "efforts", "origins", "iterations", "in_range", "goodness"}
    assert t["actions"].shape == (13, 12) and t["actions"].dtype == np.float64
    assert t["results"].shape == (13, 1)
    assert t["efforts"].shape == (13,)
    assert list(t["origins"][:3]) == ["seed"] * 3
    assert list(t["iterations"]) == list(range(1, 14))
    assert t["in_range"].dtype == np.bool_
    # Every stored outcome is the thrower's for the stored action.
    results, efforts = thrower.evaluate(t["actions"])
    assert np.array_equal(results, t["results"]) and np.array_equal(efforts, t["efforts"])


def test_lookup_and_performance(learner, thrower):
    learner.learn(thrower, 100)
    goals = np.linspace(100.0, 2400.0, 24)
    for rule in ("best", "bracketing"):
        actions = learner.lookup(goals, rule=rule)
        assert actions.shape == (24, 12)
        landed, _ = thrower.evaluate(actions)
        # Learned in 103 trials: every goal is reached within 10 cm.
        assert np.max(np.abs(landed[:, 0] - goals)) < 100.0, (rule, landed[:, 0] - goals)
    # The best-entry lookup's miss is the table's: performance says the same.
    p = learner.performance(goals)
    best = learner.lookup(goals)
    landed, efforts = thrower.evaluate(best)
    assert p["error"] == pytest.approx(np.mean(np.abs(landed[:, 0] - goals)), rel=1e-12)
    assert p["effort"] == pytest.approx(np.mean(efforts), rel=1e-12)
    assert p["penalty"] == pytest.approx(p["error"] + p["effort"], rel=1e-12)
    # One goal as a scalar, a list or a 2-d array.
    assert np.array_equal(learner.lookup(500.0), learner.lookup([[500.0]]))
    assert set(learner.performance()) == {"penalty", "error", "effort"}


def test_learning_reaches_the_known_optimum_of_a_redundant_plant():
    # result = sum(a), effort = sum(a²): the least effort for goal g is g²/3 at a = g/3 (1, 1, 1).
    learner = gfi.Learner(bounds=([-10.0] * 3, [10.0] * 3), region=([0.0], [10.0]), seed=7,
                          error_weight=100.0)
    seeds = np.array([[1.0, 0.0, 0.0], [2.0, 1.0, 0.0]])
    learner.seed(seeds, seeds.sum(axis=1), (seeds ** 2).sum(axis=1))
    learner.learn(sum_plant, 300)
    goals = np.linspace(1.0, 9.0, 9)
    actions = learner.lookup(goals)
    assert np.max(np.abs(actions.sum(axis=1) - goals)) < 0.3
    # The least effort for the result reached, s = sum(a), is s²/3 (Cauchy-Schwarz).
    optimum, effort = actions.sum(axis=1) ** 2 / 3.0, (actions ** 2).sum(axis=1)
    # Blind (no effort model) and in 302 trials: within 20 % of the least effort over the goals.
    assert np.all(effort >= optimum - 1e-9) and np.all(effort < 2.0 * optimum + 1.0)
    assert effort.sum() < 1.2 * optimum.sum(), effort / optimum


def test_a_plant_failure_is_stored_and_learning_goes_on(learner, thrower):
    calls = []

    def flaky(action):
        calls.append(1)
        if len(calls) % 3 == 0:
            raise gfi.PlantFailure("the ball hit the ceiling")
        return thrower(action)

    learner.learn(flaky, 9)
    t = learner.table()
    failed = np.isinf(t["efforts"])
    assert learner.iterations == 12 and failed.sum() == 3
    assert np.all(np.isnan(t["results"][failed]))


def test_every_method_learns(thrower):
    for method in gfi.METHODS:
        learner = seeded(method=method)
        learner.learn(thrower, 20)
        assert learner.iterations == 23 and learner.method == method
        p = learner.performance()
        assert math.isfinite(p["penalty"])


def test_random_fill_in_needs_no_seeds(thrower):
    learner = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), method="rfi")
    batch = learner.ask()
    assert batch.origins == ["random"] and np.isnan(batch.goals[0, 0])
    learner.learn(thrower, 5)
    assert learner.iterations == 5


def test_configuration_keywords_are_merged_into_the_defaults(thrower):
    learner = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), local_candidates=3,
                          screen={"tol": 0.01}, goodness_k=7, error_weight=2.0,
                          goal={"RangeExpansion": {"axis": 0, "step_fraction": 0.1}})
    c = learner.config["method"]["Gfi"]
    assert c["local_candidates"] == 3
    assert c["screen"]["tol"] == 0.01 and c["screen"]["units"] == "Relative"
    assert learner.config["goodness_k"] == 7
    assert learner.config["penalty"] == {"error_weight": 2.0, "effort_weight": 1.0}
    assert learner.config["goal"] == {"RangeExpansion": {"axis": 0, "step_fraction": 0.1}}
    paper = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), method="gfi-paper")
    assert paper.config["method"]["Gfi"]["local_linear"] is None
    # numpy values are plain numbers to the configuration.
    gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), local_candidates=np.int64(4))


def test_every_shape_from_1x1_to_3x64():
    for n in range(1, gfi.MAX_TASK_DIM + 1):
        for m in range(1, gfi.MAX_ACTION_DIM + 1):
            learner = gfi.Learner(bounds=(np.zeros(m), np.ones(m)), region=(np.zeros(n), np.ones(n)),
                                  method="rfi", seed=n * 100 + m)
            assert (learner.task_dim, learner.action_dim) == (n, m)
            batch = learner.ask()
            assert batch.actions.shape == (1, m)
            learner.tell(batch.ids, np.full((1, n), 0.5), [1.0])
            back = gfi.Learner.from_bytes(learner.to_bytes())
            assert (back.task_dim, back.action_dim, back.iterations) == (n, m, 1)
            assert np.array_equal(back.table()["actions"], learner.table()["actions"])


def test_a_guided_learner_in_64_dimensions_learns():
    m = 64
    learner = gfi.Learner(bounds=(-np.ones(m), np.ones(m)), region=([0.0], [10.0]), seed=3,
                          error_weight=10.0)
    rng = np.random.default_rng(0)
    seeds = rng.uniform(0.0, 0.3, (4, m))
    learner.seed(seeds, seeds.sum(axis=1), (seeds ** 2).sum(axis=1))
    learner.learn(sum_plant, 60)
    assert learner.iterations == 64
    assert learner.performance()["error"] < learner.performance()["penalty"]


def test_pickling_round_trips_the_state(learner, thrower):
    learner.learn(thrower, 5)
    learner.ask()
    back = pickle.loads(pickle.dumps(learner))
    assert back.to_bytes() == learner.to_bytes()
    assert back.pending.ids[0] == learner.pending.ids[0]


def test_save_and_load(tmp_path, learner, thrower):
    learner.learn(thrower, 5)
    path = tmp_path / "learner.gfi"
    learner.save(path)
    assert gfi.Learner.load(str(path)).to_bytes() == learner.to_bytes()
    assert not [p for p in tmp_path.iterdir() if p.name != "learner.gfi"]


def test_repr_and_properties(learner, thrower):
    assert repr(learner) == (
        'Learner(method="gfi", task_dim=1, action_dim=12, iterations=3, successes=3)'
    )
    lower, upper = learner.bounds
    assert np.array_equal(lower, thrower.bounds[0]) and np.array_equal(upper, thrower.bounds[1])
    assert [list(x) for x in learner.region] == [[0.0], [2500.0]]
    assert repr(thrower) == "RigidThrower(dim=1, v_max=6, step_time=0.2, gravity=9.81)"
    assert "Batch(ids=[4]" in repr(learner.ask())


def test_a_plant_may_change_its_copy_of_the_action(learner, thrower):
    def scribbling(action):
        outcome = thrower(action)
        action[:] = 0.0
        return outcome

    learner.learn(scribbling, 5)
    t = learner.table()
    assert not np.any(np.all(t["actions"] == 0.0, axis=1))
    results, efforts = thrower.evaluate(t["actions"])
    assert np.array_equal(results, t["results"]) and np.array_equal(efforts, t["efforts"])
