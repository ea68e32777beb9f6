"""MJCF (MuJoCo XML) model of a :class:`~continuumlab.robot.design.RobotDesign`.

One body per vertebra, each joined to its parent at mid-gap by a symmetric
two-axis elastic joint: half the yaw, the pitch, the other half of the yaw (three
hinges, the two yaw halves tied by an equality constraint). The split makes the
joint's rotation exp(a·ŷ + b·x̂) up to third order, so the order of the axes no
longer matters (a yaw-then-pitch Cardan pair twists the disk by a·b/2 per joint,
which moved the tip axis by degrees against the pitch-then-yaw order), and no
torsion spring is needed: the tip twists only as the kinematics make it. Each
half hinge has twice the joint stiffness, so the bending energy is k(a² + b²)/2.

One spatial tendon per tendon of the design's routing (by default three, at radius
r, through every disk to the tip disk) runs through sites at its angle and radius
on every disk up to the last disk of its end segment. Each is driven by a pull-only
actuator on tendon length whose control is the length change L in metres (after
the drive's spool scale, offset and slack: :class:`~continuumlab.robot.routing.TendonDrive`)
and whose gain is the cable's axial stiffness:

    force = k·(L − (length − length₀)) − pretension,   clamped to [−max_tension, 0].

Bend limits are a cone on each vertebra's tilt (disk contact limits the tilt,
whatever its direction). MuJoCo has no cone limit for a hinge pair, so the cone is
the circumscribed 24-gon of ``_CONE_SIDES`` limited fixed tendons per vertebra,
a·cos φ + b·sin φ ≤ limit: exact along yaw and pitch, at most 0.86 % wider on
the diagonals (the static solver's cone is exact). Contacts are off (the disks
never touch in a chain model); the mounting is the base's orientation relative to
gravity. With tendon friction (``tendon_friction_coefficient`` > 0) every chord
of every tendon is also a spatial tendon of its own (``t1c0``, ...), so that the
capstan model can apply a tension that varies along the path.

The file opens in MuJoCo's viewer (``python -m mujoco.viewer --mjcf=robot.xml``),
whose Control panel shows one slider per tendon (``tendon1`` .. ``tendon3`` by
default, ``tendon1`` .. ``tendonK`` for K tendons).

Examples
--------
>>> import mujoco
>>> from continuumlab.robot.design import RobotDesign
>>> m = mujoco.MjModel.from_xml_string(build_mjcf(RobotDesign.preset(segments=1)))
>>> m.nbody - 2, m.njnt, m.ntendon, m.nu, m.neq
(5, 15, 63, 3, 5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from continuumlab.robot.design import RobotDesign

# Base orientation (w, x, y, z) of each mounting. Horizontal: base z -> world +x,
# base y -> world -z (down), base x -> world -y.
_MOUNT_QUAT = {
    "upright": (1.0, 0.0, 0.0, 0.0),
    "hanging": (0.0, 1.0, 0.0, 0.0),
    "horizontal": (0.5, -0.5, 0.5, -0.5),
}

#: Bend cones of the real model: close to hard (solimp near 1, a time constant of
#: 0.5 ms, just above two steps). A cable pulling with its full 250 N against a
#: segment's cone still pushes each vertebra a fraction of a degree past it (below
#: 0.7°: tests/robot/test_simulator.py), and the vertebrae pressed there by a
#: saturated cable keep a small internal vibration (the tip nearly still; such holds
#: end flagged not converged); the static solver treats the cones as exact.
_LIMIT_SOLIMP = "0.999 0.9999 0.0005 0.5 2"
_LIMIT_SOLREF = "0.0005 1"
#: Softer limits for heavily damped settling with a large step (hard ones chatter).
_SOFT_LIMIT_SOLIMP = "0.95 0.99 0.001 0.5 2"
_SOFT_LIMIT_SOLREF = "0.02 1"


#: Colours of tendons 1, 2, 3, ... in the viewer (repeated beyond six).
_TENDON_RGBA = (
    "0.85 0.2 0.2 1",
    "0.2 0.7 0.2 1",
    "0.2 0.35 0.9 1",
    "0.9 0.6 0.1 1",
    "0.6 0.2 0.8 1",
    "0.1 0.7 0.75 1",
)

#: Sides of the polygon that stands for each vertebra's bend cone in MuJoCo: half
#: as many limited fixed tendons, at angles k·180°/(sides/2).
_CONE_SIDES = 24
#: Joint orders: which axis is split around the other.
JOINT_ORDERS = ("yaw-pitch", "pitch-yaw")


@dataclass(frozen=True)
class Dynamics:
    """Numerical settings that change the dynamics but not the static equilibrium."""

    timestep_s: float
    joint_damping: float  # N·m·s/rad
    tendon_damping: float  # N·s/m
    armature: float  # kg·m²
    soft_limits: bool = False


def tip_disk_inertia(design: RobotDesign) -> float:
    """Inertia of one disk about a joint axis at mid-gap below it, kg·m²."""
    m = design.vertebra_mass_g * 1e-3
    R = design.disk_radius_mm * 1e-3
    h = design.vertebra_spacing_mm * 1e-3 / 2
    return m * (R**2 / 4 + h**2)


def realistic_dynamics(design: RobotDesign) -> Dynamics:
    """Timestep, damping and armature for :meth:`Simulator.run` (real dynamics).

    The step is chosen from the fastest mode: the tip disk on its joint spring plus
    the three cables' rotational stiffness (the actuator stiffness is integrated
    explicitly, so the step must resolve it). A stiff backbone on small, light disks
    needs steps of 10⁻⁷ s: such a design stays valid (the static solve, which
    collections and validations use, does not depend on the step), and
    :meth:`~continuumlab.robot.simulator.Simulator.run` warns with its estimated
    wall time before a run that would take minutes.
    """
    armature = 0.25 * tip_disk_inertia(design)  # rotor-like inertia: damps the clamp limit cycle
    k_fast = design.joint_stiffness_Nm_per_rad + design.cable_stiffness_N_per_m * cable_lever_m2(
        design
    )
    omega = math.sqrt(k_fast / (tip_disk_inertia(design) + armature))
    dt = min(1e-3, 0.9 / omega)  # explicit actuator stiffness: stable below 2 / omega
    # round down to a tidy value so the XML stays readable
    exponent = math.floor(math.log10(dt))
    dt = float(f"{math.floor(dt / 10**exponent)}e{exponent}")
    return Dynamics(
        timestep_s=dt,
        joint_damping=design.joint_damping_Nms_per_rad,
        tendon_damping=design.cable_damping_Ns_per_m,
        armature=armature,
    )


def cable_lever_m2(design: RobotDesign) -> float:
    """Largest Σ r²·cos²(φ − ψ) over bend directions ψ of all tendons, m².

    The cables' rotational stiffness of a joint they all pass, per N/m of cable
    stiffness: 1.5 r² for three tendons at 120° (the default layout, spelt out
    so its step stays what it was); for any layout the largest eigenvalue of
    Σ r² u uᵀ, counting every tendon (an upper bound for the joints that only
    some pass).
    """
    if design.default_routing:
        return 1.5 * (design.tendon_radius_mm * 1e-3) ** 2
    s = c = sn = 0.0
    for t in design.tendon_layout:
        r2 = (t.radius_mm * 1e-3) ** 2
        phi = math.radians(t.angle_deg)
        s += r2
        c += r2 * math.cos(2 * phi)
        sn += r2 * math.sin(2 * phi)
    return 0.5 * (s + math.hypot(c, sn))


def _fmt(x: float) -> str:
    return f"{x:.10g}"


def _vec(*xs: float) -> str:
    return " ".join(_fmt(x) for x in xs)


def joint_names(j: int, joint_order: str = "yaw-pitch") -> tuple[str, str, str]:
    """Names of vertebra j's three hinges, base to tip (the split axis comes first and last)."""
    outer, inner = ("yaw", "pitch") if joint_order == "yaw-pitch" else ("pitch", "yaw")
    return f"v{j}_{outer}1", f"v{j}_{inner}", f"v{j}_{outer}2"


