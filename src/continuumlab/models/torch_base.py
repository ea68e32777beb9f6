"""What the PyTorch estimators (``BNN`` and ``RNN``) share: a base class and its pieces.

:class:`TorchRegressor` holds the fit skeleton (checks, scalers, validation
split, a seeded and thread-capped torch session, the epoch loop with early
stopping) and the public state methods the zoo saves and loads through; a
subclass says how to prepare its inputs, how to train one network and how to
rebuild it from saved tensors.

Both networks standardise inputs and outputs (angles in degrees and lengths in
millimetres differ by orders of magnitude from what an optimiser likes), train
full-batch on one capped CPU thread with a fixed seed, hold out a validation
split (by group when groups are given, so repeats of one target never sit on
both sides) and stop early on the validation mean absolute error, measured in
the output units (mm), which is what ``history_`` records.
"""

from __future__ import annotations

import abc
import contextlib
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.model_selection import GroupShuffleSplit, ShuffleSplit
from sklearn.utils.validation import check_array, check_is_fitted, check_X_y

from continuumlab.errors import ModelError
from continuumlab.models.saved import check_saved_params, saved_count
from continuumlab.parallel import torch_threads


@dataclass(frozen=True)
class Standardizer:
    """Affine map ``z = (x - mean) / scale`` per column, fitted on training data.

    Attributes
    ----------
    mean, scale : ndarray of shape (n_columns,)
        Column means and standard deviations (a constant column gets scale 1,
        so it maps to zero instead of dividing by zero).
    """

    mean: np.ndarray
    scale: np.ndarray

    @classmethod
    def fit(cls, values: np.ndarray) -> Standardizer:
        values = np.asarray(values, dtype=float)
        scale = values.std(axis=0)
        scale = np.where(scale > 1e-12, scale, 1.0)
        return cls(values.mean(axis=0), scale)

    def transform(self, values: np.ndarray) -> np.ndarray:
        return (np.asarray(values, dtype=float) - self.mean) / self.scale

    def inverse(self, values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=float) * self.scale + self.mean

    def to_json(self) -> dict[str, list[float]]:
        return {"mean": self.mean.tolist(), "scale": self.scale.tolist()}

    @classmethod
    def from_json(cls, data: Any, size: int | None = None, field: str = "scaler") -> Standardizer:
        """Inverse of :meth:`to_json`, checked: ``size`` finite means, positive scales.

        Raises
        ------
        ModelError
            Not an object of two lists of ``size`` numbers (the message names ``field``).
        """
        if not isinstance(data, dict):
            raise ModelError(f"{field} must be an object with 'mean' and 'scale' lists")
        parts = []
        for key in ("mean", "scale"):
            values = data.get(key)
            if not isinstance(values, list) or not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in values
            ):
                raise ModelError(f"{field}.{key} must be a list of numbers")
            if size is not None and len(values) != size:
                raise ModelError(
                    f"{field}.{key} has {len(values)} entries, the declared sizes give {size}"
                )
            array = np.asarray(values, dtype=float)
            if not np.isfinite(array).all():
                raise ModelError(f"{field}.{key} holds a non-finite number")
            parts.append(array)
        if (parts[1] <= 0).any():
            raise ModelError(f"{field}.scale must be positive (it divides)")
        return cls(parts[0], parts[1])


