"""Calibrated likelihoods (tactgp/tasks/calibration.py) against hand computations and
maximum-likelihood references."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.optimize import minimize_scalar
from scipy.special import log_softmax

from tactgp.acquisition.action import update_belief
from tactgp.errors import ConfigError, InvalidInputError
from tactgp.models import OneVsAllGPC
from tactgp.tasks.calibration import (
    expected_calibration_error,
    fit_exponent,
    held_out_probabilities,
    reliability,
    tempered,
)
from tactgp.tasks.learn import class_probabilities
from tactgp.tasks.recognise import ObservationModel, discriminate


def test_reliability_and_ece_by_hand():
    conf = [0.95, 0.92, 0.91, 0.55, 0.52, 0.15]
    right = [True, True, False, True, False, False]
    rows = reliability(conf, right, bins=10)
    assert [(r["lo"], r["n"]) for r in rows] == [(0.1, 1), (0.5, 2), (0.9, 3)]
    top = rows[-1]
    assert top["confidence"] == pytest.approx((0.95 + 0.92 + 0.91) / 3)
    assert top["accuracy"] == pytest.approx(2 / 3)
    # ECE = sum_b n_b / n |acc_b - conf_b|
    ece = (1 / 6 * abs(0 - 0.15) + 2 / 6 * abs(0.5 - 0.535)
           + 3 / 6 * abs(2 / 3 - (0.95 + 0.92 + 0.91) / 3))
    assert expected_calibration_error(conf, right, bins=10) == pytest.approx(ece)
    # a confidence of exactly 1 falls in the last bin
    assert reliability([1.0], [True], bins=4)[0]["lo"] == 0.75


def test_reliability_refuses_bad_input():
    with pytest.raises(InvalidInputError, match="confidence"):
        reliability([1.2], [True])
    with pytest.raises(InvalidInputError, match="equal"):
        reliability([0.5, 0.6], [True])
    with pytest.raises(ConfigError, match="bins must be >= 1, got 0"):
        reliability([0.5], [True], bins=0)


def _ml_exponent(g: np.ndarray, y: np.ndarray, prior_scale: float | None) -> float:
    """Independent reference: scipy's bounded search on the explicit objective."""
    def obj(t):
        b = math.exp(t)
        v = -float(np.sum(log_softmax(b * g, axis=1)[np.arange(len(y)), y]))
        return v + (t * t / (2 * prior_scale**2) if prior_scale else 0.0)
    return math.exp(minimize_scalar(obj, bounds=(math.log(0.05), math.log(20.0)),
                                    method="bounded", options={"xatol": 1e-6}).x)


@pytest.mark.parametrize("beta_true", [0.4, 2.5])
def test_fit_exponent_recovers_the_temperature_that_made_the_labels(beta_true):
    rng = np.random.default_rng(0)
    n, c = 4000, 5
    logits = rng.normal(0, 1.5, (n, c))
    probs = np.exp(log_softmax(logits, axis=1))
    # labels drawn from the tempered model softmax(beta * log p)
    p_true = np.exp(log_softmax(beta_true * np.log(probs), axis=1))
    y = np.array([rng.choice(c, p=p) for p in p_true])
    beta = fit_exponent(torch.as_tensor(probs), torch.as_tensor(y), None, prior_scale=None)
    assert beta == pytest.approx(beta_true, rel=0.08)
    assert beta == pytest.approx(_ml_exponent(np.log(probs), y, None), rel=1e-3)


def test_fit_exponent_with_prior_and_correction_matches_reference():
    rng = np.random.default_rng(1)
    probs = np.exp(log_softmax(rng.normal(0, 1, (12, 3)), axis=1))
    prior = np.array([0.5, 0.3, 0.2])
    g = np.log(probs) - np.log(prior)
    y = g.argmax(axis=1)  # few samples, all right: the likelihood alone runs off
    free = fit_exponent(torch.as_tensor(probs), torch.as_tensor(y), torch.as_tensor(prior),
                        prior_scale=None)
    held = fit_exponent(torch.as_tensor(probs), torch.as_tensor(y), torch.as_tensor(prior))
    assert free == pytest.approx(20.0, rel=1e-3)  # the bound
    assert held == pytest.approx(_ml_exponent(g, y, 1.0), rel=1e-3)
    assert 1.0 < held < 10.0
    assert fit_exponent(torch.zeros(0, 3), torch.zeros(0, dtype=torch.long), None) == 1.0


def test_tempered_likelihoods():
    p = torch.tensor([0.6, 0.3, 0.1], dtype=torch.float64)
    q = torch.tensor([0.5, 0.25, 0.25], dtype=torch.float64)
    assert torch.allclose(tempered(p, 1.0, None), p)
    assert torch.allclose(tempered(p, 1.0, q), p)
    two = p**2 / (p**2).sum()
    assert torch.allclose(tempered(p, 2.0, None), two)
    # corrected: the likelihood ratio to p_train is (p / q)^beta
    b = torch.full((3,), 1 / 3, dtype=torch.float64)
    ratio = (p / q) ** 3
    assert torch.allclose(update_belief(b, tempered(p, 3.0, q), q), ratio / ratio.sum())
    # an output equal to p_train says nothing, whatever beta
    assert torch.allclose(update_belief(b, tempered(q, 7.0, q), q), b)


