"""The controller contract: target angles in, tendon length changes out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray


@runtime_checkable
class Controller(Protocol):
    """Anything that maps target tip angles to tendon commands.

    ``__call__(targets)`` takes targets of shape (n, 2) — (alpha, beta) in degrees —
    and returns tendon length changes of shape (n, 3) — L1, L2, L3 in mm.
    """

    def __call__(self, targets: NDArray[np.float64]) -> NDArray[np.float64]: ...


@runtime_checkable
class Regressor(Protocol):
    """A fitted regression model: what :class:`~continuumlab.controllers.ModelController` drives.

    scikit-learn's estimators, the zoo's torch models and any object with
    ``predict(X)`` of shape (n, n_inputs) -> (n, n_outputs) qualify.
    """

    def predict(self, X: NDArray[np.float64]) -> ArrayLike: ...
