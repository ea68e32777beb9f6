"""Gaussian process regression (``GPR``) of each tendon length, with predictive std in mm.

scikit-learn's ``GaussianProcessRegressor`` shares one kernel between all
outputs and knows nothing of input scaling. Here each tendon gets its own GP
(own length scales and noise level) on standardised angles, and the std comes
back in millimetres. Type-II maximum likelihood of the kernel costs O(n^3) per
optimiser step, so the hyperparameters are learned on a fixed-size random
subsample of rows; the posterior is then conditioned on all rows with those
hyperparameters (one Cholesky factorisation per output).

Real data (issue 9) need three more things:

* **Repeats.** Readings of one pose scatter by the tracker's noise; given the
  target ids (``fit(X, y, groups=...)``), the noise variance of each output is
  bounded below by half the noise floor those repeats show
  (:func:`continuumlab.stats.noise_floor`, output scatter plus input scatter
  through the local slope), so the optimiser cannot explain the scatter of
  near-identical inputs by a collapsed length scale with no noise. The
  optimiser can restart from random hyperparameters (``n_restarts_optimizer``;
  none by default: with that bound, 2 restarts found the very optimum of the
  single start on the default data at several times the cost:
  ``benchmarks/results/benchmark_stage.json`` as committed in 55fd042), and its
  convergence warnings are kept in ``convergence_warnings_`` for the leaderboard's notes.
* **Size.** Conditioning on n rows costs O(n²) memory and O(n³) time. Up to
  ``max_exact_rows`` rows the posterior is exact; above, it is the sparse
  variational posterior of Titsias (2009, "Variational learning of inducing
  variables in sparse Gaussian processes", the VFE bound's optimal q(u)), in
  closed form in NumPy (:func:`sparse_posterior`; nothing here imports Pyro or
  any GP library): ``n_inducing`` inducing inputs fixed at the k-means centres
  of the standardised inputs (scikit-learn's ``MiniBatchKMeans``, not
  optimised), the kernel hyperparameters those learned by the exact GP on the
  ``n_hyper_rows`` subsample (not re-optimised on the bound), a jitter of 1e-6
  of the signal variance on K_uu. It is the posterior Pyro's
  ``SparseGPRegression(approx="VFE")`` gives with the same inputs,
  hyperparameters and jitter (tests/models/test_gpr_scaling.py compares the
  two), computed without torch. Fitting costs O(n m²), a query O(m²), whatever
  n. ``approximation_`` says which was used.
* **Memory.** :meth:`memory_bytes` estimates what a fit needs, so the benchmark
  can skip a model that would not fit in memory, with a reason.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_array, check_is_fitted, check_X_y

from continuumlab.errors import ModelError
from continuumlab.stats import noise_floor

#: Above this many rows the posterior is the sparse (VFE) one; exact costs 8 n² bytes per output.
MAX_EXACT_ROWS = 3000
#: Inducing inputs of the sparse posterior.
N_INDUCING = 256


def default_kernel(n_inputs: int = 2, noise_bounds: tuple[float, float] = (1e-9, 1.0)):
    """Amplitude x anisotropic Matérn (ν = 2.5) + white noise, bounded for standardised data.

    Matérn 5/2 rather than RBF: the robot's map has creases where a joint reaches
    its bend limit or a tendon goes slack, and the RBF's infinite smoothness
    forces a short length scale everywhere to follow them.

    Bounds: amplitude^2 in [1e-2, 1e3] (outputs are normalised to unit
    variance), length scales in [1e-2, 1e2] standard deviations of the input,
    noise variance in [1e-9, 1] of the output variance by default (``noise_bounds``
    raises the lower end where repeats show the noise; the default noise, 0.02 mm
    on the lengths plus 0.1 deg on the angles, about 0.07 mm per length through
    the map's slope, on lengths of tens of mm is a few 1e-6).
    """
    shape = Matern(np.ones(n_inputs), (1e-2, 1e2), nu=2.5)
    lo, hi = noise_bounds
    start = min(max(1e-4, 2 * lo), hi)
    return ConstantKernel(1.0, (1e-2, 1e3)) * shape + WhiteKernel(start, (lo, hi))


class IndependentGPRegressor(RegressorMixin, BaseEstimator):
    """One Gaussian process per output on standardised inputs, std in output units.

    Parameters
    ----------
    kernel : sklearn kernel or None, default None
        Prior kernel for every output; None means :func:`default_kernel`.
    n_hyper_rows : int, default 256
        Rows drawn at random to learn the kernel hyperparameters (all rows if
        fewer). The posterior always conditions on all rows.
    n_restarts_optimizer : int, default 0
        Extra optimiser starts from random hyperparameters (each costs as much
        as the first; worth it on data whose likelihood has several optima).
    random_state : int or None, default 0
        Seed of the subsample, the optimiser restarts and the inducing inputs.
    max_exact_rows : int, default 3000
        Most rows for the exact posterior; above, the sparse (VFE) one.
    n_inducing : int, default 256
        Inducing inputs of the sparse posterior (k-means centres).

    Attributes
    ----------
    estimators_ : list of GaussianProcessRegressor
        One fitted GP per output, hyperparameters fixed, conditioned on all rows.
    kernels_ : list of kernels
        The learned kernel of each output (in standardised input units).
    convergence_warnings_ : list of str
        scikit-learn's convergence warnings from the hyperparameter search,
        kept here rather than printed (the benchmark puts them in its notes): a
        length scale at its upper bound only says that the map is close to
        linear along that input; a noise level at its lower bound is a warning sign.
    approximation_ : str
        ``"exact"`` or the sparse posterior with its inducing points, in words.
    noise_lower_bounds_ : ndarray of shape (k,)
        Lower bound of each output's noise variance (share of its variance).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-90, 90, (80, 2))
    >>> Y = np.column_stack([X[:, 0] / 1.5, np.sin(X[:, 1] / 40), X[:, 0] * X[:, 1] / 900])
    >>> gp = IndependentGPRegressor().fit(X, Y)
    >>> mean, std = gp.predict(X[:3], return_std=True)
    >>> bool(np.abs(mean - Y[:3]).max() < 0.05), std.shape
    (True, (3, 3))
    """

    def __init__(
        self,
        kernel=None,
        n_hyper_rows: int = 256,
        n_restarts_optimizer: int = 0,
        random_state=0,
        max_exact_rows: int = MAX_EXACT_ROWS,
        n_inducing: int = N_INDUCING,
    ):
        self.kernel = kernel
        self.n_hyper_rows = n_hyper_rows
        self.n_restarts_optimizer = n_restarts_optimizer
        self.random_state = random_state
        self.max_exact_rows = max_exact_rows
        self.n_inducing = n_inducing

    def memory_bytes(self, n_rows: int, n_features: int, n_outputs: int) -> int:
        """Bytes a fit on ``n_rows`` rows needs at its peak (float64 matrices).

        Exact: the kernel matrix and its Cholesky factor, 2 n² per output being
        fitted plus the kept factors of the others; sparse: a few m × n blocks.
        """
        n, k = int(n_rows), int(n_outputs)
        if n <= int(self.max_exact_rows):
            return 8 * n * n * (k + 2) + 8 * n * (n_features + k)
        m = min(int(self.n_inducing), n)
        return 8 * (6 * m * n + (k + 2) * m * m + n * (n_features + k))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags

    def fit(self, X, y, groups=None) -> IndependentGPRegressor:
        """Learn kernel hyperparameters per output, then condition on all rows.

        Parameters
        ----------
        X : array-like of shape (n, d)
            Inputs (e.g. target yaw and pitch in degrees).
        y : array-like of shape (n, k)
            Outputs (e.g. tendon lengths in mm).
        groups : array-like of shape (n,), optional
            Target id of each row; repeats bound the noise from below.

        Returns
        -------
        self
        """
        X, y = check_X_y(X, y, multi_output=True, y_numeric=True, dtype=float)
        if int(self.n_hyper_rows) < 2:
            raise ModelError(f"n_hyper_rows must be at least 2, got {self.n_hyper_rows!r}")
        if int(self.n_inducing) < 2 or int(self.max_exact_rows) < 2:
            raise ModelError("n_inducing and max_exact_rows must be at least 2")
        self.single_output_ = y.ndim == 1
        y = y.reshape(len(y), -1)
        self.n_features_in_ = X.shape[1]
        self.scaler_ = StandardScaler().fit(X)
        xs = self.scaler_.transform(X)
        rng = np.random.default_rng(self.random_state)
        n_hyper = min(int(self.n_hyper_rows), len(xs))
        subset = np.sort(rng.choice(len(xs), size=n_hyper, replace=False))
        self.noise_lower_bounds_ = _noise_lower_bounds(X, y, groups)
        exact = len(xs) <= int(self.max_exact_rows)
        if not exact and self.kernel is not None:
            raise ModelError(
                f"GPR: {len(xs)} rows is above max_exact_rows={self.max_exact_rows} and the "
                "sparse posterior needs the default kernel; raise max_exact_rows or drop kernel="
            )
        inducing = np.empty((0, X.shape[1]))
        self.approximation_ = "exact"
        if not exact:
            inducing = _inducing_inputs(xs, int(self.n_inducing), self.random_state)
            self.approximation_ = (
                f"sparse VFE posterior (Titsias 2009), {len(inducing)} inducing "
                f"points (k-means) for {len(xs)} rows, hyperparameters from {n_hyper} rows"
            )
        self.kernels_, self.estimators_, self.convergence_warnings_ = [], [], []
        self.sparse_ = []
        for k in range(y.shape[1]):
            seed = None if self.random_state is None else int(self.random_state) + k
            prior = (
                default_kernel(X.shape[1], (float(self.noise_lower_bounds_[k]), 1.0))
                if self.kernel is None
                else self.kernel
            )
            learner = GaussianProcessRegressor(
                kernel=clone(prior),
                normalize_y=True,
                n_restarts_optimizer=int(self.n_restarts_optimizer),
                random_state=seed,
            )
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ConvergenceWarning)
                learner.fit(xs[subset], y[subset, k])
            for warning in caught:
                if issubclass(warning.category, ConvergenceWarning):
                    self.convergence_warnings_.append(f"output {k}: {warning.message}")
                else:  # anything else is not ours to swallow
                    warnings.warn_explicit(
                        warning.message, warning.category, warning.filename, warning.lineno
                    )
            self.kernels_.append(learner.kernel_)
            if exact:
                posterior = GaussianProcessRegressor(
                    kernel=learner.kernel_, normalize_y=True, optimizer=None
                ).fit(xs, y[:, k])
                self.estimators_.append(posterior)
            else:
                self.sparse_.append(sparse_posterior(xs, y[:, k], learner.kernel_, inducing))
        return self

    def predict(self, X, return_std: bool = False):
        """Posterior mean (and std, including the learned noise) of each output.

        Parameters
        ----------
        X : array-like of shape (n, d)
            Inputs in the units of ``fit`` (degrees).
        return_std : bool, default False
            Also return the predictive standard deviation of a new measurement.

        Returns
        -------
        mean : ndarray of shape (n, k)
            In output units (mm).
        std : ndarray of shape (n, k), only with ``return_std``
            In output units (mm); includes the white-noise term, so it is the
            spread of a new measurement, comparable with held-out data.
        """
        check_is_fitted(self, "estimators_")
        X = check_array(X, dtype=float)
        if X.shape[1] != self.n_features_in_:
            raise ModelError(
                f"X has {X.shape[1]} features, but {type(self).__name__} is expecting "
                f"{self.n_features_in_} features as input"
            )
        xs = self.scaler_.transform(X)
        if getattr(self, "sparse_", None):
            parts = [post.predict(xs) for post in self.sparse_]
            mean = np.column_stack([m for m, _ in parts])
            std = np.column_stack([s for _, s in parts])
            if not return_std:
                return mean[:, 0] if self.single_output_ else mean
            return (mean[:, 0], std[:, 0]) if self.single_output_ else (mean, std)
        if not return_std:
            mean = np.column_stack([gp.predict(xs) for gp in self.estimators_])
            return mean[:, 0] if self.single_output_ else mean
        parts = [gp.predict(xs, return_std=True) for gp in self.estimators_]
        mean = np.column_stack([m for m, _ in parts])
        std = np.column_stack([s for _, s in parts])
        if self.single_output_:
            return mean[:, 0], std[:, 0]
        return mean, std


def _noise_lower_bounds(X: np.ndarray, y: np.ndarray, groups) -> np.ndarray:
    """Half the repeats' noise floor of each output, as a share of its variance (>= 1e-9).

    Without groups, or without repeats, the default lower bound 1e-9 stays.
    """
    bounds = np.full(y.shape[1], 1e-9)
    if groups is None:
        return bounds
    groups = np.asarray(groups)
    if groups.shape != (len(X),):
        raise ModelError(f"groups has shape {groups.shape}, X has {len(X)} rows")
    floor = noise_floor(X, y, groups)
    if floor is None:
        return bounds
    var = y.var(axis=0)
    share = np.where(var > 0, 0.5 * floor.per_output_mse / np.where(var > 0, var, 1.0), 0.0)
    # never above a tenth of the variance: the bound informs, it must not decide the fit
    return np.clip(share, 1e-9, 0.1)


def _inducing_inputs(xs: np.ndarray, m: int, seed) -> np.ndarray:
    """``m`` inducing inputs: k-means centres of the (standardised) inputs."""
    from sklearn.cluster import MiniBatchKMeans

    m = min(m, len(np.unique(xs, axis=0)))
    km = MiniBatchKMeans(n_clusters=m, random_state=seed, n_init=3, batch_size=4096)
    return np.asarray(km.fit(xs).cluster_centers_, dtype=float)


@dataclass
class SparsePosterior:
    """The sparse variational (VFE, Titsias 2009) posterior of one output, factors cached.

    Computed here in NumPy, with the factorisation Pyro's
    ``SparseGPRegression.forward`` uses for ``approx="VFE"``: with L_uu the
    Cholesky factor of K_uu + jitter, W = L_uu⁻¹ K_uf, L the factor of
    I + W Wᵀ/σ² and v = L⁻¹ W y/σ², a new input x with w = L_uu⁻¹ k_ux has mean
    vᵀ L⁻¹ w and variance k_xx − wᵀw + ‖L⁻¹ w‖² (+ σ² for a new measurement).
    Fitting costs O(n m²) once; a query O(m²), independent of n. A test checks
    the predictions against Pyro's own ``forward`` (Pyro is not needed to fit
    or predict). Normalised output units inside; ``y_mean`` and ``y_std`` undo
    the normalisation.
    """

    signal: Any  # the kernel without its noise term (sklearn ConstantKernel * Matern)
    inducing: np.ndarray  # Z, shape (m, d), standardised inputs
    chol_uu: np.ndarray  # L_uu, lower, (m, m)
    chol: np.ndarray  # L, lower, (m, m)
    weights: np.ndarray  # L⁻ᵀ v, shape (m,): the mean is weightsᵀ w
    noise: float
    y_mean: float
    y_std: float

    def predict(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of a new measurement at standardised inputs ``xs``, in output units."""
        w = solve_triangular(self.chol_uu, self.signal(self.inducing, xs), lower=True)  # (m, n)
        mean = self.weights @ w
        lw = solve_triangular(self.chol, w, lower=True)
        var = self.signal.diag(xs) - np.sum(w * w, axis=0) + np.sum(lw * lw, axis=0)
        std = np.sqrt(np.maximum(var, 0.0) + self.noise)
        return mean * self.y_std + self.y_mean, std * self.y_std


