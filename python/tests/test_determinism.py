"""The same seed and the same answers give the same bits; a save in between changes nothing."""

import numpy as np

import gfi
from conftest import seeded, sum_plant


def ask_tell(learner, plant, trials):
    for _ in range(trials):
        batch = learner.ask()
        result, effort = plant(batch.actions[0])
        learner.tell(batch.ids, [result], [effort])


def test_same_seed_same_bytes(thrower):
    runs = []
    for _ in range(2):
        learner = seeded(seed=11)
        ask_tell(learner, thrower, 40)
        runs.append(learner.to_bytes())
    assert runs[0] == runs[1]
    other = seeded(seed=12)
    ask_tell(other, thrower, 40)
    assert other.to_bytes() != runs[0]


def test_learn_on_a_callable_is_ask_and_tell(thrower):
    a, b = seeded(seed=4), seeded(seed=4)
    a.learn(lambda action: thrower(action), 30)
    ask_tell(b, thrower, 30)
    assert a.to_bytes() == b.to_bytes()


def test_native_learning_is_deterministic_and_split_anywhere(thrower):
    a, b = seeded(seed=9), seeded(seed=9)
    a.learn(thrower, 40)
    for chunk in (1, 7, 12, 20):
        b.learn(thrower, chunk)
    assert a.to_bytes() == b.to_bytes()


def test_a_save_and_load_between_any_two_trials_changes_nothing(tmp_path, thrower):
    straight = seeded(seed=6)
    ask_tell(straight, thrower, 25)
    resumed = seeded(seed=6)
    path = tmp_path / "learner.gfi"
    for i in range(25):
        batch = resumed.ask()
        if i % 5 == 2:  # saved with the proposal pending
            resumed.save(path)
            resumed = gfi.Learner.load(path)
            assert np.array_equal(resumed.pending.actions, batch.actions)
        result, effort = thrower(batch.actions[0])
        resumed.tell(batch.ids, [result], [effort])
        if i % 5 == 4:
            resumed = gfi.Learner.from_bytes(resumed.to_bytes())
    assert resumed.to_bytes() == straight.to_bytes()


def test_every_method_is_deterministic_in_every_dimension():
    for method in gfi.METHODS:
        for n, m in ((1, 1), (2, 5), (3, 64)):
            runs = []
            for _ in range(2):
                learner = gfi.Learner(bounds=(-np.ones(m), np.ones(m)),
                                      region=(np.zeros(n), np.ones(n) * 2.0), method=method, seed=5)
                seeds = np.linspace(0.05, 0.3, 4 * m).reshape(4, m)
                learner.seed(seeds, np.repeat(seeds.sum(axis=1, keepdims=True), n, axis=1) / np.arange(1, n + 1),
                             (seeds ** 2).sum(axis=1))
                learner.learn(lambda a: (np.full(n, a.sum()) / np.arange(1, n + 1), float((a ** 2).sum())), 15)
                runs.append(learner.to_bytes())
            assert runs[0] == runs[1], (method, n, m)
