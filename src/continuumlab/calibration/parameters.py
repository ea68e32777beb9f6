"""The design parameters a calibration may fit: names, bounds, scales, the default set.

A parameter is named by its path into :meth:`RobotDesign.to_dict`: a scalar field
by its name (``bending_stiffness_Nm2``), an item of a list by its 1-based number
(``tendons.2.slack_mm``: the second tendon's slack; ``tracker_rotation_deg.3``: the
third angle). Values are read from and written back through ``to_dict`` and
:meth:`RobotDesign.from_dict`, so every field a design has (today's and those
added later) is addressed the same way, and every calibrated design is validated
by the design's own rules.

Each kind of field (the last name in its path) has one rule (:data:`RULES`): its
scale (``"log"`` for the positive stiffnesses and scales, which are known to a
factor rather than to a difference; ``"linear"`` otherwise) and its bounds around
the start value. The fit works on the unit cube: ``u = 0`` at the lower bound,
``u = 1`` at the upper, linearly in the value or in its logarithm.

Examples
--------
>>> from continuumlab.robot.design import RobotDesign
>>> d = RobotDesign.preset("tensegrity-spine", segments=1)
>>> p = parameter(d, "bending_stiffness_Nm2")
>>> p.scale, round(p.lower, 3), round(p.upper, 3)
('log', 0.094, 9.4)
>>> round(p.to_value(p.to_unit(2.0)), 12)
2.0
>>> with_values(d, {"pretension_N": 20.0}).pretension_N
20.0
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from continuumlab.errors import DesignError
from continuumlab.robot.design import RobotDesign

Scale = Literal["log", "linear"]


@dataclass(frozen=True)
class Rule:
    """How one kind of design field is fitted.

    Attributes
    ----------
    scale : {"log", "linear"}
        Fitted in the logarithm of the value (a positive quantity known to a
        factor) or in the value itself.
    factor : float
        Log scale: the bounds are start / factor to start × factor.
    span : float
        Linear scale: the bounds are start ± span (in the field's unit), or, when
        ``relative``, start × (1 ± span).
    lower, upper : float
        Hard limits of any bound (the field's physical range).
    relative : bool
        Whether ``span`` is a share of the start value.
    unit : str
        The field's unit, for tables and figures.
    """

    scale: Scale
    unit: str
    factor: float = 10.0
    span: float = 0.0
    lower: float = -math.inf
    upper: float = math.inf
    relative: bool = False


#: One rule per kind of field, by the last name of its path. Bounds are wide enough
#: for a rough start (a design written from a drawing and a catalogue), narrow enough
#: that the simulator stays in the design's accepted ranges.
RULES: dict[str, Rule] = {
    "bending_stiffness_Nm2": Rule("log", "N·m²", factor=10.0, lower=1e-4, upper=1e3),
    "cable_stiffness_N_per_m": Rule("log", "N/m", factor=10.0, lower=10.0, upper=1e7),
    "vertebra_mass_g": Rule("log", "g", factor=5.0, lower=0.1, upper=2000.0),
    "pretension_N": Rule("linear", "N", span=1.0, relative=True, lower=0.5, upper=500.0),
    "tendon_radius_mm": Rule("linear", "mm", span=0.4, relative=True, lower=1.0, upper=200.0),
    "radius_mm": Rule("linear", "mm", span=0.4, relative=True, lower=1.0, upper=200.0),
    "vertebra_spacing_mm": Rule("linear", "mm", span=0.3, relative=True, lower=5.0, upper=200.0),
    "tendon_friction_coefficient": Rule("linear", "", span=0.3, lower=0.0, upper=1.0),
    "angle_deg": Rule("linear", "deg", span=20.0),
    "length_offset_mm": Rule("linear", "mm", span=10.0),
    "slack_mm": Rule("linear", "mm", span=5.0, lower=0.0),
    "spool_scale_mm_per_unit": Rule("log", "mm per unit", factor=5.0, lower=1e-12),
    "tracker_rotation_deg": Rule("linear", "deg", span=20.0, lower=-180.0, upper=180.0),
}

#: Fitted first when ``params`` is not given (see :func:`default_names`): the backbone's
#: stiffness, the pretension and the routing radius, the three a drawing gets least right.
DEFAULT_SCALARS = ("bending_stiffness_Nm2", "pretension_N", "tendon_radius_mm")


@dataclass(frozen=True)
class Parameter:
    """One fitted design parameter: its path, start value, bounds and scale.

    Attributes
    ----------
    name : str
        Path into ``RobotDesign.to_dict()`` (``"tendons.2.slack_mm"``).
    start : float
        Value in the start design.
    lower, upper : float
        Bounds of the fit (lower < upper).
    scale : {"log", "linear"}
    unit : str
    """

    name: str
    start: float
    lower: float
    upper: float
    scale: Scale
    unit: str

    def to_unit(self, value: float) -> float:
        """The value's place in the bounds: 0 at ``lower``, 1 at ``upper``."""
        if self.scale == "log":
            return math.log(value / self.lower) / math.log(self.upper / self.lower)
        return (value - self.lower) / (self.upper - self.lower)

    def to_value(self, u: float) -> float:
        """Inverse of :meth:`to_unit`."""
        if self.scale == "log":
            return float(self.lower * (self.upper / self.lower) ** u)
        return float(self.lower + u * (self.upper - self.lower))

    def slope(self, u: float) -> float:
        """d value / d u at ``u`` (standard errors from the unit cube to the value's unit)."""
        if self.scale == "log":
            return self.to_value(u) * math.log(self.upper / self.lower)
        return self.upper - self.lower


def _split(name: str) -> list[str | int]:
    """``"tendons.2.slack_mm"`` -> ``["tendons", 1, "slack_mm"]`` (numbers 1-based in the name)."""
    parts: list[str | int] = []
    for part in name.split("."):
        if part.isdigit():
            if int(part) < 1:
                raise DesignError(f"parameter {name!r}: items are numbered from 1")
            parts.append(int(part) - 1)
        else:
            parts.append(part)
    return parts


def fittable_names(design: RobotDesign) -> list[str]:
    """Every parameter path of ``design`` that has a fitting rule, in the design's order."""
    names: list[str] = []

    def walk(value: Any, path: list[str]) -> None:
        if isinstance(value, Mapping):
            for key, item in value.items():
                walk(item, [*path, str(key)])
        elif isinstance(value, list | tuple):
            for i, item in enumerate(value):
                walk(item, [*path, str(i + 1)])
        elif isinstance(value, int | float) and not isinstance(value, bool):
            leaf = next((p for p in reversed(path) if not p.isdigit()), "")
            if leaf in RULES:
                names.append(".".join(path))

    walk(design.to_dict(), [])
    if not getattr(design, "default_routing", True):
        # a listed layout gives every tendon its own radius: the shared one moves nothing
        names = [n for n in names if n != "tendon_radius_mm"]
    return names


def value_of(design: RobotDesign, name: str) -> float:
    """The value at path ``name`` of ``design`` (DesignError, listing the valid names, if none)."""
    node: Any = design.to_dict()
    try:
        for part in _split(name):
            node = node[part]
    except (KeyError, IndexError, TypeError):
        node = None
    if name not in fittable_names(design) or isinstance(node, bool) or node is None:
        raise DesignError(
            f"unknown calibration parameter {name!r}; this design's are: "
            f"{', '.join(fittable_names(design))}"
        )
    return float(node)


def parameter(design: RobotDesign, name: str) -> Parameter:
    """The :class:`Parameter` at path ``name`` of ``design``, with its bounds around the start.

    Raises
    ------
    DesignError
        ``name`` is not a fittable path of this design (the message lists them).
    """
    start = value_of(design, name)
    leaf = str(next(p for p in reversed(_split(name)) if isinstance(p, str)))
    rule = RULES[leaf]
    scale: Scale = rule.scale
    if rule.scale == "log" and start < 0:
        # a negative spool scale (the motor's positive direction pulls in): the same
        # factor either way, on a linear scale (a log needs one sign)
        lo, hi, scale = start * rule.factor, start / rule.factor, "linear"
    elif rule.scale == "log":
        if start == 0:
            raise DesignError(f"parameter {name!r} is fitted on a log scale; its start must be > 0")
        lo, hi = start / rule.factor, start * rule.factor
    else:
        span = rule.span * abs(start) if rule.relative else rule.span
        lo, hi = start - span, start + span
    if scale == rule.scale:
        lo, hi = max(lo, rule.lower), min(hi, rule.upper)
    if name == "tendon_radius_mm" or leaf == "radius_mm":
        # the routing holes must stay inside the disk (the design's own rule)
        hi = min(hi, float(design.disk_radius_mm))
    if name == "pretension_N":
        hi = min(hi, 0.9 * float(design.max_tension_N))
    if not lo < hi:
        raise DesignError(f"parameter {name!r}: no room to fit around its start {start:g}")
    return Parameter(name, start, lo, hi, scale, rule.unit)


def default_names(design: RobotDesign, *, ordered: bool) -> list[str]:
    """The parameters fitted when none are named, those of them the design has, in order:

    :data:`DEFAULT_SCALARS` (the shared radius only with the default layout); the
    friction when the data have a recorded order (else it is not seen); the
    tracker's three angles; each tendon's spool scale when the design says its
    commands are motor units (a scale other than 1 mm per unit). Length offsets and
    slack are fitted when named: from angles alone an offset's effect at small
    commands is mostly a tilt of the tracker's frame, which the default already
    fits. Of effects the data cannot tell apart, the first named is kept
    (:mod:`~continuumlab.calibration.identifiability`).
    """
    known = fittable_names(design)
    names = [n for n in DEFAULT_SCALARS if n in known]
    if ordered and "tendon_friction_coefficient" in known:
        names.append("tendon_friction_coefficient")
    names += [n for n in known if n.startswith("tracker_rotation_deg.")]
    scales = [n for n in known if n.endswith(".spool_scale_mm_per_unit")]
    if any(value_of(design, n) != 1.0 for n in scales):
        names += scales
    return names


def parameters(
    design: RobotDesign, names: Sequence[str] | None, *, ordered: bool
) -> list[Parameter]:
    """The fitted parameters: ``names`` (checked, distinct) or :func:`default_names`."""
    chosen = default_names(design, ordered=ordered) if names is None else list(names)
    if not chosen:
        raise DesignError("no parameters to calibrate")
    twice = sorted({n for n in chosen if chosen.count(n) > 1})
    if twice:
        raise DesignError(f"calibration parameter {twice[0]!r} is named twice")
    return [parameter(design, n) for n in chosen]


def with_values(design: RobotDesign, values: Mapping[str, float]) -> RobotDesign:
    """A copy of ``design`` with the parameters at the given paths set, validated again.

    Raises
    ------
    DesignError
        A path that is not there, or a value the design refuses.
    """
    data = copy.deepcopy(design.to_dict())
    if "tendon_radius_mm" in values and getattr(design, "default_routing", False):
        # the default layout follows the shared radius: its spelt-out tendons with it
        for tendon in data.get("tendons") or []:
            tendon["radius_mm"] = float(values["tendon_radius_mm"])
    for name, value in values.items():
        value_of(design, name)  # the path exists and is fittable
        parts = _split(name)
        node: Any = data
        for part in parts[:-1]:
            node = node[part]
        node[parts[-1]] = float(value)
    return RobotDesign.from_dict(data)


def unit_vector(params: Sequence[Parameter], design: RobotDesign) -> np.ndarray:
    """The parameters' values in ``design`` on the unit cube, shape (p,)."""
    return np.array([p.to_unit(value_of(design, p.name)) for p in params])


def design_at(start: RobotDesign, params: Sequence[Parameter], u: np.ndarray) -> RobotDesign:
    """``start`` with each parameter set to its value at unit coordinate ``u[i]``."""
    return with_values(
        start, {p.name: p.to_value(float(x)) for p, x in zip(params, u, strict=True)}
    )