@contextlib.contextmanager
def torch_session(seed: int | None, n_threads: int) -> Iterator[torch.Generator]:
    """Seed torch, force deterministic kernels and cap threads for one fit or predict.

    The previous thread count, determinism flag and torch's global random state
    are restored afterwards (the seeding happens inside
    :func:`torch.random.fork_rng`), so a fit or a predict never changes the
    process for the code around it: the caller's ``torch.rand`` draws stay the
    same whether or not a model ran in between.

    Parameters
    ----------
    seed : int or None
        Seed for ``torch.manual_seed`` (None means 0: runs stay reproducible).
    n_threads : int
        Intra-op threads while fitting (1 keeps parallel benchmarks honest).

    Yields
    ------
    torch.Generator
        A generator seeded with ``seed`` for any explicit draws.
    """
    if int(n_threads) < 1:
        raise ModelError(f"n_threads must be a positive integer, got {n_threads!r}")
    seed = 0 if seed is None else int(seed)
    old_det = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        # fork_rng saves the CPU generator and restores it on exit; devices=[] because
        # these models run on the CPU only (and it would warn about CUDA otherwise).
        with torch_threads(int(n_threads)), torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            yield torch.Generator().manual_seed(seed)
    finally:
        torch.use_deterministic_algorithms(old_det)


def history_from_json(value: object) -> dict[str, list[float]]:
    """A saved ``history_`` (name -> list of per-epoch numbers), checked.

    Raises
    ------
    ModelError
        If ``value`` is not a JSON object of lists of numbers of one length.
    """
    if not isinstance(value, dict) or not all(
        isinstance(v, list) and all(isinstance(x, int | float) for x in v) for v in value.values()
    ):
        raise ModelError(
            "the saved 'history' must be a JSON object of lists of numbers (epoch, train_mae, "
            f"val_mae), got {type(value).__name__}"
        )
    if len({len(v) for v in value.values()}) > 1:
        raise ModelError("the saved 'history' lists must all have one entry per epoch")
    return {str(k): list(v) for k, v in value.items()}


def check_fit_data(X, y) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate ``X`` (n, d) and ``y`` (n, k) as float arrays.

    Returns ``X``, ``y`` as (n, k) and whether ``y`` came in 1-D (then
    predictions go out 1-D, the scikit-learn convention).
    """
    X, y = check_X_y(X, y, multi_output=True, y_numeric=True, dtype=float)
    single_output = y.ndim == 1
    if single_output:
        y = y[:, None]
    if X.shape[0] < 10:
        raise ModelError(
            f"at least 10 rows are needed to fit a network, got n_samples={X.shape[0]}"
        )
    return X, y, single_output


def check_predict_data(X, n_inputs: int, owner: str) -> np.ndarray:
    """Validate ``X`` at prediction time against the number of fitted input columns."""
    X = check_array(X, dtype=float)
    if X.shape[1] != n_inputs:
        raise ModelError(
            f"X has {X.shape[1]} features, but {owner} is expecting {n_inputs} features as input"
        )
    return X


def validation_split(
    n_rows: int, fraction: float, groups=None, seed: int | None = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Indices of a training and a validation part for early stopping.

    Parameters
    ----------
    n_rows : int
        Number of rows.
    fraction : float
        Share of rows (or of groups) held out, in (0, 0.5].
    groups : array-like of shape (n_rows,), optional
        Group labels (e.g. ``target_id``): a whole group goes to one side.
        Without groups the split is by row at random.
    seed : int or None
        Seed of the split.

    Returns
    -------
    train, val : ndarray of int
        Row indices, disjoint, together all rows.
    """
    if not 0.0 < fraction <= 0.5:
        raise ModelError(f"validation_fraction must be in (0, 0.5], got {fraction!r}")
    seed = 0 if seed is None else int(seed)
    if groups is not None:
        groups = np.asarray(groups)
        if groups.shape[0] != n_rows:
            raise ModelError(f"groups has {groups.shape[0]} entries, X has {n_rows} rows")
        if np.unique(groups).size >= 4:
            splitter = GroupShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
            train, val = next(splitter.split(np.zeros(n_rows), groups=groups))
            return train, val
    splitter = ShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
    train, val = next(splitter.split(np.zeros(n_rows)))
    return train, val


