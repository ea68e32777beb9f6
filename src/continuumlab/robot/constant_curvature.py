"""The analytic constant-curvature model of a tendon-driven continuum robot.

A robot of constant curvature bent by the rotation vector (β, α, 0) (degrees; α
bends the tip toward +x, β toward −y) changes the length of a tendon at angle φ on
radius r by

    L(φ) = −r · (α cos φ − β sin φ) · π/180.

With r = 38.2 mm, r·π/180 = 1/1.5 mm per degree and the three tendons at 180°, +60°,
−60° give exactly the paper's decoupled transfer function. Here it is the fast
baseline and the test oracle of the MuJoCo simulator. :func:`routing_influence`
is the same law for any routing (a bend per segment; a tendon sees the segments
it runs through).

:func:`discrete_tendon_lengths` is the same bend made by discrete disks: the tendon
is a straight chord between holes, so each joint bent by θⱼ changes the chord from
2h to 2(h cos(θⱼ/2) − x sin(θⱼ/2)) (h: half the disk spacing, x: the hole's offset
toward the bend). The cosine term shortens every tendon slightly, which is why the
lengthened tendon of a chord-routed robot goes slack.

Examples
--------
>>> import numpy as np
>>> np.round(tendon_lengths([[90.0, 0.0]]), 2)
array([[ 60., -30., -30.]])
>>> np.round(bend_from_lengths(tendon_lengths([[12.0, -7.0]])), 6)
array([[12., -7.]])
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.robot.routing import TendonSpec

#: Tendon angles around the backbone, degrees (tendon 1, 2, 3).
TENDON_ANGLES_DEG = np.array([180.0, 60.0, -60.0])
#: Tendon radius that makes the paper's baseline the constant-curvature law, mm.
PAPER_TENDON_RADIUS_MM = 38.2


def _as_angles(angles: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    a = np.asarray(angles, dtype=float)
    single = a.ndim == 1
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"angles must have shape (n, 2) or (2,), got {np.shape(angles)}")
    return a, single


def _influence(radius_mm: float) -> NDArray[np.float64]:
    """Matrix A (3, 2) with L = A @ [alpha, beta] (mm per degree)."""
    phi = np.deg2rad(TENDON_ANGLES_DEG)
    k = radius_mm * np.pi / 180.0
    return np.column_stack([-k * np.cos(phi), k * np.sin(phi)])


def tendon_lengths(
    angles: ArrayLike, radius_mm: float = PAPER_TENDON_RADIUS_MM
) -> NDArray[np.float64]:
    """Tendon length changes of a constant-curvature bend.

    Parameters
    ----------
    angles : array_like of shape (n, 2) or (2,)
        Tip rotation (alpha, beta), degrees.
    radius_mm : float
        Tendon radius r, mm.

    Returns
    -------
    ndarray of shape (n, 3) or (3,)
        L1, L2, L3 in mm (negative = pulled in); they always sum to zero.
    """
    a, single = _as_angles(angles)
    out = a @ _influence(radius_mm).T
    return out[0] if single else out


def bend_from_lengths(
    lengths: ArrayLike, radius_mm: float = PAPER_TENDON_RADIUS_MM
) -> NDArray[np.float64]:
    """Inverse of :func:`tendon_lengths` (least squares; the common mode is ignored).

    Parameters
    ----------
    lengths : array_like of shape (n, 3) or (3,)
        L1, L2, L3 in mm.
    radius_mm : float
        Tendon radius r, mm.

    Returns
    -------
    ndarray of shape (n, 2) or (2,)
        (alpha, beta) in degrees.
    """
    L = np.asarray(lengths, dtype=float)
    single = L.ndim == 1
    L = np.atleast_2d(L)
    if L.ndim != 2 or L.shape[1] != 3:
        raise ValueError(f"lengths must have shape (n, 3) or (3,), got {np.shape(lengths)}")
    out = L @ _inverse_influence(float(radius_mm))
    return out[0] if single else out


@functools.lru_cache(maxsize=64)
def _inverse_influence(radius_mm: float) -> NDArray[np.float64]:
    """pinv(influence)ᵀ (3, 2), once per radius: every static solve inverts its command."""
    out: NDArray[np.float64] = np.asarray(np.linalg.pinv(_influence(radius_mm)).T, dtype=float)
    out.flags.writeable = False
    return out


def discrete_tendon_lengths(
    angles: ArrayLike,
    n_joints: int,
    spacing_mm: float,
    radius_mm: float = PAPER_TENDON_RADIUS_MM,
) -> NDArray[np.float64]:
    """Tendon length changes of a bend shared evenly by ``n_joints`` discrete joints.

    Each joint sits at mid-gap between two disks ``spacing_mm`` apart and bends by
    1/n_joints of the total about one axis in the disk plane; tendons are straight
    chords between the holes.

    Parameters
    ----------
    angles : array_like of shape (n, 2) or (2,)
        Total tip rotation (alpha, beta), degrees.
    n_joints : int
        Number of joints (vertebrae) sharing the bend.
    spacing_mm : float
        Disk spacing, mm.
    radius_mm : float
        Tendon radius r, mm.

    Returns
    -------
    ndarray of shape (n, 3) or (3,)
        L1, L2, L3 in mm.

    Examples
    --------
    For small bends the chords follow the constant-curvature law:

    >>> bool(np.allclose(discrete_tendon_lengths([1e-3, 0.0], 10, 30.0),
    ...                  tendon_lengths([1e-3, 0.0]), rtol=1e-4))
    True
    """
    a, single = _as_angles(angles)
    alpha, beta = np.deg2rad(a[:, 0]), np.deg2rad(a[:, 1])
    theta = np.hypot(alpha, beta)  # total bend, rad
    # unit bend direction in the disk plane: toward (alpha, -beta)
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(theta > 0, alpha / theta, 1.0)
        dy = np.where(theta > 0, -beta / theta, 0.0)
    phi = np.deg2rad(TENDON_ANGLES_DEG)
    x = radius_mm * (dx[:, None] * np.cos(phi) + dy[:, None] * np.sin(phi))  # offset toward bend
    h = spacing_mm / 2.0
    tj = (theta / n_joints)[:, None]
    out = n_joints * 2.0 * (h * np.cos(tj / 2.0) - x * np.sin(tj / 2.0)) - n_joints * 2.0 * h
    return out[0] if single else out


def discrete_tip_position(
    angles: ArrayLike, n_joints: int, spacing_mm: float
) -> NDArray[np.float64]:
    """Tip position of the disk chain bent evenly to the swing angles (α, β).

    The constant-curvature pose of a chain of ``n_joints`` disks ``spacing_mm``
    apart with the joints at mid-gap: every joint swings by 1/n_joints of the
    total about the same axis in the disk plane. A robot that reaches its target
    with an even bend puts its tip exactly here, so the distance of a reached tip
    from this point is the tip position error of the command.

    Parameters
    ----------
    angles : array_like of shape (n, 2) or (2,)
        Swing angles (alpha, beta), degrees.
    n_joints : int
        Number of joints (vertebrae).
    spacing_mm : float
        Disk spacing, mm.

    Returns
    -------
    ndarray of shape (n, 3) or (3,)
        Tip disk centre in the base frame, mm.

    Examples
    --------
    >>> np.round(discrete_tip_position([0.0, 0.0], 10, 30.0), 6)
    array([  0.,   0., 300.])
    >>> x, y, z = discrete_tip_position([90.0, 0.0], 2000, 0.3)
    >>> radius = 600 / (np.pi / 2)   # a 600 mm arc bent by 90°
    >>> round(float(x / radius), 4), round(float(z / radius), 4)
    (1.0, 1.0)
    """
    a, single = _as_angles(angles)
    alpha, beta = np.deg2rad(a[:, 0]), np.deg2rad(a[:, 1])
    theta = np.hypot(alpha, beta)
    # the swing axis (x, y) = (β, α)/θ; each joint turns by θ/n about it
    with np.errstate(invalid="ignore", divide="ignore"):
        ux = np.where(theta > 0, beta / theta, 1.0)
        uy = np.where(theta > 0, alpha / theta, 0.0)
    h = spacing_mm / 2.0
    # the chain's direction after k joints: e_z turned by k·θ/n about (ux, uy, 0)
    k = np.arange(n_joints + 1)[None, :]
    phi = theta[:, None] * k / n_joints
    s, c = np.sin(phi), np.cos(phi)
    direction = np.stack([uy[:, None] * s, -ux[:, None] * s, c], axis=2)  # (n, n_joints+1, 3)
    # h along the direction before each joint, h after it
    out = h * (direction[:, :-1] + direction[:, 1:]).sum(axis=1)
    return out[0] if single else out


# ---------------------------------------------------------------- any routing
@functools.lru_cache(maxsize=64)
def routing_influence(tendons: tuple[TendonSpec, ...], segments: int) -> NDArray[np.float64]:
    """Matrix A (n_tendons, 2·segments): L = A @ (α₁, β₁, α₂, β₂, ...), mm per degree.

    Each segment s bends at constant curvature by (α_s, β_s) degrees; a tendon at
    angle φ on radius r that ends on segment e runs through segments 1..e only, so

        L = −r · π/180 · Σ_{s ≤ e} (α_s cos φ − β_s sin φ).
    """
    A = np.zeros((len(tendons), 2 * segments))
    for i, t in enumerate(tendons):
        k = t.radius_mm * np.pi / 180.0
        c, s = t.direction
        for seg in range(t.end_segment):
            A[i, 2 * seg] = -k * c
            A[i, 2 * seg + 1] = k * s
    A.flags.writeable = False
    return A


@functools.lru_cache(maxsize=64)
def _routing_pinv(tendons: tuple[TendonSpec, ...], segments: int) -> NDArray[np.float64]:
    out: NDArray[np.float64] = np.asarray(
        np.linalg.pinv(routing_influence(tendons, segments)).T, dtype=float
    )
    out.flags.writeable = False
    return out


def segment_bends_from_lengths(
    lengths: ArrayLike, tendons: tuple[TendonSpec, ...], segments: int
) -> NDArray[np.float64]:
    """Constant-curvature bends of every segment from tendon lengths (least squares, min norm).

    Parameters
    ----------
    lengths : array_like of shape (n, n_tendons) or (n_tendons,)
        Length changes, mm.
    tendons : tuple of TendonSpec
    segments : int

    Returns
    -------
    ndarray of shape (n, segments, 2) or (segments, 2)
        (α_s, β_s) of each segment, degrees; their sum is the tip's bend.
    """
    L = np.asarray(lengths, dtype=float)
    single = L.ndim == 1
    L = np.atleast_2d(L)
    out = (L @ _routing_pinv(tendons, segments)).reshape(len(L), segments, 2)
    return out[0] if single else out


def uniform_influence(tendons: tuple[TendonSpec, ...], segments: int) -> NDArray[np.float64]:
    """Matrix B (n_tendons, 2): the lengths of a uniform bend of the whole robot, mm/deg.

    The tip bend (α, β) shared evenly by the segments (α/N, β/N each): a tendon
    ending on segment e sees e/N of it. For the default layout at 38.2 mm this is
    the constant-curvature law the paper's baseline stands for.
    """
    A = routing_influence(tendons, segments)
    return np.column_stack([A[:, 0::2].sum(axis=1), A[:, 1::2].sum(axis=1)]) / segments
