"""Type stubs of :mod:`gfi.plants`."""

from typing import List, Tuple, final

import numpy as np
import numpy.typing as npt

__all__: List[str]

@final
class RigidThrower:
    """The paper's rigid ball thrower (1-d or 2-d), in closed form."""

    def __new__(
        cls,
        dim: int = 1,
        *,
        v_max: float = 6.0,
        step_time: float = 0.2,
        gravity: float = 9.81,
    ) -> "RigidThrower": ...
    def __call__(self, action: npt.ArrayLike) -> Tuple[npt.NDArray[np.float64], float]: ...
    def evaluate(
        self, actions: npt.ArrayLike
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def predicted_effort(self, action: npt.ArrayLike) -> float: ...
    def teacher_actions(self) -> npt.NDArray[np.float64]: ...
    @property
    def bounds(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def task_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
