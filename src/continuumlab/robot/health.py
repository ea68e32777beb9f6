"""MuJoCo's health: its warnings, a blown-up state, and poses past their bend limits.

MuJoCo reports trouble in two ways. It counts warnings per kind in ``MjData.warning``
(and silently resets a simulation whose accelerations blow up), and it prints a
line (``WARNING: Nan, Inf or huge value in QACC ...``) through the C library's
``mju_warning``: to the process's stderr and into a ``MUJOCO_LOG.TXT`` in the
working directory, unless a ``mju_user_warning`` handler is installed.
:func:`capture_mujoco_warnings` installs one (unless the program has its own), so
that the text goes into the :class:`~continuumlab.errors.SimulationError` that
:func:`check_health` raises, or, for a warning no state check claims, into a
Python :class:`RuntimeWarning`; nothing reaches the terminal behind the project's
back.

A settled pose must also respect the robot's bend cones: :func:`limit_excess_deg`
says by how much its most tilted vertebra passes its cone, and a pose past it by
more than :data:`LIMIT_TOLERANCE_DEG` is never reported as converged.
"""

from __future__ import annotations

import math
import threading
import warnings

import mujoco
import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import SimulationError

FloatArray = NDArray[np.float64]

#: How far a vertebra may tilt past its bend cone in a pose reported as converged,
#: degrees. The static solve puts vertebrae exactly on their cones (to 1e-7°); the
#: damped settle and the real dynamics have compliant limits (a few tenths of a
#: degree under a saturated cable), and a pose resting that far past is not the
#: rigid robot's rest state.
LIMIT_TOLERANCE_DEG = 0.05

#: Longest MuJoCo warning text kept per thread (the handler may be called often).
_MAX_MESSAGES = 8

_pending = threading.local()
_installed = False
_install_lock = threading.Lock()


def _on_mujoco_warning(message: str) -> None:
    """The ``mju_user_warning`` handler: keep the text for the next health check."""
    messages: list[str] | None = getattr(_pending, "messages", None)
    if messages is None:
        messages = _pending.messages = []
    if len(messages) < _MAX_MESSAGES:
        messages.append(" ".join(str(message).split()))


def capture_mujoco_warnings() -> None:
    """Route MuJoCo's printed warnings into this module (once per process).

    A handler the program installed itself (``mujoco.set_mju_user_warning``) is
    left in place.
    """
    global _installed
    if _installed:
        return
    with _install_lock:
        if not _installed:
            if mujoco.get_mju_user_warning() is None:
                mujoco.set_mju_user_warning(_on_mujoco_warning)
            _installed = True


def take_mujoco_warnings() -> list[str]:
    """The warning texts MuJoCo printed in this thread since the last call (and forget them)."""
    messages: list[str] | None = getattr(_pending, "messages", None)
    if not messages:
        return []
    _pending.messages = []
    return messages


def check_health(d: mujoco.MjData, index: int, steps: int) -> None:
    """Raise SimulationError if MuJoCo warned or the state holds NaN.

    The message names the command row, the steps taken, the warning kinds and
    MuJoCo's own text. A MuJoCo text with a healthy state (a warning about
    another model) becomes a :class:`RuntimeWarning`.
    """
    if (
        not getattr(_pending, "messages", None)
        and not d.warning.number.any()
        and np.isfinite(d.qpos).all()
        and np.isfinite(d.qvel).all()
    ):
        return  # the usual case, checked without a Python object per warning kind
    warned = [
        mujoco.mjtWarning(i).name
        for i in range(len(d.warning))
        if d.warning[i].number > 0 and i != mujoco.mjtWarning.mjWARN_BADCTRL
    ]
    if d.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number > 0:
        warned.append("mjWARN_BADCTRL")
    texts = take_mujoco_warnings()
    if warned or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        what = ", ".join(warned) if warned else "NaN in the state"
        said = f": MuJoCo: {texts[0]}" if texts else ""
        raise SimulationError(
            f"simulation of command row {index} blew up after {steps} steps ({what}{said}); "
            "the design is numerically unstable (too stiff or too light for the step)"
        )
    for text in texts:
        warnings.warn(f"MuJoCo: {text}", RuntimeWarning, stacklevel=2)


def limit_excess_deg(tilt_deg: FloatArray, limit_deg: float) -> float:
    """How far the most tilted vertebra passes its bend cone, degrees (≤ 0: inside).

    Parameters
    ----------
    tilt_deg : ndarray of shape (n,)
        Tilt of each vertebra, degrees.
    limit_deg : float
        Half-angle of each vertebra's cone, degrees (``math.inf``: no limit).
    """
    if not math.isfinite(limit_deg) or tilt_deg.size == 0:
        return -math.inf
    return float(np.max(tilt_deg)) - limit_deg
