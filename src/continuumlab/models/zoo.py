"""The model zoo: eight regressors from target angles to tendon lengths, by short name.

Every model maps targets ``X`` (n, 2) -- yaw alpha and pitch beta in degrees --
to tendon length changes ``Y`` (n, 3) -- L1, L2, L3 in mm -- or, on a user's
data, any number of inputs to any number of outputs, and follows the
scikit-learn estimator contract (``fit``/``predict``, ``get_params``, ``clone``),
with any scaling it needs inside it. The short names (``RF``, ``GB``, ``Lasso``,
``Ridge``, ``SVR``, ``GPR``, ``BNN``, ``RNN``) are the names in the CLI, in
files and in tables. More models join through :func:`register_model`.

Defaults are tuned for the default dataset: about 1,800 rows (361 targets x 5
repeats), angles within +-90 deg, smooth outputs of tens of mm, and the default
noise (:class:`continuumlab.collection.noise.Noise`: 0.02 mm on each tendon length plus
0.1 deg on each measured angle, which through the map's slope of about 0.6 mm/deg
adds up to an effective scatter of about 0.07 mm per length), and a whole benchmark
(8 models x 6 fits) timed by ``benchmarks/benchmark_stage.py``.

Fitted models are stored without pickle (:func:`save_model`, :func:`load_model`):

``<stem>.skops``
    scikit-learn models, written by ``skops.io.dump`` and read back with an
    explicit list of trusted types; a file holding any other type is refused.
``<stem>.pt`` + ``<stem>.json``
    PyTorch models (``BNN``, ``RNN``): tensors only (``torch.save`` of the
    state, read with ``weights_only=True``), and JSON with the class name,
    the hyperparameters, the input/output scalers, the training history,
    the SHA-256 of the ``.pt`` file (a swapped or edited tensor file is refused)
    and its own ``description_sha256`` (an edited number is refused too).

Loading checks before anything runs: a ``.skops`` model's trees and arrays
(:mod:`continuumlab.models.integrity`: a damaged tree can crash compiled
``predict``), a torch model's declared sizes, hyperparameters and tensor shapes
(:mod:`continuumlab.models.saved`: nothing is allocated from a size the tensors
do not confirm); then one test prediction. Any failure is a :class:`ModelError`
naming the file and the field.

The benchmark writes ``DIR/models/<NAME>.skops`` or ``.pt`` + ``.json``.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import skops.io as sio
import torch
from sklearn.base import BaseEstimator
from sklearn.compose import TransformedTargetRegressor
from sklearn.ensemble import GradientBoostingRegressor, RandomForestRegressor
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import Lasso, Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR
from sklearn.utils.validation import check_is_fitted
from skops.io.exceptions import UntrustedTypesFoundException

from continuumlab.errors import ModelError
from continuumlab.io import atomic_path
from continuumlab.models.bnn import BayesianNNRegressor
from continuumlab.models.gpr import IndependentGPRegressor
from continuumlab.models.integrity import check_loaded_model, probe_prediction
from continuumlab.models.rnn import RNNRegressor
from continuumlab.models.saved import read_json_document
from continuumlab.models.torch_base import TorchRegressor
from continuumlab.settings import MODEL_NAMES as BUILT_IN_MODELS

MODEL_NAMES: tuple[str, ...] = BUILT_IN_MODELS  # declared once, with the settings
"""The eight built-in models, in the order of every table."""

#: File-format marker and version written into every torch model's JSON.
FORMAT = "continuumlab.model"
FORMAT_VERSION = 1

# Types that a .skops file of a built-in model may hold beyond skops' own
# defaults. Listed by hand on purpose: load_model refuses any other type.
TRUSTED_SKOPS_TYPES: tuple[str, ...] = (
    "continuumlab.models.gpr.IndependentGPRegressor",
    "continuumlab.models.gpr.SparsePosterior",
    "sklearn.gaussian_process.kernels.ConstantKernel",
    "sklearn.gaussian_process.kernels.Product",
    "sklearn.gaussian_process.kernels.RBF",
    "sklearn.gaussian_process.kernels.Matern",
    "sklearn.gaussian_process.kernels.Sum",
    "sklearn.gaussian_process.kernels.WhiteKernel",
    "sklearn.tree._tree.Tree",
)

#: The torch models a ``.json`` description may name (by class name, as saved).
_TORCH_CLASSES: dict[str, type[TorchRegressor]] = {
    "BayesianNNRegressor": BayesianNNRegressor,
    "RNNRegressor": RNNRegressor,
}


@dataclass(frozen=True)
class _Entry:
    factory: Callable[[int], BaseEstimator]
    description: str
    trusted_types: tuple[str, ...] = field(default=())


# -- the built-in factories ------------------------------------------------------


def _random_forest(seed: int) -> BaseEstimator:
    # Multi-output natively; fully grown trees average the repeats of each target.
    # 100 trees: more do not help on a 10-degree grid and cost control-loop latency.
    return RandomForestRegressor(n_estimators=100, n_jobs=1, random_state=seed)


def _gradient_boosting(seed: int) -> BaseEstimator:
    # One booster per tendon; depth 3 allows the alpha-beta interaction terms.
    return MultiOutputRegressor(
        GradientBoostingRegressor(
            n_estimators=400, learning_rate=0.1, max_depth=3, random_state=seed
        )
    )


def _lasso(seed: int) -> BaseEstimator:
    return Pipeline(
        [
            ("scale", StandardScaler()),
            ("lasso", Lasso(alpha=1e-3, max_iter=10_000, random_state=seed)),
        ]
    )


def _ridge(seed: int) -> BaseEstimator:
    return Pipeline([("scale", StandardScaler()), ("ridge", Ridge(alpha=1e-3, random_state=seed))])


def _svr(seed: int) -> BaseEstimator:
    # RBF SVR on standardised inputs and outputs. epsilon = 0.005 output std is
    # of the order of the effective noise (0.02 mm on the lengths plus 0.1 deg on the
    # angles, about 0.07 mm through the map's slope, of tens of mm): a tube any tighter makes
    # every row a support vector and the fit slow, any wider costs accuracy. libsvm's stopping
    # tolerance stays at its 1e-3: 1e-2 halves the fit but costs 13 % in CV MSE (issue 22).
    return TransformedTargetRegressor(
        regressor=Pipeline(
            [
                ("scale", StandardScaler()),
                (
                    "svr",
                    MultiOutputRegressor(SVR(C=100.0, epsilon=0.005, gamma=0.2, cache_size=500)),
                ),
            ]
        ),
        transformer=StandardScaler(),
    )


def _gaussian_process(seed: int) -> BaseEstimator:
    return IndependentGPRegressor(random_state=seed)


def _bayesian_nn(seed: int) -> BaseEstimator:
    return BayesianNNRegressor(random_state=seed)


def _recurrent(seed: int) -> BaseEstimator:
    return RNNRegressor(window=4, random_state=seed)


_REGISTRY: dict[str, _Entry] = {
    "RF": _Entry(_random_forest, "Random forest, 100 fully grown trees"),
    "GB": _Entry(_gradient_boosting, "Gradient boosting, 400 depth-3 trees per tendon"),
    "Lasso": _Entry(_lasso, "Lasso (L1) linear regression on standardised angles"),
    "Ridge": _Entry(_ridge, "Ridge (L2) linear regression on standardised angles"),
    "SVR": _Entry(_svr, "Support vector regression, RBF kernel, one per tendon"),
    "GPR": _Entry(_gaussian_process, "Gaussian process per tendon, Matérn 5/2 + white noise"),
    "BNN": _Entry(_bayesian_nn, "Bayesian neural network (Pyro SVI), mean and std"),
    "RNN": _Entry(_recurrent, "GRU over the measured angles of the last 4 steps of a trajectory"),
}


# -- registry --------------------------------------------------------------------


def available_models() -> tuple[str, ...]:
    """Names of all models: the eight built-ins first, then registered ones."""
    return tuple(_REGISTRY)


def _resolve(name: str) -> str:
    if name in _REGISTRY:
        return name
    folded = {known.lower(): known for known in _REGISTRY}
    if isinstance(name, str) and name.lower() in folded:
        return folded[name.lower()]
    raise ModelError(f"unknown model {name!r}; known models: {', '.join(_REGISTRY)}")


def register_model(
    name: str,
    factory: Callable[[int], BaseEstimator],
    description: str,
    trusted_types: Iterable[str] = (),
) -> None:
    """Add a model to the zoo.

    Parameters
    ----------
    name : str
        Short name (letters, digits, ``-`` or ``_``), used in the CLI, files and tables.
    factory : callable
        ``factory(seed) -> estimator``: a new unfitted scikit-learn compatible
        regressor from (n, 2) targets in degrees to (n, 3) lengths in mm.
    description : str
        One line for tables and ``--help``.
    trusted_types : iterable of str, optional
        Fully qualified type names its ``.skops`` file may hold beyond the
        built-in list (see ``skops.io.get_untrusted_types``).
    """
    if (
        not isinstance(name, str)
        or not name
        or not name.replace("-", "").replace("_", "").isalnum()
    ):
        raise ModelError(f"model name must be letters, digits, '-' or '_', got {name!r}")
    if name.lower() in {known.lower() for known in _REGISTRY}:
        raise ModelError(
            f"model {name!r} is already registered; known models: {', '.join(_REGISTRY)}"
        )
    if not callable(factory):
        raise ModelError(f"factory for model {name!r} must be callable, got {factory!r}")
    _REGISTRY[name] = _Entry(factory, str(description), tuple(trusted_types))


def model_description(name: str) -> str:
    """One-line description of a model by short name."""
    return _REGISTRY[_resolve(name)].description


def _set_short_params(model: BaseEstimator, params: dict, name: str) -> BaseEstimator:
    """``set_params`` that also accepts the last part of a nested name (``alpha``
    for ``ridge__alpha``), as long as it names exactly one parameter."""
    known = model.get_params(deep=True)
    full = {}
    for key, value in params.items():
        if key in known:
            full[key] = value
            continue
        matches = [k for k in known if k.endswith(f"__{key}")]
        if len(matches) != 1:
            hint = "it is ambiguous: " + ", ".join(matches) if matches else "it is not a parameter"
            raise ModelError(
                f"model {name!r} has no parameter {key!r} ({hint}); "
                f"parameters: {', '.join(sorted(known))}"
            )
        full[matches[0]] = value
    return model.set_params(**full)


def make_model(name: str, seed: int = 0, **params) -> BaseEstimator:
    """A new, unfitted model by short name.

    Parameters
    ----------
    name : str
        One of :func:`available_models` (case-insensitive).
    seed : int, default 0
        Random state of the model (ignored by models without randomness).
    **params
        Hyperparameters to override, by their ``get_params`` name
        (``ridge__alpha``) or, where unambiguous, its last part (``alpha``).
        For ``RNN`` on data without trajectory order pass ``window=1``.

    Returns
    -------
    estimator
        Maps (n, 2) targets in degrees to (n, 3) tendon lengths in mm.

    Examples
    --------
    >>> make_model("Ridge", alpha=1e-6).get_params()["ridge__alpha"]
    1e-06
    >>> make_model("XGB")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    continuumlab.errors.ModelError: unknown model 'XGB'; known models: RF, GB, Lasso, ..., RNN
    """
    key = _resolve(name)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ModelError(f"seed must be a whole number, got {seed!r:.40}")
    model = _REGISTRY[key].factory(int(seed))
    return _set_short_params(model, params, key) if params else model


def default_zoo(seed: int = 0, names: Iterable[str] | None = None) -> dict[str, BaseEstimator]:
    """New unfitted models by short name, in the zoo's order (built-ins as ``MODEL_NAMES``).

    Parameters
    ----------
    seed : int, default 0
        Random state of every model.
    names : iterable of str, optional
        A subset (case-insensitive); default the eight built-ins.

    Returns
    -------
    dict of str to estimator

    Examples
    --------
    >>> list(default_zoo(names=["gpr", "GB"]))
    ['GB', 'GPR']
    """
    wanted = MODEL_NAMES if names is None else {_resolve(n) for n in names}
    return {name: make_model(name, seed) for name in _REGISTRY if name in wanted}


# -- persistence -----------------------------------------------------------------

_SUFFIXES = (".skops", ".pt", ".json")


def _stem(path: str | os.PathLike[str]) -> Path:
    if not isinstance(path, str | os.PathLike) or not str(path).strip():
        raise ModelError(f"a model path must be a non-empty path, got {path!r:.60}")
    path = Path(path)
    if not path.name:
        raise ModelError(f"a model path must name a file, got {str(path)!r}")
    return path.with_suffix("") if path.suffix in _SUFFIXES else path


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_model(model: BaseEstimator, path: str | os.PathLike[str]) -> Path:
    """Write a fitted model without pickle; return the main file's path.

    Parameters
    ----------
    model : estimator
        A fitted model of the zoo (or any scikit-learn estimator whose types
        are trusted, see :func:`register_model`).
    path : path-like
        File stem, e.g. ``DIR/models/GB``; a ``.skops``/``.pt``/``.json``
        suffix is replaced. scikit-learn models go to ``<stem>.skops``; torch
        models to ``<stem>.pt`` (tensors) and ``<stem>.json`` (everything else).

    Returns
    -------
    Path
        ``<stem>.skops`` or ``<stem>.json``: the file :func:`load_model` reads.
    """
    stem = _stem(path)
    if isinstance(model, BaseEstimator):
        try:
            check_is_fitted(model)
        except NotFittedError:
            raise ModelError(
                f"cannot save {type(model).__name__} to {stem}: it is not fitted"
            ) from None
        except TypeError:  # no fit method: scikit-learn cannot tell
            pass
    if isinstance(model, TorchRegressor):
        tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_tensors().items()}
        pt, meta = stem.with_suffix(".pt"), stem.with_suffix(".json")
        # Serialised in memory, written by Python: a full disk is then an OSError that
        # atomic_path names (torch's own writer reports it as a bare RuntimeError).
        buffer = io.BytesIO()
        torch.save(tensors, buffer)
        with atomic_path(pt) as tmp:
            tmp.write_bytes(buffer.getvalue())
            digest = _sha256(tmp)
        params = {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in model.get_params(deep=False).items()
        }
        document = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "class": type(model).__name__,
            "params": params,
            "state": model.state_json(),
            "tensors_file": pt.name,
            "tensors_sha256": digest,
        }
        document["description_sha256"] = description_sha256(document)
        with atomic_path(meta) as tmp:
            tmp.write_text(json.dumps(document, indent=1))
        return meta
    if not isinstance(model, BaseEstimator):
        raise ModelError(f"cannot save {type(model).__name__}: not a scikit-learn estimator")
    target = stem.with_suffix(".skops")
    with atomic_path(target) as tmp:
        sio.dump(model, tmp)
    return target


def _trusted_types() -> set[str]:
    trusted = set(TRUSTED_SKOPS_TYPES)
    for entry in _REGISTRY.values():
        trusted.update(entry.trusted_types)
    return trusted


def _load_skops(path: Path) -> BaseEstimator:
    try:
        # skops refuses, before building anything, every type that is neither in
        # its own safe defaults nor in this explicit list.
        model = sio.load(path, trusted=sorted(_trusted_types()))
    except UntrustedTypesFoundException as exc:
        raise ModelError(f"{path}: refusing to load untrusted types ({exc})") from None
    except Exception as exc:  # any parse failure means the file is not a skops model
        raise ModelError(
            f"{path}: not a readable .skops model file ({type(exc).__name__}: {exc})"
        ) from None
    if not (isinstance(model, BaseEstimator) and hasattr(model, "predict")):
        raise ModelError(f"{path}: holds a {type(model).__name__}, not a fitted model")
    try:
        check_is_fitted(model)
    except NotFittedError:
        raise ModelError(f"{path}: holds an unfitted {type(model).__name__}") from None
    except TypeError:  # no fit method: the test prediction below decides
        pass
    # Trusted types can still hold arrays that crash or hang compiled predict code
    # (a tree child index past the last node): check them all before returning.
    check_loaded_model(model, str(path))
    return model


def _load_torch(meta: Path) -> BaseEstimator:
    document = read_json_document(meta)
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise ModelError(f"{meta}: not a continuumlab model description (no format {FORMAT!r})")
    if document.get("format_version") != FORMAT_VERSION:
        raise ModelError(
            f"{meta}: format_version {_short(document.get('format_version'))} is not supported "
            f"(this continuumlab reads {FORMAT_VERSION})"
        )
    # Files written before the description carried its own hash have none; a file
    # that has one must match it, so an edited number is refused, not used.
    recorded = document.get("description_sha256")
    if recorded is not None and recorded != description_sha256(document):
        raise ModelError(
            f"{meta}: its content does not match its description_sha256; the file was edited "
            "or damaged (save the model again)"
        )
    cls = _TORCH_CLASSES.get(str(document.get("class")))
    if cls is None:
        raise ModelError(
            f"{meta}: unknown model class {_short(document.get('class'))}; "
            f"known: {', '.join(_TORCH_CLASSES)}"
        )
    name = document.get("tensors_file")
    # A bare file name beside the description: no folders, no '..', no absolute path,
    # so a changed description cannot point the loader at another file.
    if not isinstance(name, str) or not name or name in (".", "..") or Path(name).name != name:
        raise ModelError(
            f"{meta}: tensors_file must be the bare name of a file beside it, got {_short(name)}"
        )
    pt = meta.with_name(name)
    if not pt.is_file():
        raise ModelError(f"{meta}: its tensor file {name!r} is missing")
    if _sha256(pt) != document.get("tensors_sha256"):
        raise ModelError(
            f"{pt}: SHA-256 does not match {meta.name}; the file was changed or swapped"
        )
    try:
        tensors = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as exc:  # weights_only refuses anything but tensors and plain containers
        raise ModelError(f"{pt}: not a tensor file ({type(exc).__name__}: {exc})") from None
    if not isinstance(tensors, dict) or not all(
        isinstance(v, torch.Tensor) for v in tensors.values()
    ):
        raise ModelError(f"{pt}: expected a mapping of names to tensors")
    for key in ("params", "state"):
        if not isinstance(document.get(key), dict):
            raise ModelError(
                f"{meta}: {key!r} must be a JSON object, got {type(document.get(key)).__name__}"
            )
    try:
        model = cls.from_saved_params(document["params"])
        model.restore_state(tensors, document["state"])
    except ModelError as exc:
        raise ModelError(f"{meta}: {exc}") from None
    except (TypeError, KeyError, ValueError, AttributeError, IndexError) as exc:
        raise ModelError(
            f"{meta}: inconsistent model description ({type(exc).__name__}: {exc})"
        ) from None
    probe_prediction(model, str(meta))
    return model


def _short(value: object, limit: int = 60) -> str:
    """``repr`` of a value from a file, cut short: a 5,000-digit number is not echoed."""
    text = repr(value) if not isinstance(value, int) or value.bit_length() < 200 else "<huge int>"
    return text if len(text) <= limit else text[:limit] + "..."


def description_sha256(document: dict) -> str:
    """SHA-256 of a model description without its own ``description_sha256`` entry.

    Over the canonical JSON (sorted keys, no spaces), so re-indenting the file
    keeps it valid and any changed value does not. An integrity check against
    damage and hand edits, not a signature: whoever can write the file can
    write a matching hash.
    """
    body = {k: v for k, v in document.items() if k != "description_sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def load_model(path: str | os.PathLike[str]) -> BaseEstimator:
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : path-like
        The stem or any of its files (``.skops``, ``.json`` or ``.pt``).

    Returns
    -------
    estimator
        The fitted model; its predictions equal the saved model's.

    Raises
    ------
    ModelError
        No such model, or a file that is corrupt, changed, foreign or holds
        types that are not on the trusted list.
    """
    stem = _stem(path)
    skops_file, meta = stem.with_suffix(".skops"), stem.with_suffix(".json")
    if Path(path).suffix == ".skops" or (skops_file.is_file() and not meta.is_file()):
        if not skops_file.is_file():
            raise ModelError(f"{skops_file}: no such model file")
        return _load_skops(skops_file)
    if meta.is_file():
        return _load_torch(meta)
    raise ModelError(f"{stem}: no model file ({stem.name}.skops or {stem.name}.json + .pt)")


