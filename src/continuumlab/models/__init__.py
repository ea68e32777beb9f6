"""The learning models: eight regressors from target angles to tendon lengths.

``default_zoo`` / ``make_model`` build them by short name (``RF``, ``GB``,
``Lasso``, ``Ridge``, ``SVR``, ``GPR``, ``BNN``, ``RNN``); ``save_model`` /
``load_model`` store fitted ones without pickle.
"""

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
