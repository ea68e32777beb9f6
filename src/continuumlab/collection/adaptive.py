"""Adaptive collection: measure where the robot is least known, batch by batch.

Round 0 measures the design's ``initial`` space-filling (scrambled Sobol')
targets. After every round a Gaussian process (scikit-learn's
``GaussianProcessRegressor``: a Matérn-5/2 kernel with one length scale per
angle plus a white-noise term, fitted by maximum likelihood) is fitted to the
mean tendon lengths measured at each reached target, and the next batch is
chosen among the design's candidate points by greedy integrated variance
reduction: pick the candidate whose measurement would most lower the posterior
variance summed over the candidates in the workspace, condition the posterior
covariance on a measurement there (``Σ ← Σ - Σ_j Σ_jᵀ / (Σ_jj + σ²)``, the exact
Gaussian update), pick again. (Plain maximum variance is available too; it
spends its picks on the edges and corners of the box, where the variance is
largest but informs little.) A GP's posterior variance does not
depend on the measured values, only on where they are, so this conditional
update is the "kriging believer" without having to believe anything: the batch
is spread out because every pick lowers the variance around it.

Why a GP and not a bootstrap ensemble: at the budgets that matter (tens to a
few hundred targets) a GP is cheap (O(n³) with n targets), its variance is a
smooth, calibrated function of the distance to the data rather than the
disagreement of a few refits, and it has the closed-form conditional update
that makes a batch diverse. The three tendon lengths share one kernel, so one
variance ranks the candidates for all three.

The reachable workspace is not known before measuring: a candidate whose
nearest measured target was not reached is skipped (the sampler still probes
the boundary from the inside, but does not pile its budget into the region
beyond it).

Every round is measured by :func:`~continuumlab.collection.collect.collect`
(the simulator, or any :class:`~continuumlab.robot.interface.Robot`, the
hardware included) and kept as one chunk of the checkpoint folder as soon as it
is measured; a rerun with the same arguments reads the finished rounds back,
chooses the same next batch from them (the choice depends only on the rows),
and continues. A round interrupted half-way is measured again.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.collection.checkpoint import Checkpoint
from continuumlab.collection.designs import AdaptiveDesign, TargetList
from continuumlab.collection.noise import Noise
from continuumlab.data.dataset import Dataset

log = logging.getLogger(__name__)

__all__ = ["choose_batch", "collect_adaptive", "fit_length_model"]


def fit_length_model(
    targets: NDArray[np.float64], lengths: NDArray[np.float64], scale_deg: NDArray[np.float64]
) -> Any:
    """The GP of the tendon lengths over the (scaled) target angles.

    Parameters
    ----------
    targets : ndarray of shape (n, 2)
        Reached targets (deg).
    lengths : ndarray of shape (n, k)
        Their measured tendon lengths, mean over repeats (mm).
    scale_deg : ndarray of shape (2,)
        Half-widths of the box (deg): the inputs are divided by them.

    Returns
    -------
    sklearn.gaussian_process.GaussianProcessRegressor
        Fitted on ``targets / scale_deg`` with normalised outputs.
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(
        length_scale=[0.5, 0.5], length_scale_bounds=(0.02, 20.0), nu=2.5
    ) + WhiteKernel(1e-4, (1e-10, 1e-1))
    few = len(targets) < 6  # too few points to fit hyperparameters: keep the prior ones
    gp = GaussianProcessRegressor(
        kernel, normalize_y=not few, optimizer=None if few else "fmin_l_bfgs_b", random_state=0
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)  # a bound reached is still a fit
        gp.fit(targets / scale_deg, lengths)
    return gp


