"""Tests of tactgp.models.classification against scikit-learn's GaussianProcessClassifier."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessClassifier
from sklearn.gaussian_process.kernels import RBF, ConstantKernel
from sklearn.preprocessing import StandardScaler

from tactgp.errors import ConfigError, InvalidInputError
from tactgp.models import DirichletGPC, OneVsAllGPC


def tactile_like(seed, n_classes=5, n_train=9, n_test=40, d=15, sep=0.8):
    """Gaussian class clusters in d dims, features on scales 1e-2..1e2 (as the tactile
    descriptors: Activity in N^2 next to correlations in [-1, 1])."""
    rng = np.random.default_rng(seed)
    means = sep * rng.normal(size=(n_classes, d))
    scales = 10.0 ** rng.uniform(-2, 2, size=d)

    def draw(k):
        y = np.repeat(np.arange(n_classes), k)
        return (means[y] + rng.normal(size=(y.size, d))) * scales, y

    return draw(n_train), draw(n_test)


def sklearn_predict(X, y, Xt):
    scaler = StandardScaler().fit(X)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        clf = GaussianProcessClassifier(kernel=RBF(), multi_class="one_vs_rest")
        clf.fit(scaler.transform(X), y)
    return clf.predict(scaler.transform(Xt))


def sklearn_accuracy(X, y, Xt, yt):
    return float(np.mean(sklearn_predict(X, y, Xt) == yt))


def test_five_class_accuracy_not_worse_than_sklearn():
    # scikit-learn's per-problem accuracy hangs on where its L-BFGS-B evidence search
    # ends (seed 3: 0.745 from its default start, 0.885 as the best of 4 restarts), so
    # one problem's 200 test points cannot carry a fixed margin (seed 2's 0.79 against
    # 0.84 sat exactly on the former 0.05). The comparison is paired over the six
    # problems the OneVsAllGPC docstring quotes (1200 test points): of the points only
    # one classifier gets right, scikit-learn's excess over ours must stay within 2
    # standard deviations of a fair coin, (b - c) <= 2 sqrt(b + c) (one-sided McNemar,
    # 2.3 %). scikit-learn 1.9.1: b = 41, c = 59 (-1.8 sd); against its best of 4
    # restarts b = 38, c = 28 (+1.2 sd).
    only_sklearn = only_ours = 0
    for seed in range(6):
        (X, y), (Xt, yt) = tactile_like(seed)  # 45 samples x 15 features x 5 classes
        clf = OneVsAllGPC().fit(X, y)
        ours = clf.predict(Xt) == yt
        theirs = sklearn_predict(X, y, Xt) == yt
        assert ours.mean() > 0.6, (seed, ours.mean())  # chance is 0.2
        only_sklearn += int(np.sum(theirs & ~ours))
        only_ours += int(np.sum(ours & ~theirs))
        proba = clf.predict_proba(Xt)
        assert isinstance(proba, np.ndarray)
        assert proba.shape == (200, 5) and proba.dtype == np.float64
        np.testing.assert_allclose(proba.sum(-1), np.ones(200), rtol=0, atol=1e-12)
    assert only_sklearn - only_ours <= 2 * math.sqrt(only_sklearn + only_ours), (
        only_sklearn, only_ours)


def test_binary_accuracy_close_to_sklearn():
    (X, y), (Xt, yt) = tactile_like(4, n_classes=5, n_train=9, n_test=30)
    # Target (object 2) vs non-target (the rest), as in target search.
    yb, ytb = np.where(y == 2, "target", "non-target"), np.where(yt == 2, "target", "non-target")
    clf = OneVsAllGPC().fit(X, yb)
    assert list(clf.classes_) == ["non-target", "target"]
    acc = float(np.mean(clf.predict(Xt) == ytb))
    ref = sklearn_accuracy(X, yb, Xt, ytb)
    assert acc >= ref - 0.05, (acc, ref)
    assert acc > 0.8  # the majority guess scores 0.8
    # With two classes the binary GPs are mirror images, so normalising changes nothing.
    torch.testing.assert_close(clf.predict_proba_tensor(Xt)[:, 1], clf.positive_proba(Xt)[:, 1],
                               atol=1e-10, rtol=0)


def test_laplace_matches_sklearn_with_the_same_kernel():
    (X, y), (Xt, _) = tactile_like(5, n_classes=2, n_train=20, n_test=10, d=4)
    l, sf2 = 2.0, 3.0
    clf = OneVsAllGPC(hyperparameters="fixed", lengthscale=l, outputscale=sf2,
                      prior_mean="zero").fit(X, y)
    scaler = StandardScaler().fit(X)
    ref = GaussianProcessClassifier(
        kernel=ConstantKernel(sf2, "fixed") * RBF(l, "fixed"), optimizer=None
    ).fit(scaler.transform(X), y)
    # Same Laplace approximation (R&W Alg. 3.1), hence the same log marginal likelihood.
    assert float(clf.log_marginal_likelihood_[1]) == pytest.approx(
        ref.log_marginal_likelihood_value_, abs=1e-6
    )
    # sklearn integrates the predictive with an erf mixture; MacKay's probit approximation
    # agrees to about a percent.
    np.testing.assert_allclose(clf.positive_proba(Xt)[:, 1].numpy(),
                               ref.predict_proba(scaler.transform(Xt))[:, 1], atol=0.02)


def test_class_share_prior_mean_laplace_matches_scipy():
    """The mode and Laplace evidence with the prior mean m, against a direct numerical
    maximisation of Psi(f) = -(f - m)^T K^-1 (f - m) / 2 + sum log sigmoid(t f)."""
    from scipy.optimize import minimize

    (X, y), _ = tactile_like(7, n_classes=5, n_train=4, n_test=1, d=3)
    yb = np.where(y == 1, 1, 0)  # one class of five: share 0.2
    l, sf2 = 1.5, 4.0
    clf = OneVsAllGPC(hyperparameters="fixed", lengthscale=l, outputscale=sf2,
                      prior_mean="class_share").fit(X, yb)
    m = np.log(0.2 / 0.8) * np.sqrt(1 + np.pi * sf2 / 8)
    np.testing.assert_allclose(clf.prior_mean_.numpy(), [-m, m], rtol=1e-12)
    Z = StandardScaler().fit_transform(X)
    D = ((Z[:, None] - Z[None]) ** 2).sum(-1)
    K = sf2 * np.exp(-0.5 * D / l**2)
    Kinv = np.linalg.inv(K + 1e-12 * np.eye(len(K)))
    t = np.where(yb == 1, 1.0, -1.0)

    def neg_psi(f):
        r = f - m
        return 0.5 * r @ Kinv @ r + np.logaddexp(0, -t * f).sum()

    def grad(f):
        return Kinv @ (f - m) - t / (1 + np.exp(t * f))

    f_hat = minimize(neg_psi, np.full(len(t), m), jac=grad, method="BFGS",
                     options={"gtol": 1e-10}).x
    pi = 1 / (1 + np.exp(-f_hat))
    sW = np.sqrt(pi * (1 - pi))
    lml = -neg_psi(f_hat) - 0.5 * np.linalg.slogdet(np.eye(len(t)) + sW[:, None] * K * sW)[1]
    assert float(clf.log_marginal_likelihood_[1]) == pytest.approx(lml, abs=1e-6)


def test_class_share_prior_mean_falls_back_to_the_shares_far_from_data():
    (X, y), _ = tactile_like(8, n_classes=5, n_train=6)
    yb = np.where(y == 3, "target", "non-target")  # shares 0.8 / 0.2
    far = torch.full((2, X.shape[1]), 1e6, dtype=torch.float64)
    shared = OneVsAllGPC(prior_mean="class_share").fit(X, yb)
    torch.testing.assert_close(shared.positive_proba(far),
                               torch.tensor([[0.8, 0.2]] * 2, dtype=torch.float64),
                               atol=1e-9, rtol=0)
    torch.testing.assert_close(shared.predict_proba_tensor(far)[:, 1],
                               torch.full((2,), 0.2, dtype=torch.float64), atol=1e-9, rtol=0)
    zero = OneVsAllGPC(prior_mean="zero").fit(X, yb)
    torch.testing.assert_close(zero.predict_proba_tensor(far)[:, 1],
                               torch.full((2,), 0.5, dtype=torch.float64), atol=1e-9, rtol=0)
    # balanced classes: logit(1/2) = 0, the two means agree
    ybal = np.arange(len(y)) % 2
    torch.testing.assert_close(OneVsAllGPC(prior_mean="class_share").fit(X, ybal)
                               .predict_proba_tensor(X),
                               OneVsAllGPC().fit(X, ybal).predict_proba_tensor(X))
    with pytest.raises(ConfigError, match="unknown prior_mean 'share'"):
        OneVsAllGPC(prior_mean="share").fit(X, yb)


def test_fixed_warm_start_reproduces_mle_fit():
    (X, y), (Xt, _) = tactile_like(6)
    mle = OneVsAllGPC().fit(X, y)
    # Grid choice per class: values from the documented grid.
    assert set(mle.outputscale_.tolist()) <= {1.0, 8.0, 64.0}
    warm = OneVsAllGPC(hyperparameters="fixed", lengthscale=mle.lengthscale_.tolist(),
                       outputscale=mle.outputscale_.tolist()).fit(X, y)
    # Equal up to the Newton tolerance (the batched mle run may take an extra step).
    torch.testing.assert_close(warm.predict_proba_tensor(Xt), mle.predict_proba_tensor(Xt),
                               atol=1e-8, rtol=0)


def test_two_scale_kernel_matches_sklearn():
    """The fine component is a second RBF added to the kernel: the same Laplace evidence
    and outputs as scikit-learn's GPC with the kernel sf2 RBF(l) + sg2 RBF(lg)."""
    (X, y), (Xt, _) = tactile_like(7, n_classes=2, n_train=20, n_test=10, d=2)
    l, sf2, lg, sg2 = 1.5, 2.0, 0.3, 1.0
    clf = OneVsAllGPC(hyperparameters="fixed", lengthscale=l, outputscale=sf2,
                      fine_lengthscale=lg, fine_outputscale=sg2).fit(X, y)
    scaler = StandardScaler().fit(X)
    kernel = (ConstantKernel(sf2, "fixed") * RBF(l, "fixed")
              + ConstantKernel(sg2, "fixed") * RBF(lg, "fixed"))
    ref = GaussianProcessClassifier(kernel=kernel, optimizer=None).fit(
        scaler.transform(X), y)
    assert float(clf.log_marginal_likelihood_[1]) == pytest.approx(
        ref.log_marginal_likelihood_value_, abs=1e-6)
    np.testing.assert_allclose(clf.positive_proba(Xt)[:, 1].numpy(),
                               ref.predict_proba(scaler.transform(Xt))[:, 1], atol=0.02)


