"""Exported controllers carry the safety envelope's clamp: the valid region and the
stroke, in the Python function and in the C header (which returns the flags)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from continuumlab.controllers.codegen import CLAMPED_REGION, CLAMPED_STROKE, ExportLimits
from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.controllers.terms import TransferFunctionError
from continuumlab.hardware.envelope import ValidRegion

CC = shutil.which("cc") or shutil.which("gcc")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-ffp-contract=off"]
STROKE = 12.0


def _setup():
    rng = np.random.default_rng(7)
    # a lopsided region, as the reachable targets of a real robot give it
    region = ValidRegion.from_targets(rng.uniform([-35, -25], [30, 40], (40, 2)))
    tf = PolynomialTransferFunction.from_degree(
        2, rng.normal(size=(3, 6)) * [1, 0.3, 0.3, 0.003, 0.003, 0.003], name="poly2:GB"
    )
    inside = np.array([t for t in rng.uniform(-40, 40, (400, 2)) if region.contains(t)])[:15]
    outside = rng.uniform(-200, 200, (30, 2))
    outside = np.vstack([outside[[not region.contains(t) for t in outside]], [[500.0, 0.0]]])
    targets = np.vstack([inside, outside])
    limits = ExportLimits(region=tuple(map(tuple, region.vertices)), stroke_mm=STROKE)
    return region, tf, limits, targets


def _expected(region, tf, target):
    """The envelope's rule: onto the region (ValidRegion.clamp), then the stroke."""
    moved = region.clamp(target)
    L = tf(moved)
    flags = (0 if region.contains(target) else CLAMPED_REGION) | (
        CLAMPED_STROKE if (np.abs(L) > STROKE).any() else 0
    )
    return np.clip(L, -STROKE, STROKE), flags


def _python(tf, limits):
    namespace: dict = {}
    exec(tf.to_python(limits=limits), namespace)
    (fn,) = [v for k, v in namespace.items() if k != "__builtins__"]
    return fn


def test_the_python_export_clamps_as_the_envelope_does():
    region, tf, limits, targets = _setup()
    fn = _python(tf, limits)
    seen = set()
    for t in targets:
        (L, flags), (want, want_flags) = fn(*map(float, t)), _expected(region, tf, t)
        np.testing.assert_allclose(L, want, rtol=0, atol=1e-9)
        assert flags == want_flags
        seen.add(flags)
    assert seen >= {0, CLAMPED_REGION}  # both inside and clamped targets were exercised
    # without the clamp, yaw 500 deg gives a command far beyond any stroke
    assert np.abs(tf([500.0, 0.0])).max() > 10 * STROKE
    (L, flags) = fn(500.0, 0.0)
    assert flags & CLAMPED_REGION and np.abs(L).max() <= STROKE


def test_a_region_needs_two_inputs_and_a_stroke_must_be_positive():
    tf = PolynomialTransferFunction.from_degree(
        1, np.ones((3, 4)), inputs=("alpha", "beta", "speed")
    )
    with pytest.raises(TransferFunctionError, match="this function has 3 inputs"):
        tf.to_c(limits=ExportLimits(region=((0, 0), (1, 0), (0, 1))))
    with pytest.raises(TransferFunctionError, match="stroke_mm must be > 0"):
        ExportLimits(stroke_mm=-1.0)
    # a stroke alone is fine for any inputs
    assert "CLAMPED_STROKE; }" in tf.to_c(limits=ExportLimits(stroke_mm=5.0))


@pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")
def test_the_c_header_clamps_as_the_python_export_and_returns_the_flag(tmp_path):
    region, tf, limits, targets = _setup()
    header = tf.to_c("gb", limits)
    (tmp_path / "gb.h").write_text(header)
    rows = ",\n".join(f"{{{float(a).hex()}, {float(b).hex()}}}" for a, b in targets)
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "gb.h"\n'
        f"static const double T[{len(targets)}][2] = {{{rows}}};\n"
        "int main(void) {\n"
        f"  for (int i = 0; i < {len(targets)}; ++i) {{\n"
        "    double d[3]; float f[3];\n"
        "    int fd = gb(T[i][0], T[i][1], d);\n"
        "    int ff = gb_f((float)T[i][0], (float)T[i][1], f);\n"
        '    printf("%d %d %a %a %a %a %a %a\\n", fd, ff, d[0], d[1], d[2],\n'
        "           (double)f[0], (double)f[1], (double)f[2]);\n"
        "  }\n  return GB_CLAMPED_REGION == 1 && GB_CLAMPED_STROKE == 2 ? 0 : 1;\n}\n"
    )
    exe = tmp_path / "main"
    done = subprocess.run([CC, *C_FLAGS, "-O2", "-o", str(exe), str(tmp_path / "main.c")],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    fn = _python(tf, limits)
    for t, line in zip(targets, out.splitlines(), strict=True):
        fd, ff, *vals = line.split()
        d = np.array([float.fromhex(v) for v in vals[:3]])
        f = np.array([float.fromhex(v) for v in vals[3:]])
        L, flags = fn(*map(float, t))
        assert int(fd) == flags == _expected(region, tf, t)[1]
        np.testing.assert_allclose(d, L, rtol=0, atol=1e-9)
        np.testing.assert_allclose(f, L, rtol=0, atol=2e-3)  # float arithmetic
        assert int(ff) & CLAMPED_REGION == flags & CLAMPED_REGION