def build_mjcf(
    design: RobotDesign,
    *,
    dynamics: Dynamics | None = None,
    joint_order: str = "yaw-pitch",
    cone: bool = True,
) -> str:
    """MJCF XML of the robot, with realistic damping.

    Parameters
    ----------
    design : RobotDesign
        The robot.
    dynamics : Dynamics, optional
        Step, damping and armature; default :func:`realistic_dynamics`.
    joint_order : {"yaw-pitch", "pitch-yaw"}
        Which axis is split in halves around the other (yaw-pitch: yaw/2, pitch,
        yaw/2). The two are the same mechanism to third order in the bend.
    cone : bool
        Whether the bend cones are in the model (the static solver, which treats
        them exactly itself, builds the model without them).

    Returns
    -------
    str
        A complete MJCF document (SI units, radians).
    """
    if joint_order not in JOINT_ORDERS:
        raise ValueError(
            f"joint_order must be one of {', '.join(JOINT_ORDERS)}, got {joint_order!r}"
        )
    dyn = dynamics or realistic_dynamics(design)
    n = design.n_vertebrae
    s = design.vertebra_spacing_mm * 1e-3
    R = design.disk_radius_mm * 1e-3
    m = design.vertebra_mass_g * 1e-3
    k = design.joint_stiffness_Nm_per_rad
    kp = design.cable_stiffness_N_per_m
    tendons = design.tendon_layout
    n_t = len(tendons)
    vps = design.vertebrae_per_segment
    # the last disk each tendon reaches (its anchor), 1-based
    ends = [t.end_segment * vps for t in tendons]
    stroke = design.max_stroke_mm * 1e-3
    gravity = "0 0 -9.81" if design.gravity else "0 0 0"
    limit = design.joint_limit_deg if cone else None
    solimp = _SOFT_LIMIT_SOLIMP if dyn.soft_limits else _LIMIT_SOLIMP
    solref = _SOFT_LIMIT_SOLREF if dyn.soft_limits else _LIMIT_SOLREF
    # the yaw halves are tied as stiffly as the step allows (solref ≥ 2 steps)
    eq_solref = f"{_fmt(4 * dyn.timestep_s)} 1"
    thickness = min(0.2 * s, 0.006)
    friction = design.tendon_friction_coefficient > 0
    # Placement of the base in the world, only for viewing.
    base_pos = {
        "upright": (0.0, 0.0, 0.05),
        "hanging": (0.0, 0.0, design.length_mm * 1e-3 + 0.1),
        "horizontal": (0.0, 0.0, max(0.3, 0.6 * design.length_mm * 1e-3)),
    }[design.mounting]
    phis = np.deg2rad([t.angle_deg for t in tendons])
    site_xy = [
        (t.radius_mm * 1e-3 * math.cos(p), t.radius_mm * 1e-3 * math.sin(p))
        for t, p in zip(tendons, phis, strict=True)
    ]
    tendon_rgba = [_TENDON_RGBA[i % len(_TENDON_RGBA)] for i in range(n_t)]
    axes = {"yaw": "0 1 0", "pitch": "1 0 0"}

    def sites(prefix: str, indent: str, disk: int) -> list[str]:
        return [
            f'{indent}<site name="{prefix}_t{i + 1}" pos="{_vec(x, y, 0)}" '
            f'rgba="{tendon_rgba[i]}"/>'
            for i, (x, y) in enumerate(site_xy)
            if ends[i] >= disk
        ]

    lines: list[str] = []
    name = f"continuumlab N={design.segments} ({design.mounting})"
    lines.append(f"<mujoco model={quoteattr(name)}>")
    lines.append('  <compiler angle="radian" autolimits="true"/>')
    lines.append(
        f'  <option timestep="{_fmt(dyn.timestep_s)}" integrator="implicitfast" '
        f'gravity="{gravity}">'
    )
    lines.append('    <flag contact="disable"/>')
    lines.append("  </option>")
    lines.append('  <visual><global azimuth="120" elevation="-20"/></visual>')
    lines.append("  <default>")
    lines.append(
        f'    <joint type="hinge" stiffness="{_fmt(k)}" damping="{_fmt(dyn.joint_damping)}" '
        f'armature="{_fmt(dyn.armature)}"/>'
    )
    lines.append('    <default class="half">')
    lines.append(
        f'      <joint stiffness="{_fmt(2 * k)}" damping="{_fmt(2 * dyn.joint_damping)}" '
        f'armature="{_fmt(dyn.armature / 2)}"/>'
    )
    lines.append("    </default>")
    lines.append(
        f'    <geom type="cylinder" size="{_vec(R, thickness / 2)}" contype="0" conaffinity="0" '
        'rgba="0.75 0.75 0.72 1"/>'
    )
    lines.append('    <site type="sphere" size="0.003"/>')
    lines.append(f'    <equality solref="{eq_solref}"/>')
    lines.append("  </default>")
    lines.append("  <worldbody>")
    lines.append('    <light pos="0 0 3" dir="0 0 -1" directional="true"/>')
    lines.append(
        '    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.9 0.9 0.9 1" '
        'contype="0" conaffinity="0"/>'
    )
    lines.append(
        f'    <body name="base" pos="{_vec(*base_pos)}" '
        f'quat="{_vec(*_MOUNT_QUAT[design.mounting])}">'
    )
    lines.append('      <geom name="base_disk" rgba="0.3 0.3 0.3 1" mass="1"/>')
    lines.extend(sites("base", "      ", 0))
    indent = "      "
    for j in range(1, n + 1):
        seg = (j - 1) // design.vertebrae_per_segment + 1
        lines.append(f'{indent}<body name="v{j}" pos="0 0 {_fmt(s)}">')
        ind = indent + "  "
        for jn in joint_names(j, joint_order):
            half = ' class="half"' if jn[-1] in "12" else ""
            ax = axes[jn.split("_")[1].rstrip("12")]
            lines.append(f'{ind}<joint name="{jn}"{half} axis="{ax}" pos="0 0 {_fmt(-s / 2)}"/>')
        lines.append(f'{ind}<geom name="disk{j}" mass="{_fmt(m)}"/>')
        if j == n:
            lines.append(f'{ind}<site name="tip" pos="0 0 0" size="0.006" rgba="1 0.6 0 1"/>')
        lines.append(f"{ind}<!-- segment {seg} -->")
        lines.extend(sites(f"v{j}", ind, j))
        indent = ind
    for _ in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("    </body>")
    lines.append("  </worldbody>")
    lines.append("  <equality>")
    for j in range(1, n + 1):
        first, _, second = joint_names(j, joint_order)
        lines.append(f'    <joint joint1="{second}" joint2="{first}" polycoef="0 1 0 0 0"/>')
    lines.append("  </equality>")
    lines.append("  <tendon>")
    for i in range(n_t):
        lines.append(
            f'    <spatial name="tendon{i + 1}" width="0.0015" rgba="{tendon_rgba[i]}" '
            f'damping="{_fmt(dyn.tendon_damping)}">'
        )
        lines.append(f'      <site site="base_t{i + 1}"/>')
        for j in range(1, ends[i] + 1):
            lines.append(f'      <site site="v{j}_t{i + 1}"/>')
        lines.append("    </spatial>")
    if friction:
        # one tendon per chord (base -> v1, v1 -> v2, ...): lengths and Jacobians
        # of every piece of the path, for the capstan tension profile
        for i in range(n_t):
            prev = f"base_t{i + 1}"
            for j in range(1, ends[i] + 1):
                here = f"v{j}_t{i + 1}"
                lines.append(
                    f'    <spatial name="t{i + 1}c{j - 1}" rgba="0 0 0 0">'
                    f'<site site="{prev}"/><site site="{here}"/></spatial>'
                )
                prev = here
    if limit is not None:
        lim = math.radians(limit)
        half_sides = _CONE_SIDES // 2
        for j in range(1, n + 1):
            first, middle, second = joint_names(j, joint_order)
            yaw_first = joint_order == "yaw-pitch"
            for kk in range(half_sides):
                phi = math.pi * kk / half_sides
                ca, cb = math.cos(phi), math.sin(phi)
                c_outer, c_inner = (ca, cb) if yaw_first else (cb, ca)
                lines.append(
                    f'    <fixed name="v{j}_cone{kk}" limited="true" range="{_vec(-lim, lim)}" '
                    f'solimplimit="{solimp}" solreflimit="{solref}">'
                    f'<joint joint="{first}" coef="{_fmt(c_outer)}"/>'
                    f'<joint joint="{middle}" coef="{_fmt(c_inner)}"/>'
                    f'<joint joint="{second}" coef="{_fmt(c_outer)}"/></fixed>'
                )
    lines.append("  </tendon>")
    lines.append("  <actuator>")
    for i in range(n_t):
        # ctrl is the length change L in metres: force = kp*(ctrl - (len - len0)) - T0;
        # sites are aligned in the straight state, so len0 is the anchor's height
        bias0 = kp * (ends[i] * s) - design.pretension_N
        lines.append(
            f'    <general name="tendon{i + 1}" tendon="tendon{i + 1}" gaintype="fixed" '
            f'gainprm="{_fmt(kp)}" biastype="affine" biasprm="{_vec(bias0, -kp, 0)}" '
            f'ctrlrange="{_vec(-stroke, stroke)}" forcerange="{_vec(-design.max_tension_N, 0)}"/>'
        )
    if friction:
        # the capstan correction of each chord's tension, set every step (N, pull > 0
        # is a negative force on the chord's length)
        for i in range(n_t):
            for j in range(ends[i]):
                lines.append(
                    f'    <motor name="t{i + 1}c{j}" tendon="t{i + 1}c{j}" gear="1" '
                    'ctrllimited="false"/>'
                )
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"
