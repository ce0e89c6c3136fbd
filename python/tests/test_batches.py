"""Several proposals pending at once: ask(k), tell in any order, learn(workers=k).

The rule that makes ``learn(workers=k)`` deterministic: before each tell, the pending proposals
are topped up to ``min(k, trials left)`` and the oldest is told (``ordered`` below, by hand).
"""

import pickle
import random
import threading
import time

import numpy as np
import pytest

import gfi
from conftest import seeded
from test_errors import unchanged


def answer(learner, thrower, ids, actions):
    """Tells the thrower's outcomes of `actions` for `ids`, one at a time in that order."""
    for i, a in zip(ids, actions):
        learner.tell(int(i), *thrower(a))


def ordered(learner, plant, trials, k, stop=None):
    """learn(plant, trials, workers=k)'s protocol by ask/tell: top up, tell the oldest (the
    first `stop` tells of it, if given)."""
    for told in range(trials if stop is None else stop):
        want = min(k, trials - told)
        have = 0 if learner.pending is None else len(learner.pending)
        if have < want:
            learner.ask(want - have)
        p = learner.pending
        try:
            r, e = plant(p.actions[0])
        except gfi.PlantFailure as f:
            learner.tell_failure(p.ids[0], str(f))
        else:
            learner.tell(p.ids[0], r, e)


def rounds(learner, thrower, k, n, order):
    """n rounds of ask(k), answered in the order order(k) gives."""
    for _ in range(n):
        batch = learner.ask(k)
        perm = order(k)
        answer(learner, thrower, batch.ids[perm], batch.actions[perm])


def check_valid(learner, iterations):
    assert learner.iterations == iterations and learner.pending is None
    t = learner.table()
    lower, upper = learner.bounds
    assert t["actions"].shape == (iterations, learner.action_dim)
    assert ((t["actions"] >= lower) & (t["actions"] <= upper)).all()
    assert np.isfinite(list(learner.performance().values())).all()
    again = gfi.Learner.from_bytes(learner.to_bytes())
    assert again.to_bytes() == learner.to_bytes()


def test_a_batch_of_one_with_nothing_pending_is_the_old_ask(thrower):
    one, batched = seeded(seed=3), seeded(seed=3)
    for _ in range(20):
        b = one.ask()
        one.tell(b.ids, *thrower(b.actions[0]))
        b = batched.ask(1)
        batched.tell(b.ids[0], *thrower(b.actions[0]))
    batched.learn(lambda a: thrower(a), 10, workers=1)
    one.learn(lambda a: thrower(a), 10)
    assert one.to_bytes() == batched.to_bytes()


@pytest.mark.parametrize("method", ["gfi", "gfi-paper", "moore", "rfi"])
def test_same_seed_same_answer_order_same_bytes(method, thrower):
    runs = []
    for _ in range(2):
        learner = seeded(method=method, seed=8)
        rng = np.random.default_rng(1)
        rounds(learner, thrower, 5, 8, lambda k: rng.permutation(k))
        runs.append(learner.to_bytes())
    assert runs[0] == runs[1]


def test_other_answer_orders_give_valid_tables(thrower):
    tables = []
    for order in (lambda k: np.arange(k), lambda k: np.arange(k)[::-1],
                  lambda k: np.random.default_rng(k).permutation(k)):
        learner = seeded(seed=8)
        rounds(learner, thrower, 6, 10, order)
        check_valid(learner, 63)
        tables.append(learner.to_bytes())
    # (The same entries only under conditions: gfi-core's batches.rs, a linear plant and
    # uniform goals; here the hardest-goal choice sees the table in another order.)
    assert len(set(tables)) == 3


def test_tell_in_any_order_mixing_calls(thrower, learner):
    batch = learner.ask(6)
    assert batch.ids.tolist() == [4, 5, 6, 7, 8, 9]
    # Two at once out of order, a failure, then the rest; a new ask in between.
    r = [thrower(a) for a in batch.actions]
    learner.tell(batch.ids[[4, 1]], [r[4][0], r[1][0]], [r[4][1], r[1][1]])
    learner.tell_failure(batch.ids[2], "dropped")
    more = learner.ask(2)
    assert more.ids.tolist() == [10, 11]
    assert learner.pending.ids.tolist() == [4, 7, 9, 10, 11]
    answer(learner, thrower, [11, 4, 9, 7], [more.actions[1], batch.actions[0],
                                             batch.actions[5], batch.actions[3]])
    learner.tell(10, *thrower(more.actions[0]))
    check_valid(learner, 11)
    assert learner.table()["origins"].tolist().count("seed") == 3


