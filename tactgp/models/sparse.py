"""Sparse GP regressors, drop-in replacements for :class:`~tactgp.models.ExactGPR`.

Kaboli et al. (Autonomous Robots 2018), §4, use an exact GP per exploratory direction,
which is cheap at the paper's 60-100 probes. These sparse models are for larger
workspaces or denser grids, where ``n`` grows past a few thousand probes; they keep the
same kernel (RBF with signal variance ``sf^2``, Gaussian noise ``sn^2``) and the same
face as the exact model: a BoTorch ``Model`` built as ``Cls(train_X, train_Y, **options)``
and fitted by default, with ``posterior(X)`` latent, ``posterior(X,
observation_noise=True)`` noisy, and ``noise_variance`` in the original units.

* :class:`SGPR`: Titsias' collapsed variational bound, gpytorch ``InducingPointKernel``
  (an ``ExactGP`` whose kernel is the Nystrom approximation through ``num_inducing``
  learned inducing points).
* :class:`SVGP`: Hensman et al.'s stochastic variational GP, gpytorch ``ApproximateGP`` +
  ``VariationalStrategy`` (whitened, learned inducing locations), fitted on the full-
  batch ELBO.

Outputs are standardised inside (BoTorch ``Standardize``; posteriors come back in the
original units); inputs are scaled to ``[0, 1]`` per axis when ``input_bounds`` is given.
"""

from __future__ import annotations

import numbers
from typing import Any

import torch
from botorch.models.approximate_gp import ApproximateGPyTorchModel
from botorch.models.gpytorch import GPyTorchModel
from botorch.models.transforms.outcome import Standardize
from botorch.posteriors.gpytorch import GPyTorchPosterior
from gpytorch.constraints import GreaterThan
from gpytorch.distributions import MultivariateNormal
from gpytorch.kernels import InducingPointKernel, RBFKernel, ScaleKernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ConstantMean
from gpytorch.models import ApproximateGP, ExactGP
from gpytorch.variational import CholeskyVariationalDistribution, VariationalStrategy

from tactgp._validation import check_train_data
from tactgp.errors import InvalidInputError
from tactgp.models.fitting import fit_mle
from tactgp.models.regression import ExactPosteriorMixin, _check_bounds, _check_test_X

# Same floor as the exact model: sn^2 >= 1e-6 var(y).
_MIN_RELATIVE_NOISE = 1e-6


