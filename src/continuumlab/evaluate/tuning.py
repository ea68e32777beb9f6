"""Hyperparameter search with Optuna, on the training part only.

Each model of the zoo has a search space here (:data:`SEARCH_SPACES`). A study
minimises the cross-validated MSE (mean over outputs and over the folds of the
training part, by target), so the held-out test set is never looked at. The
sampler is Optuna's TPE seeded with ``seed``, and the trials run one after the
other, so the same seed gives the same parameters. The model's own defaults are
the first trial: tuning never returns something worse on CV than the defaults.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone

from continuumlab.errors import ModelError
from continuumlab.evaluate.fitting import fit_and_predict
from continuumlab.evaluate.splits import TargetSplit

#: Name -> function of an Optuna trial returning the ``set_params`` keywords to try.
SearchSpace = Callable[[Any], dict[str, Any]]


def _rf(trial: Any) -> dict[str, Any]:
    return {
        "n_estimators": trial.suggest_int("n_estimators", 50, 400, log=True),
        "min_samples_leaf": trial.suggest_int("min_samples_leaf", 1, 10),
        "max_features": trial.suggest_float("max_features", 0.5, 1.0),
    }


def _gb(trial: Any) -> dict[str, Any]:
    # One booster per tendon inside a MultiOutputRegressor: the names carry "estimator__".
    return {
        "estimator__n_estimators": trial.suggest_int(
            "estimator__n_estimators", 100, 1000, log=True
        ),
        "estimator__learning_rate": trial.suggest_float(
            "estimator__learning_rate", 0.01, 0.3, log=True
        ),
        "estimator__max_depth": trial.suggest_int("estimator__max_depth", 2, 6),
        "estimator__subsample": trial.suggest_float("estimator__subsample", 0.5, 1.0),
    }


def _alpha(step: str, low: float, high: float) -> SearchSpace:
    name = f"{step}__alpha"

    def space(trial: Any) -> dict[str, Any]:
        return {name: trial.suggest_float(name, low, high, log=True)}

    return space


_SVR = "regressor__svr__estimator__"


def _svr(trial: Any) -> dict[str, Any]:
    # On standardised inputs and outputs (the zoo's SVR), so the ranges are unit-free.
    return {
        f"{_SVR}C": trial.suggest_float(f"{_SVR}C", 1.0, 1e4, log=True),
        f"{_SVR}epsilon": trial.suggest_float(f"{_SVR}epsilon", 1e-3, 0.1, log=True),
        f"{_SVR}gamma": trial.suggest_float(f"{_SVR}gamma", 1e-2, 10.0, log=True),
    }


def _gpr(trial: Any) -> dict[str, Any]:
    # The kernel's own hyperparameters are learned by maximum likelihood in every fit;
    # what is left is how many rows that learning sees and how often it restarts.
    return {
        "n_hyper_rows": trial.suggest_int("n_hyper_rows", 128, 768, log=True),
        "n_restarts_optimizer": trial.suggest_int("n_restarts_optimizer", 0, 2),
    }


def _bnn(trial: Any) -> dict[str, Any]:
    return {
        "learning_rate": trial.suggest_float("learning_rate", 3e-3, 0.05, log=True),
        "prior_scale": trial.suggest_float("prior_scale", 0.3, 3.0, log=True),
    }


def _rnn(trial: Any) -> dict[str, Any]:
    # The window is not searched: it changes the inputs themselves (lagged targets).
    return {
        "hidden_size": trial.suggest_categorical("hidden_size", [16, 32, 64]),
        "learning_rate": trial.suggest_float("learning_rate", 3e-3, 0.05, log=True),
    }


#: Search space of each model of the zoo (parameter names as in ``get_params(deep=True)``).
SEARCH_SPACES: dict[str, SearchSpace] = {
    "RF": _rf,
    "GB": _gb,
    "Lasso": _alpha("lasso", 1e-6, 1.0),
    "Ridge": _alpha("ridge", 1e-6, 10.0),
    "SVR": _svr,
    "GPR": _gpr,
    "BNN": _bnn,
    "RNN": _rnn,
}


@dataclass(frozen=True)
class TuningResult:
    """The outcome of one model's study.

    Attributes
    ----------
    params : dict
        Best ``set_params`` keywords found.
    cv_mse : float
        Their cross-validated MSE on the training part (mm², mean over outputs),
        on the folds the search selected them on: the minimum over the trials,
        so biased low. :func:`continuumlab.evaluate.benchmark.benchmark` hands the
        search folds of their own and reports CV on other folds.
    default_cv_mse : float
        The same for the model's defaults (the first trial).
    trial_mse : list of float
        CV MSE of every trial, in order.
    """

    params: dict[str, Any]
    cv_mse: float
    default_cv_mse: float
    trial_mse: list[float]

    @property
    def n_trials(self) -> int:
        """Trials run."""
        return len(self.trial_mse)


def tune_model(
    model: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    space: SearchSpace,
    *,
    n_trials: int = 20,
    seed: int = 0,
) -> TuningResult:
    """Search ``model``'s hyperparameters by cross-validated MSE on the training part.

    Parameters
    ----------
    model : estimator
        Unfitted scikit-learn compatible estimator (cloned for every fit).
    X : ndarray of shape (n, n_features)
        Model inputs of every usable row (deg).
    Y : ndarray of shape (n, n_outputs)
        Outputs (mm).
    groups : ndarray of shape (n,)
        Target id of each row (passed to ``fit`` when it takes ``groups``).
    split : TargetSplit
        Only its ``folds`` are used: the test rows are never touched.
    space : callable
        Trial -> ``set_params`` keywords.
    n_trials : int
        Trial budget, the defaults included (at least 1).
    seed : int
        Seed of the TPE sampler.

    Returns
    -------
    TuningResult
    """
    import optuna

    if n_trials < 1:
        raise ModelError(f"n_trials must be at least 1, got {n_trials}")
    logging.getLogger("optuna").setLevel(logging.WARNING)
    valid = set(model.get_params())

    def cv_mse(params: Mapping[str, Any]) -> float:
        unknown = sorted(set(params) - valid)
        if unknown:
            raise ModelError(
                f"search space of {type(model).__name__} names unknown parameter(s) {unknown}"
            )
        est = clone(model).set_params(**params)
        scores = [
            float(
                np.mean(
                    fit_and_predict(est, X, Y, groups, fit, val, keep_model=False).errors["mse"]
                )
            )
            for fit, val in split.folds
        ]
        return float(np.mean(scores))

    sampler = optuna.samplers.TPESampler(seed=seed)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    defaults = model.get_params()
    # The defaults go first, so the search can only improve on them.
    first = _defaults_in_space(space, defaults)
    if first:
        study.enqueue_trial(first, skip_if_exists=True)
    study.optimize(lambda t: cv_mse(space(t)), n_trials=n_trials, show_progress_bar=False)
    values = [t.value for t in study.trials if t.value is not None]
    default_mse = values[0] if first else float("nan")
    # Ask the space again with the best values, so spaces that map a choice to a
    # value (a string to a tuple, say) return what set_params needs.
    best = space(optuna.trial.FixedTrial(study.best_trial.params))
    return TuningResult(
        params=best, cv_mse=float(study.best_value), default_cv_mse=default_mse, trial_mse=values
    )


def _defaults_in_space(space: SearchSpace, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """The model's defaults of the parameters the space searches ({} unless all fit in it)."""
    asked: list[tuple[str, str, tuple[Any, ...]]] = []

    class _Recorder:
        """A stand-in trial that records what a space asks for."""

        def __getattr__(self, kind: str) -> Callable[..., Any]:
            def suggest(name: str, *args: Any, **kw: Any) -> Any:
                asked.append((name, kind, args))
                return args[0][0] if kind == "suggest_categorical" else args[0]

            return suggest

    space(_Recorder())
    first: dict[str, Any] = {}
    for name, kind, args in asked:
        if name not in defaults:
            return {}
        value = defaults[name]
        if kind == "suggest_categorical":
            fits = value in args[0]
        else:
            numeric = isinstance(value, int | float | np.number) and not isinstance(value, bool)
            fits = numeric and args[0] <= value <= args[1]
            if kind == "suggest_int":
                fits = fits and float(value).is_integer()
        if not fits:
            return {}
        first[name] = value
    return first


def tune_zoo(
    models: Mapping[str, Any],
    features: Mapping[str, NDArray[np.float64]],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    *,
    n_trials: int = 20,
    seed: int = 0,
    workers: int = 1,
    spaces: Mapping[str, SearchSpace] | None = None,
) -> dict[str, TuningResult]:
    """Tune every model that has a search space; one study per model, in parallel.

    Returns
    -------
    dict of str to TuningResult
        Only the models that were tuned.
    """
    from continuumlab.parallel import pmap

    spaces = SEARCH_SPACES if spaces is None else spaces
    names = [n for n in models if n in spaces]
    # through the one mapping layer: quiet workers on Ctrl-C, and the run's Dask cluster
    jobs = pmap(
        _tune_one,
        [(models[n], features[n], Y, groups, split, spaces[n], n_trials, seed) for n in names],
        workers=max(1, min(workers, len(names))),
    )
    return dict(zip(names, jobs, strict=True))


def _tune_one(job: tuple[Any, ...]) -> TuningResult:
    """One model's study (a module-level function: worker processes get it by name)."""
    model, X, Y, groups, split, space, n_trials, seed = job
    return tune_model(model, X, Y, groups, split, space, n_trials=n_trials, seed=seed)
