"""One-query latency: GB ``predict`` vs an identified polynomial in Python and in C.

Measures, in one run on one thread:

* ``gb_single_us``: one ``predict`` of the gradient-boosting model (the paper's
  choice) on one target, median of 200 calls;
* ``polynomial_python_single_us``: the degree-2 polynomial distilled from GB,
  as the exported Python function (``to_python``, plain floats), median of many
  calls; ``polynomial_call_single_us``: the same through ``__call__`` (NumPy);
* ``polynomial_c_ns``: the exported C header (double), compiled with the system's
  gcc ``-O2``, timed over a loop of 10⁶ queries with varying targets;
* the same for the compact controller (``compact_*``, double and float in C).

The models come from ``--models`` (a benchmark's ``models/`` folder) and the
functions from ``--tf`` (``transfer_functions.json``) when given; otherwise GB is
fitted here on the paper's baseline law with noise on a 10° grid and the
polynomials distilled from it (latency does not depend on the data, only on the
model's size: 400 depth-3 trees per tendon).

Usage: ``python benchmarks/transfer.py [--models DIR] [--tf FILE] [--json PATH]``.
Timings on a shared machine are pessimistic; the speed-ups are ratios from one run.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from continuumlab.controllers import DecoupledTransferFunction, PolynomialTransferFunction
from continuumlab.identify import distill, load_transfer_functions, reachable_grid

C_MAIN = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "tf.h"
#define N 1000000
static double sec(void) {
  struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(void) {
  static TYPE a[1024], b[1024];
  for (int i = 0; i < 1024; ++i) { a[i] = (TYPE)(-90.0 + 180.0 * i / 1023.0);
                                   b[i] = (TYPE)(90.0 - 175.0 * ((i * 37) % 1024) / 1023.0); }
  volatile TYPE sink = 0; TYPE out[3];
  double best = 1e30;
  for (int rep = 0; rep < 5; ++rep) {
    double t0 = sec();
    for (int i = 0; i < N; ++i) { FN(a[i & 1023], b[i & 1023], out); sink += out[0] + out[2]; }
    double dt = (sec() - t0) / N;
    if (dt < best) best = dt;
  }
  printf("%.6f\n", best * 1e9);
  return sink == 12345.0;
}
"""


def median_call_us(fn, args_list, budget_s: float = 1.0, max_calls: int = 20000) -> float:
    times = []
    end = time.perf_counter() + budget_s
    for i in range(max_calls):
        args = args_list[i % len(args_list)]
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
        if i >= 200 and time.perf_counter() > end:
            break
    return statistics.median(times) * 1e6


def c_ns(tf: PolynomialTransferFunction, ctype: str, gcc: str) -> float:
    fname = tf.identifier() + ("_f" if ctype == "float" else "")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "tf.h").write_text(tf.to_c())
        (d / "main.c").write_text(C_MAIN.replace("TYPE", ctype).replace("FN", fname))
        cmd = [gcc, "-std=c99", "-O2", "-Wall", "-Werror", "-o", str(d / "m"), str(d / "main.c")]
        subprocess.run(cmd, check=True, capture_output=True)
        done = subprocess.run([str(d / "m")], capture_output=True, text=True)
        return float(done.stdout.strip())


def gb_and_functions(models: str | None, tf_path: str | None):
    from continuumlab.models.zoo import load_model, make_model

    if models:
        gb = load_model(Path(models) / "GB")
        X = None
    else:
        rng = np.random.default_rng(0)
        axis = np.arange(-90.0, 91.0, 10.0)
        X = np.repeat(np.array(np.meshgrid(axis, axis)).reshape(2, -1).T, 5, axis=0)
        Y = DecoupledTransferFunction()(X) + rng.normal(0, 0.05, (len(X), 3))
        gb = make_model("GB", seed=0).fit(X, Y)
    if tf_path:
        functions, _ = load_transfer_functions(tf_path)
        # keyed by the names users see (transfer_functions.json schema 2)
        poly2 = functions.get("poly2:GB") or next(f for f in functions.values() if f.degree == 2)
        compact = functions.get("compact:GB")
    else:
        grid = reachable_grid(
            X if X is not None else np.array([[-90, -90], [90, -90], [90, 90], [-90, 90.0]]),
            step_deg=3.0,
        )
        poly2 = distill(gb, grid, degree=2, name="poly2:GB").function
        compact = distill(gb, grid, degree=8, name="compact:GB").function
    return gb, poly2, compact


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", help="a benchmark's models/ folder (uses its GB)")
    ap.add_argument("--tf", help="transfer_functions.json from 'continuumlab identify'")
    ap.add_argument("--json", help="write the results to this JSON file")
    args = ap.parse_args()

    gb, poly2, compact = gb_and_functions(args.models, args.tf)
    rng = np.random.default_rng(1)
    targets = rng.uniform(-80, 80, (256, 2))
    rows = [(t[None, :],) for t in targets]
    pairs = [(float(a), float(b)) for a, b in targets]

    res: dict[str, object] = {}
    res["gb_single_us"] = median_call_us(gb.predict, rows, budget_s=1.0, max_calls=200)
    if args.models and (Path(args.models) / "GPR.skops").is_file():
        from continuumlab.models.zoo import load_model

        # the compact controller's source on the default robot, for reference
        gpr = load_model(Path(args.models) / "GPR")
        res["gpr_single_us"] = median_call_us(gpr.predict, rows, budget_s=1.0, max_calls=200)
    for key, tf in (("polynomial", poly2), ("compact", compact)):
        if tf is None:
            continue
        ns: dict = {}
        exec(tf.to_python(), ns)
        res[f"{key}_python_single_us"] = median_call_us(ns[tf.identifier()], pairs)
        res[f"{key}_call_single_us"] = median_call_us(tf, rows)
        res[f"{key}_terms"] = len(tf.terms)
        res[f"{key}_name"] = tf.name
    gcc = shutil.which("gcc")
    if gcc:
        res["polynomial_c_ns"] = c_ns(poly2, "double", gcc)
        res["polynomial_c_float_ns"] = c_ns(poly2, "float", gcc)
        if compact is not None:
            res["compact_c_ns"] = c_ns(compact, "double", gcc)
            res["compact_c_float_ns"] = c_ns(compact, "float", gcc)
        res["gcc"] = subprocess.run([gcc, "--version"], capture_output=True, text=True).stdout
        res["gcc"] = str(res["gcc"]).splitlines()[0]
    else:
        res["polynomial_c_ns"] = None
        res["note_c"] = "gcc not found: C latency not measured"
    res["speedup_python_vs_gb"] = res["gb_single_us"] / res["polynomial_python_single_us"]
    res["speedup_call_vs_gb"] = res["gb_single_us"] / res["polynomial_call_single_us"]
    res["machine"] = f"{platform.processor() or platform.machine()}, {platform.python_version()}"
    res["source"] = {"models": args.models, "tf": args.tf}

    table = Table(title="One-query latency (one thread)")
    table.add_column("what")
    table.add_column("time", justify="right")
    for k, v in res.items():
        if isinstance(v, float):
            unit = "ns" if k.endswith("_ns") else ("×" if k.startswith("speedup") else "µs")
            table.add_row(k, f"{v:.4g} {unit}")
    Console().print(table)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
