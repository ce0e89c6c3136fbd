"""Bad input: a clear exception of gfi's hierarchy, and the learner's state unchanged."""

import contextlib

import numpy as np
import pytest

import gfi
from conftest import seeded


@contextlib.contextmanager
def unchanged(learner, exception, *words):
    """Expects `exception` with every word in its message, and the learner's bytes as before."""
    before = learner.to_bytes()
    with pytest.raises(exception) as info:
        yield
    message = str(info.value)
    for w in words:
        assert w in message, (w, message)
    assert learner.to_bytes() == before


def test_the_hierarchy():
    for e in (gfi.ConfigError, gfi.OutcomeError, gfi.ProposalError, gfi.StateError,
              gfi.EmptyTableError, gfi.PlantFailure):
        assert issubclass(e, gfi.GfiError)
    assert issubclass(gfi.ConfigError, ValueError) and issubclass(gfi.OutcomeError, ValueError)


def test_bounds_and_regions(thrower):
    with pytest.raises(gfi.ConfigError, match=r"action bound 1: lower 2 exceeds upper 1"):
        gfi.Learner(bounds=([0.0, 2.0], [1.0, 1.0]), region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="region lower = 5"):
        gfi.Learner(bounds=([0.0], [1.0]), region=([5.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="65 action components"):
        gfi.Learner(bounds=(np.zeros(65), np.ones(65)), region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="4 result components"):
        gfi.Learner(bounds=([0.0], [1.0]), region=(np.zeros(4), np.ones(4)))
    with pytest.raises(gfi.ConfigError, match="action dimension"):
        gfi.Learner(bounds=([], []), region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="upper action bounds: expected 2, got 1"):
        gfi.Learner(bounds=([0.0, 0.0], [1.0]), region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="non-finite lower action bound: component 0 = NaN"):
        gfi.Learner(bounds=([np.nan], [1.0]), region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="expected a pair"):
        gfi.Learner(bounds=[0.0, 1.0, 2.0], region=([0.0], [1.0]))
    with pytest.raises(gfi.ConfigError, match="not an array of numbers"):
        gfi.Learner(bounds=(["a"], ["b"]), region=([0.0], [1.0]))


def test_configuration(thrower):
    b, r = thrower.bounds, ([0.0], [2500.0])
    with pytest.raises(gfi.ConfigError, match='unknown method "gfj"'):
        gfi.Learner(bounds=b, region=r, method="gfj")
    with pytest.raises(gfi.ConfigError, match="unknown field `local_candidate`"):
        gfi.Learner(bounds=b, region=r, local_candidate=3)
    with pytest.raises(gfi.ConfigError, match="invalid error_weight = -1"):
        gfi.Learner(bounds=b, region=r, error_weight=-1.0)
    with pytest.raises(gfi.ConfigError, match="invalid goodness_k = 0"):
        gfi.Learner(bounds=b, region=r, goodness_k=0)
    with pytest.raises(gfi.ConfigError, match="seed = -1"):
        gfi.Learner(bounds=b, region=r, seed=-1)
    with pytest.raises(gfi.ConfigError, match="configuration keywords"):
        gfi.Learner(bounds=b, region=r, max_lambda=float("nan"))
    with pytest.raises(gfi.ConfigError, match="invalid type"):
        gfi.Learner(bounds=b, region=r, local_candidates="many")


def test_ask(learner):
    with unchanged(learner, gfi.ConfigError, "k = 0", ">= 1"):
        learner.ask(0)
    with unchanged(learner, gfi.ConfigError, "k = -3"):
        learner.ask(-3)
    with unchanged(learner, gfi.ConfigError, "pending proposals of 4097 is too large",
                   "at most 4096"):
        learner.ask(gfi.MAX_PENDING + 1)
    with unchanged(learner, gfi.ConfigError, "of 9223372036854775808 is too large"):
        learner.ask(2 ** 63)
    empty = gfi.Learner(bounds=([0.0], [1.0]), region=([0.0], [1.0]))
    with unchanged(empty, gfi.EmptyTableError, "no successful entry", "seed()"):
        empty.ask()


def test_tell_refuses_bad_shapes_and_values(learner):
    batch = learner.ask()
    ids = batch.ids
    with unchanged(learner, gfi.ConfigError, "results: expected shape (1, 1), got shape (1, 2)"):
        learner.tell(ids, [[1.0, 2.0]], [1.0])
    with unchanged(learner, gfi.ConfigError, "efforts: expected shape (1,), got shape (2,)"):
        learner.tell(ids, [[1.0]], [1.0, 2.0])
    with unchanged(learner, gfi.ConfigError, "results: expected shape (1, 1), got shape (2,)"):
        learner.tell(ids, [1.0, 2.0], [1.0])
    with unchanged(learner, gfi.OutcomeError, "results[0, 0] = NaN"):
        learner.tell(ids, [[np.nan]], [1.0])
    with unchanged(learner, gfi.OutcomeError, "results[0, 0] = inf"):
        learner.tell(ids, [[np.inf]], [1.0])
    with unchanged(learner, gfi.OutcomeError, "efforts[0] = -0.5", ">= 0"):
        learner.tell(ids, [[1.0]], [-0.5])
    with unchanged(learner, gfi.OutcomeError, "efforts[0] = inf"):
        learner.tell(ids, [[1.0]], [np.inf])
    with unchanged(learner, gfi.ConfigError, "ids: expected integers, got 1.5"):
        learner.tell([1.5], [[1.0]], [1.0])
    with unchanged(learner, gfi.ConfigError, "ids: expected integers, got 'x'"):
        learner.tell("x", [[1.0]], [1.0])
    with unchanged(learner, gfi.ConfigError, "ids: empty"):
        learner.tell([], np.zeros((0, 1)), [])
    # Still pending, and accepted once right.
    learner.tell(ids, [[1000.0]], [30.0])


def test_tell_refuses_ids_not_pending(learner, thrower):
    with unchanged(learner, gfi.ProposalError, "no proposal 4 is pending", "ask()"):
        learner.tell([4], [[1.0]], [1.0])
    batch = learner.ask()
    assert batch.ids[0] == 4
    with unchanged(learner, gfi.ProposalError, "no proposal 9", "pending: 4"):
        learner.tell([9], [[1.0]], [1.0])
    with unchanged(learner, gfi.ProposalError, "no proposal 0"):
        learner.tell([0], [[1.0]], [1.0])
    with unchanged(learner, gfi.ProposalError, "no proposal -2"):
        learner.tell([-2], [[1.0]], [1.0])
    with unchanged(learner, gfi.ProposalError, "proposal 2 was already told"):
        learner.tell([2], [[1.0]], [1.0])
    with unchanged(learner, gfi.ProposalError, "id 4 is given twice"):
        learner.tell([4, 4], [[1.0], [1.0]], [1.0, 1.0])
    r, e = thrower(batch.actions[0])
    learner.tell(batch.ids, [r], [e])
    with unchanged(learner, gfi.ProposalError, "proposal 4 was already told"):
        learner.tell(batch.ids, [r], [e])
    with unchanged(learner, gfi.ProposalError, "proposal 4 was already told"):
        learner.tell_failure(batch.ids)


def test_tell_failure_checks_its_reasons(learner):
    batch = learner.ask()
    with unchanged(learner, gfi.ConfigError, "reasons: 2 given for 1 ids"):
        learner.tell_failure(batch.ids, ["a", "b"])
    with unchanged(learner, gfi.ConfigError, "reasons: expected a text"):
        learner.tell_failure(batch.ids, 3)
    learner.tell_failure(batch.ids, ["dropped"])


def test_seed(learner, thrower):
    teacher = thrower.teacher_actions()
    results, efforts = thrower.evaluate(teacher)
    outside = teacher.copy()
    outside[1, 3] = 7.0
    with unchanged(learner, gfi.ConfigError, "actions[1]", "component 3 = 7 outside its bounds [-6, 6]"):
        learner.seed(outside, results, efforts)
    nan = teacher.copy()
    nan[2, 0] = np.nan
    with unchanged(learner, gfi.ConfigError, "actions[2]", "non-finite action: component 0 = NaN"):
        learner.seed(nan, results, efforts)
    with unchanged(learner, gfi.ConfigError, "actions: expected shape (3, 12), got shape (3, 11)"):
        learner.seed(teacher[:, :11], results, efforts)
    with unchanged(learner, gfi.ConfigError, "results: expected shape (3, 1), got shape (2, 1)"):
        learner.seed(teacher, results[:2], efforts)
    with unchanged(learner, gfi.OutcomeError, "efforts[1] = -1"):
        learner.seed(teacher, results, [1.0, -1.0, 1.0])
    with unchanged(learner, gfi.ConfigError, "efforts: empty"):
        learner.seed(np.zeros((0, 12)), np.zeros((0, 1)), [])
    learner.ask()
    with unchanged(learner, gfi.ProposalError, "proposal 4 is pending"):
        learner.seed(teacher, results, efforts)


def test_a_plant_that_raises_or_returns_garbage_leaves_no_trace(learner, thrower):
    learner.learn(thrower, 3)

    class Boom(Exception):
        pass

    def raising(action):
        raise Boom("the robot's driver crashed")

    with unchanged(learner, Boom, "driver crashed"):
        learner.learn(raising, 5)

    garbage = {
        "None": lambda a: None,
        "a text": lambda a: "far",
        "a triple": lambda a: (1.0, 2.0, 3.0),
        "a result of 2": lambda a: ([1.0, 2.0], 1.0),
        "a NaN result": lambda a: ([np.nan], 1.0),
        "an infinite effort": lambda a: ([1.0], np.inf),
        "a negative effort": lambda a: ([1.0], -1.0),
        "a text effort": lambda a: ([1.0], "cheap"),
    }
    for what, plant in garbage.items():
        with unchanged(learner, gfi.OutcomeError, "the plant returned", "proposal 7"):
            learner.learn(plant, 2)

    # A plant that fails later: the trials before it are kept, the failing one leaves no trace.
    calls = []

    def late(action):
        calls.append(1)
        if len(calls) == 3:
            raise Boom("third")
        return thrower(action)

    reference = gfi.Learner.from_bytes(learner.to_bytes())
    reference.learn(lambda action: thrower(action), 2)  # blind, as `late` is
    with pytest.raises(Boom):
        learner.learn(late, 5)
    assert learner.to_bytes() == reference.to_bytes()
    # A proposal pending before learn() is kept pending when the plant raises.
    learner.ask()
    with unchanged(learner, Boom):
        learner.learn(raising, 1)


def test_learn_arguments(learner, thrower):
    with unchanged(learner, gfi.ConfigError, "trials = -1"):
        learner.learn(thrower, -1)
    with unchanged(learner, gfi.ConfigError, "workers = 0"):
        learner.learn(thrower, 1, workers=0)
    with unchanged(learner, gfi.ConfigError, "workers = 4097", "at most 4096"):
        learner.learn(thrower, 10, workers=4097)
    with unchanged(learner, gfi.ConfigError, "workers = 4097", "at most 4096"):
        learner.learn(lambda a: thrower(a), 10, workers=4097)
    with unchanged(learner, gfi.ConfigError, "is not callable"):
        learner.learn(42, 1)
    two = gfi.plants.RigidThrower(2)
    with unchanged(learner, gfi.ConfigError, "RigidThrower(dim=2", "2-d results and 18-d actions"):
        learner.learn(two, 1)
    learner.learn(thrower, 0)


def test_lookup_and_performance_arguments(learner):
    with unchanged(learner, gfi.ConfigError, 'rule = "nearest"'):
        learner.lookup([100.0], rule="nearest")
    with unchanged(learner, gfi.ConfigError, "pool = 0"):
        learner.lookup([100.0], rule="bracketing", pool=0)
    with unchanged(learner, gfi.ConfigError, "non-finite goal: component 0 = NaN"):
        learner.lookup([np.nan])
    with unchanged(learner, gfi.ConfigError, "goals: expected shape (k, 1), got shape (2, 2)"):
        learner.performance([[1.0, 2.0], [3.0, 4.0]])
    with unchanged(learner, gfi.ConfigError, "grid size"):
        learner.performance(np.zeros((0, 1)))
    empty = gfi.Learner(bounds=([0.0], [1.0]), region=([0.0], [1.0]))
    for rule in ("best", "bracketing"):
        with unchanged(empty, gfi.EmptyTableError):
            empty.lookup([0.5], rule=rule)
    with unchanged(empty, gfi.EmptyTableError):
        empty.performance()


def test_states_that_cannot_be_read(learner):
    good = learner.to_bytes()
    with pytest.raises(gfi.StateError, match="bad magic"):
        gfi.Learner.from_bytes(b"not a state at all, not a state at all")
    with pytest.raises(gfi.StateError, match="truncated"):
        gfi.Learner.from_bytes(good[:-10])
    flipped = bytearray(good)
    flipped[40] ^= 0x10
    with pytest.raises(gfi.StateError, match="checksum"):
        gfi.Learner.from_bytes(bytes(flipped))
    with pytest.raises(gfi.ConfigError, match="expected bytes"):
        gfi.Learner.from_bytes("learner.gfi")
    assert gfi.Learner.from_bytes(bytearray(good)).to_bytes() == good
    with pytest.raises(FileNotFoundError, match="no-such-file"):
        gfi.Learner.load("/nonexistent/no-such-file.gfi")


def test_save_to_a_directory_that_does_not_exist_leaves_nothing(tmp_path, learner):
    with pytest.raises(FileNotFoundError, match="missing"):
        learner.save(tmp_path / "missing" / "learner.gfi")
    assert list(tmp_path.iterdir()) == []


def test_the_thrower_refuses_bad_actions(thrower):
    with pytest.raises(gfi.PlantFailure, match="6"):
        thrower(np.full(12, 7.0))
    with pytest.raises(gfi.ConfigError, match=r"action: expected shape \(12,\), got shape \(11,\)"):
        thrower(np.zeros(11))
    with pytest.raises(gfi.ConfigError, match="dim = 3"):
        gfi.plants.RigidThrower(3)
    with pytest.raises(gfi.ConfigError, match="v_max"):
        gfi.plants.RigidThrower(v_max=-1.0)


def test_a_second_method_call_during_a_plant_call_is_refused(thrower):
    learner = seeded()

    def nosy(action):
        learner.table()
        return thrower(action)

    with pytest.raises(RuntimeError, match="borrow"):
        learner.learn(nosy, 1)
