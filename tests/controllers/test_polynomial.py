"""PolynomialTransferFunction: terms, evaluation, text and code exports, round trips."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from continuumlab.controllers import (
    DecoupledTransferFunction,
    PolynomialTransferFunction,
    TransferFunctionError,
    monomial_exponents,
)
from continuumlab.errors import CommandError, ContinuumLabError

PAPER_TERMS = ("1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2")
GCC = shutil.which("gcc")


def random_function(degree: int = 3, seed: int = 0, name: str = "poly3:test"):
    rng = np.random.default_rng(seed)
    exps = monomial_exponents(degree)
    # coefficients of the size a real fit has: O(1) mm at 90 deg for every term
    coef = rng.normal(size=(3, len(exps))) / 90.0 ** exps.sum(axis=1)
    return PolynomialTransferFunction(exps, coef, name=name)


def test_degree_two_has_exactly_the_papers_terms_in_order():
    tf = PolynomialTransferFunction.from_degree(2, np.zeros((3, 6)))
    assert tf.terms == PAPER_TERMS
    assert tf.degree == 2


def test_term_count_is_binomial_for_any_degree_and_inputs():
    from math import comb

    for k in (1, 2, 3):
        for d in range(6):
            assert len(monomial_exponents(d, k)) == comb(d + k, k)


def test_evaluation_matches_hand_computed_monomials():
    tf = random_function(3)
    a, b = 37.5, -12.25
    by_hand = np.array([[a**i * b**j for i, j in tf.exponents] @ row for row in tf.coefficients])
    np.testing.assert_allclose(tf([a, b]), by_hand, rtol=1e-13)
    batch = tf([[a, b], [0.0, 0.0]])
    assert batch.shape == (2, 3)
    np.testing.assert_allclose(batch[1], tf.coefficients[:, 0])


def test_baseline_as_polynomial_equals_the_decoupled_function():
    coef = [[0, 1 / 1.5, 0], [0, -1 / 3, 1 / 1.732], [0, -1 / 3, -1 / 1.732]]
    tf = PolynomialTransferFunction.from_degree(1, coef)
    T = np.random.default_rng(1).uniform(-90, 90, (20, 2))
    np.testing.assert_allclose(tf(T), DecoupledTransferFunction()(T), atol=1e-12)


def test_any_number_of_inputs_and_outputs():
    tf = PolynomialTransferFunction.from_degree(
        2, np.arange(20.0).reshape(2, 10), inputs=("a", "b", "c"), outputs=("y1", "y2")
    )
    assert tf.terms[:4] == ("1", "a", "b", "c")
    assert tf([1.0, 2.0, 3.0]).shape == (2,)
    # y = sum_k coef_k * term_k at (1, 2, 3): terms 1,a,b,c,a²,ab,ac,b²,bc,c²
    terms = np.array([1, 1, 2, 3, 1, 2, 3, 4, 6, 9.0])
    np.testing.assert_allclose(tf([1.0, 2.0, 3.0]), np.arange(20.0).reshape(2, 10) @ terms)


def test_equations_printed_the_papers_way():
    coef = np.array([[1.0197, 0.1833, -0.07, 0.0, 0.0123, 0.0]] * 3)
    line = PolynomialTransferFunction.from_degree(2, coef).equations()[0]
    assert line.startswith("L1 = 1.0197 + (0.1833) α + (−0.0700) β + (0.0000) α² + (0.0123) αβ")
    assert line.endswith("(0.0000) β²")
    small = PolynomialTransferFunction.from_degree(1, [[0, 1.234e-5, 0]], outputs=("L1",))
    assert "1.234×10⁻⁵" in small.equations()[0]


def test_latex_and_jupyter_repr():
    tf = random_function(2, name="poly2:x")
    tex = tf.to_latex()
    assert tex.startswith("\\begin{aligned}") and tex.endswith("\\end{aligned}")
    assert "L_{1} &=" in tex and "\\alpha^{2}" in tex and "\\alpha\\,\\beta" in tex
    assert tf._repr_latex_() == f"$${tex}$$"


def test_json_round_trip_is_identical():
    tf = random_function(5, seed=3, name="compact:GPR")
    back = PolynomialTransferFunction.from_json(tf.to_json())
    assert back == tf
    assert np.array_equal(back.coefficients, tf.coefficients)  # bit for bit
    assert json.loads(tf.to_json())["terms"][:6] == list(PAPER_TERMS)


def test_python_export_is_self_contained_and_agrees():
    tf = random_function(4, seed=2, name="poly4:demo")
    namespace: dict = {}
    exec(tf.to_python(), namespace)  # no imports needed
    fn = namespace["poly4_demo"]
    for a, b in np.random.default_rng(5).uniform(-90, 90, (10, 2)):
        np.testing.assert_allclose(fn(a, b), tf([a, b]), rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(GCC is None, reason="gcc is not installed; the C export cannot be compiled")
def test_c_header_compiles_with_wall_werror_and_agrees_to_1e9(tmp_path):
    tf = random_function(6, seed=4, name="compact:GPR")
    (tmp_path / "tf.h").write_text(tf.to_c())
    T = np.random.default_rng(6).uniform(-90, 90, (25, 2))
    rows = ",\n".join(f"{{{float(a)!r}, {float(b)!r}}}" for a, b in T)
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "tf.h"\n'
        f"static const double T[{len(T)}][2] = {{{rows}}};\n"
        "int main(void) {\n"
        f"  for (int i = 0; i < {len(T)}; ++i) {{\n"
        "    double d[3]; float f[3];\n"
        "    compact_GPR(T[i][0], T[i][1], d);\n"
        "    compact_GPR_f((float)T[i][0], (float)T[i][1], f);\n"
        '    printf("%.17g %.17g %.17g %.9g %.9g %.9g\\n", d[0], d[1], d[2], f[0], f[1], f[2]);\n'
        "  }\n  return 0;\n}\n"
    )
    exe = tmp_path / "main"
    cmd = [GCC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe)]
    subprocess.run([*cmd, str(tmp_path / "main.c")], check=True, capture_output=True)
    out = np.loadtxt(subprocess.run([str(exe)], check=True, capture_output=True, text=True)
                     .stdout.splitlines())  # fmt: skip
    expected = tf(T)
    np.testing.assert_allclose(out[:, :3], expected, rtol=0, atol=1e-9)
    # float: single precision, of the order of 1e-6 relative to the terms' size
    np.testing.assert_allclose(out[:, 3:], expected, rtol=0, atol=1e-3 * np.abs(expected).max())


def test_c_header_allocates_nothing_and_needs_no_library():
    text = random_function(3).to_c()
    for word in ("malloc", "calloc", "#include", "pow("):
        assert word not in text


def test_bad_targets_are_command_errors():
    tf = random_function(2)
    with pytest.raises(CommandError, match="shape"):
        tf([[1.0, 2.0, 3.0]])
    with pytest.raises(CommandError, match="row 1, column beta"):
        tf([[1.0, 2.0], [0.0, np.nan]])


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ({"terms": ["1", "alpha", "gamma"], "coefficients": {"L1": [0, 1, 2]}}, "'gamma'"),
        ({"terms": ["1", "alpha"], "coefficients": {"L1": [0, 1, 2]}}, "3 coefficients for 2"),
        ({"terms": ["1", "alpha", "alpha"], "coefficients": {"L1": [0, 1, 2]}}, "repeat"),
        ({"terms": ["1", "alpha^x"], "coefficients": {"L1": [0, 1]}}, "power"),
        ({"terms": ["1"], "coefficients": {"L1": ["a"]}}, "numbers"),
        ({"terms": ["1"], "coefficients": []}, "coefficients"),
        ({"coefficients": {"L1": [1.0]}}, "terms"),
    ],
)
def test_malformed_specifications_are_one_clear_error(doc, needle):
    with pytest.raises(TransferFunctionError, match=needle) as info:
        PolynomialTransferFunction.from_dict(doc)
    assert isinstance(info.value, ContinuumLabError)
    assert "\n" not in str(info.value)


def test_units_travel_with_the_json():
    # a target correction maps degrees to degrees; the file must not claim mm
    tf = PolynomialTransferFunction(
        [[0, 0], [1, 0]], [[0.5, 2.0]], outputs=("dalpha",), units=("deg", "deg")
    )
    doc = json.loads(tf.to_json())
    assert doc["units"] == {"inputs": "deg", "outputs": "deg"}
    back = PolynomialTransferFunction.from_json(tf.to_json())
    assert back == tf and back.units == ("deg", "deg")
    # a file without units keeps the default meaning: degrees in, mm out
    del doc["units"]
    assert PolynomialTransferFunction.from_dict(doc).units == ("deg", "mm")


_PAPER_DOC = PolynomialTransferFunction.from_degree(2, np.arange(18.0).reshape(3, 6)).to_dict()


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.update(terms=[*PAPER_TERMS[:3], "alpha^²", *PAPER_TERMS[4:]]), "'²' is not"),
        (
            lambda d: d.update(terms=[*PAPER_TERMS[:3], "alpha^" + "9" * 30, *PAPER_TERMS[4:]]),
            "above 32",
        ),
        (
            lambda d: d.update(terms=[*PAPER_TERMS[:3], "alpha^1000000000", *PAPER_TERMS[4:]]),
            "above 32",
        ),
        (
            lambda d: d.update(terms=[*PAPER_TERMS[:3], "alpha*" * 40 + "beta", *PAPER_TERMS[4:]]),
            "above 32",
        ),
        (lambda d: d.update(inputs=5), "'inputs' must be a list of names"),
        (lambda d: d.update(inputs="alpha"), "'inputs' must be a list of names"),
        (lambda d: d.update(outputs=[1, 2, 3]), "'outputs' must be a list of names"),
        (lambda d: d.update(name={"a": 1}), "'name' must be a string"),
        (lambda d: d.update(units={"inputs": [1]}), "'units' must map"),
        (lambda d: d["coefficients"]["L1"].__setitem__(0, 10**400), "L1 must be finite"),
        (lambda d: d["coefficients"]["L2"].__setitem__(1, True), "L2 must be numbers"),
    ],
)
def test_malformed_transfer_function_json_is_one_line(edit, needle):
    # Before: ValueError, OverflowError, TypeError tracebacks, or a function with
    # input names ('a', 'l', 'p', 'h', 'a') or a power of 1e9 (a huge array at call time).
    doc = json.loads(json.dumps(_PAPER_DOC))
    edit(doc)
    with pytest.raises(TransferFunctionError, match=needle) as info:
        PolynomialTransferFunction.from_json(json.dumps(doc))
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


@pytest.mark.parametrize(
    "text", ["[" * 10_000 + "]" * 10_000, '{"terms": ' + "1" * 5000 + "}", b"\xff\xfe{", None]
)
def test_deep_huge_or_non_text_json_is_one_line(text):
    with pytest.raises(TransferFunctionError, match="transfer function: ") as info:
        PolynomialTransferFunction.from_json(text)
    assert len(str(info.value)) < 300


def test_api_misuse_is_a_transfer_function_error():
    with pytest.raises(TransferFunctionError, match="degree must be at most 32"):
        PolynomialTransferFunction.from_degree(10**6, np.zeros((3, 1)))
    with pytest.raises(TransferFunctionError, match="degree must be a whole number"):
        monomial_exponents(True)
    with pytest.raises(TransferFunctionError, match="input names must be a sequence"):
        PolynomialTransferFunction([[0, 0]], [[1.0]] * 3, inputs=5)
    with pytest.raises(TransferFunctionError, match="arrays of numbers"):
        PolynomialTransferFunction([["a", "b"]], [[1.0]] * 3)
    with pytest.raises(TransferFunctionError, match="units must be"):
        PolynomialTransferFunction([[0, 0]], [[1.0]] * 3, units="deg")
