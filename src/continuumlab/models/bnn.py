"""Bayesian neural network (``BNN``): target angles to tendon lengths, with uncertainty.

The network is a Bayesian model in Pyro, not an ordinary MLP: every weight
and bias has a Gaussian prior, the observation noise of each tendon is a
latent variable too, and the posterior is approximated by stochastic
variational inference (a mean-field Gaussian ``AutoNormal`` guide, ELBO with
analytic KL terms). Predictions average the network over posterior weight
samples; their spread is the epistemic part of the predictive standard
deviation, the learned noise the aleatoric part.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
import pyro
import pyro.distributions as dist
import torch
from pyro.infer import TraceMeanField_ELBO
from pyro.infer.autoguide import AutoNormal
from pyro.infer.autoguide.initialization import init_to_value

from continuumlab.errors import ModelError
from continuumlab.models.saved import check_tensors
from continuumlab.models.torch_base import (
    EarlyStopping,
    Standardizer,
    TorchRegressor,
    mae_mm,
    torch_session,
    train_epochs,
    warmup_cosine,
)

#: Most weights x posterior draws a loaded model may ask ``predict`` for (float32: 1 GiB).
_MAX_DRAWS = 2**28

# Pyro's global parameter store would let two BNNs in one process overwrite
# each other's variational parameters; module-local parameters keep each
# guide's parameters inside the guide. Validation is off in the inner loop
# because it costs more than the arithmetic for a network this small.
_PYRO_SETTINGS = {
    "module_local_params": True,
    "validate_distributions_pyro": False,
    "validate_distributions_torch": False,
    "validate_poutine": False,
    "validate_infer": False,
}


class _Layout:
    """Shapes of the weights packed in the flat parameter vector theta.

    Layer ``i`` maps ``sizes[i]`` to ``sizes[i + 1]`` units (tanh between
    layers); a linear skip maps the inputs straight to the outputs, because
    the tendon law is linear to first order and the hidden layers then only
    need to learn what the linear law misses.
    """

    def __init__(self, n_inputs: int, hidden: tuple[int, ...], n_outputs: int, prior_scale: float):
        sizes = (n_inputs, *hidden, n_outputs)
        self.n_layers = len(sizes) - 1
        self.blocks: list[tuple[str, tuple[int, ...]]] = []
        scales: list[torch.Tensor] = []
        for i in range(self.n_layers):
            fan_in, fan_out = sizes[i], sizes[i + 1]
            self.blocks += [(f"w{i}", (fan_in, fan_out)), (f"b{i}", (fan_out,))]
            # Prior std ~ 1/sqrt(fan_in) keeps prior functions O(1) in standardised units.
            scales += [
                torch.full((fan_in * fan_out,), prior_scale / math.sqrt(fan_in)),
                torch.full((fan_out,), prior_scale),
            ]
        self.blocks.append(("skip", (n_inputs, n_outputs)))
        scales.append(torch.full((n_inputs * n_outputs,), prior_scale))
        self.prior_scale = torch.cat(scales)
        self.size = int(self.prior_scale.numel())

    def unpack(self, theta: torch.Tensor) -> dict[str, torch.Tensor]:
        """Views of theta (..., size) as weight tensors (..., *shape)."""
        out, start = {}, 0
        for name, shape in self.blocks:
            n = math.prod(shape)
            out[name] = theta[..., start : start + n].reshape(*theta.shape[:-1], *shape)
            start += n
        return out

    def forward(self, x: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
        """Network output; ``theta`` (S, size) and ``x`` (n, d) give (S, n, k)."""
        p = self.unpack(theta)
        h = x
        for i in range(self.n_layers):
            h = h @ p[f"w{i}"] + p[f"b{i}"].unsqueeze(-2)
            if i < self.n_layers - 1:
                h = torch.tanh(h)
        return h + x @ p["skip"]


class BayesianNNRegressor(TorchRegressor):
    """Bayesian neural network from target angles to tendon lengths, fitted by SVI in Pyro.

    Model (in standardised units): theta ~ Normal(0, prior_scale / sqrt(fan_in))
    for all weights and biases, sigma_k ~ LogNormal(log 0.05, 2) for each output,
    y_ik ~ Normal(f(x_i; theta)_k, sigma_k). Guide: a mean-field Gaussian
    (``AutoNormal``) over theta and log sigma, trained full-batch with Adam on
    the ELBO (``TraceMeanField_ELBO``); one epoch is one step over the
    training part. Early stopping watches the validation negative
    log-likelihood under the posterior mean weights and median noise, and keeps
    the best guide.

    Parameters
    ----------
    hidden_sizes : tuple of int, default (16, 16, 16)
        Units per hidden layer (tanh).
    prior_scale : float, default 1.0
        Prior standard deviation of the weights, times 1/sqrt(fan_in).
    max_epochs : int, default 600
        Most SVI steps.
    learning_rate : float, default 0.02
        Peak Adam step for the weight posterior (warm-up, then cosine decay).
    noise_learning_rate : float, default 0.01
        Constant Adam step for the noise posterior; it must keep tracking the
        fit as it improves, so it is not decayed.
    init_scale : float, default 1e-3
        Initial posterior standard deviation of every weight.
    patience : int, default 300
        Epochs without a better validation log-likelihood before stopping.
    min_delta : float, default 0.0
        Least relative improvement of the validation score that resets the
        patience (:class:`~continuumlab.models.torch_base.EarlyStopping`).
    validation_fraction : float, default 0.1
        Share of rows (or of groups) held out for early stopping.
    n_samples : int, default 200
        Posterior samples used by ``predict``.
    random_state : int, default 0
        Seed of initialisation, SVI, validation split and predictive samples.
    n_threads : int, default 1
        Torch threads during fit and predict.

    Attributes
    ----------
    history_ : dict
        ``{"epoch": [...], "train_mae": [...], "val_mae": [...]}``, MAE in mm.
    noise_std_ : ndarray of shape (n_outputs,)
        Posterior median of the observation noise, in output units (mm).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-90, 90, (200, 2))
    >>> Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732, -X[:, 1] / 1.732])
    >>> bnn = BayesianNNRegressor(max_epochs=50, n_samples=20).fit(X, Y)
    >>> mean, std = bnn.predict(X[:4], return_std=True)
    >>> mean.shape, std.shape, bool((std > 0).all())
    ((4, 3), (4, 3), True)
    """

    def __init__(
        self,
        hidden_sizes: tuple[int, ...] = (16, 16, 16),
        prior_scale: float = 1.0,
        max_epochs: int = 600,
        learning_rate: float = 0.02,
        noise_learning_rate: float = 0.01,
        init_scale: float = 1e-3,
        patience: int = 300,
        min_delta: float = 0.0,
        validation_fraction: float = 0.1,
        n_samples: int = 200,
        random_state: int | None = 0,
        n_threads: int = 1,
    ):
        self.hidden_sizes = hidden_sizes
        self.prior_scale = prior_scale
        self.max_epochs = max_epochs
        self.learning_rate = learning_rate
        self.noise_learning_rate = noise_learning_rate
        self.init_scale = init_scale
        self.patience = patience
        self.min_delta = min_delta
        self.validation_fraction = validation_fraction
        self.n_samples = n_samples
        self.random_state = random_state
        self.n_threads = n_threads

    _fitted_attribute = "theta_loc_"
    _saved_limits: ClassVar[dict[str, tuple[float, float]]] = {
        **TorchRegressor._saved_limits,
        "hidden_sizes": (1, 100_000),
        "n_samples": (2, 100_000),
        "prior_scale": (1e-12, 1e12),
        "init_scale": (0.0, 1e12),
    }

    # -- fitting ---------------------------------------------------------------

    def _layout(self) -> _Layout:
        hidden = tuple(int(h) for h in self.hidden_sizes)
        if not hidden or min(hidden) < 1:
            raise ModelError(f"hidden_sizes must be positive integers, got {self.hidden_sizes!r}")
        return _Layout(self.n_features_in_, hidden, self.n_outputs_, float(self.prior_scale))

    def _prepare(self, X: np.ndarray, y: np.ndarray) -> None:
        self.n_features_in_, self.n_outputs_ = X.shape[1], y.shape[1]
        self.x_scaler_, self.y_scaler_ = Standardizer.fit(X), Standardizer.fit(y)
        self._layout()  # checks hidden_sizes before any training

    @contextlib.contextmanager
    def _session(self) -> Iterator[torch.Generator]:
        with super()._session() as gen, pyro.settings.context(**_PYRO_SETTINGS):
            yield gen

    def _train(
        self,
        X: np.ndarray,
        y: np.ndarray,
        train: np.ndarray,
        val: np.ndarray,
        gen: torch.Generator,
    ) -> EarlyStopping:
        """Fit the variational posterior by SVI (see the class docstring)."""
        layout = self._layout()
        xs = torch.tensor(self.x_scaler_.transform(X), dtype=torch.float32)
        ys = torch.tensor(self.y_scaler_.transform(y), dtype=torch.float32)
        x_tr, y_tr, x_va, y_va = xs[train], ys[train], xs[val], ys[val]
        y_scale = torch.tensor(self.y_scaler_.scale, dtype=torch.float32)
        prior_scale = layout.prior_scale
        k = self.n_outputs_

        def model(x: torch.Tensor, obs: torch.Tensor | None = None) -> None:
            theta = pyro.sample(
                "theta", dist.Normal(torch.zeros_like(prior_scale), prior_scale).to_event(1)
            )
            sigma = pyro.sample(
                "sigma", dist.LogNormal(math.log(0.05), 2.0).expand([k]).to_event(1)
            )
            mean = layout.forward(x, theta)
            with pyro.plate("rows", x.shape[0]):
                pyro.sample("obs", dist.Normal(mean, sigma).to_event(1), obs=obs)

        theta0 = torch.randn(layout.size, generator=gen) * prior_scale
        blocks = layout.unpack(theta0)
        # Start at the least-squares linear law with small hidden weights in the
        # last layer: the posterior search then begins near a good function.
        blocks["skip"].copy_(torch.linalg.lstsq(x_tr, y_tr).solution)
        blocks[f"w{layout.n_layers - 1}"].mul_(0.1)
        for i in range(layout.n_layers):
            blocks[f"b{i}"].zero_()
        sigma0 = torch.full((k,), 0.01)
        guide = AutoNormal(
            model,
            init_loc_fn=init_to_value(values={"theta": theta0, "sigma": sigma0}),
            init_scale=float(self.init_scale),
        )
        guide(x_tr, y_tr)  # creates the variational parameters
        named = dict(guide.named_parameters())
        noise = [p for n, p in named.items() if ".sigma" in n]
        weights = [p for n, p in named.items() if ".sigma" not in n]
        max_epochs = int(self.max_epochs)
        optim = torch.optim.Adam(
            [
                {"params": weights, "lr": float(self.learning_rate)},
                {"params": noise, "lr": float(self.noise_learning_rate)},
            ],
            betas=(0.9, 0.99),
        )
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optim, [warmup_cosine(max_epochs), lambda epoch: 1.0]
        )
        elbo = TraceMeanField_ELBO()
        stopper = EarlyStopping(
            self.patience,
            lambda: {n: p.detach().clone() for n, p in named.items()},
            min_delta=float(self.min_delta),
        )

        def epoch() -> tuple[float, float, float]:
            optim.zero_grad()
            loss = elbo.differentiable_loss(model, guide, x_tr, y_tr)
            loss.backward()
            optim.step()
            schedule.step()
            with torch.no_grad():
                loc = guide.locs.theta
                val_pred = layout.forward(x_va, loc)
                train_mae = mae_mm(layout.forward(x_tr, loc), y_tr, y_scale)
                val_mae = mae_mm(val_pred, y_va, y_scale)
                # Posterior-mean weights and median noise: cheap, and it judges the
                # noise estimate as well as the fit.
                noise_sd = torch.exp(guide.locs.sigma)
                val_nll = -float(dist.Normal(val_pred, noise_sd).log_prob(y_va).mean())
            return train_mae, val_mae, val_nll

        train_epochs(max_epochs, stopper, epoch)
        best: dict[str, torch.Tensor] = stopper.best_state  # type: ignore[assignment]
        with torch.no_grad():
            for n, p in named.items():
                p.copy_(best[n])
            self.theta_loc_ = guide.locs.theta.detach().clone()
            self.theta_scale_ = guide.scales.theta.detach().clone()
            # AutoNormal keeps sigma's loc in unconstrained (log) space.
            self.log_noise_loc_ = guide.locs.sigma.detach().clone()
            self.log_noise_scale_ = guide.scales.sigma.detach().clone()
        return stopper

    def _after_fit(self) -> None:
        self.noise_std_ = np.exp(self.log_noise_loc_.double().numpy()) * self.y_scaler_.scale

    # -- prediction ------------------------------------------------------------

    def predict(self, X, return_std: bool = False):
        """Posterior predictive mean (and standard deviation) of the tendon lengths.

        Parameters
        ----------
        X : array-like of shape (n, 2)
            Target yaw and pitch in degrees.
        return_std : bool, default False
            Also return the predictive standard deviation.

        Returns
        -------
        mean : ndarray of shape (n, 3)
            Mean over ``n_samples`` posterior draws, in mm.
        std : ndarray of shape (n, 3), only with ``return_std``
            sqrt(variance of the network over draws + mean noise variance), in mm.
        """
        X = self._check_predict(X)
        layout = self._layout()
        n_samples = int(self.n_samples)
        if n_samples < 2:
            raise ModelError(f"n_samples must be at least 2, got {self.n_samples!r}")
        with torch_session(self.random_state, self.n_threads) as gen, torch.no_grad():
            # Fixed draws (seeded by random_state): predict is a deterministic function.
            eps = torch.randn((n_samples, layout.size), generator=gen)
            theta = self.theta_loc_ + self.theta_scale_ * eps
            eps_noise = torch.randn((n_samples, self.n_outputs_), generator=gen)
            noise_var = torch.exp(2 * (self.log_noise_loc_ + self.log_noise_scale_ * eps_noise))
            xs = torch.tensor(self.x_scaler_.transform(X), dtype=torch.float32)
            means, variances = [], []
            for start in range(0, len(xs), 2048):  # bounded memory: (S, rows, units)
                f = layout.forward(xs[start : start + 2048], theta)
                means.append(f.mean(0))
                variances.append(f.var(0) + noise_var.mean(0))
            mean = torch.cat(means).double().numpy() if means else np.zeros((0, self.n_outputs_))
            var = (
                torch.cat(variances).double().numpy()
                if variances
                else np.zeros((0, self.n_outputs_))
            )
        mean = self.y_scaler_.inverse(mean)
        std = np.sqrt(var) * self.y_scaler_.scale
        if self.single_output_:  # scikit-learn convention: 1-D y in, 1-D predictions out
            mean, std = mean[:, 0], std[:, 0]
        return (mean, std) if return_std else mean

    # -- the saved state (TorchRegressor.state_tensors / restore_state) -----------

    def _tensors(self) -> dict[str, torch.Tensor]:
        return {
            "theta_loc": self.theta_loc_,
            "theta_scale": self.theta_scale_,
            "log_noise_loc": self.log_noise_loc_,
            "log_noise_scale": self.log_noise_scale_,
        }

    def _rebuild(self, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
        # The parameter count from the checked sizes, in Python integers: the layout
        # (which allocates its prior) is built only once the tensors confirm it.
        sizes = (self.n_features_in_, *(int(h) for h in self.hidden_sizes), self.n_outputs_)
        size = sum(a * b + b for a, b in itertools.pairwise(sizes))
        size += self.n_features_in_ * self.n_outputs_
        if size * int(self.n_samples) > _MAX_DRAWS:
            raise ModelError(
                f"params.n_samples {self.n_samples} posterior draws of {size} weights would "
                f"take more than {_MAX_DRAWS * 4 // 2**30} GiB at predict time"
            )
        expected = {
            "theta_loc": (size,),
            "theta_scale": (size,),
            "log_noise_loc": (self.n_outputs_,),
            "log_noise_scale": (self.n_outputs_,),
        }
        check_tensors(tensors, expected, "BNN")
        if self._layout().size != size:
            raise ModelError(f"BNN layout does not match its {size} saved weights")
        self.theta_loc_ = tensors["theta_loc"].float()
        self.theta_scale_ = tensors["theta_scale"].float()
        self.log_noise_loc_ = tensors["log_noise_loc"].float()
        self.log_noise_scale_ = tensors["log_noise_scale"].float()
        self._after_fit()