@pytest.mark.parametrize("k", [2, 8, 16])
def test_a_batch_is_diverse(k):
    learner = seeded(seed=2)
    learner.learn(gfi.plants.RigidThrower(), 40)
    batch = learner.ask(k)
    goals = batch.goals[:, 0]
    assert np.isfinite(goals).all()
    assert len(set(goals.tolist())) == k
    guided = batch.sources[batch.sources >= 0]
    assert len(guided) >= k - 1 and len(set(guided.tolist())) == len(guided)
    assert len({a.tobytes() for a in batch.actions}) == k
    assert (batch.sources < learner.iterations).all()


def test_pending_proposals_survive_bytes_files_and_pickles(tmp_path, thrower):
    straight, saved = seeded(seed=5), seeded(seed=5)
    path = tmp_path / "learner.gfi"
    for learner in (straight, saved):
        batch = learner.ask(5)
        learner.tell(batch.ids[3], *thrower(batch.actions[3]))
        learner.tell(batch.ids[0], *thrower(batch.actions[0]))
    before = saved.pending
    for trip in (lambda l: gfi.Learner.from_bytes(l.to_bytes()),
                 lambda l: pickle.loads(pickle.dumps(l)),
                 lambda l: (l.save(path), gfi.Learner.load(path))[1]):
        saved = trip(saved)
        after = saved.pending
        assert after.ids.tolist() == before.ids.tolist() == [5, 6, 8]
        for name in ("actions", "goals", "sources"):
            assert np.array_equal(getattr(after, name), getattr(before, name), equal_nan=True)
        assert after.origins == before.origins
    assert saved.to_bytes() == straight.to_bytes()
    for learner in (straight, saved):
        p = learner.pending
        answer(learner, thrower, p.ids[::-1], p.actions[::-1])
        rounds(learner, thrower, 3, 4, lambda k: np.arange(k))
    assert saved.to_bytes() == straight.to_bytes()


def test_ids_not_pending_and_ids_twice(learner, thrower):
    batch = learner.ask(3)
    assert batch.ids.tolist() == [4, 5, 6]
    with unchanged(learner, gfi.ProposalError, "no proposal 7 was asked for", "pending: 4"):
        learner.tell([5, 7], [[1.0], [1.0]], [1.0, 1.0])
    with unchanged(learner, gfi.ProposalError, "id 5 is given twice"):
        learner.tell_failure([5, 4, 5])
    with unchanged(learner, gfi.ProposalError, "proposal 2 was already told"):
        learner.tell([6, 2], [[1.0], [1.0]], [1.0, 1.0])
    learner.tell(5, *thrower(batch.actions[1]))
    # All ids are checked before any is stored: 4 and 6 are still pending.
    with unchanged(learner, gfi.ProposalError, "proposal 5 was already told"):
        learner.tell([4, 6, 5], [[1.0]] * 3, [1.0] * 3)
    with unchanged(learner, gfi.OutcomeError, "efforts[1] = -1"):
        learner.tell([6, 4], [[1.0], [1.0]], [1.0, -1.0])
    with unchanged(learner, gfi.ProposalError, "proposal 4 is pending"):
        learner.seed(batch.actions[:1], [1.0], [1.0])
    assert learner.pending.ids.tolist() == [4, 6]
    learner.tell_failure([6, 4], ["late", "lost"])
    with unchanged(learner, gfi.ProposalError, "proposal 6 was already told"):
        learner.tell_failure(6)
    with unchanged(learner, gfi.ProposalError, "no proposal 7 is pending", "ask()"):
        learner.tell_failure(7)
    check_valid(learner, 6)


def test_k_up_to_the_core_limit(learner):
    learner.ask(gfi.MAX_PENDING - 2)
    with unchanged(learner, gfi.ConfigError, "pending proposals of 4097 is too large"):
        learner.ask(3)
    with unchanged(learner, gfi.ConfigError, "k = 0"):
        learner.ask(0)
    assert len(learner.ask(2)) == 2 and len(learner.pending) == gfi.MAX_PENDING
    with unchanged(learner, gfi.ConfigError, "pending proposals of 4097 is too large"):
        learner.ask()


def sleepy(thrower, seed=0):
    """The thrower, sleeping 0-5 ms a trial (so that calls in flight return out of order),
    failing (PlantFailure) for throws beyond 2.2 m, callable from several threads."""
    lock = threading.Lock()
    rng = random.Random(seed)

    def plant(action):
        with lock:
            pause = rng.uniform(0.0, 0.005)
        time.sleep(pause)
        result, effort = thrower(action)
        if result[0] > 2200.0:
            raise gfi.PlantFailure("beyond the net")
        return result, effort

    return plant


