"""The robot's design: geometry, masses, stiffnesses, limits and mounting.

:class:`RobotDesign` is a frozen, validated dataclass. Every parameter carries its
unit in its name and an accepted range; an invalid value raises
:class:`~continuumlab.errors.DesignError` naming the parameter and the range.

Presets:

``"tensegrity-spine"`` (the default)
    A rigid-vertebra tendon-driven continuum robot on an elastic NiTi backbone
    (the usual construction: a flexible backbone, often NiTi, carrying rigid
    vertebrae: Kierbel, Perugini & Russo, "A comparison of monolithic 3D-printed
    tendon-driven continuum robot designs", *Robotica*, 2025), mounted
    horizontally so that gravity acts across it. Parameters, each from its material:

    * backbone: superelastic NiTi rod, 4 mm diameter, E = 75 GPa (austenite),
      EI = E·π·d⁴/64 = 0.94 N·m²;
    * vertebrae: 3D-printed PLA disks (1.24 g/cm³), 90 mm diameter, lightened,
      12 g each, 30 mm apart, 5 per segment; tendon holes at r = 38.2 mm, which
      makes the paper's baseline (L1 = α/1.5, ...) exactly the constant-curvature
      law;
    * tendons: 0.8 mm 7×7 stainless-steel wire rope (metallic area ≈ 0.3 mm²,
      EA ≈ 3·10⁴ N), 5·10⁴ N/m over the 0.6 m arm; pretension 15 N; the drive
      limits the pull to 250 N, about half the rope's breaking load;
    * bend limit: disk contact, 24° per segment (a cone of 4.8° per vertebra).

    Measured by ``benchmarks/design_figures.py``: at zero command the 4-segment
    arm sags 4.1 % of its length (24.5 mm, S-shaped) and its tip droops 0.13°;
    with the baseline transfer function at ±90° targets N = 1, 2, 3 saturate at
    ±24°, ±48°, ±72° in yaw (0.1–0.2° less in pitch, against gravity), while
    N = 4 reaches +85.9°/−87.8° in yaw and +86.5°/−86.8° in pitch (gravity makes
    pitch asymmetric; the yaw asymmetry is the single tendon against the pair).
    No tendon comes near its limit on reachable targets (at most 82 N at N = 4,
    over the reachable targets of the default 10° grid).
``"tensegrity-spine-friction"``
    The default robot with capstan friction μ = 0.1 between its steel tendons
    and the polymer holes (a low dry steel-on-polymer coefficient), the model of
    tendon friction in the guide holes of disk-type robots used by "Cosserat
    Rod-Based Tendon Friction Modeling, Simulation, and Experiments for
    Tendon-Driven Continuum Robots", *Micromachines* 16(3):346, 2025,
    doi:10.3390/mi16030346: the tension of a sliding tendon changes by e^(∓μθ)
    across each hole it bends through by θ. On a slow out-and-back yaw sweep to
    20° per segment (1° steps) the band is at most 0.07°, 0.18°, 0.28°, 0.37°
    wide at N = 1..4 (``benchmarks/design_figures.py``): the stiff steel tendons
    fix the shape by their lengths, so friction mostly changes their tension,
    and the lengths that hold a target scatter with the path taken to it.
``"ideal"``
    No gravity, near-inextensible cables, no bend limit, no friction: the case in
    which the constant-curvature law gives the answer.

Examples
--------
>>> d = RobotDesign.preset("tensegrity-spine", segments=2)
>>> d.segments, d.n_vertebrae, d.mounting
(2, 10, 'horizontal')
>>> d.replace(segments=3).n_vertebrae
15
>>> RobotDesign.from_dict(d.to_dict()) == d
True
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from continuumlab.errors import DesignError
from continuumlab.robot.routing import (
    TendonDrive,
    TendonSpec,
    check_layout,
    default_layout,
    parse_tendons,
    tracker_rotation,
)

MOUNTINGS = ("upright", "horizontal", "hanging")

#: Largest design file read, bytes: a design is a score of numbers (about 600 bytes).
MAX_FILE_BYTES = 1_000_000
#: Longest integer literal read from a design file, digits.
MAX_INT_DIGITS = 30

# (low, high) accepted, inclusive; None in high means unbounded.
_RANGES: dict[str, tuple[float, float]] = {
    "segments": (1, 8),
    "vertebrae_per_segment": (1, 20),
    "vertebra_spacing_mm": (5.0, 200.0),
    "tendon_radius_mm": (1.0, 200.0),
    "disk_radius_mm": (1.0, 300.0),
    "vertebra_mass_g": (0.1, 2000.0),
    "bending_stiffness_Nm2": (1e-4, 1e3),
    "bend_limit_deg": (1.0, 360.0),
    "cable_stiffness_N_per_m": (10.0, 1e7),
    "pretension_N": (0.0, 500.0),
    "max_tension_N": (1.0, 1e4),
    "max_stroke_mm": (1.0, 1000.0),
    "tendon_friction_coefficient": (0.0, 1.0),
    "joint_damping_Nms_per_rad": (0.0, 100.0),
    "cable_damping_Ns_per_m": (0.0, 1e4),
}


def shown(value: Any) -> str:
    """``repr`` of a value, cut to one short line (a 5,000-digit number is not echoed)."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"


