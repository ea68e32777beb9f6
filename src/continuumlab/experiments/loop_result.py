"""The result of a closed loop: :class:`ClosedLoopResult`, its scores and its files.

``closed_loop.json`` (schema :data:`SCHEMA_VERSION`) is written by
:meth:`ClosedLoopResult.save` and read only through :meth:`ClosedLoopResult.load`,
which checks every field. Scores are over the reachable unseen targets
(:mod:`continuumlab.experiments.closed_loop`); the tidy tables
:meth:`ClosedLoopResult.by_set` and :meth:`ClosedLoopResult.by_bend` break them
down by target set and by total bend.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.errors import ContinuumLabError
from continuumlab.experiments.cost import BEST_RULE, OPERATION_BUDGET
from continuumlab.experiments.pose_source import Reference
from continuumlab.experiments.targets import ON_GRID_SETS, ClosedLoopTargets
from continuumlab.io import atomic_path, jsonable

__all__ = ["SCHEMA_VERSION", "ClosedLoopResult", "ControllerScore"]

FloatArray = NDArray[np.float64]

#: Version of ``closed_loop.json``'s layout (what :meth:`ClosedLoopResult.load` reads).
SCHEMA_VERSION = 2

#: Bins of the total bend sqrt(alpha^2 + beta^2) (deg) for the error against bend.
BEND_BINS_DEG = (0.0, 20.0, 40.0, 60.0, 85.0, 180.0)


@dataclass(frozen=True)
class ControllerScore:
    """One row of ``closed_loop.json``: a controller's closed-loop figures.

    Attributes
    ----------
    name : str
    kind : {"baseline", "polynomial", "model", "other"}
        The paper's law, an identified polynomial, a raw model, anything else.
    rms_error_deg : float
        Mean over the draws of unseen targets of each draw's RMS tip-angle error
        over its reachable targets (deg).
    rms_ci95_low_deg, rms_ci95_high_deg : float
        95 % interval of that mean across the draws (NaN with one draw).
    max_error_deg : float
        Largest tip-angle error over the reachable unseen targets (deg).
    rms_position_error_mm : float
        Tip-position error against the exact solve's tip over the reachable unseen targets (mm).
    on_grid_rms_error_deg : float
        RMS tip-angle error over the reachable on-grid targets (the paper's
        sweeps, training targets; deg), NaN without them.
    operations_per_command : int
        Floating-point operations of one command
        (:func:`~continuumlab.experiments.cost.operation_count`).
    within_budget : bool
        ``operations_per_command`` <= :data:`~continuumlab.experiments.cost.OPERATION_BUDGET`.
    us_per_command : float
        Median Python time of one command (one target at a time, µs, this machine).
    load_average : float
        1-minute load average when ``us_per_command`` was timed.
    n_targets, n_reachable, n_saturated, n_bad, n_draws : int
        Scored targets, reachable ones among them, commands clipped to the
        stroke, untrustworthy poses (of all targets), draws.
    """

    name: str
    kind: str
    rms_error_deg: float
    rms_ci95_low_deg: float
    rms_ci95_high_deg: float
    max_error_deg: float
    rms_position_error_mm: float
    on_grid_rms_error_deg: float
    operations_per_command: int
    within_budget: bool
    us_per_command: float
    load_average: float
    n_targets: int
    n_reachable: int
    n_saturated: int
    n_bad: int
    n_draws: int

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class ClosedLoopResult:
    """Result of :func:`closed_loop`.

    Attributes
    ----------
    scores : list of ControllerScore
        One per controller, in the order given.
    per_target : DataFrame
        One row per controller and target: set, target, reachable, reached
        angles, angle error (deg), tip position and its error (mm), commands (mm).
    targets : ClosedLoopTargets
    reference : Reference
    refinement : dict of str to list of dict
        Per refined controller, each round's ``rms_error_deg`` and ``max_error_deg``.
    refined : dict of str to PolynomialTransferFunction
        The target correction after the last refinement round, by controller
        name: the refined controller is ``CorrectedController(controller, it)``.
    backbones : dict of str to ndarray of shape (n, n_vertebrae + 1, 3)
        Backbone shapes (mm) of the baseline and the best controller, per target.
    info : dict
    """

    scores: list[ControllerScore]
    per_target: pd.DataFrame
    targets: ClosedLoopTargets
    reference: Reference
    refinement: dict[str, list[dict[str, float]]] = field(default_factory=dict)
    refined: dict[str, PolynomialTransferFunction] = field(default_factory=dict)
    backbones: dict[str, FloatArray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> str:
        """The best controller: :data:`~continuumlab.experiments.cost.BEST_RULE`."""
        return _lowest(self.scores) or self.scores[0].name

    @property
    def best_model(self) -> str | None:
        """The raw model (``kind == "model"``) that is best by the same rule, or None."""
        return _lowest([s for s in self.scores if s.kind == "model"])

    @property
    def compact(self) -> str | None:
        """The compact controller: the compact polynomial of :attr:`best_model`, if driven."""
        names = {s.name for s in self.scores}
        key = f"compact:{self.best_model}"
        return key if self.best_model is not None and key in names else None

    def score(self, name: str) -> ControllerScore:
        for s in self.scores:
            if s.name == name:
                return s
        raise KeyError(name)

    def model_scores(self) -> tuple[dict[str, float], dict[str, bool]]:
        """Each raw model's closed-loop RMS (deg) and whether it fits the budget, by name
        (what :meth:`continuumlab.evaluate.leaderboard.Leaderboard.ranked_by_closed_loop` takes)."""
        models = [s for s in self.scores if s.kind == "model"]
        return {s.name: s.rms_error_deg for s in models}, {s.name: s.within_budget for s in models}

    def to_frame(self) -> pd.DataFrame:
        """The scores, one row per controller (index ``name``)."""
        return pd.DataFrame([s.to_dict() for s in self.scores]).set_index("name")

    def by_set(self) -> pd.DataFrame:
        """Tidy RMS tip-angle error per controller and target set, over its reachable targets.

        Columns: ``controller``, ``set``, ``on_grid`` (a training-grid sweep),
        ``n_reachable``, ``rms_error_deg``.
        """
        frame = self.per_target[self.per_target["reachable"].astype(bool)]
        rows = [
            {
                "controller": c,
                "set": st,
                "on_grid": st in ON_GRID_SETS,
                "n_reachable": len(g),
                "rms_error_deg": float(np.sqrt(np.mean(g["error_deg"].to_numpy(float) ** 2))),
            }
            for (c, st), g in frame.groupby(["controller", "set"], sort=False)
        ]
        return pd.DataFrame(
            rows, columns=["controller", "set", "on_grid", "n_reachable", "rms_error_deg"]
        )

    def by_bend(self, bins_deg: Sequence[float] = BEND_BINS_DEG) -> pd.DataFrame:
        """Tidy RMS tip-angle error against the total bend sqrt(α² + β²) of the target.

        Over the reachable unseen targets, per controller and bin. Columns:
        ``controller``, ``bend_from_deg``, ``bend_to_deg``, ``n_reachable``, ``rms_error_deg``.
        """
        frame = self.per_target[
            self.per_target["reachable"].astype(bool) & ~self.per_target["set"].isin(ON_GRID_SETS)
        ]
        if not len(frame):  # only on-grid targets: the bend of those
            frame = self.per_target[self.per_target["reachable"].astype(bool)]
        bend = np.hypot(frame["target_alpha"].to_numpy(float), frame["target_beta"].to_numpy(float))
        edges = np.asarray(bins_deg, dtype=float)
        rows = []
        for c in dict.fromkeys(frame["controller"].tolist()):
            own = frame["controller"].to_numpy() == c
            for lo, hi in itertools.pairwise(edges):
                sel = own & (bend >= lo) & (bend < hi)
                err = frame["error_deg"].to_numpy(float)[sel]
                rows.append(
                    {
                        "controller": c,
                        "bend_from_deg": lo,
                        "bend_to_deg": hi,
                        "n_reachable": int(sel.sum()),
                        "rms_error_deg": float(np.sqrt(np.mean(err**2))) if len(err) else math.nan,
                    }
                )
        return pd.DataFrame(rows)

    def to_json_dict(self) -> dict[str, Any]:
        """The content of ``closed_loop.json``."""
        return jsonable(
            {
                "schema_version": SCHEMA_VERSION,
                "controllers": [s.to_dict() for s in self.scores],
                "best": self.best,
                "best_rule": BEST_RULE,
                "operation_budget": OPERATION_BUDGET,
                "best_model": self.best_model,
                "compact": self.compact,
                "by_set": self.by_set().to_dict(orient="records"),
                "by_bend": self.by_bend().to_dict(orient="records"),
                "refinement": self.refinement,
                "refined": {k: tf.to_dict() for k, tf in self.refined.items()},
                **self.info,
            }
        )

    def save(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write ``closed_loop.json``, ``per_target.csv``, ``reference.csv`` and
        ``backbones.npz`` into ``out_dir``, each atomically."""
        out = Path(out_dir)
        written = []
        with atomic_path(out / "closed_loop.json") as tmp:
            tmp.write_text(json.dumps(self.to_json_dict(), indent=2) + "\n", encoding="utf-8")
        written.append(out / "closed_loop.json")
        with atomic_path(out / "per_target.csv") as tmp:
            self.per_target.to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "per_target.csv")
        ref = self.reference
        frame = pd.DataFrame(
            {
                "set": self.targets.sets,
                "target_alpha": self.targets.targets[:, 0],
                "target_beta": self.targets.targets[:, 1],
                "reachable": ref.reachable,
                "solve_error_deg": ref.error_deg,
                **{f"L{k + 1}": ref.L[:, k] for k in range(ref.L.shape[1])},
                **{f"reached_{c}": ref.reached_deg[:, j] for j, c in enumerate(("alpha", "beta"))},
                **{f"tip_{c}_mm": ref.tip_mm[:, j] for j, c in enumerate("xyz")},
            }
        )
        with atomic_path(out / "reference.csv") as tmp:
            frame.to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "reference.csv")
        if self.backbones:
            with atomic_path(out / "backbones.npz") as tmp:
                with open(tmp, "wb") as fh:
                    arrays: dict[str, Any] = dict(self.backbones)
                    np.savez_compressed(fh, **arrays)
            written.append(out / "backbones.npz")
        return written

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> ClosedLoopResult:
        """Read a folder written by :meth:`save`.

        Raises
        ------
        ContinuumLabError
            Missing or malformed ``closed_loop.json``.
        """
        out = Path(out_dir)
        path = out / "closed_loop.json"
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            per_target = pd.read_csv(out / "per_target.csv")
            ref_frame = pd.read_csv(out / "reference.csv")
        except FileNotFoundError as exc:
            raise ContinuumLabError(f"{out}: not a closed-loop folder ({exc.filename})") from None
        except (json.JSONDecodeError, UnicodeDecodeError, pd.errors.ParserError) as exc:
            raise ContinuumLabError(f"{path}: malformed ({' '.join(str(exc).split())})") from None
        scores = _checked_scores(doc, path)
        missing = [c for c in _REFERENCE_COLUMNS if c not in ref_frame]
        missing += [f"per_target.csv:{c}" for c in _PER_TARGET_COLUMNS if c not in per_target]
        if missing:
            raise ContinuumLabError(f"{out}: missing column(s) {', '.join(missing)}")
        targets = ClosedLoopTargets(
            ref_frame[["target_alpha", "target_beta"]].to_numpy(float),
            ref_frame["set"].to_numpy(str),
        )
        reference = Reference(
            L=ref_frame[[c for c in ref_frame.columns.astype(str) if c.startswith("L")]].to_numpy(
                float
            ),
            reached_deg=ref_frame[["reached_alpha", "reached_beta"]].to_numpy(float),
            tip_mm=ref_frame[["tip_x_mm", "tip_y_mm", "tip_z_mm"]].to_numpy(float),
            reachable=ref_frame["reachable"].to_numpy(bool),
            error_deg=ref_frame["solve_error_deg"].to_numpy(float),
        )
        backbones: dict[str, FloatArray] = {}
        if (out / "backbones.npz").exists():
            with np.load(out / "backbones.npz") as npz:
                backbones = {k: npz[k] for k in npz.files}
        refined = {
            k: PolynomialTransferFunction.from_dict(v) for k, v in doc.get("refined", {}).items()
        }
        known = {
            "schema_version", "controllers", "best", "best_rule",
            "best_model", "compact", "by_set", "by_bend", "refinement", "refined",
        }  # fmt: skip
        return cls(
            scores=scores,
            per_target=per_target,
            targets=targets,
            reference=reference,
            refinement=doc.get("refinement", {}),
            refined=refined,
            backbones=backbones,
            info={k: v for k, v in doc.items() if k not in known},
        )


