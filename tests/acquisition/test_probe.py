"""Tests of tactgp.acquisition.probe against numpy GP algebra and brute force."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
from botorch.acquisition.active_learning import qNegIntegratedPosteriorVariance
from botorch.models import SingleTaskGP
from botorch.models.transforms.input import Normalize
from botorch.optim import optimize_acqf_discrete
from gpytorch.kernels import RBFKernel, ScaleKernel

from tactgp.acquisition.base import select_discrete
from tactgp.acquisition.probe import (
    IntegratedVarianceReduction,
    MaxPosteriorVariance,
    RandomProbe,
    UniformRaster,
    joint_posterior_covariance,
    latent_posterior_variance,
    observation_noise_variance,
)
from tactgp.errors import InvalidInputError
from tactgp.models import ExactGPR, IncrementalGPR

SF2, LENGTH, SN2 = 0.04, 0.12, 1e-3  # outputscale (m^2), lengthscale (m), noise (m^2)


def make_gp(train_x: torch.Tensor, standardize: bool = False) -> SingleTaskGP:
    y = torch.sin(6 * train_x[:, :1]) * 0.1 + train_x[:, 1:] ** 2
    model = SingleTaskGP(
        train_x, y, covar_module=ScaleKernel(RBFKernel()),
        **({} if standardize else {"outcome_transform": None}),
    )
    model.covar_module.outputscale = SF2
    model.covar_module.base_kernel.lengthscale = LENGTH
    model.likelihood.noise = SN2
    return model.eval()


def T2(row: list[float]) -> torch.Tensor:
    return torch.tensor(row, dtype=torch.float64)


def grid(n1: int, n2: int) -> torch.Tensor:
    a = torch.linspace(0.02, 0.3, n1, dtype=torch.float64)
    b = torch.linspace(0.015, 0.06, n2, dtype=torch.float64)
    return torch.cartesian_prod(a, b)


def hyperparameters(model: SingleTaskGP) -> tuple[float, float, float]:
    """(sf^2, l, sn^2) as the model holds them (the constraints' transforms round them)."""
    return (
        model.covar_module.outputscale.item(),
        model.covar_module.base_kernel.lengthscale.item(),
        model.likelihood.noise.item(),
    )


def np_variance(
    train: np.ndarray, test: np.ndarray, hyper: tuple[float, float, float]
) -> np.ndarray:
    """v(p) = k(p, p) - k*^T (K + sn^2 I)^-1 k*, RBF kernel, in numpy."""
    sf2, length, sn2 = hyper

    def rbf(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
        return sf2 * np.exp(-d2 / (2 * length**2))

    K = rbf(train, train) + sn2 * np.eye(len(train))
    ks = rbf(train, test)
    return sf2 - np.einsum("ij,ij->j", ks, np.linalg.solve(K, ks))


@pytest.fixture
def data():
    gen = torch.Generator().manual_seed(0)
    train_x = torch.rand(7, 2, generator=gen, dtype=torch.float64) * torch.tensor(
        [0.3, 0.06], dtype=torch.float64
    )
    return train_x, grid(5, 4)


def test_max_posterior_variance_equals_numpy(data):
    train_x, cand = data
    model = make_gp(train_x)
    acqf = MaxPosteriorVariance(model, cand)
    expected = np_variance(train_x.numpy(), cand.numpy(), hyperparameters(model))
    got = acqf(cand.unsqueeze(-2))
    assert got.dtype == torch.float64 and got.shape == (20,)
    np.testing.assert_allclose(got.detach().numpy(), expected, rtol=0, atol=1e-12)
    assert select_discrete(acqf, cand) == int(np.argmax(expected))


@pytest.mark.parametrize("standardize", [False, True])
def test_integrated_variance_reduction_equals_brute_force(data, standardize):
    train_x, cand = data
    model = make_gp(train_x, standardize=standardize)
    # the posterior is in the data's units; with Standardize, the likelihood's noise and
    # the kernel live in standardised units and scale by std^2
    scale = float(model.outcome_transform.stdvs) ** 2 if standardize else 1.0
    tr, c = train_x.numpy(), cand.numpy()
    hyper = hyperparameters(model)
    before = np_variance(tr, c, hyper).sum()
    brute = np.array([
        before - np_variance(np.vstack([tr, c[i : i + 1]]), c, hyper).sum()
        for i in range(len(c))
    ]) * scale
    acqf = IntegratedVarianceReduction(model, cand)
    assert float(acqf.noise_variance) == pytest.approx(hyper[2] * scale, rel=1e-12)
    got = acqf(cand.unsqueeze(-2)).detach().numpy()
    np.testing.assert_allclose(got, brute, rtol=0, atol=1e-8 * scale)
    # the same ranking: no two reductions are within 1e-8 of each other here
    assert np.diff(np.sort(brute)).min() > 1e-8 * scale
    np.testing.assert_array_equal(np.argsort(-got), np.argsort(-brute))
    probed = [int(i) for i in np.argsort(-brute)[:3]]
    assert select_discrete(acqf, cand, exclude=probed) == int(np.argsort(-brute)[3])


@pytest.mark.parametrize("use_model_posterior", [False, True])
def test_integrated_variance_reduction_off_grid_rows(data, use_model_posterior):
    """Rows of X that are not candidates: the same brute force, in a mixed batch."""
    train_x, cand = data
    model = make_gp(train_x)
    X = torch.stack([cand[3], T2([0.111, 0.022]), cand[7], T2([0.25, 0.05])]).unsqueeze(-2)
    tr, c, hyper = train_x.numpy(), cand.numpy(), hyperparameters(model)
    before = np_variance(tr, c, hyper).sum()
    brute = [before - np_variance(np.vstack([tr, x.numpy()]), c, hyper).sum() for x in X]
    acqf = IntegratedVarianceReduction(model, cand, use_model_posterior=use_model_posterior)
    np.testing.assert_allclose(acqf(X).detach().numpy(), brute, rtol=0, atol=1e-8)
    on_grid = acqf(cand.unsqueeze(-2))[[3, 7]].detach().numpy()
    np.testing.assert_allclose(on_grid, brute[::2], rtol=0, atol=1e-8)


class ScaledInputGP(SingleTaskGP):
    """Like tactgp's ExactGPR: scales its inputs inside ``forward``."""

    def forward(self, x: torch.Tensor):
        return super().forward((x - 0.1) / 0.2)


@pytest.mark.parametrize("variant", ["raw", "standardize", "normalize", "scaled_forward"])
def test_direct_covariance_equals_model_posterior(data, variant):
    train_x, cand = data
    y = train_x[:, :1] ** 2
    if variant == "raw":
        model = make_gp(train_x)
    elif variant == "standardize":
        model = make_gp(train_x, standardize=True)
    elif variant == "normalize":
        model = SingleTaskGP(
            train_x, y, input_transform=Normalize(d=2), covar_module=ScaleKernel(RBFKernel())
        )
    else:
        model = ScaledInputGP(train_x, y, covar_module=ScaleKernel(RBFKernel()))
    model.covar_module.base_kernel.lengthscale = 0.3
    Z = torch.cat([cand, train_x[:2] + 0.01])
    direct = joint_posterior_covariance(model, Z)
    generic = joint_posterior_covariance(model, Z, use_model_posterior=True)
    torch.testing.assert_close(direct, generic, rtol=0, atol=1e-12 * generic.detach().max().item())


def _variance_models(train_x, y):
    """The exact GPs the exploration loop uses, and BoTorch's, on one data set."""
    bounds = torch.tensor([[0.0, 0.0], [0.3, 0.075]], dtype=torch.float64)
    fixed = ExactGPR(train_x, y, hyperparameters="fixed", lengthscale=0.3, outputscale=SF2,
                     noise=SN2, input_bounds=bounds)
    return {
        "raw": make_gp(train_x), "standardize": make_gp(train_x, standardize=True),
        "scaled_forward": ScaledInputGP(train_x, y.unsqueeze(-1),
                                        covar_module=ScaleKernel(RBFKernel())),
        "exactgpr_mle": ExactGPR(train_x, y), "exactgpr_fixed": fixed,
    }


def _solve_tolerance(model, train_x) -> float:
    """Relative tolerance between two float64 routes to k** - k*' (K + sn2 I)^-1 k*: about
    machine epsilon times the condition number of K + sn2 I, and at least 1e-12. The MLE
    fit's noise (5e-10 against a signal variance of 3e-3) gives a condition of 2e5: the
    two routes then differ by 1.2e-12 of the largest variance on an AMD EPYC, beyond a
    flat 1e-12 (a formula error would differ by the variance itself)."""
    with torch.no_grad():
        K = model.forward(train_x).covariance_matrix
        K = K + model.likelihood.noise.reshape(()) * torch.eye(K.shape[-1], dtype=K.dtype)
        cond = float(torch.linalg.cond(K))
    return max(1e-12, float(torch.finfo(torch.float64).eps) * cond)


@pytest.mark.parametrize(
    "variant", ["raw", "standardize", "scaled_forward", "exactgpr_mle", "exactgpr_fixed"])
def test_latent_variance_equals_model_posterior(data, variant):
    train_x, cand = data
    y = torch.sin(6 * train_x[:, 0]) * 0.1 + train_x[:, 1] ** 2
    model = _variance_models(train_x, y)[variant]
    Z = torch.cat([cand, train_x[:2]])  # off-grid rows and training points
    direct = latent_posterior_variance(model, Z)
    with torch.no_grad():
        joint = model.posterior(Z).variance.reshape(-1)  # one q-batch: joint posterior
        single = model.posterior(Z.unsqueeze(-2)).variance.reshape(-1)  # b x 1 x d
    assert direct.shape == (Z.shape[0],) and direct.dtype == torch.float64
    atol = _solve_tolerance(model, train_x) * float(joint.max())
    torch.testing.assert_close(direct, joint, rtol=0, atol=atol)
    torch.testing.assert_close(direct, single, rtol=0, atol=atol)
    acqf = MaxPosteriorVariance(model, cand)
    torch.testing.assert_close(acqf(cand.unsqueeze(-2)), single[: cand.shape[0]], rtol=0,
                               atol=atol)


def test_latent_variance_of_other_models_is_their_posterior(data):
    train_x, cand = data
    y = torch.sin(6 * train_x[:, 0]) * 0.1
    inc = IncrementalGPR(train_x, y, lengthscale=0.1, outputscale=SF2, noise=SN2,
                         candidates=cand)
    torch.testing.assert_close(latent_posterior_variance(inc, cand), inc.candidate_variance(),
                               rtol=0, atol=1e-14)


def test_latent_variance_has_gpytorchs_floor(data):
    """Variances below GPyTorch's min_variance (1e-10 in float64) come back as 1e-10, with
    its warning, as model.posterior(Z).variance does: a noise of 1e-14 m^2 puts the
    latent variance at the training points near 1e-14."""
    from linear_operator.utils.warnings import NumericalWarning

    train_x, _ = data
    y = train_x[:, 0] * 0.1
    gp = ExactGPR(train_x, y, hyperparameters="fixed", lengthscale=0.05, outputscale=SF2,
                  noise=1e-14)
    with pytest.warns(NumericalWarning, match="Rounding negative variances"):
        direct = latent_posterior_variance(gp, train_x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        ref = gp.posterior(train_x).variance.reshape(-1).detach()
    assert float(direct.min()) == 1e-10 and bool((ref == 1e-10).any())
    torch.testing.assert_close(direct, ref, rtol=0, atol=1e-16)


def test_integrated_variance_reduction_matches_botorch(data):
    """IVR = m * (qNIPV(x) + mean_p v(p)): the same ordering as BoTorch's qNIPV."""
    train_x, cand = data
    model = make_gp(train_x)
    ivr = IntegratedVarianceReduction(model, cand)(cand.unsqueeze(-2))
    nipv = qNegIntegratedPosteriorVariance(model, mc_points=cand)(cand.unsqueeze(-2))
    mean_before = model.posterior(cand).variance.mean()
    np.testing.assert_allclose(
        ivr.detach().numpy(), (len(cand) * (nipv + mean_before)).detach().numpy(), atol=1e-8
    )
    assert int(ivr.argmax()) == int(nipv.argmax())


def test_same_choice_as_botorch_optimize_acqf_discrete(data):
    train_x, cand = data
    model = make_gp(train_x)
    for acqf in (MaxPosteriorVariance(model, cand), IntegratedVarianceReduction(model, cand),
                 RandomProbe(model, cand, seed=4), UniformRaster(model, cand)):
        best, _ = optimize_acqf_discrete(acqf, q=1, choices=cand)
        assert best.reshape(-1).tolist() == cand[select_discrete(acqf, cand)].tolist()


@pytest.mark.filterwarnings("ignore::botorch.exceptions.warnings.InputDataWarning")
def test_noise_variance_sources(data):
    train_x, cand = data
    model = make_gp(train_x)
    assert observation_noise_variance(model) == pytest.approx(SN2, rel=1e-6)
    assert observation_noise_variance(model, 0.5) == 0.5
    model.noise_variance = 0.25
    assert IntegratedVarianceReduction(model, cand).noise_variance == 0.25
    assert IntegratedVarianceReduction(model, cand, noise_variance=0.1).noise_variance == 0.1
    with pytest.raises(InvalidInputError, match="noise_variance"):
        observation_noise_variance(model, -1.0)
    fixed = SingleTaskGP(
        train_x, train_x[:, :1], train_Yvar=torch.full((7, 1), 1e-3, dtype=torch.float64),
        outcome_transform=None,
    )
    fixed.likelihood.noise = torch.linspace(1e-3, 2e-3, 7, dtype=torch.float64)
    with pytest.raises(InvalidInputError, match="pass noise_variance explicitly"):
        IntegratedVarianceReduction(fixed, cand)


def test_uniform_raster_order():
    # a 3 x 2 grid given out of order: columns x = 0.1, 0.2, 0.3; z = 0.015, 0.03
    cand = torch.tensor(
        [[0.3, 0.03], [0.1, 0.03], [0.2, 0.015], [0.1, 0.015], [0.3, 0.015], [0.2, 0.03]],
        dtype=torch.float64,
    )
    acqf = UniformRaster(None, cand)
    assert acqf(cand.unsqueeze(-2)).tolist() == [-5.0, -1.0, -2.0, -0.0, -4.0, -3.0]
    visited: list[int] = []
    for _ in range(6):
        visited.append(select_discrete(acqf, cand, exclude=visited))
    expected = [[0.1, 0.015], [0.1, 0.03], [0.2, 0.015], [0.2, 0.03], [0.3, 0.015], [0.3, 0.03]]
    assert cand[visited].tolist() == expected
    # already probed points (e.g. the initial grid) are skipped
    assert cand[select_discrete(acqf, cand, exclude=[3, 1])].tolist() == [0.2, 0.015]
    # columns survive rounding errors in the first coordinate
    noisy = cand.clone()
    noisy[1, 0] += 1e-12
    assert UniformRaster(None, noisy)(noisy.unsqueeze(-2)).tolist() == acqf(
        cand.unsqueeze(-2)
    ).tolist()


def test_random_probe_reproducible_and_covering():
    cand = grid(3, 2)

    def sequence(seed: int, start: list[int]) -> list[int]:
        picked = list(start)
        while len(picked) < len(cand):
            # rebuilt every step, as a loop built from a config factory does
            picked.append(select_discrete(RandomProbe(None, cand, seed=seed), cand, picked))
        return picked

    a = sequence(11, [0, 5])
    assert a == sequence(11, [0, 5])
    assert sorted(a) == list(range(6))
    assert a[:2] == [0, 5]
    assert len({tuple(sequence(s, [])) for s in range(20)}) > 10
    # the first pick is uniform over the unprobed points
    firsts = np.bincount([sequence(s, [0])[1] for s in range(500)], minlength=6)
    assert firsts[0] == 0
    assert all(60 <= c <= 140 for c in firsts[1:]), firsts


def test_bad_input(data):
    train_x, cand = data
    model = make_gp(train_x)
    bad = cand.clone()
    bad[3, 1] = float("inf")
    with pytest.raises(InvalidInputError, match=r"candidates\[3, 1\]"):
        MaxPosteriorVariance(model, bad)
    with pytest.raises(InvalidInputError, match="empty"):
        IntegratedVarianceReduction(model, torch.zeros(0, 2, dtype=torch.float64))
    with pytest.raises(InvalidInputError, match="duplicate"):
        RandomProbe(model, torch.cat([cand, cand[:1]]))
    with pytest.raises(InvalidInputError, match="dimensions"):
        UniformRaster(model, cand[:, 0])
    with pytest.raises(InvalidInputError, match="botorch Model"):
        MaxPosteriorVariance("gp", cand)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"b x 1 x 2"):
        MaxPosteriorVariance(model, cand)(cand.reshape(10, 2, 2))
