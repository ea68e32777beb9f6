"""The hardware file: where the servos and the tracker are and what the limits are.

A TOML file with the units in the key names (see ``docs/real-robot.md``)::

    [robot]
    design = "design.json"          # RobotDesign JSON, relative to this file
    # or: preset = "tensegrity-spine" and segments = 1

    [bus]
    port = "/dev/ttyUSB0"
    baud_rate = 57600
    operating_mode = "extended_position"   # position, extended_position, current_based_position
    current_unit_mA = 2.69                  # mA per count of address 126
    latency_timer_ms = 16                   # the USB adapter's latency timer

    [[servo]]                               # one per tendon, L1 then L2 then ...
    id = 1
    spool_radius_mm = 10.0
    sign = 1                                # +1: increasing ticks let the tendon out
    zero_offset_ticks = 0                   # present position at L = 0

    [tracker]
    kind = "udp-json"
    listen = "127.0.0.1:5005"
    max_age_s = 0.2

    [limits]
    stroke_mm = 30.0                        # |L| per tendon
    speed_mm_per_s = 20.0
    current_limit_mA = 1000.0
    settle_timeout_s = 3.0
    still_deg = 0.2

Every problem is one line naming the file, the key and what is allowed
(:class:`~continuumlab.errors.HardwareError`).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.errors import ContinuumLabError, HardwareError
from continuumlab.hardware.control_table import OPERATING_MODES, TICKS_PER_REV
from continuumlab.robot.design import RobotDesign

__all__ = ["BusConfig", "HardwareConfig", "Limits", "ServoConfig", "TrackerConfig"]

#: Baud rates the SDK's port handler accepts.
BAUD_RATES = (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000)
TRACKER_KINDS = ("udp-json", "natnet")
#: Keys of [tracker] that only OptiTrack NatNet has.
NATNET_KEYS = ("version", "tip_id", "base_id", "up_axis", "interface")


@dataclass(frozen=True)
class ServoConfig:
    """One tendon's servo: its id, spool radius (mm), direction and zero (ticks)."""

    id: int
    spool_radius_mm: float
    sign: int = 1
    zero_offset_ticks: int = 0

    @property
    def mm_per_tick(self) -> float:
        """Tendon length change per encoder count, mm."""
        return 2 * math.pi * self.spool_radius_mm / TICKS_PER_REV

    def ticks(self, L_mm: float) -> int:
        """Goal position (ticks) for the tendon length change L, mm."""
        return self.zero_offset_ticks + self.sign * round(L_mm / self.mm_per_tick)

    def length_mm(self, ticks: int) -> float:
        """Tendon length change (mm) at a present position in ticks."""
        return self.sign * (ticks - self.zero_offset_ticks) * self.mm_per_tick


@dataclass(frozen=True)
class BusConfig:
    """The serial bus: port, baud rate, operating mode, current unit (mA per count), and
    the USB adapter's latency timer (ms): the SDK waits 2 × it + 2 ms for an answer."""

    port: str
    baud_rate: int = 57600
    operating_mode: str = "extended_position"
    current_unit_mA: float = 2.69
    latency_timer_ms: float = 16.0


@dataclass(frozen=True)
class TrackerConfig:
    """Where the tracker's stream arrives and how old a pose may be (s).

    For ``kind = "natnet"`` (OptiTrack Motive): the bitstream ``version`` Motive
    streams, the streaming ids of the tip's and (optionally) the base's rigid
    bodies, the ``up_axis`` of Motive's frame (``"y"``, Motive's default, or ``"z"``)
    and, for a multicast ``host``, the local ``interface`` that joins the group
    (see :mod:`continuumlab.hardware.optitrack`).
    """

    kind: str = "udp-json"
    host: str = "127.0.0.1"
    port: int = 5005
    max_age_s: float = 0.2
    version: str = "4.1"
    tip_id: int = 1
    base_id: int | None = None
    up_axis: str = "y"
    interface: str = "0.0.0.0"