def _num_inducing(value: Any, n: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise InvalidInputError(f"num_inducing must be a positive integer, got {value!r}")
    return min(int(value), n)


def farthest_point_subset(Z: torch.Tensor, k: int) -> torch.Tensor:
    """``k`` rows of ``Z`` spread out by greedy farthest-point selection.

    Deterministic (starts from the row nearest the centroid), so inducing points and
    hence fits are reproducible without a seed.

    Args:
        Z: `n x d` points.
        k: number of rows to pick, ``<= n``.

    Returns:
        `k x d` selected rows (a copy).
    """
    first = int(torch.argmin(((Z - Z.mean(0)) ** 2).sum(-1)))
    chosen = [first]
    dist = ((Z - Z[first]) ** 2).sum(-1)
    for _ in range(k - 1):
        nxt = int(torch.argmax(dist))
        chosen.append(nxt)
        dist = torch.minimum(dist, ((Z - Z[nxt]) ** 2).sum(-1))
    return Z[chosen].clone()


def _prepare(train_X: Any, train_Y: Any, input_bounds: Any) -> tuple:
    """Checked data, the input scaling, and the standardised outputs."""
    X, y = check_train_data(train_X, train_Y)
    bounds = _check_bounds(input_bounds, X.shape[-1])
    lo = bounds[0] if bounds is not None else torch.zeros(X.shape[-1], dtype=torch.float64)
    span = (bounds[1] - bounds[0]) if bounds is not None else torch.ones_like(lo)
    transform = Standardize(m=1)
    transform.train()
    y_t = transform(y.unsqueeze(-1))[0].squeeze(-1)
    return X, bounds, lo, span, transform, y_t


class SGPR(ExactPosteriorMixin, ExactGP, GPyTorchModel):
    """Sparse GP regression (Titsias 2009) with gpytorch's ``InducingPointKernel``.

    Args:
        train_X: `n x d` training inputs.
        train_Y: `n` or `n x 1` training outputs.
        num_inducing: number of inducing points (capped at ``n``), initialised by
            farthest-point selection among the (scaled) training inputs and then learned.
        input_bounds: `2 x d` bounds; inputs are scaled to ``[0, 1]`` per axis.
        fit: fit hyperparameters and inducing points by the collapsed bound (BoTorch
            ``fit_gpytorch_mll``); False leaves the starting values.
        max_attempts: BoTorch's fit attempts.

    Example:
        >>> X = torch.linspace(0, 1, 200, dtype=torch.float64).unsqueeze(-1)
        >>> gp = SGPR(X, torch.sin(6 * X), num_inducing=16)
        >>> gp.posterior(X[:3]).mean.shape
        torch.Size([3, 1])
    """

    _num_outputs = 1

    def __init__(
        self,
        train_X: Any,
        train_Y: Any,
        *,
        num_inducing: int = 32,
        input_bounds: Any = None,
        fit: bool = True,
        max_attempts: int = 5,
    ) -> None:
        X, bounds, lo, span, transform, y_t = _prepare(train_X, train_Y, input_bounds)
        m = _num_inducing(num_inducing, X.shape[0])
        likelihood = GaussianLikelihood(noise_constraint=GreaterThan(_MIN_RELATIVE_NOISE))
        ExactGP.__init__(self, X, y_t, likelihood)
        self._d = X.shape[-1]
        self.register_buffer("_lo", lo)
        self.register_buffer("_span", span)
        self._input_bounds = bounds
        self.outcome_transform = transform
        self.mean_module = ConstantMean()
        self.covar_module = InducingPointKernel(
            ScaleKernel(RBFKernel()),
            inducing_points=farthest_point_subset(self._scale(X), m),
            likelihood=likelihood,
        )
        self.to(torch.float64)
        if fit:
            fit_mle(self, max_attempts=max_attempts)
        self.eval()

    def _scale(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self._lo) / self._span

    def forward(self, x: torch.Tensor) -> MultivariateNormal:
        """Prior at ``x`` (`... x q x d`) under the Nystrom kernel."""
        z = self._scale(x)
        return MultivariateNormal(self.mean_module(z), self.covar_module(z))

    @property
    def inducing_points(self) -> torch.Tensor:
        """`m x d` inducing points, in the original input units."""
        return self.covar_module.inducing_points.detach() * self._span + self._lo

    @property
    def noise_variance(self) -> torch.Tensor:
        """``sn^2`` in output units squared (a float64 scalar tensor)."""
        return self.likelihood.noise.detach().reshape(()) * self.outcome_transform.stdvs.reshape(
            ()
        ) ** 2


class _SVGPModule(ApproximateGP):
    """The gpytorch part of :class:`SVGP`: variational ``q(u)`` at learned inducing
    points, constant mean, scaled RBF kernel; it works on scaled inputs."""

    def __init__(self, inducing_points: torch.Tensor) -> None:
        q_u = CholeskyVariationalDistribution(inducing_points.shape[0])
        strategy = VariationalStrategy(
            self, inducing_points, q_u, learn_inducing_locations=True
        )
        super().__init__(strategy)
        self.mean_module = ConstantMean()
        self.covar_module = ScaleKernel(RBFKernel())

    def forward(self, z: torch.Tensor) -> MultivariateNormal:
        return MultivariateNormal(self.mean_module(z), self.covar_module(z))


class SVGP(ApproximateGPyTorchModel):
    """Stochastic variational GP regression (Hensman et al. 2013) as a BoTorch ``Model``.

    The ELBO is maximised on the full batch with BoTorch's ``fit_gpytorch_mll``
    (L-BFGS-B), which is the right trade-off at robot-loop sizes; for very large ``n``
    fit the module yourself with minibatches (``fit=False``).

    Args:
        train_X: `n x d` training inputs.
        train_Y: `n` or `n x 1` training outputs.
        num_inducing: number of inducing points (capped at ``n``), initialised by
            farthest-point selection, then learned.
        input_bounds: `2 x d` bounds; inputs are scaled to ``[0, 1]`` per axis.
        fit: fit by the ELBO at construction.
        max_attempts: BoTorch's fit attempts.
        maxiter: L-BFGS-B iterations per attempt. The whitened variational parameters
            converge slowly (thousands of iterations to scipy's tolerance) while the
            predictions settle within a few hundred, hence the cap.

    Example:
        >>> X = torch.linspace(0, 1, 200, dtype=torch.float64).unsqueeze(-1)
        >>> gp = SVGP(X, torch.sin(6 * X), num_inducing=16)
        >>> gp.posterior(X[:3], observation_noise=True).variance.shape
        torch.Size([3, 1])
    """

    def __init__(
        self,
        train_X: Any,
        train_Y: Any,
        *,
        num_inducing: int = 32,
        input_bounds: Any = None,
        fit: bool = True,
        max_attempts: int = 5,
        maxiter: int = 500,
    ) -> None:
        X, bounds, lo, span, transform, y_t = _prepare(train_X, train_Y, input_bounds)
        m = _num_inducing(num_inducing, X.shape[0])
        Z = (X - lo) / span
        inner = _SVGPModule(farthest_point_subset(Z, m))
        likelihood = GaussianLikelihood(noise_constraint=GreaterThan(_MIN_RELATIVE_NOISE))
        super().__init__(model=inner, likelihood=likelihood, num_outputs=1)
        # BoTorch's fit reads the training data from the gpytorch module.
        inner.train_inputs = (Z,)
        inner.train_targets = y_t
        self._d = X.shape[-1]
        self.register_buffer("_lo", lo)
        self.register_buffer("_span", span)
        self._input_bounds = bounds
        self.outcome_transform = transform
        self.to(torch.float64)
        if fit:
            fit_mle(self, max_attempts=max_attempts, maxiter=maxiter)
        self.eval()

    def posterior(
        self, X: Any, output_indices: list[int] | None = None,
        observation_noise: bool = False, posterior_transform: Any = None, **kwargs: Any,
    ) -> GPyTorchPosterior:
        """Posterior at ``X`` (`(b) x q x d`), original output units."""
        X = _check_test_X(X, self._d)
        return super().posterior(
            (X - self._lo) / self._span, output_indices=output_indices,
            observation_noise=observation_noise, posterior_transform=posterior_transform,
        )

    @property
    def inducing_points(self) -> torch.Tensor:
        """`m x d` inducing points, in the original input units."""
        z = self.model.variational_strategy.inducing_points.detach()
        return z * self._span + self._lo

    @property
    def noise_variance(self) -> torch.Tensor:
        """``sn^2`` in output units squared (a float64 scalar tensor)."""
        return self.likelihood.noise.detach().reshape(()) * self.outcome_transform.stdvs.reshape(
            ()
        ) ** 2