def quantised_1d(repeats):
    """A 1-D feature as the CoM search's eta: each of 4 classes takes 3 exact values, and
    the classes' values interleave 5e-5 apart inside blocks 0.05 apart (spread 0.1)."""
    values = np.array([[0.3 + 0.05 * j + 5e-5 * c for j in range(3)] for c in range(4)])
    X = np.repeat(values.reshape(-1), repeats)[:, None]
    y = np.repeat(np.repeat(np.arange(4), 3), repeats)
    return X, y


def test_fine_component_resolves_repeated_values_and_is_left_out_elsewhere():
    X, y = quantised_1d(3)
    Xt, yt = quantised_1d(1)
    fine = OneVsAllGPC().fit(X, y)
    single = OneVsAllGPC(fine_outputscales=(0.0,)).fit(X, y)
    # The evidence picks the fine component for every class, which then tells the
    # interleaved values apart; the broad RBF alone cannot (its smallest lengthscale is
    # 0.011 standardised units, the classes lie 0.0012 apart: it gets the blocks' end
    # classes and mixes the middle ones).
    assert bool((fine.fine_outputscale_ > 0).all())
    assert float(np.mean(fine.predict(Xt) == yt)) == 1.0
    assert float(np.mean(single.predict(Xt) == yt)) < 0.7
    assert bool((fine.log_marginal_likelihood_ > single.log_marginal_likelihood_).all())
    # Continuous, well-separated clusters: no repeated values, the fine component only
    # costs evidence and is left out (the fit equals the single RBF's).
    (Xc, yc), (Xct, _) = tactile_like(3, d=1, sep=3.0)
    both = OneVsAllGPC().fit(Xc, yc)
    assert both.fine_outputscale_.tolist() == [0.0] * 5
    torch.testing.assert_close(
        both.predict_proba_tensor(Xct),
        OneVsAllGPC(fine_outputscales=(0.0,)).fit(Xc, yc).predict_proba_tensor(Xct))


