"""Generated C and Python from hostile names: they compile, import, and agree bit for bit.

Every case builds a transfer function whose name, units or column names come from
an attacker's ``transfer_functions.json``; the header is compiled with
``gcc -Wall -Wextra -Werror -Wdouble-promotion`` and run, the Python is executed,
and both are compared with :meth:`PolynomialTransferFunction.__call__`.
"""

from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from continuumlab.controllers import PolynomialTransferFunction, TransferFunctionError, codegen
from continuumlab.controllers.polynomial import monomial_exponents
from continuumlab.identify.export import read_transfer_functions

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-ffp-contract=off"]

#: Free text that tries to leave a C comment or a Python docstring (and run code there).
HOSTILE_TEXT = [
    'x */ __attribute__((constructor)) static void pwn(void) { puts("PWNED"); } /*',
    'x """\n    print("PWNED")\n    """',
    "x '''; print('PWNED') #",
    "x ??/\n*/ int pwned = 1; /*",  # a trigraph line splice
    "x \\\nint pwned = 1;",  # a backslash at the end of a line
    "x\n#define double int\n",
    "x /* nested",
    "x \u2028 \u0000 \x1b[31m é",
]

#: Input and output names that are keywords, standard names or generated temporaries.
HOSTILE_COLUMNS = [
    (("int", "double"), ("return", "main")),
    (("return", "class"), ("L1", "L2")),
    (("main", "NULL"), ("EOF", "stdin")),
    (("True", "None"), ("False", "print")),
    (("a", "p_a_2"), ("L1", "L2")),  # collides with the temporary a**2
    (("a", "t_4"), ("L1", "t_7")),  # collides with the product terms
    (("alpha", "beta"), ("beta", "alpha")),  # outputs named like the inputs, swapped
    (("out", "out_"), ("L1", "L2")),
    (("new", "this"), ("delete", "template")),  # C++ keywords
    (("size_t", "_Bool"), ("__import__", "lambda")),
    (("f", "f_f"), ("L1", "L2")),  # the function's own name and its float twin
    (("F_N_INPUTS", "CONTINUUMLAB_F_H"), ("L1", "L2")),  # the header's macros
]


def _function(inputs=("alpha", "beta"), outputs=("L1", "L2"), name="f", units=("deg", "mm")):
    exps = monomial_exponents(3, len(inputs))
    rng = np.random.default_rng(len(name) + 7 * len(inputs))
    coef = rng.normal(size=(len(outputs), len(exps))) / 90.0 ** exps.sum(axis=1)
    return PolynomialTransferFunction(
        exps, coef, inputs=inputs, outputs=outputs, name=name, units=units
    )


def _loaded(tf: PolynomialTransferFunction) -> PolynomialTransferFunction:
    """The function as it comes back from an attacker's transfer_functions.json."""
    doc = {"functions": {tf.name: json.loads(tf.to_json())}}
    return read_transfer_functions(json.loads(json.dumps(doc)))[tf.name]


