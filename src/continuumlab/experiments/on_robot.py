"""The closed loop on a :class:`~continuumlab.robot.interface.Robot`, one target at a time.

For every controller and every target: the target passes the controller's valid
region (:class:`~continuumlab.hardware.envelope.ValidRegion`: refused, or clamped
onto its edge, and recorded), the controller gives the tendon lengths, the robot
moves there through its own safety envelope, waits until still and is measured.
The error is the angle between the *requested* target and the measured tip
direction (a clamped target counts against the controller: the robot did not go
where it was told). There is no exact reference on hardware: the tip position is
recorded as the tracker gives it, and no tip-position error is computed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import HardwareError
from continuumlab.hardware.envelope import ValidRegion
from continuumlab.robot.interface import Robot
from continuumlab.validation import check_targets

__all__ = ["closed_loop_on_robot", "refine_on_robot", "summarise"]

Controller = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def closed_loop_on_robot(
    robot: Robot,
    controllers: Mapping[str, Controller],
    targets: ArrayLike,
    *,
    region: ValidRegion | None = None,
    region_mode: str = "refuse",
    home_between: bool = False,
) -> pd.DataFrame:
    """Send every controller to every target on the robot and measure where it went.

    Parameters
    ----------
    robot : Robot
    controllers : mapping of str to callable
        Name -> controller: targets (n, 2) deg -> tendon lengths (n, 3) mm.
    targets : array_like of shape (n, 2)
        Requested (α, β), deg.
    region : ValidRegion, optional
        The controllers' valid region; None: every target is used as given.
    region_mode : {"refuse", "clamp"}
        What happens to a target outside the region: a refused one is recorded with
        ``refused = True`` and nothing is sent for it; a clamped one is sent at the
        nearest point of the region and recorded with ``clamped = True``.
    home_between : bool
        Return home before every target (each approach from the same state).

    Returns
    -------
    DataFrame
        One row per (controller, target): ``controller``, ``target_alpha``,
        ``target_beta``, ``sent_alpha``, ``sent_beta``, ``clamped``, ``refused``,
        ``note``, ``alpha``, ``beta``, ``error_deg``, ``L1``..``Lk`` (measured, mm; one per tendon),
        ``still``, ``tip_x_mm``..``tip_z_mm``.
    """
    t, _ = check_targets(targets, allow_single=False)
    rows = []
    for name, ctrl in controllers.items():
        for target in t:
            row: dict[str, object] = {
                "controller": name,
                "target_alpha": float(target[0]),
                "target_beta": float(target[1]),
            }
            sent, note, refused = target, "", False
            if region is not None:
                try:
                    sent, note = region.apply(target, region_mode)
                except HardwareError as exc:
                    refused, note = True, str(exc)
            row.update(
                sent_alpha=float(sent[0]), sent_beta=float(sent[1]), clamped=bool(note) and
                not refused, refused=refused, note=note,
            )  # fmt: skip
            if refused:
                rows.append(row | _missing(robot.design.n_tendons))
                continue
            if home_between:
                robot.home()
            L = np.asarray(ctrl(np.asarray(sent, dtype=float)[None, :]), dtype=float).reshape(-1)
            robot.command(L)
            still = robot.wait_still()
            m = robot.measure()
            tip = np.full(3, np.nan) if m.tip_mm is None else m.tip_mm
            row.update(
                alpha=m.alpha,
                beta=m.beta,
                error_deg=math.hypot(m.alpha - target[0], m.beta - target[1]),
                **{f"L{j + 1}": float(v) for j, v in enumerate(m.L_mm)},
                still=bool(still),
                **{f"tip_{a}_mm": float(tip[j]) for j, a in enumerate("xyz")},
            )
            rows.append(row)
    return pd.DataFrame(rows)


def _missing(n_tendons: int) -> dict[str, object]:
    """The measured columns of a refused target: nothing was sent, nothing measured."""
    nan = math.nan
    lengths: dict[str, object] = {f"L{j + 1}": nan for j in range(n_tendons)}
    return {"alpha": nan, "beta": nan, "error_deg": nan, **lengths,
            "still": False, "tip_x_mm": nan, "tip_y_mm": nan, "tip_z_mm": nan}  # fmt: skip


def summarise(result: pd.DataFrame) -> pd.DataFrame:
    """Per controller: targets sent, refused, clamped, RMS and largest angle error (deg)."""
    g = result.groupby("controller", sort=False)
    return pd.DataFrame(
        {
            "sent": g["refused"].apply(lambda r: int((~r).sum())),
            "refused": g["refused"].sum().astype(int),
            "clamped": g["clamped"].sum().astype(int),
            "rmse_deg": g["error_deg"].apply(lambda e: float(np.sqrt(np.nanmean(e**2)))),
            "max_deg": g["error_deg"].max(),
        }
    )


def refine_on_robot(
    robot: Robot,
    controller: Controller,
    targets: ArrayLike,
    rounds: int,
    *,
    region: ValidRegion | None = None,
    gain: float = 1.0,
) -> pd.DataFrame:
    """Refine a controller on the robot: ``rounds`` corrections of each target's input.

    Round 0 sends the controller's lengths for the target t; every later round sends
    those for t + Σ gain·(t − measured), the measured errors of the rounds before
    (fixed-point iteration on the controller's input: a static map is corrected by
    what the robot did, with no model of the robot). The corrected input stays in
    the valid region (clamped onto it) when one is given.

    Returns
    -------
    DataFrame
        One row per (target, round): ``target``, ``round``, ``target_alpha``,
        ``target_beta``, ``input_alpha``, ``input_beta``, ``alpha``, ``beta``,
        ``error_deg``, ``L1``..``L3``.
    """
    t, _ = check_targets(targets, allow_single=False)
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 0 <= rounds <= 100:
        raise HardwareError(f"refine rounds must be a whole number in 0..100, got {rounds!r}")
    rows = []
    for i, target in enumerate(t):
        u = target.astype(float).copy()
        for k in range(rounds + 1):
            if region is not None:
                u, _ = region.apply(u, "clamp")
            L = np.asarray(controller(u[None, :]), dtype=float).reshape(-1)
            robot.command(L)
            robot.wait_still()
            m = robot.measure()
            miss = target - m.angles
            rows.append({
                "target": i, "round": k, "target_alpha": float(target[0]),
                "target_beta": float(target[1]), "input_alpha": float(u[0]),
                "input_beta": float(u[1]), "alpha": m.alpha, "beta": m.beta,
                "error_deg": float(np.hypot(*miss)),
                **{f"L{j + 1}": float(v) for j, v in enumerate(m.L_mm)},
            })  # fmt: skip
            u = u + gain * miss
    return pd.DataFrame(rows)