def warmup_cosine(
    max_epochs: int, warmup: float = 0.1, floor: float = 0.01
) -> Callable[[int], float]:
    """Learning-rate factor: linear warm-up (``warmup`` share of epochs), cosine to ``floor``."""
    n_warm = max(1, int(warmup * max_epochs))

    def factor(epoch: int) -> float:
        if epoch < n_warm:
            return (epoch + 1) / n_warm
        progress = (epoch - n_warm) / max(1, max_epochs - n_warm)
        return floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))

    return factor


class EarlyStopping:
    """Track the best validation score, keep its state, and say when to stop.

    The score is the validation MAE unless the model passes another one (the
    BNN uses its validation negative log-likelihood, which also judges the
    learned noise); the history always records train and validation MAE in mm.

    Every new lowest score is kept (its state is what the fit ends with), but
    only an improvement by more than ``min_delta`` (relative) resets the
    patience: a score that still creeps down by a hair per epoch on a plateau
    (as under a decaying learning rate) stops the training, where a bare
    "any improvement" rule never fires.

    Parameters
    ----------
    patience : int
        Epochs without an improvement of the validation score by more than
        ``min_delta`` before stopping.
    snapshot : callable
        Returns a copy of the current trainable state (restored at the end).
    min_delta : float
        Least relative improvement that counts, as a share of the best score's
        magnitude (0: any improvement counts).

    Examples
    --------
    A plateau that creeps down by 1e-6 per epoch: with ``min_delta=1e-3`` the
    stop comes ``patience`` epochs after the last real improvement (epoch 4).

    >>> stop = EarlyStopping(3, lambda: None, min_delta=1e-3)
    >>> scores = [1.0, 0.8, 0.6, 0.5, 0.4] + [0.4 - 1e-6 * k for k in range(1, 20)]
    >>> next(k for k, s in enumerate(scores) if stop.update(k, s, s))
    7
    >>> stop.best_epoch  # yet the state kept is the lowest score's
    7
    """

    def __init__(self, patience: int, snapshot: Callable[[], object], min_delta: float = 0.0):
        self.patience = int(patience)
        self.snapshot = snapshot
        self.min_delta = float(min_delta)
        if not 0.0 <= self.min_delta < 1.0:
            raise ModelError(f"min_delta must be in [0, 1), got {min_delta!r}")
        self.best = math.inf
        self.best_epoch = -1
        #: The epoch of the last improvement by more than ``min_delta``.
        self.improved_epoch = -1
        self._reference = math.inf
        self.best_state: object = None
        self.history: dict[str, list[float]] = {"epoch": [], "train_mae": [], "val_mae": []}

    def update(
        self, epoch: int, train_mae: float, val_mae: float, score: float | None = None
    ) -> bool:
        """Record one epoch; return True when training should stop."""
        score = val_mae if score is None else float(score)
        self.history["epoch"].append(int(epoch))
        self.history["train_mae"].append(float(train_mae))
        self.history["val_mae"].append(float(val_mae))
        if not math.isfinite(train_mae):
            raise ModelError(
                f"training diverged at epoch {epoch} (MAE is {train_mae}); lower learning_rate"
            )
        if score < self.best:
            self.best, self.best_epoch, self.best_state = score, epoch, self.snapshot()
        ref = self._reference
        if score < (ref - self.min_delta * abs(ref) if math.isfinite(ref) else math.inf):
            self._reference, self.improved_epoch = score, epoch
        return epoch - self.improved_epoch >= self.patience


def mae_mm(pred_std: torch.Tensor, target_std: torch.Tensor, y_scale: torch.Tensor) -> float:
    """Mean absolute error in output units (mm) from standardised predictions and targets."""
    return float(((pred_std - target_std).abs() * y_scale).mean())


def fitted_state_json(model: Any) -> dict[str, Any]:
    """The fitted state every torch regressor here shares, as JSON-safe values.

    Shapes, output flag, both scalers, training history and best epoch; each
    model adds its own entries (the RNN its window) beside these.
    """
    return {
        "n_features_in": model.n_features_in_,
        "n_outputs": model.n_outputs_,
        "single_output": bool(model.single_output_),
        "x_scaler": model.x_scaler_.to_json(),
        "y_scaler": model.y_scaler_.to_json(),
        "history": model.history_,
        "best_epoch": model.best_epoch_,
    }