@dataclass(frozen=True)
class Limits:
    """The safety envelope's limits (see :mod:`continuumlab.hardware.envelope`)."""

    stroke_mm: float = 30.0
    speed_mm_per_s: float = 20.0
    current_limit_mA: float = 1000.0
    settle_timeout_s: float = 3.0
    still_deg: float = 0.2


@dataclass(frozen=True)
class HardwareConfig:
    """A parsed hardware file."""

    path: Path
    design: RobotDesign
    bus: BusConfig
    servos: tuple[ServoConfig, ...]
    tracker: TrackerConfig
    limits: Limits = field(default_factory=Limits)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HardwareConfig:
        """Read and check a hardware file (HardwareError: one line naming file and key)."""
        p = Path(path)
        try:
            raw = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise HardwareError(f"{p}: hardware file not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise HardwareError(f"{p}: cannot read the hardware file ({exc})") from None
        except tomllib.TOMLDecodeError as exc:
            raise HardwareError(f"{p}: not valid TOML ({exc})") from None
        return _parse(p, raw)

    def describe(self) -> str:
        """Which robot this is, in one line: servos, port, tracker, the file."""
        ids = ", ".join(str(s.id) for s in self.servos)
        t = self.tracker
        scheme = "natnet" if t.kind == "natnet" else "udp"
        return (
            f"{len(self.servos)} Dynamixel servos (ids {ids}) on {self.bus.port}, tracker "
            f"{scheme}://{t.host}:{t.port} ({t.kind}); hardware file {self.path}"
        )

    def to_toml(self) -> str:
        """The file's text (what :meth:`load` reads back)."""
        d = self.design
        lines = [
            "# continuumlab hardware file: units are in the key names",
            "[robot]",
            f"design_json = {_q(_json_inline(d.to_dict()))}",
            "",
            "[bus]",
            f"port = {_q(self.bus.port)}",
            f"baud_rate = {self.bus.baud_rate}",
            f"operating_mode = {_q(self.bus.operating_mode)}",
            f"current_unit_mA = {self.bus.current_unit_mA!r}",
            f"latency_timer_ms = {self.bus.latency_timer_ms!r}",
        ]
        for k, s in enumerate(self.servos):
            lines += [
                "",
                f"[[servo]]  # tendon {k + 1}",
                f"id = {s.id}",
                f"spool_radius_mm = {s.spool_radius_mm!r}",
                f"sign = {s.sign}",
                f"zero_offset_ticks = {s.zero_offset_ticks}",
            ]
        t, lim = self.tracker, self.limits
        lines += [
            "",
            "[tracker]",
            f"kind = {_q(t.kind)}",
            f"listen = {_q(f'{t.host}:{t.port}')}",
            f"max_age_s = {t.max_age_s!r}",
        ]
        if t.kind == "natnet":
            lines += [
                f"version = {_q(t.version)}  # Motive's bitstream version",
                f"tip_id = {t.tip_id}  # streaming id of the tip's rigid body",
                *([] if t.base_id is None else [f"base_id = {t.base_id}  # the base's"]),
                f"up_axis = {_q(t.up_axis)}  # Motive's up axis (its default: y)",
                f"interface = {_q(t.interface)}",
            ]
        lines += [
            "",
            "[limits]",
            f"stroke_mm = {lim.stroke_mm!r}",
            f"speed_mm_per_s = {lim.speed_mm_per_s!r}",
            f"current_limit_mA = {lim.current_limit_mA!r}",
            f"settle_timeout_s = {lim.settle_timeout_s!r}",
            f"still_deg = {lim.still_deg!r}",
            "",
        ]
        return "\n".join(lines)


def _q(text: str) -> str:
    """A TOML basic string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _json_inline(d: dict[str, Any]) -> str:
    import json

    return json.dumps(d, sort_keys=True)


class _Table:
    """A TOML table with typed getters that raise one line naming file and key."""

    def __init__(self, path: Path, name: str, raw: Any, known: tuple[str, ...]) -> None:
        if not isinstance(raw, dict):
            raise HardwareError(f"{path}: [{name}] must be a table")
        unknown = sorted(set(raw) - set(known))
        if unknown:
            raise HardwareError(
                f"{path}: [{name}] has unknown key {unknown[0]!r}; known: {', '.join(known)}"
            )
        self.path, self.name, self.raw = path, name, raw

    def where(self, key: str) -> str:
        return f"{self.path}: [{self.name}] {key}"

    def number(self, key: str, default: float | None, low: float, high: float) -> float:
        v = self.raw.get(key, default)
        if v is None:
            raise HardwareError(f"{self.where(key)} is missing (a number in [{low:g}, {high:g}])")
        if isinstance(v, bool) or not isinstance(v, int | float) or not low <= v <= high:
            raise HardwareError(
                f"{self.where(key)} must be a number in [{low:g}, {high:g}], got {v!r}"
            )
        return float(v)

    def integer(self, key: str, default: int | None, low: int, high: int) -> int:
        v = self.raw.get(key, default)
        if v is None:
            raise HardwareError(f"{self.where(key)} is missing (a whole number in {low}..{high})")
        if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
            raise HardwareError(
                f"{self.where(key)} must be a whole number in {low}..{high}, got {v!r}"
            )
        return int(v)

    def text(self, key: str, default: str | None, choices: tuple[str, ...] = ()) -> str:
        v = self.raw.get(key, default)
        if v is None:
            raise HardwareError(f"{self.where(key)} is missing (a text)")
        if not isinstance(v, str) or not v or (choices and v not in choices):
            allowed = f"one of {', '.join(choices)}" if choices else "a non-empty text"
            raise HardwareError(f"{self.where(key)} must be {allowed}, got {v!r}")
        return v


def _parse(path: Path, raw: dict[str, Any]) -> HardwareConfig:
    for key in raw:
        if key not in ("robot", "bus", "servo", "tracker", "limits"):
            raise HardwareError(
                f"{path}: unknown section [{key}]; known: robot, bus, servo, tracker, limits"
            )
    for key in ("robot", "bus", "servo", "tracker"):
        if key not in raw:
            raise HardwareError(f"{path}: section [{key}] is missing")
    design = _design(
        path, _Table(path, "robot", raw["robot"], ("design", "design_json", "preset", "segments"))
    )
    bus_t = _Table(
        path,
        "bus",
        raw["bus"],
        ("port", "baud_rate", "operating_mode", "current_unit_mA", "latency_timer_ms"),
    )
    baud = bus_t.integer("baud_rate", 57600, 9600, 4_000_000)
    if baud not in BAUD_RATES:
        raise HardwareError(
            f"{bus_t.where('baud_rate')} must be one of "
            f"{', '.join(map(str, BAUD_RATES))}, got {baud}"
        )
    bus = BusConfig(
        port=bus_t.text("port", None),
        baud_rate=baud,
        operating_mode=bus_t.text("operating_mode", "extended_position", tuple(OPERATING_MODES)),
        current_unit_mA=bus_t.number("current_unit_mA", 2.69, 1e-6, 1e3),
        latency_timer_ms=bus_t.number("latency_timer_ms", 16.0, 1.0, 1000.0),
    )
    servos_raw = raw["servo"]
    n_t = design.n_tendons  # one servo per tendon of the design, in command order
    if not isinstance(servos_raw, list) or len(servos_raw) != n_t:
        n = len(servos_raw) if isinstance(servos_raw, list) else "no list of"
        names = ", ".join(f"L{j + 1}" for j in range(n_t))
        raise HardwareError(
            f"{path}: needs exactly {n_t} [[servo]] tables ({names}), one per tendon of the "
            f"design, got {n}"
        )
    servos = []
    for k, s in enumerate(servos_raw):
        t = _Table(
            path, f"servo {k + 1}", s, ("id", "spool_radius_mm", "sign", "zero_offset_ticks")
        )
        sign = t.integer("sign", 1, -1, 1)
        if sign == 0:
            raise HardwareError(f"{t.where('sign')} must be 1 or -1, got 0")
        servos.append(
            ServoConfig(
                id=t.integer("id", None, 0, 252),
                spool_radius_mm=t.number("spool_radius_mm", None, 0.1, 1000.0),
                sign=sign,
                zero_offset_ticks=t.integer("zero_offset_ticks", 0, -(2**31), 2**31 - 1),
            )
        )
    ids = [s.id for s in servos]
    if len(set(ids)) != len(ids):
        raise HardwareError(f"{path}: [[servo]] ids must differ, got {ids}")
    tracker = _tracker(
        _Table(path, "tracker", raw["tracker"], ("kind", "listen", "max_age_s", *NATNET_KEYS))
    )
    lim_t = _Table(
        path,
        "limits",
        raw.get("limits", {}),
        ("stroke_mm", "speed_mm_per_s", "current_limit_mA", "settle_timeout_s", "still_deg"),
    )
    limits = Limits(
        stroke_mm=lim_t.number("stroke_mm", 30.0, 1.0, design.max_stroke_mm),
        speed_mm_per_s=lim_t.number("speed_mm_per_s", 20.0, 1e-3, 1000.0),
        current_limit_mA=lim_t.number("current_limit_mA", 1000.0, 1.0, 1e5),
        settle_timeout_s=lim_t.number("settle_timeout_s", 3.0, 0.01, 600.0),
        still_deg=lim_t.number("still_deg", 0.2, 1e-4, 10.0),
    )
    return HardwareConfig(path, design, bus, tuple(servos), tracker, limits)


def _tracker(tr: _Table) -> TrackerConfig:
    kind = tr.text("kind", "udp-json", TRACKER_KINDS)
    host, port = _address(tr, tr.text("listen", None))
    max_age_s = tr.number("max_age_s", 0.2, 1e-3, 60.0)
    if kind != "natnet":
        extra = [k for k in NATNET_KEYS if k in tr.raw]
        if extra:
            raise HardwareError(f'{tr.where(extra[0])} is for kind = "natnet" only')
        return TrackerConfig(kind=kind, host=host, port=port, max_age_s=max_age_s)
    from continuumlab.hardware.natnet import VERSIONS

    versions = tuple(f"{a}.{b}" for a, b in VERSIONS)
    tip = tr.integer("tip_id", 1, 0, 2**31 - 1)
    base = tr.integer("base_id", None, 0, 2**31 - 1) if "base_id" in tr.raw else None
    if base == tip:
        raise HardwareError(f"{tr.where('base_id')} must differ from tip_id ({tip})")
    return TrackerConfig(
        kind=kind,
        host=host,
        port=port,
        max_age_s=max_age_s,
        version=tr.text("version", "4.1", versions),
        tip_id=tip,
        base_id=base,
        up_axis=tr.text("up_axis", "y", ("y", "z")),
        interface=tr.text("interface", "0.0.0.0"),
    )


def _design(path: Path, t: _Table) -> RobotDesign:
    import json

    try:
        if "design_json" in t.raw:
            return RobotDesign.from_dict(json.loads(t.text("design_json", None)))
        if "design" in t.raw:
            return RobotDesign.load(path.parent / t.text("design", None))
        preset = t.text("preset", "tensegrity-spine")
        if "segments" in t.raw:
            return RobotDesign.preset(preset, segments=t.integer("segments", None, 1, 8))
        return RobotDesign.preset(preset)
    except json.JSONDecodeError as exc:
        raise HardwareError(f"{t.where('design_json')} is not valid JSON ({exc})") from None
    except ContinuumLabError as exc:
        if isinstance(exc, HardwareError):
            raise
        raise HardwareError(f"{path}: [robot]: {exc}") from None


def _address(t: _Table, text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise HardwareError(f"{t.where('listen')} must be HOST:PORT (port 1..65535), got {text!r}")
    return host, int(port)
