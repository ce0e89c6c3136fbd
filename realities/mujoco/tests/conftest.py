import json
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)  # realities/mujoco
REPO = os.path.dirname(os.path.dirname(ROOT))
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)


@pytest.fixture(scope="session")
def clamp_fixture():
    with open(os.path.join(REPO, "fixtures", "clamp_trajectory.json")) as f:
        return json.load(f)


@pytest.fixture(scope="session")
def reality():
    """The reality at its defaults (16 segments, 0.25 ms), settled once for the session."""
    from gfi_mujoco import params as P
    from gfi_mujoco.sim import Reality

    return Reality(P.Config(timestep=0.00025))
