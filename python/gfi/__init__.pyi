"""Type stubs of :mod:`gfi` (the classes live in the Rust extension ``gfi._gfi``)."""

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

from . import plants as plants
from ._errors import ConfigError as ConfigError
from ._errors import EmptyTableError as EmptyTableError
from ._errors import GfiError as GfiError
from ._errors import OutcomeError as OutcomeError
from ._errors import PlantFailure as PlantFailure
from ._errors import ProposalError as ProposalError
from ._errors import StateError as StateError

__version__: str
__all__: List[str]

METHODS: List[str]
MAX_TASK_DIM: int
MAX_ACTION_DIM: int
MAX_PENDING: int
FORMAT_VERSION: int

_Floats = npt.ArrayLike
_Ids = Union[int, Sequence[int], npt.NDArray[np.integer[Any]]]
_Plant = Callable[[npt.NDArray[np.float64]], Tuple[_Floats, float]]

@final
class Batch:
    """Proposals asked for together (row i of each array belongs to ``ids[i]``); ``sources``
    is the table row each was built around (-1 where none)."""

    @property
    def ids(self) -> npt.NDArray[np.int64]: ...
    @property
    def actions(self) -> npt.NDArray[np.float64]: ...
    @property
    def goals(self) -> npt.NDArray[np.float64]: ...
    @property
    def sources(self) -> npt.NDArray[np.int64]: ...
    @property
    def origins(self) -> List[str]: ...
    def __len__(self) -> int: ...

@final
class Learner:
    """A GFI learner over N-d results (1-3) and M-d actions (1-64), ask-and-tell."""

    def __new__(
        cls,
        bounds: Tuple[_Floats, _Floats],
        region: Tuple[_Floats, _Floats],
        method: str = "gfi",
        seed: int = 0,
        error_weight: float = 1.0,
        **config: Any,
    ) -> "Learner": ...
    def ask(self, k: int = 1) -> Batch:
        """``k`` new proposals beside those pending, diverse; tell them in any order."""
    def tell(self, ids: _Ids, results: _Floats, efforts: _Floats) -> None: ...
    def tell_failure(
        self, ids: _Ids, reasons: Optional[Union[str, Sequence[str]]] = None
    ) -> None: ...
    def seed(self, actions: _Floats, results: _Floats, efforts: _Floats) -> None: ...
    def learn(self, plant: Union[_Plant, plants.RigidThrower], trials: int, workers: int = 1) -> None:
        """``trials`` trials, ``workers`` in flight (a thread pool for a callable), told in id
        order: the same seed gives the same bits whatever the timing."""
    def lookup(self, goals: _Floats, rule: str = "best", pool: int = 32) -> npt.NDArray[np.float64]: ...
    def performance(self, goals: Optional[_Floats] = None) -> Dict[str, float]: ...
    def table(self) -> Dict[str, npt.NDArray[Any]]: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: Union[bytes, bytearray]) -> "Learner": ...
    def save(self, path: Union[str, "os.PathLike[str]"]) -> None: ...
    @staticmethod
    def load(path: Union[str, "os.PathLike[str]"]) -> "Learner": ...
    @property
    def task_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def method(self) -> str: ...
    @property
    def iterations(self) -> int: ...
    @property
    def pending(self) -> Optional[Batch]:
        """Every pending proposal, oldest first, or ``None``."""
    @property
    def bounds(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def region(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def config(self) -> Dict[str, Any]: ...
    @property
    def metadata(self) -> Optional[str]: ...
    def __reduce__(self) -> Tuple[Callable[[bytes], "Learner"], Tuple[bytes]]: ...
