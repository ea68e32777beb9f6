"""Fit a robot design to measurements: least squares on the simulator.

The residuals are simulated minus measured pose (the data's inputs: α, β and any
tip coordinates), the simulator driven by each row's measured command (the data's
outputs), in the data's own units, each pose column divided by its noise floor
from the repeats (:func:`continuumlab.stats.noise_floor` of the poses given the
commands: the scatter of the pose over repeats plus the commands' scatter
propagated through the local slope), so that a residual of 1 is one noise
standard deviation in any column.

The search: the start design and ``starts`` Latin-hypercube points
(:class:`scipy.stats.qmc.LatinHypercube`) in the parameters' bounds are scored in
one parallel batch; :func:`scipy.optimize.least_squares` (trust region
reflective, bounded on the unit cube, forward-difference Jacobian whose columns
are simulated in one parallel batch) refines the best ``refine`` of them, and the
lowest cost wins. Parameters found not identifiable at that solution
(:mod:`~continuumlab.calibration.identifiability`) are then held at their start
values and the rest refined again.

Held-out targets are split off first, by target exactly as the benchmark splits
(:func:`continuumlab.evaluate.splits.split_by_target`, the same ``test_size`` and
``seed``), and are never fitted on.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.stats import qmc

from continuumlab.calibration.identifiability import RULE, identifiable, standard_errors
from continuumlab.calibration.measurements import Measurements, measurements
from continuumlab.calibration.parameters import Parameter, design_at, parameters, unit_vector
from continuumlab.calibration.result import CalibrationResult, OutputResidual, ParameterEstimate
from continuumlab.calibration.simulate import PoseSimulator
from continuumlab.data.dataset import Dataset
from continuumlab.errors import CommandError, SimulationError
from continuumlab.evaluate.splits import split_by_target
from continuumlab.io import atomic_path
from continuumlab.robot.design import RobotDesign
from continuumlab.stats import noise_floor

#: Forward-difference step on the unit cube (a thousandth of each parameter's range:
#: far above the static solve's tolerance, small beside the curvature of the fit).
FD_STEP = 1e-3
#: Least-squares iterations per refinement (each costs 1 + p simulations of the rows).
MAX_ITERATIONS = 30
#: Smallest share of the fitted rows that must settle on the calibrated design.
MIN_CONVERGED = 0.5
#: Files of a calibration folder (besides the figures).
DESIGN_FILE, PREDICTIONS_FILE = "design.json", "predictions.csv"


@dataclass(frozen=True)
class Calibration:
    """A calibration's result: the design, its file's content and the poses it predicts.

    Attributes
    ----------
    start, design : RobotDesign
        The start design and the calibrated one.
    result : CalibrationResult
        What ``calibration.json`` holds.
    measurements : Measurements
    fit_rows, heldout_rows : ndarray of int
    before, after : ndarray of shape (n, m)
        Simulated poses of every row (fitted and held out) on the start and the
        calibrated design, in the data's units.
    """

    start: RobotDesign
    design: RobotDesign
    result: CalibrationResult
    measurements: Measurements
    fit_rows: NDArray[np.intp]
    heldout_rows: NDArray[np.intp]
    before: NDArray[np.float64]
    after: NDArray[np.float64]

    def predictions(self) -> pd.DataFrame:
        """One row per data row: ``row``, ``part`` (fitted / held out), ``target`` and, per
        pose column, the ``measured_``, ``start_`` and ``calibrated_`` values (data's units)."""
        m = self.measurements
        part = np.full(len(m), "fitted", dtype=object)
        part[self.heldout_rows] = "held out"
        table: dict[str, object] = {"row": np.arange(len(m)), "part": part, "target": m.groups}
        for j, c in enumerate(m.columns):
            table[f"measured_{c}"] = m.poses[:, j]
            table[f"start_{c}"] = self.before[:, j]
            table[f"calibrated_{c}"] = self.after[:, j]
        return pd.DataFrame(table)

    def save(self, folder: str | os.PathLike[str]) -> list[Path]:
        """``design.json``, ``calibration.json`` and ``predictions.csv`` into ``folder``."""
        root = Path(folder)
        root.mkdir(parents=True, exist_ok=True)
        written = [self.design.save(root / DESIGN_FILE), self.result.save(root)]
        with atomic_path(root / PREDICTIONS_FILE) as tmp:
            self.predictions().to_csv(tmp, index=False, float_format="%.10g")
        return [*written, root / PREDICTIONS_FILE]


class _Objective:
    """Weighted residuals of the free parameters (others at fixed unit values), cached."""

    def __init__(
        self,
        sim: PoseSimulator,
        start: RobotDesign,
        params: Sequence[Parameter],
        sigma: NDArray[np.float64],
    ) -> None:
        self.sim, self.start, self.params, self.sigma = sim, start, list(params), sigma
        self.measured = sim.data.poses[sim.rows]
        self.base = unit_vector(self.params, start)
        self.free = list(range(len(self.params)))
        self.evaluations = 0
        self._cache: dict[bytes, NDArray[np.float64]] = {}

    def full(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        u = self.base.copy()
        u[self.free] = x
        return u

    def many(self, xs: Sequence[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
        """Residual vectors at many points of the free parameters, in one parallel batch."""
        todo = [x for x in xs if np.asarray(x).tobytes() not in self._cache]
        if todo:
            designs = [design_at(self.start, self.params, self.full(x)) for x in todo]
            for x, poses in zip(todo, self.sim.poses(designs), strict=True):
                r = ((poses - self.measured) / self.sigma).ravel()
                self._cache[np.asarray(x).tobytes()] = r
            self.evaluations += len(todo)
        return [self._cache[np.asarray(x).tobytes()] for x in xs]

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.many([x])[0]

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Forward differences (backward at the upper bound), all columns in one batch."""
        steps = [FD_STEP if xi + FD_STEP <= 1.0 else -FD_STEP for xi in x]
        points = [x]
        for i, h in enumerate(steps):
            xp = x.copy()
            xp[i] += h
            points.append(xp)
        r0, *rs = self.many(points)
        return np.column_stack([(r - r0) / h for r, h in zip(rs, steps, strict=True)])


def _refine(obj: _Objective, x0: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    if len(x0) == 0:
        r = obj(x0)
        return x0, 0.5 * float(r @ r)
    fit = least_squares(
        obj,
        np.clip(x0, 0.0, 1.0),
        jac=obj.jacobian,
        bounds=(0.0, 1.0),
        method="trf",
        x_scale=1.0,
        max_nfev=MAX_ITERATIONS,
    )
    return np.asarray(fit.x), float(fit.cost)


def _split(m: Measurements, holdout_fraction: float, seed: int):
    if holdout_fraction <= 0:
        return np.arange(len(m), dtype=np.intp), np.zeros(0, dtype=np.intp)
    split = split_by_target(m.groups, folds=2, test_size=holdout_fraction, seed=seed)
    return split.train.astype(np.intp), split.test.astype(np.intp)


def _rms(sim: NDArray[np.float64], measured: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.sqrt(np.mean((sim - measured) ** 2, axis=0))


def calibrate(
    data: Dataset,
    start: RobotDesign,
    params: Sequence[str] | None = None,
    *,
    holdout_fraction: float = 0.2,
    seed: int = 0,
    starts: int = 4,
    refine: int = 2,
    workers: int = 1,
) -> Calibration:
    """Fit the named parameters of ``start`` so that the simulator reproduces ``data``.

    Parameters
    ----------
    data : Dataset
        Inputs: measured pose columns (α, β and maybe the tip position; see
        :mod:`~continuumlab.calibration.measurements`); outputs: the commands, one
        column per tendon of the design, in the units the design takes.
    start : RobotDesign
        The start (a rough design of the robot): bounds are set around it and the
        parameters not fitted keep its values.
    params : sequence of str, optional
        Paths of the fitted parameters (see
        :func:`~continuumlab.calibration.parameters.fittable_names`); default
        :func:`~continuumlab.calibration.parameters.default_names`.
    holdout_fraction : float
        Share of the targets held out to test the calibrated design, 0 (none) to 0.9.
    seed : int
        Seed of the split and the multistart points.
    starts : int
        Latin-hypercube points scored besides the start design, 0 to 64.
    refine : int
        How many of the best points are refined by least squares, at least 1.
    workers : int
        Local processes for the simulations (a current Dask client takes precedence).

    Returns
    -------
    Calibration

    Raises
    ------
    DesignError
        An unknown parameter name (listing the valid ones).
    DatasetError
        Pose columns a simulator does not report; too few targets to hold some out.
    SimulationError
        The simulation blew up, the commands do not fit the design, or the fit
        diverged (most fitted rows do not settle on its design).
    """
    if not 0.0 <= holdout_fraction <= 0.9:
        raise CommandError(f"holdout_fraction must be from 0 to 0.9, got {holdout_fraction!r}")
    if not 0 <= starts <= 64 or refine < 1:
        raise CommandError(f"starts must be 0 to 64 and refine at least 1, got {starts}, {refine}")
    m = measurements(data)
    chosen = parameters(start, params, ordered=m.paths is not None)
    fit_rows, held_rows = _split(m, holdout_fraction, seed)
    floor = noise_floor(m.commands[fit_rows], m.poses[fit_rows], m.groups[fit_rows])
    if floor is not None and np.all(floor.per_output_mse > 0):
        sigma = np.sqrt(floor.per_output_mse)
        weighting = "each pose column divided by its noise floor from repeats (noise_sd)"
    else:
        sigma = np.ones(m.poses.shape[1])
        weighting = "unweighted, in the data's units (no repeats to give a noise floor)"
    sim = PoseSimulator(m, fit_rows, workers=workers)
    obj = _Objective(sim, start, chosen, sigma)

    # global: the start and a Latin hypercube in the bounds, scored in one batch
    x_start = obj.base.copy()
    points = [x_start]
    if starts:
        points += list(qmc.LatinHypercube(d=len(chosen), seed=seed).random(starts))
    costs = [0.5 * float(r @ r) for r in obj.many(points)]
    cost_before = costs[0]
    best_x, best_cost = x_start, cost_before
    for k in np.argsort(costs, kind="stable")[:refine]:
        x, cost = _refine(obj, np.asarray(points[k]))
        if cost < best_cost:
            best_x, best_cost = x, cost
    u = obj.full(best_x)

    # identifiability at the solution; the flagged ones back to their start, the rest again
    names = [p.name for p in chosen]
    flags = identifiable(obj.jacobian(u), names)
    free = [i for i, f in enumerate(flags) if f.identifiable]
    if len(free) < len(chosen):
        obj.base = np.where([f.identifiable for f in flags], u, x_start)
        obj.free = free
        x, best_cost = _refine(obj, obj.base[free])
        u = obj.full(x)
    J = obj.jacobian(u[free]) if free else np.zeros((obj(u[free]).size, 0))
    se_free = standard_errors(J, obj(u[free]))
    design = design_at(start, chosen, u)
    converged = sim.converged(design)
    if not np.isfinite(best_cost) or converged.mean() < MIN_CONVERGED:
        raise SimulationError(
            f"the calibration diverged: only {converged.mean():.0%} of the fitted rows settle on "
            "its design; start nearer the robot or fit fewer parameters"
        )

    everyone = np.arange(len(m), dtype=np.intp)
    every = PoseSimulator(m, everyone, workers=workers)
    before, after = every.poses([start, design])
    estimates = []
    for i, p in enumerate(chosen):
        se = float(se_free[free.index(i)] * abs(p.slope(float(u[i])))) if i in free else None
        estimates.append(
            ParameterEstimate(
                name=p.name,
                unit=p.unit,
                scale=p.scale,
                start=p.start,
                estimate=p.to_value(float(u[i])),
                lower=p.lower,
                upper=p.upper,
                standard_error=se if se is None or np.isfinite(se) else None,
                identifiable=flags[i].identifiable,
                at_bound=bool(i in free and (u[i] <= 1e-6 or u[i] >= 1 - 1e-6)),
                note=flags[i].note,
            )
        )
    measured = m.poses
    fb, fa = _rms(before[fit_rows], measured[fit_rows]), _rms(after[fit_rows], measured[fit_rows])
    held = len(held_rows) > 0
    hb = _rms(before[held_rows], measured[held_rows]) if held else None
    ha = _rms(after[held_rows], measured[held_rows]) if held else None
    residuals = [
        OutputResidual(
            column=c,
            unit=m.units[j],
            noise_sd=float(sigma[j]) if floor is not None else None,
            fit_before=float(fb[j]),
            fit_after=float(fa[j]),
            heldout_before=None if hb is None else float(hb[j]),
            heldout_after=None if ha is None else float(ha[j]),
        )
        for j, c in enumerate(m.columns)
    ]
    result = CalibrationResult(
        parameters=estimates,
        residuals=residuals,
        fit_rows=len(fit_rows),
        heldout_rows=len(held_rows),
        heldout_targets=len(np.unique(m.groups[held_rows])),
        holdout_fraction=float(holdout_fraction),
        seed=seed,
        weighting=weighting,
        replayed_in_order=m.paths is not None,
        identifiability_rule=RULE,
        starts=starts,
        evaluations=obj.evaluations,
        simulator_calls=sim.calls + every.calls,
        cost_before=cost_before,
        cost_after=float(best_cost),
        converged_share=float(converged.mean()),
    )
    return Calibration(start, design, result, m, fit_rows, held_rows, before, after)


__all__ = ["DESIGN_FILE", "PREDICTIONS_FILE", "Calibration", "calibrate"]
