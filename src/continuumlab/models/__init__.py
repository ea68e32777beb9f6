"""The learning models: eight regressors from target angles to tendon lengths.

``default_zoo`` / ``make_model`` build them by short name (``RF``, ``GB``,
``Lasso``, ``Ridge``, ``SVR``, ``GPR``, ``BNN``, ``RNN``); ``save_model`` /
``load_model`` store fitted ones without pickle.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from continuumlab import lazy

if TYPE_CHECKING:
    from continuumlab.models.bnn import BayesianNNRegressor
    from continuumlab.models.gpr import IndependentGPRegressor
    from continuumlab.models.residual import PriorResidual
    from continuumlab.models.rnn import RNNRegressor, lagged_targets
    from continuumlab.models.zoo import (
        MODEL_NAMES,
        available_models,
        default_zoo,
        load_model,
        make_model,
        model_description,
        register_model,
        save_model,
    )

# name -> submodule: each is imported on first use (continuumlab.lazy), so a worker
# process importing one submodule does not load them all
_WHERE = {
    "BayesianNNRegressor": "bnn",
    "IndependentGPRegressor": "gpr",
    "MODEL_NAMES": "zoo",
    "PriorResidual": "residual",
    "RNNRegressor": "rnn",
    "available_models": "zoo",
    "default_zoo": "zoo",
    "lagged_targets": "rnn",
    "load_model": "zoo",
    "make_model": "zoo",
    "model_description": "zoo",
    "register_model": "zoo",
    "save_model": "zoo",
}

__all__ = [
    "MODEL_NAMES",
    "BayesianNNRegressor",
    "IndependentGPRegressor",
    "PriorResidual",
    "RNNRegressor",
    "available_models",
    "default_zoo",
    "lagged_targets",
    "load_model",
    "make_model",
    "model_description",
    "register_model",
    "save_model",
]


def __getattr__(name: str) -> Any:
    return lazy.attribute(__name__, _WHERE, name)


def __dir__() -> list[str]:
    return lazy.names(__name__, _WHERE)