def _plain(value: Any) -> Any:
    """A NumPy scalar (np.int64, np.float32, np.bool_) as the Python number it holds."""
    if isinstance(value, np.bool_ | np.integer | np.floating):
        return value.item()
    return value


def _parse_int(text: str) -> int:
    """JSON integer literals, refused beyond :data:`MAX_INT_DIGITS` digits."""
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise DesignError(f"an integer of {digits} digits (no design parameter needs so many)")
    return int(text)


@dataclass(frozen=True)
class RobotDesign:
    """A tendon-driven continuum robot: N segments of vertebrae on elastic joints.

    The backbone runs along +z of the base frame at rest. Each vertebra is a rigid
    disk joined to its parent by an elastic two-axis joint at mid-gap. By default
    three tendons at radius ``tendon_radius_mm`` (tendon 1 at 180°, tendon 2 at
    +60°, tendon 3 at −60°) pass through every disk and end on the tip disk; any
    other routing is listed in ``tendons`` (:class:`~continuumlab.robot.routing.TendonSpec`:
    angle, radius, end segment and drive per tendon).

    Design parameters are addressed by their path in :meth:`to_dict`: a scalar by
    its name (``bending_stiffness_Nm2``), a tendon's field as
    ``tendons.<i>.<field>`` (i from 1: ``tendons.2.slack_mm``), a tracker angle as
    ``tracker_rotation_deg.<k>`` (k from 1).

    Parameters
    ----------
    segments : int
        Number of segments N, 1 to 8.
    vertebrae_per_segment : int
        Vertebrae (disks, each with one elastic joint) per segment, 1 to 20.
    vertebra_spacing_mm : float
        Distance between neighbouring disks along the backbone, mm, 5 to 200.
    tendon_radius_mm : float
        Radius of the tendon routing holes, mm, 1 to 200, of the default layout and
        of every listed tendon that omits ``radius_mm``. 38.2 mm makes the paper's
        decoupled transfer function exactly the constant-curvature law.
    disk_radius_mm : float
        Outer radius of a disk (inertia and drawing only), mm, 1 to 300.
    vertebra_mass_g : float
        Mass of one vertebra, g, 0.1 to 2000.
    bending_stiffness_Nm2 : float
        Bending stiffness EI of the backbone, N·m², 1e-4 to 1e3. Each joint gets the
        rotational stiffness EI / spacing (N·m/rad) about both bending axes.
    bend_limit_deg : float or None
        Largest bend of one segment, degrees, 1 to 360, or None for no limit: each of
        its vertebrae may tilt, in any direction, by at most this over the number of
        vertebrae (a cone: disk contact limits the tilt whatever its direction).
    cable_stiffness_N_per_m : float
        Axial stiffness of one tendon (the actuator's position gain), N/m, 10 to 1e7.
    pretension_N : float
        Tendon tension in the straight rest state (L = 0), N, 0 to 500.
    max_tension_N : float
        Largest pull a tendon actuator can exert, N, 1 to 1e4.
    max_stroke_mm : float
        Largest accepted |L| (tendon length change) command, mm, 1 to 1000.
    tendon_friction_coefficient : float
        Capstan friction coefficient μ of a tendon in its holes, 0 to 1: the tension
        of a sliding tendon changes by e^(∓μ·θ) across a hole it bends through by
        θ (the source of hysteresis; 0: frictionless).
    joint_damping_Nms_per_rad : float
        Realistic viscous damping of each joint, N·m·s/rad, 0 to 100 (``Simulator.run``).
    cable_damping_Ns_per_m : float
        Realistic viscous damping of each tendon, N·s/m, 0 to 1e4 (``Simulator.run``).
    gravity : bool
        Whether gravity (9.81 m/s²) acts.
    mounting : {"upright", "horizontal", "hanging"}
        Orientation of the base relative to gravity. ``"upright"``: backbone points
        up. ``"hanging"``: backbone points down. ``"horizontal"``: backbone along the
        world's +x axis with the base frame's +y axis pointing down, so that gravity
        droops the arm toward +y, which is a negative pitch β.
    tendons : tuple of TendonSpec or None
        The tendon routing, 2 to 16 tendons, in command order (column L1 is tendon
        1). None (the default): the three-tendon layout above at
        ``tendon_radius_mm``, ending on the tip disk, commands in mm; it follows
        ``tendon_radius_mm`` and ``segments`` when they change. A listed layout is
        fixed as listed (a file's tendon without ``radius_mm`` takes
        ``tendon_radius_mm`` when the file is read, one without ``end_segment`` the
        last segment). A listed layout equal to the default is stored as None, so
        both spellings are one design. Refused: a tendon ending beyond
        ``segments``, two tendons through one hole (same angle and radius), a
        segment with fewer than two non-collinear tendons running through it.
    tracker_rotation_deg : (float, float, float)
        Rotation of the tracker's frame relative to the base, intrinsic z-y-x
        angles (ψ about z, then θ about the new y, then φ about the newest x),
        degrees, each −360 to 360 (:func:`~continuumlab.robot.routing.tracker_rotation`).
        Every pose the simulator reports (α, β, twist, tip axis, tip and backbone
        positions) is in the tracker's frame, as a tracker would measure it; the
        tendon angles and the bend cones stay in the base frame. Default
        (0, 0, 0): the tracker is the base frame.
    """

    segments: int = 4
    vertebrae_per_segment: int = 5
    vertebra_spacing_mm: float = 30.0
    tendon_radius_mm: float = 38.2
    disk_radius_mm: float = 45.0
    vertebra_mass_g: float = 12.0
    bending_stiffness_Nm2: float = 0.94
    bend_limit_deg: float | None = 24.0
    cable_stiffness_N_per_m: float = 50000.0
    pretension_N: float = 15.0
    max_tension_N: float = 250.0
    max_stroke_mm: float = 120.0
    tendon_friction_coefficient: float = 0.0
    joint_damping_Nms_per_rad: float = 1.5
    cable_damping_Ns_per_m: float = 20.0
    gravity: bool = True
    mounting: str = "horizontal"
    tendons: tuple[TendonSpec, ...] | None = None
    tracker_rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    _PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "tensegrity-spine": {},
        "tensegrity-spine-friction": {"tendon_friction_coefficient": 0.1},
        "ideal": {
            "gravity": False,
            "mounting": "upright",
            "cable_stiffness_N_per_m": 2e5,
            "bend_limit_deg": None,
            "tendon_friction_coefficient": 0.0,
            "pretension_N": 10.0,
            "bending_stiffness_Nm2": 0.1,
            "max_tension_N": 2000.0,
            "cable_damping_Ns_per_m": 20.0,
        },
    }

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f.name
            if name in ("tendons", "tracker_rotation_deg"):
                continue  # checked below, once the scalars are known good
            value = _plain(getattr(self, name))
            object.__setattr__(self, name, value)  # NumPy scalars become Python ones
            if name in ("segments", "vertebrae_per_segment"):
                if isinstance(value, bool) or not isinstance(value, int):
                    lo, hi = _RANGES[name]
                    raise DesignError(
                        f"{name} must be an integer from {lo} to {hi}, got {shown(value)}"
                    )
            if name == "gravity":
                if not isinstance(value, bool):
                    raise DesignError(f"gravity must be True or False, got {shown(value)}")
                continue
            if name == "mounting":
                if not isinstance(value, str) or value not in MOUNTINGS:
                    raise DesignError(
                        f"mounting must be one of {', '.join(MOUNTINGS)}, got {shown(value)}"
                    )
                continue
            if name == "bend_limit_deg" and value is None:
                continue
            lo, hi = _RANGES[name]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DesignError(f"{name} must be a number from {lo} to {hi}, got {shown(value)}")
            # compared as given (NaN fails): a 400-digit integer does not fit a float
            if not lo <= value <= hi:
                raise DesignError(f"{name} must be from {lo} to {hi}, got {shown(value)}")
        if self.disk_radius_mm < self.tendon_radius_mm:
            raise DesignError(
                f"disk_radius_mm must be at least tendon_radius_mm ({self.tendon_radius_mm}), "
                f"got {self.disk_radius_mm!r}"
            )
        if self.pretension_N >= self.max_tension_N:
            # every cable would sit at its force limit at rest: no stiffness, no control
            raise DesignError(
                f"pretension_N must be below max_tension_N ({self.max_tension_N}), "
                f"got {self.pretension_N!r}"
            )
        self._check_routing()

    def _check_routing(self) -> None:
        """Tendons and the tracker's rotation: parsed, defaulted, validated."""
        rot = self.tracker_rotation_deg
        if isinstance(rot, str | bytes) or not hasattr(rot, "__len__") or len(rot) != 3:
            raise DesignError(
                f"tracker_rotation_deg must be 3 angles (z, y, x; degrees), got {shown(rot)}"
            )
        angles = tuple(_plain(a) for a in rot)
        for k, a in enumerate(angles, start=1):
            if isinstance(a, bool) or not isinstance(a, int | float) or not -360 <= a <= 360:
                raise DesignError(
                    f"tracker_rotation_deg.{k} must be a number from -360 to 360, got {shown(a)}"
                )
        object.__setattr__(self, "tracker_rotation_deg", tuple(float(a) for a in angles))
        if self.tendons is None:
            return
        tendons = parse_tendons(self.tendons, self.tendon_radius_mm, self.segments)
        check_layout(tendons, self.segments)
        widest = max(t.radius_mm for t in tendons)
        if self.disk_radius_mm < widest:
            raise DesignError(
                f"disk_radius_mm must be at least the widest tendon radius ({widest:g}), "
                f"got {self.disk_radius_mm!r}"
            )
        default = default_layout(self.tendon_radius_mm, self.segments)
        # the default layout spelt out is the default design: one design, one set of numbers
        object.__setattr__(self, "tendons", None if tendons == default else tendons)

    # ------------------------------------------------------------------ derived
    @property
    def n_vertebrae(self) -> int:
        """Total number of vertebrae (= elastic joints), segments × vertebrae_per_segment."""
        return self.segments * self.vertebrae_per_segment

    @property
    def length_mm(self) -> float:
        """Backbone length from the base disk to the tip disk, mm."""
        return self.n_vertebrae * self.vertebra_spacing_mm

    @property
    def joint_stiffness_Nm_per_rad(self) -> float:
        """Rotational stiffness of one joint about each bending axis, N·m/rad (EI / spacing)."""
        return self.bending_stiffness_Nm2 / (self.vertebra_spacing_mm * 1e-3)

    @property
    def tendon_layout(self) -> tuple[TendonSpec, ...]:
        """Every tendon, in command order (the default layout spelt out if ``tendons`` is None)."""
        if self.tendons is None:
            return default_layout(self.tendon_radius_mm, self.segments)
        return self.tendons

    @property
    def n_tendons(self) -> int:
        """Number of tendons (= actuators = command columns)."""
        return 3 if self.tendons is None else len(self.tendons)

    @property
    def default_routing(self) -> bool:
        """Whether the tendons are the paper's three at 180°/±60° ending on the tip."""
        return self.tendons is None

    @property
    def drive(self) -> TendonDrive:
        """The tendons' command path: the data's units -> length changes, mm."""
        return TendonDrive(self.tendon_layout)

    @property
    def tracker_matrix(self) -> np.ndarray | None:
        """The tracker's axes in the base frame (3, 3), or None when it is the base frame."""
        if not any(self.tracker_rotation_deg):
            return None
        return tracker_rotation(self.tracker_rotation_deg)

    @property
    def path_dependent(self) -> bool:
        """Whether the rest pose depends on the path (tendon friction): collect along paths."""
        return self.tendon_friction_coefficient > 0

    @property
    def joint_limit_deg(self) -> float | None:
        """Largest tilt of one vertebra, degrees (None: unlimited): the half-angle of its
        bend cone, the segment's limit shared evenly by its vertebrae."""
        if self.bend_limit_deg is None:
            return None
        return self.bend_limit_deg / self.vertebrae_per_segment

    # ------------------------------------------------------------------ presets
    @classmethod
    def preset(cls, name: str = "tensegrity-spine", **changes: Any) -> RobotDesign:
        """A named design, optionally with some parameters changed.

        Parameters
        ----------
        name : str
            One of :meth:`preset_names`.
        **changes
            Parameters to override, e.g. ``segments=2``.

        Returns
        -------
        RobotDesign
        """
        if name not in cls._PRESETS:
            raise DesignError(
                f"preset must be one of {', '.join(cls.preset_names())}, got {shown(name)}"
            )
        params = {**cls._PRESETS[name], **changes}
        return cls(**cls._checked_keys(params))

    @classmethod
    def preset_names(cls) -> list[str]:
        """Names accepted by :meth:`preset`."""
        return list(cls._PRESETS)

    @classmethod
    def _checked_keys(cls, params: dict[str, Any]) -> dict[str, Any]:
        known = {f.name for f in fields(cls)}
        for key in params:
            if key not in known:
                raise DesignError(
                    f"unknown design parameter {shown(key)}; known: {', '.join(sorted(known))}"
                )
        return params

    def replace(self, **changes: Any) -> RobotDesign:
        """A copy with some parameters changed, validated again."""
        return dataclasses.replace(self, **self._checked_keys(changes))

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of every parameter (for dataset metadata).

        ``tendons`` is always the full list (one dict per tendon, every field), and
        ``tracker_rotation_deg`` a list of 3, so that ``tendons.<i>.<field>`` and
        ``tracker_rotation_deg.<k>`` address every parameter; :meth:`from_dict`
        reads it back to an equal design.
        """
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["tendons"] = [t.to_dict() for t in self.tendon_layout]
        out["tracker_rotation_deg"] = list(self.tracker_rotation_deg)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobotDesign:
        """Inverse of :meth:`to_dict`; unknown keys raise DesignError."""
        if not isinstance(data, dict):
            raise DesignError(f"a design must be a dict of parameters, got {type(data).__name__}")
        params = dict(cls._checked_keys(dict(data)))
        for key in ("segments", "vertebrae_per_segment"):
            # JSON round trips may turn 4 into 4.0
            if isinstance(params.get(key), float) and params[key].is_integer():
                params[key] = int(params[key])
        if isinstance(params.get("tracker_rotation_deg"), list):
            params["tracker_rotation_deg"] = tuple(params["tracker_rotation_deg"])
        return cls(**params)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write every parameter as JSON (atomically), to edit and :meth:`load` again."""
        from continuumlab.io import atomic_path

        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RobotDesign:
        """Read a design from a JSON file of parameters.

        Parameters left out keep the default robot's values, so a file may hold
        only what differs: ``{"segments": 3, "vertebra_mass_g": 25}``.

        The file is UTF-8 JSON (a byte-order mark is accepted, as editors on Windows
        write one), at most :data:`MAX_FILE_BYTES` long.

        Raises
        ------
        DesignError
            Missing or unreadable file, a folder, not UTF-8, invalid JSON (with line
            and column), nested too deeply, an integer of more than
            :data:`MAX_INT_DIGITS` digits, unknown parameter or a value out of range;
            the message starts with the file name.
        """
        p = Path(path)
        try:
            if p.is_dir():
                raise DesignError(f"{p}: is a folder, not a design file")
            with p.open("rb") as fh:
                raw = fh.read(MAX_FILE_BYTES + 1)
        except FileNotFoundError:
            raise DesignError(f"{p}: no such design file") from None
        except OSError as exc:
            raise DesignError(f"{p}: cannot read the design file ({exc.strerror or exc})") from None
        if len(raw) > MAX_FILE_BYTES:
            raise DesignError(
                f"{p}: larger than {MAX_FILE_BYTES} bytes; a design file holds about 20 numbers"
            )
        if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
            raise DesignError(f"{p}: UTF-16 text; save the design file as UTF-8")
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise DesignError(
                f"{p}: not UTF-8 text (byte {exc.start}); save the design file as UTF-8 JSON"
            ) from None
        try:
            data = json.loads(text, parse_int=_parse_int)
        except json.JSONDecodeError as exc:
            raise DesignError(
                f"{p}: not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
            ) from None
        except RecursionError:
            raise DesignError(f"{p}: JSON nested too deeply; a design is one flat object") from None
        except DesignError as exc:
            raise DesignError(f"{p}: {exc}") from None
        try:
            return cls.from_dict(data)
        except DesignError as exc:
            raise DesignError(f"{p}: {exc}") from None
