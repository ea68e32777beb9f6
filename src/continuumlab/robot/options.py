"""The simulator's numerical options and call arguments: accepted ranges and their checks.

Every option of :class:`~continuumlab.robot.simulator.Simulator` and of its
``run`` is checked when it is given, against the range below; a bad value raises
:class:`~continuumlab.errors.CommandError` (:class:`~continuumlab.errors.DesignError`
for something that is not a design) naming the option, the accepted range and
the value. Nothing is clamped or converted silently: a tolerance of 0 or NaN would
make the static solve never converge and fall back to damped stepping, a step
budget of 0 would return the start pose, and a hold of 10¹² s would run forever.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import CommandError, DesignError
from continuumlab.robot.design import RobotDesign, shown
from continuumlab.validation import as_numbers

#: Static solve tolerance, rad: far below 1e-15 double precision cannot meet it
#: (bends of order 0.1 rad); above 1e-3 rad (0.06°) the solve stops visibly short.
TOL_RAD_RANGE = (1e-15, 1e-3)
#: Damped settle tolerance on joint speeds, rad/s.
TOL_RAD_PER_S_RANGE = (1e-9, 1.0)
#: Step budget of one damped settle (5 steps are checked at a time).
MAX_STEPS_RANGE = (5, 10_000_000)
#: Threads of ``settle_many``.
THREADS_RANGE = (1, 256)
#: Longest hold of one command in ``run``, s (a robot settles within seconds).
MAX_HOLD_S = 3600.0
#: Most samples ``run`` may record (each holds the whole backbone: about 1 kB).
MAX_SAMPLES = 2_000_000
#: Convergence tolerance of a hold's end in ``run``, deg/s.
TOL_DEG_PER_S_RANGE = (1e-6, 100.0)


def check_design(design: Any) -> RobotDesign:
    """The simulator's design: a :class:`RobotDesign`, or None for the default robot."""
    if design is None:
        return RobotDesign.preset()
    if not isinstance(design, RobotDesign):
        raise DesignError(
            "the simulator needs a RobotDesign (e.g. RobotDesign.preset('tensegrity-spine') "
            f"or RobotDesign.load(path)), got {type(design).__name__} {shown(design)}"
        )
    return design


def check_number(name: str, value: Any, low: float, high: float) -> float:
    """A real number from ``low`` to ``high`` (inclusive); booleans and texts are refused."""
    ok = not isinstance(value, bool | np.bool_) and isinstance(value, int | float | np.number)
    if ok and not isinstance(value, complex | np.complexfloating):
        number = float(value)
        if math.isfinite(number) and low <= number <= high:
            return number
    raise CommandError(f"{name} must be a number from {low:g} to {high:g}, got {shown(value)}")


def check_count(name: str, value: Any, low: int, high: int) -> int:
    """A whole number from ``low`` to ``high``; booleans and floats are refused."""
    ok = not isinstance(value, bool | np.bool_) and isinstance(value, int | np.integer)
    if ok and low <= value <= high:
        return int(value)
    raise CommandError(f"{name} must be an integer from {low} to {high}, got {shown(value)}")


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of ``choices``."""
    if isinstance(value, str) and value in choices:
        return value
    raise CommandError(f"{name} must be one of {', '.join(choices)}, got {shown(value)}")


def check_holds(hold_s: Any, m_cmd: int) -> NDArray[np.float64]:
    """Hold times (m_cmd,) of ``Simulator.run``, s: one for all commands or one each."""
    holds = as_numbers(hold_s, "hold_s", "(s, one or one per command)")
    if holds.shape not in ((), (m_cmd,)):
        raise CommandError(
            f"hold_s must be one time or one per command ({m_cmd}), got shape {holds.shape}"
        )
    holds = np.broadcast_to(holds, (m_cmd,)).copy()
    bad = ~(np.isfinite(holds) & (holds > 0) & (holds <= MAX_HOLD_S))
    if bad.any():
        k = int(np.argmax(bad))
        raise CommandError(
            f"hold_s must be > 0 and at most {MAX_HOLD_S:g} s for every command; "
            f"command {k} has {holds[k]:g} s"
        )
    return holds


def duration_words(seconds: float) -> str:
    """A wall time in words: ``"40 s"``, ``"12 min"``, ``"3.5 h"``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
