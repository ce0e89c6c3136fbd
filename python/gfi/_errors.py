"""The exceptions of :mod:`gfi`, mirroring ``gfi_core::GfiError``."""

__all__ = [
    "GfiError",
    "ConfigError",
    "OutcomeError",
    "ProposalError",
    "StateError",
    "EmptyTableError",
    "PlantFailure",
]


class GfiError(Exception):
    """Base of every exception :mod:`gfi` raises."""


class ConfigError(GfiError, ValueError):
    """A configuration, a shape or an input out of range (bounds with lower > upper, a wrong
    array shape, an action outside the bounds, ``k <= 0``, more than ``MAX_PENDING`` proposals
    pending, an unknown keyword, ...)."""


class OutcomeError(GfiError, ValueError):
    """An outcome no plant may report: a NaN or infinite result or effort, a negative effort,
    or a plant that returned something other than ``(result, effort)``."""


class ProposalError(GfiError):
    """An id that is not pending (never asked for, told before, or given twice in one call), or
    a proposal pending where none may be (``seed``)."""


class StateError(GfiError):
    """A saved state that cannot be read: not a state, truncated, corrupted, of a newer format,
    or of a shape this package does not learn."""


class EmptyTableError(GfiError):
    """The table has no successful entry where one is needed (a guided proposal, a lookup):
    seed it first."""


class PlantFailure(GfiError):
    """Raised by a plant to report a failed trial (the ball never landed, a limit was hit):
    :meth:`gfi.Learner.learn` stores it as a failed entry and goes on (also when raised in a
    worker thread, ``workers > 1``). Its text is the reason."""