def restore_fitted_state(model: Any, state: dict[str, Any]) -> None:
    """Inverse of :func:`fitted_state_json`: set those attributes on ``model``.

    Every declared size is checked before it is used (:func:`saved_count`), the
    scalers against them (the input scaler's width comes from
    ``model._restore_shapes``, which sets what the subclass derives from them).

    Raises
    ------
    ModelError
        A missing or out-of-range size, a scaler of the wrong width, a history
        that is not lists of numbers; the message names the field.
    """
    missing = [k for k in _STATE_KEYS if k not in state]
    if missing:
        raise ModelError(f"state has no {missing[0]!r}")
    model.n_features_in_ = saved_count(state["n_features_in"], "state.n_features_in")
    model.n_outputs_ = saved_count(state["n_outputs"], "state.n_outputs")
    if not isinstance(state["single_output"], bool):
        raise ModelError("state.single_output must be true or false")
    if state["single_output"] and model.n_outputs_ != 1:
        raise ModelError(f"state.single_output is true but state.n_outputs is {model.n_outputs_}")
    model.single_output_ = state["single_output"]
    width = model._restore_shapes(state)
    model.x_scaler_ = Standardizer.from_json(state["x_scaler"], width, "state.x_scaler")
    model.y_scaler_ = Standardizer.from_json(state["y_scaler"], model.n_outputs_, "state.y_scaler")
    model.history_ = history_from_json(state["history"])
    model.best_epoch_ = saved_count(state["best_epoch"], "state.best_epoch", -1, 10**9)


_STATE_KEYS = (
    "n_features_in",
    "n_outputs",
    "single_output",
    "x_scaler",
    "y_scaler",
    "history",
    "best_epoch",
)


def train_epochs(
    max_epochs: int,
    stopper: EarlyStopping,
    epoch: Callable[[], tuple[float, float, float | None]],
) -> EarlyStopping:
    """Run ``epoch()`` up to ``max_epochs`` times, until ``stopper`` says stop.

    ``epoch()`` takes one optimiser step and returns the train and validation MAE
    (mm) and the validation score early stopping watches (None: the MAE).
    """
    for k in range(int(max_epochs)):
        train_mae, val_mae, score = epoch()
        if stopper.update(k, train_mae, val_mae, score=score):
            break
    return stopper