_REFERENCE_COLUMNS = (
    "set", "target_alpha", "target_beta", "reachable", "solve_error_deg",
    "reached_alpha", "reached_beta", "tip_x_mm", "tip_y_mm", "tip_z_mm",
)  # fmt: skip
_PER_TARGET_COLUMNS = ("controller", "set", "target_alpha", "target_beta", "reachable", "error_deg")


def _checked_scores(doc: Any, path: Path) -> list[ControllerScore]:
    """The controllers of ``closed_loop.json``, every field checked (one line on error)."""
    if not isinstance(doc, Mapping):
        raise ContinuumLabError(f"{path}: malformed (not a JSON object)")
    version = doc.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ContinuumLabError(
            f"{path}: schema_version {version!r:.20} is not {SCHEMA_VERSION} (written by another "
            "version of continuumlab); run the closed loop again"
        )
    entries = doc.get("controllers")
    if not isinstance(entries, list) or not entries:
        raise ContinuumLabError(f"{path}: 'controllers' must be a non-empty list")
    fields = ControllerScore.__dataclass_fields__
    scores = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, Mapping) or set(entry) != set(fields):
            raise ContinuumLabError(
                f"{path}: controllers[{k}] must have exactly the fields {', '.join(fields)}"
            )
        row: dict[str, Any] = {}
        for name, value in entry.items():
            want = fields[name].type
            if want == "str":
                ok = isinstance(value, str)
            elif want == "bool":
                ok = isinstance(value, bool)
            elif want == "int":
                ok = isinstance(value, int) and not isinstance(value, bool)
            else:
                ok = value is None or (
                    isinstance(value, int | float) and not isinstance(value, bool)
                )
            if not ok:
                raise ContinuumLabError(f"{path}: controllers[{k}].{name} must be a {want}")
            row[name] = math.nan if value is None else value
        scores.append(ControllerScore(**row))
    return scores