def choose_batch(
    gp: Any,
    candidates: NDArray[np.float64],
    k: int,
    *,
    noise_var: float = 0.0,
    criterion: str = "integrated",
) -> NDArray[np.int64]:
    """Greedy batch of ``k`` candidate indices, each pick conditioning the posterior for the next.

    Parameters
    ----------
    gp : fitted GaussianProcessRegressor
        Its ``kernel_`` is used; a ``WhiteKernel`` summand, if any, is left out of
        the latent covariance (the measurement noise is ``noise_var``).
    candidates : ndarray of shape (m, d)
        Points to choose among, in the GP's (scaled) inputs. They are also the
        points over which the integrated variance is summed.
    k : int
        Batch size, at most m.
    noise_var : float
        Variance of a measurement at a picked point, in the kernel's units
        (the white-noise level over the repeats).
    criterion : {"integrated", "variance"}
        ``"integrated"``: the pick that most reduces the posterior variance summed
        over all candidates (integrated variance reduction: it does not waste
        picks on the edges of the box, where the variance is large but affects
        little else); ``"variance"``: the largest posterior variance itself.

    Returns
    -------
    ndarray of int, shape (k,)
        Indices into ``candidates``, in the order picked.

    Examples
    --------
    On a line with data at 0 and 1, the first pick is the point farthest from both:

    >>> from sklearn.gaussian_process import GaussianProcessRegressor
    >>> from sklearn.gaussian_process.kernels import RBF
    >>> gp = GaussianProcessRegressor(RBF(0.3), optimizer=None).fit([[0.0], [1.0]], [0.0, 1.0])
    >>> c = np.array([[0.1], [0.5], [0.9]])
    >>> choose_batch(gp, c, 1, criterion="variance").tolist()
    [1]
    """
    from sklearn.gaussian_process.kernels import Sum, WhiteKernel

    if criterion not in ("integrated", "variance"):
        raise ValueError(f"criterion must be 'integrated' or 'variance', got {criterion!r}")
    kernel = gp.kernel_
    if isinstance(kernel, Sum) and isinstance(kernel.k2, WhiteKernel):
        kernel = kernel.k1  # the latent function's covariance; the noise is noise_var
    X = gp.X_train_
    K = kernel(X) + np.eye(len(X)) * (_white(gp.kernel_) + 1e-10)
    Kc = kernel(candidates, X)
    cov = kernel(candidates) - Kc @ np.linalg.solve(K, Kc.T)
    picked: list[int] = []
    free = np.ones(len(candidates), dtype=bool)
    for _ in range(k):
        denom = np.diag(cov) + noise_var + 1e-12
        if criterion == "integrated":
            # a measurement at j lowers the variance at c by cov[c, j]^2 / (var_j + noise)
            score = (cov**2).sum(axis=0) / denom
        else:
            score = np.diag(cov).copy()
        j = int(np.argmax(np.where(free, score, -np.inf)))
        picked.append(j)
        free[j] = False
        col = cov[:, j].copy()
        cov -= np.outer(col, col) / denom[j]
    return np.asarray(picked, dtype=np.int64)


def _white(kernel: Any) -> float:
    from sklearn.gaussian_process.kernels import Sum, WhiteKernel

    if isinstance(kernel, Sum) and isinstance(kernel.k2, WhiteKernel):
        return float(kernel.k2.noise_level)
    return 0.0


def _next_batch(
    design: AdaptiveDesign, frame: pd.DataFrame, chosen: NDArray[np.float64], k: int
) -> NDArray[np.float64]:
    """The next ``k`` targets (deg) from the rows measured so far."""
    cand = design.candidate_targets()
    taken = (np.abs(cand[:, None, :] - chosen[None, :, :]).max(axis=2) < 1e-9).any(axis=1)
    # one mean length per tendon, whatever the routing (L1..Lk)
    lengths = [c for c in frame.columns if re.fullmatch(r"L\d+", str(c))]
    per_target = frame.groupby("target_id").agg(
        ta=("target_alpha", "first"),
        tb=("target_beta", "first"),
        reached=("reachable", "all"),
        **{c: (c, "mean") for c in lengths},
    )
    t = per_target[["ta", "tb"]].to_numpy(float)
    reached = per_target["reached"].to_numpy(bool)
    # outside the measured workspace: the nearest measured target was not reached
    from scipy.spatial import cKDTree

    nearest = cKDTree(t).query(cand)[1]
    allowed = ~taken & reached[nearest]
    if allowed.sum() < k:  # nothing reachable left to learn from: any untaken candidate
        allowed = ~taken
    scale = np.array(
        [np.ptp(design.alpha_range_deg) / 2, np.ptp(design.beta_range_deg) / 2], dtype=float
    )
    pool = np.flatnonzero(allowed)
    if reached.sum() == 0:
        return cand[pool[:k]]
    gp = fit_length_model(t[reached], per_target.loc[reached, lengths].to_numpy(), scale)
    repeats = max(int(frame.groupby("target_id").size().min()), 1)
    picked = choose_batch(gp, cand[pool] / scale, k, noise_var=_white(gp.kernel_) / repeats)
    return cand[pool[picked]]


