"""Models for tens of thousands of rows: size switches and memory estimates.

The zoo's defaults are tuned for the default dataset (about 1,500 training
rows). On a real robot's recording of 30,000 rows two of them would not
finish: an exact kernel SVR costs O(n²) to O(n³) per output, and an exact GP
O(n²) memory (the GP switches to its sparse posterior itself, see
:mod:`continuumlab.models.gpr`). :func:`for_size` swaps a model for its
large-data form above a stated size and says so in one line for the
leaderboard's notes; :func:`memory_bytes` estimates what a fit needs so that
a model that would not fit in memory is skipped with a reason, not killed.
"""

from __future__ import annotations

import os
from typing import Any

from sklearn.base import clone
from sklearn.compose import TransformedTargetRegressor
from sklearn.ensemble import GradientBoostingRegressor, HistGradientBoostingRegressor
from sklearn.kernel_approximation import Nystroem
from sklearn.multioutput import MultiOutputRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR, LinearSVR

#: Above this many training rows the RBF SVR becomes Nystroem features + a linear SVR.
SVR_MAX_ROWS = 5000
#: Above this many training rows gradient boosting grows its trees on binned inputs.
GB_MAX_ROWS = 10_000
#: Nystroem components of the large-data SVR (an RBF feature map of this rank).
NYSTROEM_COMPONENTS = 800
#: Row-epochs of the recurrent network's training (its cost grows with rows x epochs):
#: the default dataset's 1,168 training rows x 500 epochs stay far below, unchanged.
RNN_ROW_EPOCHS = 4_000_000


def _boosting(model: Any) -> GradientBoostingRegressor | None:
    """The booster of the zoo's GB layout (one GradientBoostingRegressor per output), or None."""
    if isinstance(model, MultiOutputRegressor) and isinstance(
        model.estimator, GradientBoostingRegressor
    ):
        return model.estimator
    return None


def _svr_parts(model: Any) -> tuple[Pipeline, SVR] | None:
    """The (pipeline, SVR) of the zoo's SVR layout, or None for any other model."""
    if not isinstance(model, TransformedTargetRegressor):
        return None
    pipe = model.regressor
    if not isinstance(pipe, Pipeline) or "svr" not in pipe.named_steps:
        return None
    step = pipe.named_steps["svr"]
    inner = step.estimator if isinstance(step, MultiOutputRegressor) else step
    return (pipe, inner) if isinstance(inner, SVR) else None