#: Models read (or saved) once: resolved stem -> (file stamp, model), newest last; a few runs'.
_LOADED: dict[str, tuple[tuple[tuple[str, int, int], ...], BaseEstimator]] = {}
_LOADED_MAX = 16


def load_model_once(path: str | os.PathLike[str]) -> BaseEstimator:
    """:func:`load_model`, read once per process while the model's files are unchanged.

    The stages of a run (transfer functions, closed loop, report) read the same
    saved fits; skops audits every node of a forest on each load (seconds per
    model). A file written again (another size or modification time) is read
    again. The model is shared: callers only predict with it.

    Parameters
    ----------
    path : path-like
        As for :func:`load_model`.

    Returns
    -------
    estimator
    """
    stem = _stem(path)
    key, stamp = str(stem.resolve()) + "|" + Path(path).suffix, _file_stamp(stem)
    hit = _LOADED.pop(key, None)
    model = hit[1] if hit is not None and hit[0] == stamp else load_model(path)
    _remember(key, stamp, model)
    return model


def remember_saved_model(path: str | os.PathLike[str], model: BaseEstimator) -> None:
    """Let :func:`load_model_once` give ``model`` for ``path``, where :func:`save_model` just
    wrote it: the stages after the benchmark in one process need not read back (seconds per
    forest, skops audits every node) a model it holds, whose file predicts the same (the round
    trip is exact). A file written again afterwards is read from disk, as for any cached entry.
    """
    stem = _stem(path)
    _remember(str(stem.resolve()) + "|" + Path(path).suffix, _file_stamp(stem), model)


def _file_stamp(stem: Path) -> tuple[tuple[str, int, int], ...]:
    files = [stem.with_suffix(s) for s in _SUFFIXES if stem.with_suffix(s).is_file()]
    return tuple((f.name, f.stat().st_size, f.stat().st_mtime_ns) for f in files)


def _remember(key: str, stamp: tuple[tuple[str, int, int], ...], model: BaseEstimator) -> None:
    _LOADED.pop(key, None)  # then added as the newest
    _LOADED[key] = (stamp, model)
    while len(_LOADED) > _LOADED_MAX:
        _LOADED.pop(next(iter(_LOADED)))