def polynomial_notes(result: ClosedLoopResult) -> list[str]:
    """Why a raw model loses to its own degree-d polynomial in closed loop, if one does.

    For each raw model beaten by ``poly<d>:<model>`` (by more than 5 %): the RMS distance (mm) of
    both controllers' commands from the exact commands (the reference solve), on
    the on-grid targets (training targets) and on the unseen ones. A model that
    is close on the grid and far off it interpolates its training targets and
    strays between them; its smooth polynomial does not.
    """
    frame = result.per_target
    ref_L = result.reference.L
    n = len(result.targets)
    notes = []
    for model in (s for s in result.scores if s.kind == "model"):
        polys = [
            s for s in result.scores if s.kind == "polynomial" and s.name.endswith(f":{model.name}")
        ]
        polys = [p for p in polys if p.name.startswith("poly")]
        for poly in polys:
            # a clear loss only (5 %): equal maps (a linear model and its polynomial) tie
            if not poly.rms_error_deg < 0.95 * model.rms_error_deg:
                continue
            parts = []
            for name in (model.name, poly.name):
                rows = frame[frame["controller"] == name]
                if len(rows) != n:
                    break
                n_t = ref_L.shape[1]
                cmd = rows[[f"L{j + 1}" for j in range(n_t) if f"L{j + 1}" in rows]].to_numpy(float)
                miss = np.linalg.norm(cmd - ref_L[:, : cmd.shape[1]], axis=1)
                reach = rows["reachable"].to_numpy(bool)
                grid = rows["set"].isin(ON_GRID_SETS).to_numpy()
                on = miss[reach & grid]
                off = miss[reach & ~grid]
                parts.append(
                    (
                        float(np.sqrt(np.mean(on**2))) if len(on) else math.nan,
                        float(np.sqrt(np.mean(off**2))) if len(off) else math.nan,
                    )
                )
            if len(parts) != 2:
                continue
            (m_on, m_off), (p_on, p_off) = parts
            notes.append(
                f"{model.name} loses to its own polynomial {poly.name} in closed loop "
                f"({model.rms_error_deg:.3g}° against {poly.rms_error_deg:.3g}° RMS on unseen "
                f"targets). Distance of the commands from the exact ones (RMS, mm): "
                f"{model.name} {m_on:.3g} on the grid (training targets), {m_off:.3g} off it; "
                f"{poly.name} {p_on:.3g} and {p_off:.3g}. "
                + (
                    f"{model.name} fits its training targets closely and strays between them; "
                    "the smooth polynomial, fitted to it on a dense grid, averages that out."
                    if m_off > m_on and p_off < m_off
                    else "The polynomial's smoothness helps even on the grid."
                )
            )
    return notes


def _lowest(scores: Sequence[ControllerScore]) -> str | None:
    """The name of the lowest finite RMS among those within the budget (None if none is)."""
    pool = [s for s in scores if s.within_budget and math.isfinite(s.rms_error_deg)]
    return min(pool, key=lambda s: (s.rms_error_deg, s.name)).name if pool else None