def for_size(name: str, model: Any, n_rows: int, seed: int = 0) -> tuple[Any, str | None]:
    """``model`` as it should be fitted on ``n_rows`` training rows, and a note if changed.

    Above :data:`SVR_MAX_ROWS` rows an RBF SVR (the zoo's layout: scaled inputs
    and outputs, one SVR per output) becomes a Nystroem approximation of the
    same RBF kernel (:data:`NYSTROEM_COMPONENTS` components, same gamma) and a
    linear epsilon-insensitive SVR with the same C and epsilon per output: the
    same model class at O(n m) cost instead of O(n²) or worse. A recurrent
    network (a model with ``window`` and ``max_epochs``) trains full-batch, so
    its cost is rows x epochs: its epochs are capped at :data:`RNN_ROW_EPOCHS`
    / rows. Above :data:`GB_MAX_ROWS` gradient boosting (one booster per
    output) grows the same trees on binned inputs (scikit-learn's histogram
    booster), an order of magnitude faster. Other models are returned unchanged.

    Parameters
    ----------
    name : str
        Model name for the note.
    model : estimator
        Unfitted.
    n_rows : int
        Training rows of the final fit.
    seed : int
        Seed of the Nystroem sample.

    Returns
    -------
    (estimator, str or None)
    """
    params = model.get_params() if hasattr(model, "get_params") else {}
    if "window" in params and "max_epochs" in params:
        epochs = int(params["max_epochs"])
        cap = max(RNN_ROW_EPOCHS // max(int(n_rows), 1), 50)
        if epochs > cap:
            patience = min(int(params.get("patience", cap)), max(cap // 3, 10))
            note = (
                f"{name}: {n_rows} training rows; its full-batch epochs are capped at {cap} "
                f"(of {epochs}, early-stopping patience {patience}) to keep the fit within "
                f"{RNN_ROW_EPOCHS:,} row-epochs."
            )
            return clone(model).set_params(max_epochs=cap, patience=patience), note
        return model, None
    boosted = _boosting(model)
    if boosted is not None:
        if n_rows <= GB_MAX_ROWS:
            return model, None
        hist = MultiOutputRegressor(
            HistGradientBoostingRegressor(
                max_iter=int(boosted.n_estimators),
                learning_rate=float(boosted.learning_rate),
                max_depth=boosted.max_depth,
                max_leaf_nodes=None,
                early_stopping=False,
                random_state=boosted.random_state,
            )
        )
        note = (
            f"{name}: {n_rows} training rows is above {GB_MAX_ROWS}, so its trees are grown on "
            f"binned inputs (HistGradientBoostingRegressor, 255 bins; same {boosted.n_estimators} "
            f"depth-{boosted.max_depth} trees per output, learning rate {boosted.learning_rate:g})."
        )
        return hist, note
    parts = _svr_parts(model)
    if parts is None or n_rows <= SVR_MAX_ROWS:
        return model, None
    _, svr = parts
    components = min(NYSTROEM_COMPONENTS, n_rows)
    gamma = svr.gamma if isinstance(svr.gamma, int | float) else None
    large = TransformedTargetRegressor(
        regressor=Pipeline(
            [
                ("scale", StandardScaler()),
                (
                    "features",
                    Nystroem(kernel="rbf", gamma=gamma, n_components=components, random_state=seed),
                ),
                (
                    "svr",
                    MultiOutputRegressor(
                        LinearSVR(
                            C=float(svr.C),
                            epsilon=float(svr.epsilon),
                            loss="squared_epsilon_insensitive",
                            dual=False,
                            max_iter=5000,
                            random_state=seed,
                        )
                    ),
                ),
            ]
        ),
        transformer=clone(model.transformer) if model.transformer is not None else None,
    )
    note = (
        f"{name}: {n_rows} training rows is above {SVR_MAX_ROWS}, so its RBF kernel is "
        f"approximated by {components} Nystroem components (gamma {gamma}) and fitted by a "
        f"linear SVR (C {svr.C:g}, epsilon {svr.epsilon:g}, squared epsilon-insensitive loss)."
    )
    return large, note


def cap_epochs(name: str, model: Any, max_epochs: int) -> tuple[Any, str | None]:
    """``model`` trained for at most ``max_epochs`` epochs, and a note if that changed it.

    For the networks (a model with ``max_epochs`` and ``patience``, the zoo's BNN
    and RNN): their learning-rate schedules span ``max_epochs``, so a capped
    network still warms up and decays, in fewer steps, and its early-stopping
    patience is at most the cap. A quick look (``run --quick``) sets the cap;
    with fewer epochs a network is less accurate than its defaults make it, so the
    note says so in the leaderboard. Other models are returned unchanged.

    Examples
    --------
    >>> from continuumlab.models.zoo import make_model
    >>> capped, note = cap_epochs("BNN", make_model("BNN"), 150)
    >>> capped.get_params()["max_epochs"], note.split(";")[0]
    (150, 'BNN: trained for at most 150 epochs (of 600)')
    >>> cap_epochs("Ridge", make_model("Ridge"), 150)[1] is None
    True
    """
    params = model.get_params() if hasattr(model, "get_params") else {}
    if "max_epochs" not in params or "patience" not in params:
        return model, None
    epochs = int(params["max_epochs"])
    if epochs <= int(max_epochs):
        return model, None
    patience = min(int(params["patience"]), int(max_epochs))
    note = (
        f"{name}: trained for at most {max_epochs} epochs (of {epochs}); "
        f"[benchmark] max_epochs, which a quick look sets: it is less accurate than with its "
        f"own epochs."
    )
    return clone(model).set_params(max_epochs=int(max_epochs), patience=patience), note


def memory_bytes(model: Any, n_rows: int, n_features: int, n_outputs: int) -> int:
    """Estimated peak memory (bytes) of fitting ``model`` on ``n_rows`` rows.

    A model's own ``memory_bytes(n, d, k)`` when it has one (the GP); an RBF
    SVR's kernel cache (``cache_size`` MB) plus its support vectors; forests
    about 100 bytes per node with 2 n nodes per tree; everything else a few
    copies of the data.
    """
    n, d, k = int(n_rows), int(n_features), int(n_outputs)
    own = getattr(model, "memory_bytes", None)
    if callable(own):
        return int(own(n, d, k))
    data = 8 * n * (d + k) * 6
    parts = _svr_parts(model)
    if parts is not None:
        return data + int(parts[1].cache_size * 2**20) + 8 * n * d
    trees = getattr(model, "n_estimators", None)
    if trees is not None and hasattr(model, "estimators_") is False and hasattr(model, "criterion"):
        return data + 100 * 2 * n * int(trees)
    return data


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable`` on Linux, else physical memory)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30
