"""Measurement noise: what a motion-capture system and tendon encoders add.

The collector records *measured* angles (the reached tip angles plus motion
capture noise) and *recorded* tendon lengths (the commanded lengths plus encoder
noise). Both are independent, zero-mean Gaussians with the standard deviations
given here; zero means a perfect sensor.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import ContinuumLabError


@dataclass(frozen=True)
class Noise:
    """Gaussian measurement noise on tip angles and tendon lengths.

    Parameters
    ----------
    angle_deg : float
        Standard deviation of the angle noise (deg), on yaw and pitch
        independently. Motion capture of a tip marker gives about 0.1-0.3 deg.
    length_mm : float
        Standard deviation of the tendon length noise (mm), each tendon
        independently. An encoder on a 10 mm spool with 4096 counts gives ~0.01 mm.
    seed : int or None
        Seed of the noise stream. None: the collector derives it from its own
        ``seed`` (the usual case); an int fixes the noise independently of it.
        Either way each chunk of a collection draws its own stream from it
        (see :meth:`rng`), so the noise never repeats from chunk to chunk.

    Examples
    --------
    >>> n = Noise(angle_deg=0.2, length_mm=0.0, seed=1)
    >>> a, L = n.apply(np.zeros((4, 2)), np.ones((4, 3)))
    >>> bool(np.all(L == 1.0)), a.shape
    (True, (4, 2))
    """

    angle_deg: float = 0.1
    length_mm: float = 0.02
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("angle_deg", "length_mm"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and 0 <= v <= 100):
                raise ContinuumLabError(f"Noise {name} must be a number in [0, 100], got {v!r}")
        if self.seed is not None and not isinstance(self.seed, int | np.integer):
            raise ContinuumLabError(f"Noise seed must be an int or None, got {self.seed!r}")

    def rng(self, stream: np.random.SeedSequence | int | None = None) -> np.random.Generator:
        """Random generator for the noise.

        Parameters
        ----------
        stream : SeedSequence or int, optional
            The seed of one chunk of work. The collector builds it from
            :attr:`seed` (or, when that is None, from its own ``seed``) plus the
            chunk's number, so every chunk draws different noise and the
            result is still the same for any number of processes. Given, it is
            used as is; omitted, the generator comes from :attr:`seed` alone.
        """
        return np.random.default_rng(self.seed if stream is None else stream)

    def apply(
        self,
        angles_deg: ArrayLike,
        lengths_mm: ArrayLike,
        rng: np.random.Generator | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return noisy copies of angles (n, 2) in deg and lengths (n, 3) in mm.

        The angle noise is drawn first, as one (n, 2) array, then the length
        noise as one (n, 3) array (each in row-major order), so a given
        generator state always gives the same numbers.
        """
        rng = self.rng() if rng is None else rng
        a = np.array(angles_deg, dtype=float)
        L = np.array(lengths_mm, dtype=float)
        da = rng.standard_normal(a.shape)
        dL = rng.standard_normal(L.shape)
        return a + self.angle_deg * da, L + self.length_mm * dL

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (goes into the dataset's metadata)."""
        return {"kind": "gaussian", **asdict(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Noise:
        """Inverse of :meth:`to_dict`."""
        return cls(angle_deg=d["angle_deg"], length_mm=d["length_mm"], seed=d.get("seed"))
