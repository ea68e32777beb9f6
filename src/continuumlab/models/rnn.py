"""Recurrent network (``RNN``): the recent angle history along the path to tendon lengths.

With tendon friction the lengths that hold a target depend on how the robot
got there (hysteresis), so a static map from the current angles cannot be
exact. ``RNNRegressor`` reads the last ``window`` steps of the model inputs
along the collection path: in the benchmark these are the *measured* tip angles
(alpha, beta) of this row and of the rows before it on its trajectory
(:func:`lagged_targets` on the dataset's ``trajectory`` and ``step``), and it
predicts the tendon lengths at the current step. In deployment (inverse
kinematics in a control loop) the same history would be the commanded angles
of the previous steps instead.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch

from continuumlab.errors import ModelError
from continuumlab.models.saved import MAX_SIZE, check_tensors, saved_count
from continuumlab.models.torch_base import (
    EarlyStopping,
    Standardizer,
    TorchRegressor,
    mae_mm,
    train_epochs,
    warmup_cosine,
)

_CELLS = {"gru": torch.nn.GRU, "lstm": torch.nn.LSTM}


def lagged_targets(X, trajectory, step, window: int) -> np.ndarray:
    """Inputs for :class:`RNNRegressor`: each row's last ``window`` steps, oldest first.

    Parameters
    ----------
    X : array-like of shape (n, d)
        The model inputs, one row per measurement (any number of columns, e.g.
        yaw and pitch in degrees, or tip x, y, z in mm): the benchmark passes
        the measured ones (in deployment they would be the commanded ones).
    trajectory : array-like of shape (n,)
        Collection trajectory of each row (any hashable labels).
    step : array-like of shape (n,)
        Integer position of the row along its trajectory (0, 1, 2, ...). Two
        rows of one trajectory may not share a step.
    window : int
        Number of steps in each sequence (1 = the current row only).

    Returns
    -------
    ndarray of shape (n, d * window)
        Row ``i`` is ``[x(t-w+1), ..., x(t)]`` (each ``d`` wide) for the row's own
        step ``t`` along its trajectory, in the original row order. Before a
        trajectory's first row the sequence is padded by repeating that first
        row (the robot rested there before the path began). A missing step
        (a gap, e.g. after rows were dropped) is filled the same way, with the
        last row before it: the sequence holds ``window`` consecutive *steps*,
        never a row from further back than ``window - 1`` steps.

    Raises
    ------
    ModelError
        ``X`` is not two-dimensional or holds NaN; two rows of one
        trajectory have the same step, or a step is not an integer.

    Examples
    --------
    >>> X = [[0, 0], [10, 0], [20, 5], [0, 90]]
    >>> lagged_targets(X, trajectory=[0, 0, 0, 1], step=[0, 1, 2, 0], window=2)
    array([[ 0.,  0.,  0.,  0.],
           [ 0.,  0., 10.,  0.],
           [10.,  0., 20.,  5.],
           [ 0., 90.,  0., 90.]])

    Steps 1 and 3 are missing (rows dropped): step 2 sees step 0 across the gap,
    step 4 sees step 2.

    >>> lagged_targets([[0, 0], [20, 0], [40, 0]], [0, 0, 0], [0, 2, 4], window=2)
    array([[ 0.,  0.,  0.,  0.],
           [ 0.,  0., 20.,  0.],
           [20.,  0., 40.,  0.]])
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] < 1:
        raise ModelError(f"X must have shape (n, n_inputs), got {X.shape}")
    if not np.isfinite(X).all():
        row = int(np.flatnonzero(~np.isfinite(X).all(axis=1))[0])
        raise ModelError(f"X has a NaN or infinite value in row {row}")
    d = X.shape[1]
    window = int(window)
    if window < 1:
        raise ModelError(f"window must be a positive integer, got {window!r}")
    trajectory = np.asarray(trajectory)
    step = np.asarray(step)
    if trajectory.shape != (len(X),) or step.shape != (len(X),):
        raise ModelError(
            f"trajectory and step need one entry per row of X ({len(X)}), "
            f"got {trajectory.shape} and {step.shape}"
        )
    if len(X) and not np.all(np.isfinite(np.asarray(step, dtype=float))):
        raise ModelError("step must hold finite integer positions along the trajectory")
    if len(X) and not np.array_equal(np.asarray(step, dtype=float), np.round(step)):
        raise ModelError("step must hold integer positions along the trajectory (0, 1, 2, ...)")
    step = np.asarray(step, dtype=np.int64)
    out = np.empty((len(X), d * window))
    _, traj_index = np.unique(trajectory, return_inverse=True)
    for label in np.unique(traj_index):
        rows = np.flatnonzero(traj_index == label)
        rows = rows[np.argsort(step[rows], kind="stable")]
        steps = step[rows]
        repeated = np.flatnonzero(np.diff(steps) == 0)
        if repeated.size:
            raise ModelError(
                f"trajectory {trajectory[rows[0]]} has two rows at step {steps[repeated[0]]}: "
                "each step along a path must be measured once"
            )
        for lag in range(window):  # column block `lag` holds the row `window-1-lag` steps back
            # The latest row at or before step t - back; before the first row, the first row.
            back = window - 1 - lag
            pos = np.searchsorted(steps, steps - back, side="right") - 1
            out[rows, d * lag : d * lag + d] = X[rows[np.maximum(pos, 0)]]
    return out


