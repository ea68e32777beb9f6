"""A picture of the robot: its disks, backbone and tendons, at rest and bent.

The shapes are static equilibria solved by the simulator (so gravity's droop is
the real one) and saved by the stage that owns the robot
(:class:`~continuumlab.robot.poses.RobotPoses`, see
:mod:`continuumlab.experiments.robot_pictures`): this module only draws them.
Disks are drawn with the design's disk radius, perpendicular to the backbone,
and the three tendons through their holes at the tendon radius (tendon 1 at
180°, 2 at +60°, 3 at −60° in each disk's frame).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.report.figures.style import save, tendon_color

if TYPE_CHECKING:
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.poses import RobotPoses

#: Angle of each tendon's hole in a disk's frame, degrees (the project's convention).
TENDON_ANGLES_DEG = (180.0, 60.0, -60.0)


def _tendons_in_words(design: RobotDesign) -> str:
    """'tendons at r = 38.2 mm' (the default) or '4 tendons at r = 20 mm' / '... r = 6–9 mm'."""
    if design.default_routing:
        return f"tendons at r = {design.tendon_radius_mm:g} mm"
    radii = sorted({t.radius_mm for t in design.tendon_layout})
    r = f"{radii[0]:g} mm" if len(radii) == 1 else f"{radii[0]:g}–{radii[-1]:g} mm"
    return f"{design.n_tendons} tendons at r = {r}"


def disk_frames(backbone_mm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal frames (x, y, z = tangent) of every disk along a backbone.

    The base disk has the base frame; each next frame is the previous one turned
    by the smallest rotation that carries the previous tangent onto the new one
    (parallel transport), so a bent backbone gets no artificial twist.

    Parameters
    ----------
    backbone_mm : ndarray of shape (m, 3)
        Disk centres from the base, mm.

    Returns
    -------
    ndarray of shape (m, 3, 3)
        ``frames[i]`` has rows x, y, z of disk i.

    Examples
    --------
    >>> f = disk_frames(np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 2.0]]))
    >>> np.allclose(f[2], np.eye(3))
    True
    """
    b = np.asarray(backbone_mm, dtype=float)
    m = len(b)
    tangents = np.empty_like(b)
    tangents[0] = (0.0, 0.0, 1.0)
    for i in range(1, m - 1):
        # the central chord is parallel to the tangent on a circular arc
        d = b[i + 1] - b[i - 1]
        n = np.linalg.norm(d)
        tangents[i] = d / n if n > 0 else tangents[i - 1]
    if m >= 3:
        # the tip: turn on by the last step's rotation (exact on a circular arc)
        tangents[-1] = _rotation(tangents[-3], tangents[-2]) @ tangents[-2]
    elif m == 2:
        d = b[1] - b[0]
        tangents[1] = d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else tangents[0]
    frames = np.empty((m, 3, 3))
    frames[0] = np.eye(3)
    for i in range(1, m):
        frames[i] = frames[i - 1] @ _rotation(tangents[i - 1], tangents[i]).T
    return frames


def _rotation(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The smallest rotation matrix carrying unit vector a onto unit vector b."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.eye(3)
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def robot_geometry(
    design: RobotDesign, backbone_mm: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """Disk outlines and tendon paths of one pose, mm.

    Returns
    -------
    dict
        ``"disks"``: (m, 40, 3) outline of each disk; ``"tendons"``: (3, m, 3)
        path of each tendon through its holes; ``"backbone"``: (m, 3).
    """
    b = np.asarray(backbone_mm, dtype=float)
    frames = disk_frames(b)
    phi = np.linspace(0, 2 * math.pi, 40)
    ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (40, 2)
    disks = b[:, None, :] + design.disk_radius_mm * (
        ring[None, :, 0:1] * frames[:, None, 0] + ring[None, :, 1:2] * frames[:, None, 1]
    )
    tendons = []
    vps = design.vertebrae_per_segment
    for t in design.tendon_layout:
        c, s = t.direction
        path = b + t.radius_mm * (c * frames[:, 0] + s * frames[:, 1])
        # a tendon anchored before the tip is drawn to its anchor disk only
        if t.end_segment is not None and t.end_segment < design.segments:
            path[t.end_segment * vps + 1 :] = np.nan
        tendons.append(path)
    return {"disks": disks, "tendons": np.array(tendons), "backbone": b}


def _reached(pose: Any) -> str:
    """Where the tip went, to 0.1° (a rounded −0.04° is written 0.0°, not −0.0°)."""
    a, b = (round(v, 1) + 0.0 for v in (pose.alpha, pose.beta))
    return f"reached α = {a:.1f}°, β = {b:.1f}°"


def pose_views(
    design: RobotDesign, poses: RobotPoses
) -> list[tuple[str, dict[str, NDArray[np.float64]]]]:
    """Each saved pose's title (what it is, where the tip went) and geometry, mm."""
    return [
        (
            f"{pose.label}: {_reached(pose)}",
            robot_geometry(design, pose.backbone),
        )
        for pose in poses.poses
    ]


def robot_figure(design: RobotDesign, path: str | os.PathLike[str], poses: RobotPoses) -> Path:
    """Write the picture of the robot in its saved poses (side by side) to ``path``.

    Parameters
    ----------
    design : RobotDesign
        The robot the poses were solved for (disk and tendon radii, the title).
    path : path-like
        Image file; the format follows the suffix.
    poses : RobotPoses
        The saved equilibria (``DIR/robot_poses.json``): drawn, never solved here.
    """
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    n = len(poses.poses)
    fig = plt.figure(figsize=(5.5 * n, 5.0), layout="constrained")
    shapes = [robot_geometry(design, p.backbone) for p in poses.poses]
    pts = np.concatenate([s["disks"].reshape(-1, 3) for s in shapes])
    span = float(np.max(np.ptp(pts, axis=0))) or 1.0
    centre = (pts.max(axis=0) + pts.min(axis=0)) / 2
    titles = [f"({chr(ord('a') + j)}) {p.label}" for j, p in enumerate(poses.poses)]
    for j, (geo, pose) in enumerate(zip(shapes, poses.poses, strict=True)):
        ax = fig.add_subplot(1, n, j + 1, projection="3d")
        disks = Poly3DCollection(
            list(geo["disks"]), facecolor="#c8d6e5", edgecolor="#576574", lw=0.4, alpha=0.55
        )
        ax.add_collection3d(disks)
        b = geo["backbone"]
        ax.plot(b[:, 0], b[:, 1], b[:, 2], "-", color="k", lw=1.6, label="backbone")
        for i, tendon in enumerate(geo["tendons"]):
            name = f"L{i + 1}"
            ax.plot(*tendon.T, "-", color=tendon_color(name), lw=1.4, label=f"tendon {i + 1}")
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - span / 2, c + span / 2)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=18, azim=-55)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.set_title(f"{titles[j]}\n{_reached(pose)}", fontsize=10)
        if j == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(
        f"The robot: N = {design.segments} segments × {design.vertebrae_per_segment} vertebrae, "
        f"{design.length_mm:.0f} mm long, disks Ø {2 * design.disk_radius_mm:.0f} mm, "
        f"{_tendons_in_words(design)}\n"
        f"static equilibria from the simulator, base frame; mounting {design.mounting}, "
        f"gravity {'on' if design.gravity else 'off'}"
    )
    return save(fig, path)