def test_warm_start_params_keep_the_fine_component():
    X, y = quantised_1d(2)
    mle = OneVsAllGPC().fit(X, y)
    params = mle.warm_start_params()
    assert params["hyperparameters"] == "fixed"
    assert params["fine_outputscale"] == mle.fine_outputscale_.tolist()
    warm = OneVsAllGPC().set_params(**params).fit(X, y)
    torch.testing.assert_close(warm.predict_proba_tensor(X), mle.predict_proba_tensor(X),
                               atol=1e-8, rtol=0)


def test_string_labels_and_standardisation_stored():
    (X, y), (Xt, _) = tactile_like(7, n_classes=3)
    names = np.array(["sponge", "can", "box"])[y]
    clf = OneVsAllGPC().fit(X, names)
    assert list(clf.classes_) == ["box", "can", "sponge"]
    assert set(clf.predict(Xt)) <= {"box", "can", "sponge"}
    torch.testing.assert_close(clf.feature_mean_, torch.as_tensor(X.mean(0)))
    # Rescaling a feature changes nothing: the classifier standardises inside fit.
    X2, Xt2 = X.copy(), Xt.copy()
    X2[:, 0] *= 1e4
    Xt2[:, 0] *= 1e4
    clf2 = OneVsAllGPC().fit(X2, names)
    torch.testing.assert_close(clf2.predict_proba_tensor(Xt2), clf.predict_proba_tensor(Xt),
                               atol=1e-8, rtol=0)


