"""Property tests: mutated model and transfer-function files (Hypothesis).

The rule for every loader: a file either loads into what it says (a model
whose predictions equal the saved one's, a transfer function whose
coefficients are the file's numbers) or is refused with the project's own
error, in one line. Never another exception, a crash or a hang.

* byte flips in ``.json``/``.pt``/``.skops`` files: equal predictions or ModelError;
* field edits with random JSON values in a torch description, unforged (equal
  or ModelError) and with a forged ``description_sha256`` (ModelError, or a
  model whose predictions are finite and of the right shape);
* random edits of decision-tree node arrays inside a valid ``.skops`` zip, run
  in a subprocess because an unchecked edit would segfault: ModelError or
  finite predictions; the same subprocess shows that the issue's file (child
  index 1e9) is refused and that, unchecked, it does crash;
* byte flips and field edits in ``transfer_functions.json``: TransferFunctionError,
  or functions equal to the file's content.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from continuumlab.controllers.polynomial import PolynomialTransferFunction, TransferFunctionError
from continuumlab.errors import ModelError
from continuumlab.identify.export import transfer_functions_document
from continuumlab.identify.identification import Identification
from continuumlab.models import load_model, make_model, save_model
from continuumlab.models import zoo as zoo_module

PROPERTY = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: JSON values a careless or hostile edit puts in a field: sizes at and past every
#: bound, numbers that do not fit a double, wrong types, nesting.
ODD_NUMBERS = st.sampled_from(
    [0, -1, 1, 2, 3, 7, 2**31, 2**63, 10**18, 10**400, 1e300, -1e-300, 0.5, 1e-12]
)
JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | ODD_NUMBERS
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)


def _paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key/index path in a parsed JSON document (inner nodes too)."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _set_path(doc: Any, path: tuple, value: Any) -> None:
    for step in path[:-1]:
        doc = doc[step]
    doc[path[-1]] = value


def _flip(raw: bytes, flips: list[tuple[int, int]]) -> bytes:
    data = bytearray(raw)
    for pos, mask in flips:
        data[pos % len(data)] ^= mask
    return bytes(data)


FLIPS = st.lists(st.tuples(st.integers(0, 10**9), st.integers(1, 255)), min_size=1, max_size=3)


@pytest.fixture(scope="module")
def saved_models(tmp_path_factory):
    """name -> (folder with the saved files, fitted model, X)."""
    rng = np.random.default_rng(11)
    X = rng.uniform(-90, 90, (50, 2))
    Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732])
    specs = {
        "RNN": {"max_epochs": 20, "window": 1, "hidden_size": 6},
        "BNN": {"max_epochs": 20, "n_samples": 10, "hidden_sizes": (6,)},
        "Ridge": {},
        "RF": {"n_estimators": 3, "max_depth": 4},
    }
    out = {}
    for name, params in specs.items():
        folder = tmp_path_factory.mktemp(name)
        model = make_model(name, **params).fit(X, Y)
        save_model(model, folder / name)
        out[name] = (folder, model, X)
    return out


def _copy(folder: Path, into: Path) -> None:
    into.mkdir(parents=True, exist_ok=True)
    for f in folder.iterdir():
        (into / f.name).write_bytes(f.read_bytes())


def _loads_equal_or_refuses(path: Path, model: Any, X: np.ndarray) -> bool:
    """True when the file loaded (predictions asserted equal), False when refused."""
    try:
        loaded = load_model(path)
    except ModelError as exc:
        assert "\n" not in str(exc)
        return False
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    return True


@PROPERTY
@given(
    name=st.sampled_from(["RNN", "BNN", "Ridge", "RF"]), suffix=st.sampled_from([0, 1]), flips=FLIPS
)
def test_byte_flips_in_model_files_are_refused_or_harmless(
    saved_models, tmp_path_factory, name, suffix, flips
):
    folder, model, X = saved_models[name]
    work = tmp_path_factory.mktemp("flip")
    _copy(folder, work)
    files = sorted(work.iterdir())  # .json and .pt, or the one .skops
    target = files[suffix % len(files)]
    target.write_bytes(_flip(target.read_bytes(), flips))
    _loads_equal_or_refuses(work / name, model, X)


@PROPERTY
@given(name=st.sampled_from(["RNN", "BNN"]), data=st.data(), value=JSON_VALUES)
def test_field_edits_in_a_torch_description(saved_models, tmp_path_factory, name, data, value):
    folder, model, X = saved_models[name]
    work = tmp_path_factory.mktemp("edit")
    _copy(folder, work)
    meta = work / f"{name}.json"
    document = json.loads(meta.read_text())
    paths = [p for p in _paths(document) if p[0] in ("params", "state", "class", "format_version")]
    path = data.draw(st.sampled_from(paths))
    _set_path(document, path, value)
    meta.write_text(json.dumps(document))
    _loads_equal_or_refuses(meta, model, X)  # unforged: the hash refuses any real change

    # Forged: the checks behind the hash decide; a model that loads predicts sanely.
    document["description_sha256"] = zoo_module.description_sha256(document)
    meta.write_text(json.dumps(document))
    try:
        loaded = load_model(meta)
    except ModelError as exc:
        assert str(exc).startswith(f"{meta}: ") and "\n" not in str(exc)
        return
    out = loaded.predict(X)
    assert out.shape == (len(X), 3) and np.isfinite(out).all()


# -- decision trees inside a valid .skops zip (in a subprocess: a gap would segfault) --

_TREE_SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    import skops.io as sio
    from hypothesis import HealthCheck, given, settings, strategies as st
    from model_files import SkopsFile
    from continuumlab.errors import ModelError
    from continuumlab.models import load_model

    source, work = sys.argv[1], sys.argv[2]
    base = SkopsFile(source)
    n_trees = len(base.trees())
    X = np.array([[-90.0, -90.0], [90.0, 90.0], [0.0, 0.0], [-30.0, 60.0], [45.0, -10.0]])
    counts = {"refused": 0, "loaded": 0}
    FIELDS = ["left_child", "right_child", "feature", "threshold", "n_node_samples"]
    VALUES = st.one_of(
        st.sampled_from([-2, -1, 0, 1, 2, 3, 10**9, -(10**9), 2**62]),
        st.integers(-5, 200),
        st.floats(allow_nan=True, allow_infinity=True),
    )

    @settings(max_examples=int(sys.argv[3]), deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(tree=st.integers(0, n_trees - 1), edits=st.lists(
        st.tuples(st.sampled_from(FIELDS), st.integers(0, 10**6), VALUES), min_size=1, max_size=3))
    def prop(tree, edits):
        f = SkopsFile(source)
        node = f.trees()[tree]
        nodes = f.tree_nodes(node)
        for field, index, value in edits:
            if nodes[field].dtype.kind == "i":  # an integer field takes whole int64 values
                if not float(value).is_integer() or not -(2**63) <= int(value) < 2**63:
                    continue
                value = int(value)
            nodes[field][index % len(nodes)] = value
        f.set_tree_nodes(node, nodes)
        path = f.write(__import__("pathlib").Path(work) / "edited.skops")
        try:
            model = load_model(path)
        except ModelError:
            counts["refused"] += 1
            return
        out = model.predict(X)
        assert out.shape == (len(X), 3) and np.isfinite(out).all()
        counts["loaded"] += 1

    prop()
    print("property ok", counts["refused"], counts["loaded"], flush=True)

    # The issue's file: a child index of 1e9 on every split.
    f = SkopsFile(source)
    node = f.trees()[0]
    nodes = f.tree_nodes(node)
    nodes["left_child"][nodes["left_child"] != -1] = 10**9
    f.set_tree_nodes(node, nodes)
    bad = f.write(__import__("pathlib").Path(work) / "child_1e9.skops")
    try:
        load_model(bad)
        print("accepted", flush=True)
    except ModelError as exc:
        print("refused:", exc, flush=True)
    unchecked = sio.load(bad, trusted=["sklearn.tree._tree.Tree"])
    unchecked.predict(X)  # segfaults: what the refusal above prevents
    print("no crash", flush=True)
    """
)


