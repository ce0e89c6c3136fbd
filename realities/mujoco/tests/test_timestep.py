"""(3) Time-step convergence: the landings of a few commands (the teacher ramp family at 0.45
and 0.75 of the limit, the full ramp, and a forward-backward-forward whip that leaves and
re-enters the cup once) move by less than 1 cm when MuJoCo's time step is halved from the
default 0.25 ms to 0.125 ms.

Not every command converges this way: a command whose ball leaves and falls back into the cup
several times (the fixture's "mixed": four releases) lands 10 cm apart at the two steps — its
landing depends on the details of grazing contacts, as a real ball's would (README)."""

import pytest

from gfi_mujoco import params as P
from gfi_mujoco import puma
from gfi_mujoco.sim import Reality


@pytest.fixture(scope="module")
def fine():
    return Reality(P.Config(timestep=0.000125))


def commands(clamp_fixture):
    whip = next(r["action"] for r in clamp_fixture["actions"] if r["name"] == "whip")
    return {
        "ramp 0.45": puma.ramp(0.45),
        "ramp 0.75": puma.ramp(0.75),
        "ramp 1.0": puma.ramp(1.0),
        "whip": whip,
    }


def test_landings_move_less_than_a_centimetre_when_the_step_is_halved(reality, fine, clamp_fixture):
    for name, action in commands(clamp_fixture).items():
        coarse = reality.throw(action)["landing_mm"]
        finer = fine.throw(action)["landing_mm"]
        assert abs(coarse - finer) < 10.0, (name, coarse, finer)