def test_dirichlet_classifier():
    (X, y), (Xt, yt) = tactile_like(0)
    clf = DirichletGPC().fit(X, y)
    proba = clf.predict_proba_tensor(Xt)
    assert proba.shape == (200, 5)
    torch.testing.assert_close(proba.sum(-1), torch.ones(200, dtype=torch.float64))
    torch.testing.assert_close(clf.predict_proba_tensor(Xt), proba)  # seeded sampling
    acc = float(np.mean(clf.predict(Xt) == yt))
    ova = float(np.mean(OneVsAllGPC().fit(X, y).predict(Xt) == yt))
    assert acc >= ova - 0.1 and acc > 0.6
    moment = DirichletGPC(probabilities="moment").fit(X, y)
    agree = np.mean(moment.predict(Xt) == clf.predict(Xt))
    assert agree > 0.9


# ------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("cls", [OneVsAllGPC, DirichletGPC])
def test_single_class_named(cls):
    with pytest.raises(InvalidInputError, match=r"only \['can'\]"):
        cls().fit(np.random.default_rng(0).normal(size=(4, 3)), ["can"] * 4)


@pytest.mark.parametrize("cls", [OneVsAllGPC, DirichletGPC])
def test_nan_inf_and_mismatch_named(cls):
    X = np.random.default_rng(0).normal(size=(6, 3))
    y = np.array([0, 1, 0, 1, 0, 1])
    Xb = X.copy()
    Xb[2, 1] = np.inf
    with pytest.raises(InvalidInputError, match=r"X\[2, 1\] = inf"):
        cls().fit(Xb, y)
    with pytest.raises(InvalidInputError, match=r"y\[3\] = nan"):
        cls().fit(X, [0.0, 1.0, 0.0, np.nan, 0.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"X has 6.*y has 5"):
        cls().fit(X, y[:5])
    with pytest.raises(InvalidInputError, match="not fitted"):
        cls().predict_proba(X)
    clf = cls().fit(X, y)
    with pytest.raises(InvalidInputError, match=r"X has 4 features, but \w+ is expecting 3"):
        clf.predict_proba(np.zeros((2, 4)))


def test_unknown_options_named():
    # The constructors store their arguments as given (scikit-learn's rule); fit checks.
    X, y = np.random.default_rng(0).normal(size=(6, 2)), [0, 1, 2, 0, 1, 2]
    with pytest.raises(ConfigError, match=r"'cv'.*mle, fixed"):
        OneVsAllGPC(hyperparameters="cv").fit(X, y)
    with pytest.raises(ConfigError, match="needs outputscale"):
        OneVsAllGPC(hyperparameters="fixed", lengthscale=1.0).fit(X, y)
    with pytest.raises(ConfigError, match=r"'mean'.*sample, moment"):
        DirichletGPC(probabilities="mean").fit(X, y)
    with pytest.raises(ConfigError, match=r"max_newton_iter must be an integer >= 1, got 0"):
        OneVsAllGPC(max_newton_iter=0).fit(X, y)
    with pytest.raises(ConfigError, match=r"lengthscale_factors .* got \(1\.0, -2\.0\)"):
        OneVsAllGPC(lengthscale_factors=(1.0, -2.0)).fit(X, y)
    with pytest.raises(ConfigError, match=r"alpha_epsilon must be in \(0, 1\), got 1\.5"):
        DirichletGPC(alpha_epsilon=1.5).fit(X, y)
    with pytest.raises(ConfigError, match=r"num_samples must be an integer >= 1, got 2\.5"):
        DirichletGPC(num_samples=2.5).fit(X, y)
    with pytest.raises(ConfigError, match=r"fine_outputscales must be .*non-negative.*"
                                          r"got \(0\.0, -1\.0\)"):
        OneVsAllGPC(fine_outputscales=(0.0, -1.0)).fit(X, y)
    with pytest.raises(ConfigError, match=r"fine_lengthscale must be a positive number, got 0"):
        OneVsAllGPC(fine_lengthscale=0).fit(X, y)
    with pytest.raises(InvalidInputError, match=r"fine_outputscale must be .*got -2"):
        OneVsAllGPC(hyperparameters="fixed", lengthscale=1.0, outputscale=1.0,
                    fine_outputscale=-2).fit(X, y)
    with pytest.raises(InvalidInputError, match="3 positive numbers"):
        OneVsAllGPC(hyperparameters="fixed", lengthscale=[1.0, 2.0], outputscale=1.0).fit(X, y)