def test_damaged_trees_are_refused_or_predict_sanely_never_crash(saved_models, tmp_path):
    folder, _, _ = saved_models["RF"]
    tests_dir = Path(__file__).resolve().parents[1]
    run = subprocess.run(
        [sys.executable, "-c", _TREE_SCRIPT, str(folder / "RF.skops"), str(tmp_path), "60"],
        capture_output=True,
        text=True,
        timeout=400,
        env={**os.environ, "PYTHONPATH": str(tests_dir)},
    )
    lines = run.stdout.splitlines()
    assert lines and lines[0].startswith("property ok"), run.stdout + run.stderr[-2000:]
    refused, loaded = map(int, lines[0].split()[2:])
    assert refused + loaded == 60 and refused > 0  # every example ran; most edits are refused
    assert lines[1].startswith("refused:") and "has left child 1000000000" in lines[1]
    assert run.returncode == -signal.SIGSEGV, (run.returncode, run.stdout, run.stderr[-500:])


# -- transfer-function files ------------------------------------------------------------


@pytest.fixture(scope="module")
def tf_document():
    direct = PolynomialTransferFunction.from_degree(
        2, np.arange(18.0).reshape(3, 6) / 7 - 1, name="poly2:direct"
    )
    compact = PolynomialTransferFunction.from_terms(
        ["1", "alpha", "beta^2"],
        [[0.5, 0.6, 0.0], [0.1, -0.3, 1e-4], [0.0, -0.3, -1e-4]],
        name="compact:GPR",
    )
    reports = {
        "poly2:direct": {
            "kind": "direct",
            "source": "measurements",
            "test_mse": 0.01,
            "test_mse_per_output": {"L1": 0.01, "L2": 0.02, "L3": 0.0},
            "fidelity_r2": None,
            "fidelity_mse": None,
            "mse_ratio_to_noise_floor": 1.1,
        },
        "compact:GPR": {
            "kind": "compact",
            "source": "GPR",
            "test_mse": 0.02,
            "test_mse_per_output": {},
            "fidelity_r2": 0.99,
            "fidelity_mse": 0.001,
            "mse_ratio_to_noise_floor": None,
        },
    }
    doc = transfer_functions_document(
        {"poly2:direct": direct, "compact:GPR": compact},
        reports,
        {"noise_floor_mse": 0.009, "best": "poly2:direct", "compacts": {"GPR": "compact:GPR"}},
    )
    return json.dumps(doc, indent=2)


