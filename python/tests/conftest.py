"""Shared fixtures: the rigid 1-d thrower, a seeded learner, the ``gfi`` tool."""

import os
import pathlib
import shutil

import numpy as np
import pytest

import gfi

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def thrower():
    return gfi.plants.RigidThrower()


def seeded(method="gfi", seed=1, region=(0.0, 2500.0), **config):
    """A learner on the 1-d thrower with ``gfi run``'s three teacher seeds."""
    t = gfi.plants.RigidThrower()
    learner = gfi.Learner(
        bounds=t.bounds, region=([region[0]], [region[1]]), method=method, seed=seed, **config
    )
    teacher = t.teacher_actions()
    learner.seed(teacher, *t.evaluate(teacher))
    return learner


@pytest.fixture
def learner():
    return seeded()


def sum_plant(action):
    """A redundant plant: result = sum of the action, effort = sum of squares."""
    a = np.asarray(action)
    return np.array([a.sum()]), float((a ** 2).sum())


@pytest.fixture(scope="session")
def gfi_bin():
    """The ``gfi`` tool: $GFI_BIN, else target/release/gfi of this repository (build it with
    ``cargo build --release -p gfi-experiments --bin gfi``)."""
    candidates = [os.environ.get("GFI_BIN"), str(REPO / "target" / "release" / "gfi")]
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(str(pathlib.Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "gfi"))
    candidates.append(shutil.which("gfi"))
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    pytest.fail(
        "the gfi tool was not found: build it with "
        "`cargo build --release -p gfi-experiments --bin gfi` or set GFI_BIN"
    )