@pytest.mark.parametrize("k", [2, 4, 7])
def test_learn_with_workers_is_ordered_telling_whatever_the_timing(k, thrower):
    reference = seeded(seed=4)
    ordered(reference, sleepy(thrower), 41, k)
    check_valid(reference, 44)
    assert "failure" not in reference.table()["origins"].tolist()  # origins name methods
    assert np.isnan(reference.table()["results"][:, 0]).any()     # the net caught some
    for timing in range(2):
        learner = seeded(seed=4)
        learner.learn(sleepy(thrower, seed=timing), 41, workers=k)
        assert learner.to_bytes() == reference.to_bytes(), (k, timing)
    one = seeded(seed=4)
    one.learn(sleepy(thrower), 41, workers=1)
    assert one.to_bytes() != reference.to_bytes()


def test_learn_with_workers_executes_what_is_pending_first(thrower):
    a, b = seeded(seed=6), seeded(seed=6)
    for learner in (a, b):
        learner.ask(3)
    a.learn(sleepy(thrower), 10, workers=4)
    ordered(b, sleepy(thrower), 10, 4)
    assert a.to_bytes() == b.to_bytes() and a.pending is None
    # More pending than trials: the oldest are executed, the rest stay pending.
    a.ask(5)
    a.learn(sleepy(thrower), 2, workers=4)
    assert a.pending.ids.tolist() == [16, 17, 18]


def test_learn_with_workers_calls_the_plant_from_k_threads(thrower):
    threads, lock, running, most = set(), threading.Lock(), [0], [0]

    def plant(action):
        with lock:
            threads.add(threading.get_ident())
            running[0] += 1
            most[0] = max(most[0], running[0])
        time.sleep(0.02)
        with lock:
            running[0] -= 1
        return thrower(action)

    learner = seeded(seed=1)
    learner.learn(plant, 24, workers=4)
    assert threading.get_ident() not in threads and 2 <= len(threads) <= 4
    assert 2 <= most[0] <= 4  # never more than k at once (at least 2 on any machine)
    # The pool is shut down before learn returns.
    assert not [t for t in threading.enumerate() if t.name.startswith("gfi-plant")]


def test_a_plant_that_raises_with_workers(thrower):
    # Which action will the 9th proposal be? The reference tells us (the same bits).
    reference = seeded(seed=7)
    ordered(reference, thrower, 20, 4)
    ninth = reference.table()["actions"][3 + 8]

    class Boom(Exception):
        pass

    def raising(action):
        time.sleep(0.002)
        if np.array_equal(action, ninth):
            raise Boom("the robot's driver crashed")
        return thrower(action)

    learner = seeded(seed=7)
    with pytest.raises(Boom, match="driver crashed"):
        learner.learn(raising, 20, workers=4)
    # As after the 8th tell: the trials then in flight (the 9th among them) stay pending.
    expected = seeded(seed=7)
    ordered(expected, thrower, 20, 4, stop=8)
    assert learner.to_bytes() == expected.to_bytes()
    assert learner.pending.ids[0] == 12 and len(learner.pending) == 3
    # Garbage from a worker is an OutcomeError naming the proposal; the same rule holds.
    with unchanged(learner, gfi.OutcomeError, "the plant returned None", "proposal 12"):
        learner.learn(lambda a: None, 5, workers=3)
    # The next learn executes the pending trials first and goes on as if nothing happened.
    learner.learn(lambda a: thrower(a), 12, workers=4)
    assert learner.to_bytes() == reference.to_bytes()


def test_native_learning_with_workers(thrower):
    runs = []
    for _ in range(2):
        learner = seeded(seed=9)
        learner.learn(thrower, 45, workers=4)
        check_valid(learner, 48)
        runs.append(learner.to_bytes())
    assert runs[0] == runs[1]
    one = seeded(seed=9)
    one.learn(thrower, 45)
    assert one.to_bytes() != runs[0]
    split = seeded(seed=9)
    for chunk in (10, 20, 15):
        split.learn(thrower, chunk, workers=4)
    assert split.to_bytes() != runs[0]  # each call ends with nothing in flight
    check_valid(split, 48)
    # Pending proposals are executed first, as with a callable.
    pending = seeded(seed=9)
    pending.ask(6)
    pending.learn(thrower, 4, workers=2)
    assert pending.pending.ids.tolist() == [8, 9]