def _check_against_file(path: Path) -> None:
    """Load; if it loads, every function must be exactly what the file says."""
    try:
        ident = Identification.load(path)
    except TransferFunctionError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 1000
        return
    doc = json.loads(path.read_text(encoding="utf-8-sig"))
    for key, tf in ident.functions.items():
        entry = doc["functions"][key]
        assert set(tf.outputs) <= set(entry["coefficients"])
        for o, row in zip(tf.outputs, tf.coefficients, strict=True):
            assert row.tolist() == [float(c) for c in entry["coefficients"][o]]
        assert len(tf.terms) == len(entry.get("terms", doc.get("terms")))
        out = tf(np.array([[0.0, 0.0], [30.0, -20.0]]))
        assert out.shape == (2, len(tf.outputs))
        # Powers are at most 32 (30**32 is 2e47): below 1e200 a coefficient keeps it finite.
        if np.abs(tf.coefficients).max(initial=0.0) < 1e200:
            assert np.isfinite(out).all()


@PROPERTY
@given(flips=FLIPS)
def test_byte_flips_in_transfer_functions_json(tf_document, tmp_path_factory, flips):
    path = tmp_path_factory.mktemp("tf") / "transfer_functions.json"
    path.write_bytes(_flip(tf_document.encode(), flips))
    _check_against_file(path)


@PROPERTY
@given(data=st.data(), value=JSON_VALUES)
def test_field_edits_in_transfer_functions_json(tf_document, tmp_path_factory, data, value):
    document = json.loads(tf_document)
    path_in_doc = data.draw(st.sampled_from(_paths(document)))
    _set_path(document, path_in_doc, value)
    path = tmp_path_factory.mktemp("tf") / "transfer_functions.json"
    path.write_text(json.dumps(document))
    _check_against_file(path)
