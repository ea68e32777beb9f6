"""The learned maps as surfaces: each model's tendon lengths over a (yaw, pitch) grid.

Read by the report's interactive 3D plot and its static image; the models are
the benchmark's saved final fits.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray


class FittedModelCommand:
    """A fitted model as a controller: targets (n, 2) in degrees -> L (n, 3) in mm.

    A model that reads a history of ``window`` steps (the RNN) is given the
    target as held for that long: the steady state of a held command, which is
    what the sweep and these surfaces ask for.

    Examples
    --------
    >>> from sklearn.linear_model import LinearRegression
    >>> m = LinearRegression().fit([[0, 0], [1, 0], [0, 1]], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> FittedModelCommand(m, "lin")([[1.0, 1.0]]).round(6).tolist()
    [[1.0, 1.0, 0.0]]
    """

    def __init__(self, model: Any, name: str) -> None:
        self.model, self.name = model, name
        params = model.get_params() if hasattr(model, "get_params") else {}
        self.window = int(params.get("window", 1) or 1)

    def __call__(self, targets: Any) -> NDArray[np.float64]:
        X = np.atleast_2d(np.asarray(targets, dtype=float))
        if self.window > 1:
            X = np.tile(X, (1, self.window))
        return np.asarray(self.model.predict(X), dtype=float)


def load_commands(benchmark_dir: str | Path, names: list[str]) -> dict[str, FittedModelCommand]:
    """The saved final fits of ``names`` from ``DIR/benchmark/models`` (missing ones left out).

    A benchmark run with a prior (``prior.json`` beside ``models/``) saved residual models:
    each gets its prior added back (:func:`~continuumlab.collection.prior.add_prior`, as
    the run's later stages do), so a surface is always the whole map, never a residual.
    """
    from continuumlab.collection.prior import add_prior, recorded_prior
    from continuumlab.errors import ModelError
    from continuumlab.models.zoo import load_model_once

    prior = recorded_prior(benchmark_dir)
    own = f"prior:{prior.name}" if prior is not None else None
    models = {}
    for name in names:
        if name == own:
            continue
        try:
            models[name] = load_model_once(Path(benchmark_dir) / "models" / name)
        except ModelError:
            continue
    if prior is not None:
        whole = add_prior(models, prior)
        models = {n: whole[n] for n in names if n in whole}
    return {name: FittedModelCommand(model, name) for name, model in models.items()}


def model_surfaces(
    commands: dict[str, FittedModelCommand],
    alpha_range: tuple[float, float],
    beta_range: tuple[float, float],
    points: int = 31,
) -> dict[str, Any]:
    """Every model's prediction on a ``points`` x ``points`` grid.

    Returns
    -------
    dict
        ``alpha`` (points,), ``beta`` (points,) in degrees, and ``models``:
        name -> ndarray of shape (3, points, points), ``[j, i_beta, i_alpha]`` the
        length of tendon j+1 in mm.
    """
    a = np.linspace(*alpha_range, points)
    b = np.linspace(*beta_range, points)
    A, B = np.meshgrid(a, b)  # rows: beta, columns: alpha (plotly's z[y][x])
    grid = np.column_stack([A.ravel(), B.ravel()])
    models = {}
    for name, command in commands.items():
        Y = command(grid)
        models[name] = Y.T.reshape(Y.shape[1], points, points)
    return {"alpha": a, "beta": b, "models": models}