def _toy(seed: int, per_class: int = 4):
    rng = np.random.default_rng(seed)
    centres = np.array([0.0, 1.0, 2.2])
    X = np.concatenate([c + 0.08 * rng.standard_normal(per_class) for c in centres])
    y = np.repeat(np.arange(3), per_class)
    return X[:, None], y


def test_held_out_probabilities_are_leave_one_out_refits():
    X, y = _toy(0)
    X, y = X[:-3], y[:-3]  # classes 0 and 1 with 4 samples each, class 2 with 1
    clf = OneVsAllGPC().fit(X, y)
    probs, labels = held_out_probabilities(clf, X, y, 3)
    keep = list(range(8))  # class 2's one sample is never left out
    assert labels.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    i = keep[2]
    ref = OneVsAllGPC(hyperparameters="fixed", lengthscale=clf.lengthscale_.tolist(),
                      outputscale=clf.outputscale_.tolist())
    ref.fit(np.delete(X, i, 0), np.delete(y, i))
    expect = class_probabilities(ref, torch.as_tensor(X[i:i + 1]))[0]
    assert torch.allclose(probs[2], expect, atol=1e-12)


def test_calibrated_discrimination_stops_sooner_on_a_separable_property():
    X, y = _toy(2)
    feats, labs = {"stiffness": X}, {"stiffness": y}
    node = {"_target_": "tactgp.models.OneVsAllGPC", "_partial_": True}
    raw = ObservationModel.fit(node, feats, labs)
    cal = ObservationModel.fit(node, feats, labs, calibration="temperature")
    assert raw.exponent(0, True) == 1.0 and cal.exponent(0, True) > 1.5
    rng = np.random.default_rng(5)
    steps = {}
    for name, model in (("raw", raw), ("cal", cal)):
        out = [discriminate(lambda o, p: np.array([[0.0, 1.0, 2.2][o]
                                                   + 0.08 * rng.standard_normal()]),
                            o, model, {"_target_": "tactgp.acquisition.RandomAction",
                                       "_partial_": True, "seed": 0})
               for o in range(3) for _ in range(3)]
        assert all(r.decision == o for r, o in zip(out, np.repeat(range(3), 3)))
        steps[name] = np.mean([r.steps for r in out])
    assert steps["cal"] < steps["raw"]


def test_tempering_caps_the_exponent_at_one():
    # The chain's case: every sample of an object repeats one value (one pose), held-out
    # predictions are all right and the temperature fit sharpens; tempering must not.
    X = np.array([0.549, 0.951, 0.747, 0.992, 0.755, 0.549, 0.549, 0.992, 0.951, 0.747])
    y = np.array([0, 1, 2, 3, 4, 0, 0, 3, 1, 2])
    node = {"_target_": "tactgp.models.OneVsAllGPC", "_partial_": True}
    feats, labs = {"com": X[:, None]}, {"com": y}
    sharp = ObservationModel.fit(node, feats, labs, calibration="temperature")
    capped = ObservationModel.fit(node, feats, labs, calibration="tempering")
    assert sharp.exponent(0, True) > 2.0
    assert capped.exponent(0, True) == pytest.approx(1.0, abs=1e-3)
    # ... and where the fit tempers (over-confident held-out outputs) the two agree
    probs = torch.tensor([[0.9, 0.1], [0.9, 0.1], [0.2, 0.8], [0.8, 0.2]], dtype=torch.float64)
    labels = torch.tensor([0, 1, 1, 0])
    assert fit_exponent(probs, labels, None) < 1.0
    assert fit_exponent(probs, labels, None, bounds=(0.05, 1.0)) == pytest.approx(
        fit_exponent(probs, labels, None), rel=1e-3)
    # the capped likelihood at the moved object's eta: no class above 0.9 from one CoM
    lik = capped.likelihood_probs(0, np.array([0.608]), True)
    assert float(lik.max()) < 0.9 < float(sharp.likelihood_probs(0, np.array([0.608]),
                                                                   True).max())


def test_bad_calibration_is_refused_by_name():
    X, y = _toy(3)
    node = {"_target_": "tactgp.models.OneVsAllGPC", "_partial_": True}
    with pytest.raises(ConfigError, match="calibration must be one of none, temperature, "
                                          "tempering, pool, got 'platt'"):
        ObservationModel.fit(node, {"stiffness": X}, {"stiffness": y}, calibration="platt")


def test_mean_one_step_nll_by_hand():
    from tactgp.tasks.calibration import mean_one_step_nll

    probs = torch.tensor([[0.7, 0.2, 0.1], [0.3, 0.3, 0.4]], dtype=torch.float64)
    labels = torch.tensor([0, 1])
    prior = torch.tensor([0.5, 0.25, 0.25], dtype=torch.float64)
    beta = 2.5
    ref = -np.mean([log_softmax(beta * np.log(probs[i].numpy() / prior.numpy()))[int(y)]
                    for i, y in enumerate(labels)])
    assert mean_one_step_nll(probs, labels, prior, beta) == pytest.approx(ref, rel=1e-12)
    assert mean_one_step_nll(probs, labels, None, 0.0) == pytest.approx(math.log(3))