class _SequenceNet(torch.nn.Module):
    """Recurrent cell over the angle sequence plus a linear skip from the current angles."""

    def __init__(self, cell: str, n_inputs: int, hidden: int, layers: int, n_outputs: int):
        super().__init__()
        self.rnn = _CELLS[cell](n_inputs, hidden, num_layers=layers, batch_first=True)
        self.head = torch.nn.Linear(hidden, n_outputs)
        # The tendon law is linear to first order; the skip carries it so the
        # recurrent part only learns the nonlinearity and the history effect.
        self.skip = torch.nn.Linear(n_inputs, n_outputs)

    def forward(self, seq: torch.Tensor) -> torch.Tensor:
        out, _ = self.rnn(seq)
        return self.head(out[:, -1]) + self.skip(seq[:, -1])


class RNNRegressor(TorchRegressor):
    """Recurrent network (GRU or LSTM) from the recent angle history to tendon lengths.

    The sequence is the (yaw, pitch) in degrees of the last ``window`` steps
    along the collection path, oldest first, ending with the step at which the
    tendon lengths were measured; the network reads it step by step and
    predicts L1..L3 (mm) at the last step. In the benchmark these are the
    *measured* angles of this row and the previous rows of its trajectory, built
    with :func:`lagged_targets` from a dataset's ``trajectory`` and ``step``
    columns; in deployment the history would be the commanded angles of the
    previous steps. Data without trajectory order has no history to read: use
    ``window=1``, and the inputs are just the current angles (n, 2).

    Parameters
    ----------
    window : int, default 1
        Sequence length; ``X`` must have ``2 * window`` columns (in general
        ``window`` times the number of inputs per step).
    cell : {"gru", "lstm"}, default "gru"
        Recurrent cell.
    hidden_size : int, default 16
        Units of the recurrent state.
    num_layers : int, default 1
        Stacked recurrent layers.
    max_epochs : int, default 500
        Most full-batch Adam steps.
    learning_rate : float, default 0.02
        Peak Adam step (warm-up, then cosine decay).
    weight_decay : float, default 0.0
        L2 penalty (AdamW) on all weights.
    patience : int, default 150
        Epochs without a better validation MAE before stopping.
    min_delta : float, default 0.0
        Least relative improvement of the validation MAE that resets the
        patience (:class:`~continuumlab.models.torch_base.EarlyStopping`).
    validation_fraction : float, default 0.1
        Share of rows (or of groups) held out for early stopping.
    random_state : int, default 0
        Seed of initialisation and of the validation split.
    n_threads : int, default 1
        Torch threads during fit and predict.

    Attributes
    ----------
    history_ : dict
        ``{"epoch": [...], "train_mae": [...], "val_mae": [...]}``, MAE in mm.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-90, 90, (200, 2))
    >>> Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732, -X[:, 1] / 1.732])
    >>> rnn = RNNRegressor(window=1, max_epochs=30).fit(X, Y)
    >>> rnn.predict(X[:4]).shape
    (4, 3)
    """

    def __init__(
        self,
        window: int = 1,
        cell: str = "gru",
        hidden_size: int = 16,
        num_layers: int = 1,
        max_epochs: int = 500,
        learning_rate: float = 0.02,
        weight_decay: float = 0.0,
        patience: int = 150,
        min_delta: float = 0.0,
        validation_fraction: float = 0.1,
        random_state: int | None = 0,
        n_threads: int = 1,
    ):
        self.window = window
        self.cell = cell
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.max_epochs = max_epochs
        self.learning_rate = learning_rate
        self.weight_decay = weight_decay
        self.patience = patience
        self.min_delta = min_delta
        self.validation_fraction = validation_fraction
        self.random_state = random_state
        self.n_threads = n_threads

    _fitted_attribute = "network_"
    _saved_limits: ClassVar[dict[str, tuple[float, float]]] = {
        **TorchRegressor._saved_limits,
        "window": (1, MAX_SIZE),
        "hidden_size": (1, 100_000),
        "num_layers": (1, 1000),
    }

    def _check_params(self) -> None:
        if int(self.window) < 1:
            raise ModelError(f"window must be a positive integer, got {self.window!r}")
        if self.cell not in _CELLS:
            raise ModelError(f"cell must be one of {sorted(_CELLS)}, got {self.cell!r}")

    def _sequences(self, X: np.ndarray) -> torch.Tensor:
        """(n, window*d) degrees -> standardised (n, window, d) tensor."""
        seq = X.reshape(len(X), self.window_, self.n_step_inputs_)
        return torch.tensor(self.x_scaler_.transform(seq), dtype=torch.float32)

    def _build(self) -> _SequenceNet:
        return _SequenceNet(
            self.cell,
            self.n_step_inputs_,
            int(self.hidden_size),
            int(self.num_layers),
            self.n_outputs_,
        )

    def _prepare(self, X: np.ndarray, y: np.ndarray) -> None:
        """``X`` (n, window * inputs per step): lagged (yaw, pitch) in degrees, oldest first
        (see :func:`lagged_targets`); ``y`` (n, 3): L1..L3 at the last step, in mm."""
        window = int(self.window)
        if X.shape[1] % window:
            raise ModelError(
                f"RNN with window={window} needs X of shape (n, {window} * inputs per step), "
                f"e.g. (n, {2 * window}) lagged targets from lagged_targets; got {X.shape[1]} "
                "columns; use window=1 for data without trajectory order"
            )
        self.window_, self.n_features_in_, self.n_outputs_ = window, X.shape[1], y.shape[1]
        self.n_step_inputs_ = X.shape[1] // window
        # One scaler per input, shared by all time steps: a lag is the same quantity.
        self.x_scaler_ = Standardizer.fit(X.reshape(-1, self.n_step_inputs_))
        self.y_scaler_ = Standardizer.fit(y)

    def _train(
        self,
        X: np.ndarray,
        y: np.ndarray,
        train: np.ndarray,
        val: np.ndarray,
        gen: torch.Generator,
    ) -> EarlyStopping:
        """Full-batch AdamW on the MSE, from the least-squares linear law on the skip."""
        seq = self._sequences(X)
        ys = torch.tensor(self.y_scaler_.transform(y), dtype=torch.float32)
        y_scale = torch.tensor(self.y_scaler_.scale, dtype=torch.float32)
        max_epochs = int(self.max_epochs)
        net = self._build()
        with torch.no_grad():
            current = torch.cat([seq[train, -1], torch.ones(len(train), 1)], dim=1)
            coef = torch.linalg.lstsq(current, ys[train]).solution
            net.skip.weight.copy_(coef[:-1].T)
            net.skip.bias.copy_(coef[-1])
            net.head.weight.mul_(0.1)
        optim = torch.optim.AdamW(
            net.parameters(),
            lr=float(self.learning_rate),
            weight_decay=float(self.weight_decay),
        )
        schedule = torch.optim.lr_scheduler.LambdaLR(optim, warmup_cosine(max_epochs))
        stopper = EarlyStopping(
            self.patience,
            lambda: {k: v.detach().clone() for k, v in net.state_dict().items()},
            min_delta=float(self.min_delta),
        )
        x_tr, y_tr, x_va, y_va = seq[train], ys[train], seq[val], ys[val]

        def epoch() -> tuple[float, float, None]:
            optim.zero_grad()
            pred = net(x_tr)
            loss = torch.nn.functional.mse_loss(pred, y_tr)
            loss.backward()
            optim.step()
            schedule.step()
            with torch.no_grad():
                train_mae = mae_mm(pred, y_tr, y_scale)
                val_mae = mae_mm(net(x_va), y_va, y_scale)
            return train_mae, val_mae, None

        train_epochs(max_epochs, stopper, epoch)
        best: dict[str, torch.Tensor] = stopper.best_state  # type: ignore[assignment]
        net.load_state_dict(best)
        self.network_ = net.eval()
        return stopper

    def predict(self, X) -> np.ndarray:
        """Tendon lengths (n, 3) in mm for lagged angles ``X`` (n, 2 * window) in degrees."""
        X = self._check_predict(X)
        with self._session(), torch.no_grad():
            out = self.network_(self._sequences(X)).double().numpy()
        out = self.y_scaler_.inverse(out)
        return out[:, 0] if self.single_output_ else out

    # -- the saved state (TorchRegressor.state_tensors / restore_state) -----------

    def _tensors(self) -> dict[str, torch.Tensor]:
        return dict(self.network_.state_dict())

    def _extra_state(self) -> dict[str, Any]:
        return {"window": self.window_}

    def _restore_shapes(self, state: dict[str, Any]) -> int:
        self.window_ = saved_count(state.get("window"), "state.window")
        if self.n_features_in_ % self.window_:
            raise ModelError(
                f"state.n_features_in {self.n_features_in_} is not a multiple of "
                f"state.window {self.window_}"
            )
        self.n_step_inputs_ = self.n_features_in_ // self.window_
        return self.n_step_inputs_

    def _tensor_shapes(self) -> dict[str, tuple[int, ...]]:
        """Shape of every tensor of the network the sizes declare (PyTorch's names)."""
        gates = {"gru": 3, "lstm": 4}[self.cell]
        hidden, d, k = int(self.hidden_size), self.n_step_inputs_, self.n_outputs_
        shapes: dict[str, tuple[int, ...]] = {}
        for layer in range(int(self.num_layers)):
            fan_in = d if layer == 0 else hidden
            shapes[f"rnn.weight_ih_l{layer}"] = (gates * hidden, fan_in)
            shapes[f"rnn.weight_hh_l{layer}"] = (gates * hidden, hidden)
            shapes[f"rnn.bias_ih_l{layer}"] = (gates * hidden,)
            shapes[f"rnn.bias_hh_l{layer}"] = (gates * hidden,)
        shapes |= {
            "head.weight": (k, hidden),
            "head.bias": (k,),
            "skip.weight": (k, d),
            "skip.bias": (k,),
        }
        return shapes

    def _rebuild(self, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
        self._check_params()
        # Shapes first, from the checked sizes: the network below then allocates
        # exactly what the tensor file already holds.
        check_tensors(tensors, self._tensor_shapes(), "RNN")
        net = self._build()
        try:
            net.load_state_dict(tensors)
        except (RuntimeError, KeyError) as exc:
            raise ModelError(f"RNN tensors do not match its hyperparameters: {exc}") from None
        self.network_ = net.eval()
