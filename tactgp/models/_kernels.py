"""The squared-exponential (RBF) kernel of Kaboli et al. (Autonomous Robots 2018), §4,
written out in plain torch for the models that do their own linear algebra.

``k(a, b) = sf^2 exp(-|a - b|^2 / (2 l^2))``. The gpytorch-based models use gpytorch's
``ScaleKernel(RBFKernel())``, which computes the same function; this copy exists so the
incremental regressor, the cross-validation grid and the batched Laplace classifier can
reuse one distance matrix across many hyperparameter values without a gpytorch module.
"""

from __future__ import annotations

import torch


def squared_distances(A: torch.Tensor, B: torch.Tensor) -> torch.Tensor:
    """Pairwise squared Euclidean distances.

    Computed from differences rather than ``|a|^2 + |b|^2 - 2 a.b`` so that the diagonal
    of ``squared_distances(A, A)`` is exactly zero, which the 1e-8 agreement with the
    reference equations relies on.

    Args:
        A: `... x n x d` points.
        B: `... x m x d` points.

    Returns:
        `... x n x m` squared distances.
    """
    diff = A.unsqueeze(-2) - B.unsqueeze(-3)
    return (diff * diff).sum(-1)


def rbf(
    A: torch.Tensor, B: torch.Tensor, lengthscale: float | torch.Tensor,
    outputscale: float | torch.Tensor,
) -> torch.Tensor:
    """RBF kernel matrix ``sf^2 exp(-|a - b|^2 / (2 l^2))``.

    Args:
        A: `... x n x d` points.
        B: `... x m x d` points.
        lengthscale: ``l``, a float or a tensor broadcastable to `... x 1 x 1`.
        outputscale: ``sf^2`` (the signal variance), same broadcasting as ``lengthscale``.

    Returns:
        `... x n x m` kernel matrix.
    """
    return outputscale * torch.exp(-0.5 * squared_distances(A, B) / lengthscale**2)
