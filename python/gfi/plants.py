"""Plants to learn on: the paper's rigid throwers, in closed form (Rust).

A plant is any callable ``plant(action) -> (result, effort)`` that raises
:class:`gfi.PlantFailure` for a failed trial; the ones here are also understood natively by
:meth:`gfi.Learner.learn`, which then runs them in Rust with their effort model.
"""

from ._gfi import RigidThrower

__all__ = ["RigidThrower"]
