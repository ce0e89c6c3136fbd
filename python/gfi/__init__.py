"""Guided Table Fill In (GFI): learn a table of actions that reach every goal of a region with
little effort, from few trials (Schneider & Brown, "Efficient Search for Robot Skill Learning").

Ask-and-tell, as in pycma and Optuna:

>>> import gfi
>>> thrower = gfi.plants.RigidThrower()            # the paper's 1-d ball thrower
>>> learner = gfi.Learner(bounds=thrower.bounds, region=([0.0], [2500.0]), seed=1)
>>> teacher = thrower.teacher_actions()            # three overarm ramps
>>> learner.seed(teacher, *thrower.evaluate(teacher))
>>> batch = learner.ask()                          # a proposal: execute it ...
>>> result, effort = thrower(batch.actions[0])
>>> learner.tell(batch.ids, [result], [effort])    # ... and tell its outcome
>>> learner.learn(thrower, trials=96)              # or let the learner drive the plant
>>> learner.iterations
100
>>> round(learner.performance()["error"], 1) < 50   # mean miss over 101 goals (mm)
True

The state is the ``gfi`` tool's file format: :meth:`Learner.save` writes a file that ``gfi
evaluate --state`` reads, and :meth:`Learner.load` reads the tool's.
"""

from . import plants
from ._errors import (
    ConfigError,
    EmptyTableError,
    GfiError,
    OutcomeError,
    PlantFailure,
    ProposalError,
    StateError,
)
from ._gfi import (
    FORMAT_VERSION,
    MAX_ACTION_DIM,
    MAX_PENDING,
    MAX_TASK_DIM,
    METHODS,
    Batch,
    Learner,
)

__all__ = [
    "Learner",
    "Batch",
    "plants",
    "GfiError",
    "ConfigError",
    "OutcomeError",
    "ProposalError",
    "StateError",
    "EmptyTableError",
    "PlantFailure",
    "METHODS",
    "MAX_TASK_DIM",
    "MAX_ACTION_DIM",
    "MAX_PENDING",
    "FORMAT_VERSION",
]

__version__ = "0.1.0"