class TorchRegressor(RegressorMixin, BaseEstimator, abc.ABC):
    """Base of the torch estimators: the fit skeleton and the saved state.

    Subclasses keep their hyperparameters in their own ``__init__`` (the
    scikit-learn contract), including ``validation_fraction``, ``random_state``
    and ``n_threads``, and implement :meth:`_prepare`, :meth:`_train`,
    :meth:`_tensors` and :meth:`_rebuild`. After ``fit`` every one has
    ``n_features_in_``, ``n_outputs_``, ``single_output_``, ``x_scaler_``,
    ``y_scaler_``, ``history_`` and ``best_epoch_``.
    """

    validation_fraction: float
    random_state: int | None
    n_threads: int
    #: Fitted attribute whose presence means "fitted".
    _fitted_attribute = "history_"
    #: Bounds of saved hyperparameters (see :func:`check_saved_params`); sizes the
    #: subclasses add. Seeds as numpy takes them; threads as a machine has them.
    _saved_limits: ClassVar[dict[str, tuple[float, float]]] = {
        "random_state": (0, 2**32 - 1),
        "n_threads": (1, 256),
        "validation_fraction": (1e-9, 0.5),
        "max_epochs": (0, 10**9),
        "patience": (0, 10**9),
        "min_delta": (0.0, 0.999),
    }

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags

    def fit(self, X: Any, y: Any, groups: Any = None) -> TorchRegressor:
        """Fit the network (see the subclass for the shapes and units).

        Parameters
        ----------
        X : array-like of shape (n, n_features)
            Inputs (degrees).
        y : array-like of shape (n, n_outputs) or (n,)
            Tendon length changes in mm.
        groups : array-like of shape (n,), optional
            Group labels (e.g. ``target_id``) for the validation split.

        Returns
        -------
        self
        """
        self._check_params()
        X, y, self.single_output_ = check_fit_data(X, y)
        self._prepare(X, y)
        train, val = validation_split(len(X), self.validation_fraction, groups, self.random_state)
        with self._session() as gen:
            stopper = self._train(X, y, train, val, gen)
        self.history_ = stopper.history
        self.best_epoch_ = stopper.best_epoch
        self._after_fit()
        return self

    def _check_predict(self, X: Any) -> np.ndarray:
        check_is_fitted(self, self._fitted_attribute)
        return check_predict_data(X, self.n_features_in_, type(self).__name__)

    @contextlib.contextmanager
    def _session(self) -> Iterator[torch.Generator]:
        """The torch session of a fit or predict (a subclass may add its own settings)."""
        with torch_session(self.random_state, self.n_threads) as gen:
            yield gen

    # -- the saved state (what continuumlab.models.zoo writes and reads) ----------

    def state_tensors(self) -> dict[str, torch.Tensor]:
        """The fitted tensors, by name (written to the ``.pt`` file)."""
        check_is_fitted(self, self._fitted_attribute)
        return self._tensors()

    def state_json(self) -> dict[str, Any]:
        """The rest of the fitted state as JSON-safe values (written to the ``.json`` file)."""
        check_is_fitted(self, self._fitted_attribute)
        return {**self._extra_state(), **fitted_state_json(self)}

    @classmethod
    def from_saved_params(cls, params: dict[str, Any]) -> TorchRegressor:
        """A new estimator from saved hyperparameters, each checked (type, bounds).

        Raises
        ------
        ModelError
            An unknown name, a value of the wrong type or out of :attr:`_saved_limits`.
        """
        model = cls(**check_saved_params(cls, params, cls._saved_limits))
        model._check_params()
        return model

    def restore_state(self, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
        """Make this (unfitted) estimator the fitted one that :meth:`state_tensors` and
        :meth:`state_json` describe.

        Declared sizes are checked first, then the tensors against the shapes they
        imply; only then is a network built, so nothing is allocated from a size
        the tensors do not confirm.

        Raises
        ------
        ModelError
            Sizes out of range, or tensors that do not match the sizes and the
            hyperparameters.
        """
        restore_fitted_state(self, state)
        self._rebuild(tensors, state)

    # -- what a subclass provides ---------------------------------------------------

    def _check_params(self) -> None:
        """Check hyperparameters before any data are looked at."""

    @abc.abstractmethod
    def _prepare(self, X: np.ndarray, y: np.ndarray) -> None:
        """Check ``X`` against the hyperparameters; set shapes and scalers."""

    @abc.abstractmethod
    def _train(
        self,
        X: np.ndarray,
        y: np.ndarray,
        train: np.ndarray,
        val: np.ndarray,
        gen: torch.Generator,
    ) -> EarlyStopping:
        """Train inside the seeded session; keep the best network; return the stopper."""

    def _after_fit(self) -> None:
        """Derived fitted attributes, once ``history_`` is set."""

    @abc.abstractmethod
    def _tensors(self) -> dict[str, torch.Tensor]:
        """The fitted tensors, by name."""

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _restore_shapes(self, state: dict[str, Any]) -> int:
        """Set the shapes a subclass derives from the saved state (checked); return
        the width of the input scaler."""
        return int(self.n_features_in_)

    @abc.abstractmethod
    def _rebuild(self, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
        """Rebuild the network from saved tensors (the shared state is already set)."""