def sparse_posterior(
    xs: np.ndarray, y: np.ndarray, kernel: Any, inducing: np.ndarray
) -> SparsePosterior:
    """The VFE posterior of one output with the learned ``kernel`` fixed.

    ``kernel`` is ``ConstantKernel * Matern(nu=2.5) + WhiteKernel`` (see
    :func:`default_kernel`), learned on normalised outputs; the Matérn 5/2 is
    the kernel Pyro calls ``Matern52``. The jitter on K_uu is 1e-6 of the
    signal variance, so long length scales (a nearly singular K_uu) stay well
    conditioned.
    """
    signal, white = kernel.k1, kernel.k2
    amp2 = float(signal.k1.constant_value)
    noise = float(white.noise_level)
    y_mean, y_std = float(y.mean()), float(y.std()) or 1.0
    yn = (y - y_mean) / y_std
    m = len(inducing)
    kuu = signal(inducing) + 1e-6 * amp2 * np.eye(m)
    chol_uu = np.linalg.cholesky(kuu)
    W = solve_triangular(chol_uu, signal(inducing, xs), lower=True)  # (m, n)
    inner = W @ W.T / noise
    inner[np.diag_indices(m)] += 1.0
    chol = np.linalg.cholesky(inner)
    v = solve_triangular(chol, W @ yn / noise, lower=True)
    weights = solve_triangular(chol, v, lower=True, trans="T")
    return SparsePosterior(signal, inducing, chol_uu, chol, weights, noise, y_mean, y_std)