def _run_c(tmp_path, header: str, targets: np.ndarray, n_out: int) -> tuple[list, list]:
    """Compile ``header`` with a driver; the double and float outputs, as hex floats."""
    double_fn, float_fn = re.findall(r"static inline (?:void|int) (\w+)\(", header)
    (tmp_path / "tf.h").write_text(header)
    rows = ",\n".join(f"{{{float(a).hex()}, {float(b).hex()}}}" for a, b in targets)
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include <stddef.h>\n#include <math.h>\n#include "tf.h"\n'
        f"static const double T[{len(targets)}][2] = {{{rows}}};\n"
        "int main(void) {\n"
        f"  for (int i = 0; i < {len(targets)}; ++i) {{\n"
        f"    double drv_d[{n_out}]; float drv_f[{n_out}];\n"
        f"    {double_fn}(T[i][0], T[i][1], drv_d);\n"
        f"    {float_fn}((float)T[i][0], (float)T[i][1], drv_f);\n"
        f"    for (int k = 0; k < {n_out}; ++k)\n"
        '      printf("%a %a ", drv_d[k], (double)drv_f[k]);\n'
        '    printf("\\n");\n  }\n  return 0;\n}\n'
    )
    exe = tmp_path / "main"
    done = subprocess.run(
        [GCC, *C_FLAGS, "-O2", "-o", str(exe), str(tmp_path / "main.c")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    assert "PWNED" not in out
    values = [[float.fromhex(v) for v in line.split()] for line in out.splitlines()]
    return [v[0::2] for v in values], [v[1::2] for v in values]


def _run_python(source: str, targets: np.ndarray) -> list:
    namespace: dict = {}
    compiled = compile(source, "<generated>", "exec")
    # one function and nothing else; in it a docstring, assignments and the return
    (fn_def,) = ast.parse(source).body
    assert isinstance(fn_def, ast.FunctionDef)
    doc, *assignments, ret = fn_def.body
    assert isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
    assert all(isinstance(a, ast.Assign) for a in assignments) and isinstance(ret, ast.Return)
    exec(compiled, namespace)
    (fn,) = [v for k, v in namespace.items() if k != "__builtins__"]
    return [fn(float(a), float(b)) for a, b in targets]


TARGETS = np.random.default_rng(3).uniform(-90, 90, (12, 2))


@needs_gcc
@pytest.mark.parametrize("text", HOSTILE_TEXT)
def test_hostile_names_and_units_stay_comments(tmp_path, text, capfd):
    tf = _loaded(_function(name=text[:200], units=(text[:40], text[-40:])))
    header, source = tf.to_c(), tf.to_python()
    code = re.sub(r"/\*.*?\*/", "", header, flags=re.S)  # what is not a comment
    assert "/*" not in code and "*/" not in code
    for pattern in ('"', r"\bputs\(", r"\bpwned\b", "define double", r"\bpwn\("):
        assert not re.search(pattern, code)
    doubles, _ = _run_c(tmp_path, header, TARGETS, 2)
    np.testing.assert_allclose(doubles, tf(TARGETS), rtol=0, atol=1e-12)
    py = _run_python(source, TARGETS)
    assert "PWNED" not in capfd.readouterr().out
    np.testing.assert_allclose(py, tf(TARGETS), rtol=0, atol=1e-12)


@needs_gcc
@pytest.mark.parametrize(("inputs", "outputs"), HOSTILE_COLUMNS)
def test_hostile_column_names_compile_import_and_agree(tmp_path, inputs, outputs):
    tf = _loaded(_function(inputs, outputs))
    header, source = tf.to_c(), tf.to_python()
    doubles, floats = _run_c(tmp_path, header, TARGETS, len(outputs))
    expected = tf(TARGETS)
    np.testing.assert_allclose(doubles, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(floats, expected, rtol=0, atol=1e-4 * np.abs(expected).max())
    # the generated Python is the same arithmetic as the C, term for term: bit for bit
    assert _run_python(source, TARGETS) == [tuple(row) for row in doubles]
    # every input the code spells differently is listed, in both exports
    for generated in (header, source):
        code = re.sub(r"/\*.*?\*/|\"\"\".*?\"\"\"", "", generated, flags=re.S)
        for name in set(inputs) - set(re.findall(r"\w+", code)):
            assert f"input {name} -> " in generated


def test_renaming_is_deterministic_and_listed():
    tf = _function(("True", "p_True_2"), ("True", "L2"), name="print")
    first, again = tf.to_python(), _function(("True", "p_True_2"), ("True", "L2"), "print")
    assert first == again.to_python()
    assert "input True -> True_" in first and "output True -> True__" in first
    assert "function print -> print_" in first
    assert first.startswith("def print_(True_, p_True_2):")
    header = tf.to_c()
    assert "double True, " not in header and "renamed identifiers:" in header


@needs_gcc
def test_double_literals_are_the_same_double_bit_for_bit(tmp_path):
    """Kills the ``.12g`` mutant: at (0, 0) the C function returns its constant term."""
    tf = _function(("a", "b"), ("y1", "y2", "y3"))
    tf.coefficients[:, 0] = [1 / 3, -np.pi * 1e-7, 2.0 / 7.0 * 1e5]
    targets = np.vstack([[[0.0, 0.0]], TARGETS])
    doubles, _ = _run_c(tmp_path, tf.to_c(), targets, 3)
    assert [v.hex() for v in doubles[0]] == [float(c).hex() for c in tf.coefficients[:, 0]]
    # and everywhere, exactly what the Python export computes with the file's doubles
    assert [tuple(r) for r in doubles] == _run_python(tf.to_python(), targets)


def test_c_number_round_trips_every_double():
    rng = np.random.default_rng(0)
    for c in np.concatenate([rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, 200)]):
        assert float(codegen.c_number(c).strip("()")) == c


@needs_gcc
def test_float_function_computes_in_float(tmp_path):
    """Kills the missing-``f`` mutant: a double literal in the float function is a
    promotion, which ``-Wdouble-promotion -Werror`` refuses."""
    header = _function().to_c()
    _run_c(tmp_path, header, TARGETS[:2], 2)  # compiles as generated
    body = header[header.index("_f(float") :]
    assert re.findall(r"\d\.\d*(?:e[-+]?\d+)?(?![\dfe])", body) == []
    mutant = header[: header.index("_f(float")] + re.sub(r"(\d)f\b", r"\1", body)
    (tmp_path / "m.c").write_text(mutant + "int main(void){float o[2]; f_f(1.0f, 2.0f, o);"
                                  " return (int)o[0];}\n")  # fmt: skip
    done = subprocess.run(
        [GCC, *C_FLAGS, "-c", "-o", str(tmp_path / "m.o"), str(tmp_path / "m.c")],
        capture_output=True,
        text=True,
    )
    assert done.returncode != 0 and "double-promotion" in done.stderr


@pytest.mark.parametrize("bad", ["1x", "a-b", "x y", "", "f(void){}"])
def test_function_name_argument_must_be_an_identifier(bad):
    with pytest.raises(TransferFunctionError, match="not an identifier"):
        _function().to_c(bad)
    with pytest.raises(TransferFunctionError, match="not an identifier"):
        _function().to_python(bad)


@pytest.mark.parametrize("text", HOSTILE_TEXT)
def test_comment_text_keeps_no_character_that_ends_a_comment(text):
    safe = codegen.comment_text(text)
    for bad in ("*/", "/*", '"', "'", "\\", "??", "\n", "\r", "\u2028"):
        assert bad not in safe
    assert safe.isascii() and safe.isprintable()


def test_a_reserved_prefix_is_prefixed_not_suffixed():
    # _X... and __x... stay reserved whatever is appended: the name gets a prefix
    namer = codegen.Namer(codegen.EXPORT_RESERVED)
    assert [namer.take(n) for n in ("_Bool", "__import__", "_Bool")] == [
        "x_Bool",
        "x__import__",
        "x_Bool_",
    ]
