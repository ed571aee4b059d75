"""Tests of tactgp.models.fitting: k-fold CV against a brute-force numpy loop, MLE."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from gpytorch.mlls import ExactMarginalLogLikelihood

from tactgp.errors import ConfigError, InvalidInputError
from tactgp.models import ExactGPR, cross_validate_rbf, fit_mle, kfold_indices


def test_kfold_partitions_and_is_seeded():
    folds = kfold_indices(23, 5, seed=3)
    assert len(folds) == 5
    tests = torch.cat([te for _, te in folds])
    assert sorted(tests.tolist()) == list(range(23))
    for tr, te in folds:
        assert set(tr.tolist()).isdisjoint(te.tolist())
        assert tr.numel() + te.numel() == 23
        assert te.numel() in (4, 5)
    again = kfold_indices(23, 5, seed=3)
    assert all(torch.equal(a[1], b[1]) for a, b in zip(folds, again))
    assert len(kfold_indices(3, 5)) == 3  # capped at n: leave-one-out


def test_kfold_rejects_bad_values():
    with pytest.raises(InvalidInputError, match="n = 1"):
        kfold_indices(1, 5)
    with pytest.raises(ConfigError, match=r"cv_folds.*1"):
        kfold_indices(10, 1)


def _brute_force_scores(Z, y, grid, folds, criterion):
    Z, y = Z.numpy(), y.numpy()
    out = np.zeros((len(grid["l"]), len(grid["s"]), len(grid["e"])))
    count = sum(te.numel() for _, te in folds)
    for i, l in enumerate(grid["l"]):
        for j, s in enumerate(grid["s"]):
            for k, e in enumerate(grid["e"]):
                total = 0.0
                for tr, te in folds:
                    tr, te = tr.numpy(), te.numpy()

                    def kern(a, b, l=l, s=s):
                        d2 = ((a[:, None] - b[None]) ** 2).sum(-1)
                        return s * np.exp(-d2 / (2 * l**2))

                    K = kern(Z[tr], Z[tr]) + e * np.eye(len(tr))
                    ks = kern(Z[tr], Z[te])
                    mu = ks.T @ np.linalg.solve(K, y[tr])
                    var = s - np.einsum("ij,ij->j", ks, np.linalg.solve(K, ks)) + e
                    if criterion == "loglik":
                        total += np.sum(-0.5 * np.log(2 * math.pi * var)
                                        - 0.5 * (y[te] - mu) ** 2 / var)
                    else:
                        total += np.sum((y[te] - mu) ** 2)
                out[i, j, k] = total if criterion == "loglik" else total / count
    return out


@pytest.mark.parametrize("criterion", ["loglik", "mse"])
def test_cross_validation_equals_brute_force(criterion):
    g = torch.Generator().manual_seed(0)
    Z = torch.rand(17, 2, generator=g, dtype=torch.float64)
    y = torch.sin(4 * Z[:, 0]) * Z[:, 1] + 0.05 * torch.randn(17, generator=g,
                                                              dtype=torch.float64)
    grid = {"l": [0.1, 0.3, 1.0], "s": [0.5, 2.0], "e": [1e-3, 1e-1]}
    res = cross_validate_rbf(Z, y, lengthscales=grid["l"], outputscales=grid["s"],
                             noises=grid["e"], folds=4, criterion=criterion, seed=1)
    ref = _brute_force_scores(Z, y, grid, kfold_indices(17, 4, seed=1), criterion)
    np.testing.assert_allclose(res.scores.numpy(), ref, rtol=1e-9, atol=1e-9)
    best = np.unravel_index(np.argmax(ref) if criterion == "loglik" else np.argmin(ref),
                            ref.shape)
    assert (res.lengthscale, res.outputscale, res.noise) == (
        grid["l"][best[0]], grid["s"][best[1]], grid["e"][best[2]]
    )


def test_cross_validation_rejects_bad_grid():
    Z, y = torch.rand(6, 1, dtype=torch.float64), torch.rand(6, dtype=torch.float64)
    with pytest.raises(ConfigError, match=r"cv_grid\['noise'\].*-1"):
        cross_validate_rbf(Z, y, lengthscales=[0.1], outputscales=[1.0], noises=[-1.0])
    with pytest.raises(ConfigError, match="'nll'"):
        cross_validate_rbf(Z, y, lengthscales=[0.1], outputscales=[1.0], noises=[0.1],
                           criterion="nll")


def test_fit_mle_raises_the_marginal_likelihood():
    g = torch.Generator().manual_seed(2)
    X = torch.rand(40, 1, generator=g, dtype=torch.float64)
    y = torch.sin(8 * X[:, 0]) + 0.05 * torch.randn(40, generator=g, dtype=torch.float64)
    # Start from a poor fixed setting (lengthscale 10 x too long) and fit it by MLE.
    gp = ExactGPR(X, y, hyperparameters="fixed", lengthscale=1.5, outputscale=1.0,
                  noise=0.5)

    def mll_value(model):
        model.train()
        mll = ExactMarginalLogLikelihood(model.likelihood, model)
        with torch.no_grad():
            value = float(mll(model(*model.train_inputs), model.train_targets))
        model.eval()
        return value

    before = mll_value(gp)
    fit_mle(gp)
    after = mll_value(gp)
    assert after > before + 0.5  # per-point MLL, i.e. > 20 nats in total
    assert 0.05 < float(gp.lengthscale) < 0.3  # sin(8x): one period is ~0.8
    assert float(gp.noise_variance) < 0.01


def test_fit_mle_rejects_other_models():
    with pytest.raises(InvalidInputError, match="Linear"):
        fit_mle(torch.nn.Linear(2, 1))


def test_fit_keeps_an_abnormally_ended_fit_that_beats_the_start():
    # inducing points on every training point, on one thread: L-BFGS-B's line search
    # ends ABNORMAL in every BoTorch attempt, yet the optimum it reached is good
    from tactgp.models import SGPR

    g = torch.linspace(0, 1, 6, dtype=torch.float64)
    X = torch.cartesian_prod(g, torch.linspace(0, 1, 5, dtype=torch.float64))
    y = 0.3 + 0.2 * torch.sin(3 * X[:, 0]) * torch.cos(2 * X[:, 1])
    with pytest.warns(RuntimeWarning, match="ended abnormally"):
        model = SGPR(X, y, num_inducing=30)
    Xt = X[:-1] + 0.05
    truth = 0.3 + 0.2 * torch.sin(3 * Xt[:, 0]) * torch.cos(2 * Xt[:, 1])
    assert float((model.posterior(Xt).mean.reshape(-1) - truth).abs().max()) < 1e-3