def collect_adaptive(
    sim: Any,
    design: AdaptiveDesign,
    *,
    repeats: int = 5,
    noise: Noise | None = None,
    seed: int = 0,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
    **collect_options: Any,
) -> Dataset:
    """Measure ``design.budget`` targets, each round where the last ones left most unknown.

    Parameters
    ----------
    sim : Simulator or Robot
        What :func:`~continuumlab.collection.collect.collect` measures.
    design : AdaptiveDesign
        Budget, batch, initial targets, box and candidates.
    repeats : int
        Measurements per target.
    noise : Noise, optional
        Simulated measurement noise (ignored on a Robot, which has its own).
    seed : int
        Seed of the noise; each round draws its own stream from it.
    checkpoint : path-like, optional
        Folder that keeps every finished round; a rerun with the same
        arguments continues after the last one.
    progress : bool
        Show each round's progress bar.
    **collect_options
        Passed to :func:`~continuumlab.collection.collect.collect` (``workers``,
        ``tol_deg``, ``max_iter``, ``client``, ...).

    Returns
    -------
    Dataset
        The rows of every round, in round order, with a ``round`` column (0 for
        the initial targets); ``target_id`` numbers the targets across rounds and
        ``trajectory`` is one path per round and repeat. ``meta["adaptive"]``
        holds the targets of each round.

    Examples
    --------
    >>> robot = AffineRobot(gain=[[0.9, 0.0], [0.0, 0.9]], limit_deg=50.0)
    >>> d = AdaptiveDesign(budget=12, batch=4, initial=4, candidates=256)
    >>> ds = collect_adaptive(robot, d, repeats=2, progress=False)
    >>> len(ds), sorted(set(ds.frame["round"]))
    (24, [0, 1, 2])
    """
    from continuumlab import __version__
    from continuumlab.collection.collect import collect
    from continuumlab.collection.tasks import describe_sim
    from continuumlab.robot.interface import Robot

    on_robot = isinstance(sim, Robot)
    noise = noise if noise is not None else Noise()
    key = {
        "what": "collect_adaptive",
        "robot": describe_sim(sim) if not on_robot else sim.design.to_dict(),
        "robot_kind": type(sim).__name__,
        "doe": design.to_dict(),
        "repeats": int(repeats),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "options": {k: v for k, v in collect_options.items() if k not in ("client", "workers")},
        "version": __version__,
    }
    store = Checkpoint(checkpoint, key)
    frames: list[pd.DataFrame] = []
    chosen = np.zeros((0, 2))
    metas: list[dict[str, Any]] = []
    n_done = 0
    for rnd, k in enumerate(design.rounds()):
        kept = store.get("round", rnd)
        if kept is not None:
            part = pd.DataFrame({c: v for c, v in kept.items()})
        else:
            if rnd == 0:
                targets = design.initial_targets()
            else:
                targets = _next_batch(design, pd.concat(frames, ignore_index=True), chosen, k)
            part, meta = _measure_round(
                collect, sim, targets, rnd, n_done, repeats, noise, seed, progress,
                collect_options,
            )  # fmt: skip
            metas.append(meta)
            store.put("round", rnd, {c: part[c].to_numpy() for c in part.columns})
        ids = part.groupby("target_id")[["target_alpha", "target_beta"]].first()
        chosen = np.vstack([chosen, ids.to_numpy(float)])
        n_done += len(ids)
        frames.append(part)
        log.info("adaptive round %d: %d targets, %d measured in all", rnd, len(ids), n_done)
    frame = pd.concat(frames, ignore_index=True)
    reached_all = frame.groupby("target_id")["reachable"].all()
    unreachable = reached_all.index[~reached_all.to_numpy()].to_numpy()
    by_id = frame.groupby("target_id")[["target_alpha", "target_beta"]].first()
    meta = dict(metas[-1]) if metas else {}
    meta.update(
        doe=design.to_dict(),
        seed=int(seed),
        repeats=int(repeats),
        version=__version__,
        unreachable_targets=by_id.loc[unreachable].to_numpy(float).tolist(),
        adaptive={
            "model": "GaussianProcessRegressor (Matern 5/2 + white noise), greedy integrated "
            "variance reduction",
            "rounds": design.rounds(),
            "targets_per_round": [
                frame.loc[frame["round"] == r]
                .groupby("target_id")[["target_alpha", "target_beta"]]
                .first()
                .to_numpy(float)
                .tolist()
                for r in range(len(design.rounds()))
            ],
        },
    )
    if not metas:  # every round read back: the robot's description from the key
        meta.update(design=key["robot"], noise=key["noise"], source=key["robot_kind"])
    meta.pop("solver", None)
    return Dataset(frame, meta)


def _measure_round(
    collect: Any,
    sim: Any,
    targets: NDArray[np.float64],
    rnd: int,
    offset: int,
    repeats: int,
    noise: Noise,
    seed: int,
    progress: bool,
    options: dict[str, Any],
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Measure one round's targets; its rows renumbered after the rounds before it."""
    # each round its own noise stream: the same seed must not draw the same noise twice
    sub = int(np.random.SeedSequence(seed, spawn_key=(rnd,)).generate_state(1)[0] % 2**31)
    if noise.seed is not None:
        noise = Noise(noise.angle_deg, noise.length_mm, int(noise.seed) + 7919 * rnd)
    ds = collect(sim, TargetList.of(targets), repeats=repeats, noise=noise, seed=sub,
                 progress=progress, **options)  # fmt: skip
    part = ds.frame.copy()
    part["target_id"] = part["target_id"].to_numpy() + offset
    # a round's paths start from rest: one trajectory per round and repeat
    part["trajectory"] = rnd * repeats + part["trajectory"].to_numpy()
    part["round"] = np.full(len(part), rnd, dtype=np.int64)
    return part, dict(ds.meta)
