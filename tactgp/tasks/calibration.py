r"""Calibrated likelihoods for the recognition loops, and the measures of calibration.

Why: the one-vs-all classifier's class probabilities are the binary outputs divided by
their sum (the paper's normalisation, docs/method.md section 3). On the E3 training pool
they were far less confident than they were right (1-D stiffness, 3 samples per object:
every held-out sample right, mean top probability 0.55), so the recognition loops' belief
rose slowly and the 7-action limit decided, on a small margin, where one more confident
property would have settled it. The reverse, outputs more confident than right, would
let a belief pass 0.9 on a wrong object. Neither is what a stop at ``MAP > 0.9`` means.

What: one exponent ``beta_k`` per property (a temperature ``1 / beta_k``), fitted on
held-out predictions of the classifier's own training samples, tempers the likelihood
of Bayes' rule:

- corrected update (``p(z | o) ∝ p(o | z) / p_train(o)``): ``L(o) = (p(o | z) /
  p_train(o))^beta``. Where a class-share-mean classifier knows nothing (``p = p_train``)
  the likelihood stays flat, whatever ``beta``.
- the paper's update: ``L(o) = p(o | z)^beta``.

``beta_k`` minimises the negative log probability of the true object in the one-step
belief from a uniform prior, ``softmax_o(beta log L_i(o))``, summed over the held-out
predictions ``i`` (the leave-one-out refits of the classifier on its training set,
hyperparameters fixed at the full fit's, every class kept: a sample is left out only
where its class has another), plus ``(log beta)^2 / (2 s^2)``, a log-normal prior on
``beta`` around 1 (``s`` = :data:`EXPONENT_PRIOR_SCALE`). The prior matters where the
held-out samples are few and all right: the likelihood alone then grows without bound
with ``beta``, and one observation would decide (it did, wrongly, on a CoM feature
from 2-3 samples per object). The objective is convex in ``log beta``; ``beta`` is
bounded to :data:`EXPONENT_BOUNDS`. Temperature scaling is Guo et al.'s ("On calibration of
modern neural networks", ICML 2017) one-parameter recalibration, here on the
likelihood of a Bayes filter.

``tempering`` caps ``beta`` at 1 (:data:`TEMPERING_MAX`, why there).

Measures: :func:`reliability` (a reliability diagram's bins: mean confidence and
accuracy per confidence bin) and :func:`expected_calibration_error` (ECE: the
sample-weighted mean |accuracy - confidence| over those bins; Guo et al. Eq. 3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from tactgp.errors import ConfigError, InvalidInputError
from tactgp.tasks.learn import class_probabilities

#: Calibration methods of the recognition's observation model: ``temperature`` (the
#: exponent fitted within :data:`EXPONENT_BOUNDS`), ``tempering`` (the same fit capped at
#: 1: the likelihood is made less confident, never more; :data:`TEMPERING_MAX`) and
#: ``pool`` (exponents given, fitted across poses on E3's pool:
#: :mod:`tactgp.tasks.pool_calibration`; the chain's).
CALIBRATIONS = ("none", "temperature", "tempering", "pool")
#: Those fitted on the classifier's own held-out training samples (E4 and E5 offer these).
HELD_OUT_CALIBRATIONS = ("none", "temperature", "tempering")

#: The cap of ``tempering``. Why: held-out predictions measure how well a classifier
#: predicts samples like its own training samples. Where every training sample of an
#: object comes from one pose (the chain learns each object where it lies, and the
#: simulated robot repeats a CoM search to the same eta, 0.549 three times), they measure
#: repeatability within a pose, not the spread between layouts that recognition meets
#: (the same object gave 0.608 after it was moved). The fit then sharpens (beta 6.6 on
#: that CoM feature), and one CoM observation decided wrongly above 0.9 (the demo, 5 of
#: 13 wrong decisions on tuning seeds 110-121). Capped at 1, only the evidence that the
#: classifier is over-confident is used.
TEMPERING_MAX = 1.0

#: The range of the fitted exponent: below 0.05 a property would be ignored, above 20 one
#: observation would decide alone (the leave-one-out fit on a few samples that are all
#: right would otherwise run off to infinity).
EXPONENT_BOUNDS = (0.05, 20.0)

#: ``s``, the prior's standard deviation of ``log beta``: a priori ``beta`` within
#: ``e^(+-2)`` = 0.14 .. 7.4 (two standard deviations).
EXPONENT_PRIOR_SCALE = 1.0


def check_calibration(value: object, allowed: Sequence[str] = CALIBRATIONS) -> str:
    """``value`` if it names a calibration method of ``allowed``, else one clear error."""
    if value not in allowed:
        raise ConfigError(f"calibration must be one of {', '.join(allowed)}, got "
                          f"{value!r}")
    return str(value)


def _refit_fixed(clf: Any) -> Any:
    """An unfitted copy of ``clf`` that refits with the fitted hyperparameters (a
    :class:`~tactgp.models.OneVsAllGPC`), or re-estimates them (any other)."""
    from sklearn.base import clone

    copy = clone(clf)
    if hasattr(clf, "warm_start_params"):
        copy.set_params(**clf.warm_start_params())
    return copy


def held_out_probabilities(
    clf: Any, X: np.ndarray, y: np.ndarray, n_classes: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Leave-one-out class probabilities of a fitted classifier's training samples.

    Args:
        clf: The classifier fitted on ``X``, ``y`` (classes 0..N-1).
        X: `M x d` (or `M`) training features; y: `M` labels.
        n_classes: N.

    Returns:
        ``(probs, labels)``: `M' x N` probabilities of the samples left out one at a time
        (those whose class has another sample) and their `M'` labels; `0 x N` if none.
    """
    X = np.asarray(X, dtype=np.float64)
    X = X.reshape(len(X), -1)
    y = np.asarray(y)
    counts = np.bincount(y.astype(int), minlength=n_classes)
    rows, labels = [], []
    for i in np.flatnonzero(counts[y.astype(int)] >= 2):
        keep = np.arange(len(y)) != i
        refit = _refit_fixed(clf).fit(X[keep], y[keep])  # every class kept: columns 0..N-1
        rows.append(class_probabilities(refit, torch.as_tensor(X[i:i + 1]))[0])
        labels.append(int(y[i]))
    if not rows:
        return (torch.zeros(0, n_classes, dtype=torch.float64),
                torch.zeros(0, dtype=torch.long))
    return torch.stack(rows), torch.as_tensor(labels, dtype=torch.long)


def log_likelihood_ratio(probs: torch.Tensor, prior: torch.Tensor | None) -> torch.Tensor:
    """``log L(o)`` at ``beta = 1``: ``log(p / p_train)`` (corrected) or ``log p``."""
    logp = torch.log(torch.clamp(torch.as_tensor(probs, dtype=torch.float64), min=1e-300))
    return logp if prior is None else logp - torch.log(torch.as_tensor(prior,
                                                                      dtype=torch.float64))


def _ratios(probs: torch.Tensor, labels: torch.Tensor, prior: torch.Tensor | None
            ) -> tuple[np.ndarray, np.ndarray]:
    """``log L`` at ``beta = 1`` less each row's largest, and the true class's entry."""
    g = log_likelihood_ratio(probs, prior).numpy()
    g = g - g.max(axis=1, keepdims=True)
    lab = np.asarray(labels, dtype=int)
    return g, g[np.arange(len(lab)), lab]


def _one_step_nll(g: np.ndarray, true: np.ndarray, beta: float) -> float:
    """The summed negative log probability of the true class in
    ``softmax(beta * g)``, the one-step belief from a uniform prior."""
    z = beta * g
    m = z.max(axis=1)
    return float(np.sum(m + np.log(np.exp(z - m[:, None]).sum(axis=1)) - beta * true))


def mean_one_step_nll(probs: torch.Tensor, labels: torch.Tensor,
                      prior: torch.Tensor | None, beta: float) -> float:
    """The mean negative log probability of the true class in the one-step belief of the
    likelihood tempered by ``beta`` (what :func:`fit_exponent` minimises, without its
    prior): how well it predicts held-out samples; ``log N`` for a flat one."""
    g, true = _ratios(probs, labels, prior)
    return _one_step_nll(g, true, beta) / max(len(true), 1)


def fit_exponent(probs: torch.Tensor, labels: torch.Tensor, prior: torch.Tensor | None,
                 bounds: tuple[float, float] = EXPONENT_BOUNDS,
                 prior_scale: float | None = EXPONENT_PRIOR_SCALE) -> float:
    """The exponent ``beta`` of least held-out negative log likelihood plus its prior's
    penalty (module docstring).

    Args:
        probs: `M x N` held-out class probabilities; labels: their `M` true classes.
        prior: ``p_train`` (the corrected update) or ``None`` (the paper's).
        bounds: the range searched.
        prior_scale: ``s`` of the log-normal prior; None: no prior (maximum likelihood).

    Returns:
        ``beta``; 1.0 when there is nothing to fit on (no held-out sample).
    """
    from scipy.optimize import minimize_scalar

    if len(labels) == 0:
        return 1.0
    g, true = _ratios(probs, labels, prior)

    def nll(beta: float) -> float:
        value = _one_step_nll(g, true, beta)
        if prior_scale is not None:
            value += math.log(beta) ** 2 / (2 * prior_scale**2)
        return value

    lo, hi = bounds
    # convex in beta: a bounded scalar search on log(beta) finds the minimum
    res = minimize_scalar(lambda t: nll(math.exp(t)), bounds=(math.log(lo), math.log(hi)),
                          method="bounded", options={"xatol": 1e-4})
    return float(math.exp(res.x))


def tempered(probs: torch.Tensor, beta: float, prior: torch.Tensor | None) -> torch.Tensor:
    """Classifier output whose likelihood under :func:`~tactgp.acquisition.action.
    update_belief` is the tempered one: ``p^beta p_train^(1 - beta)`` (corrected; its
    ratio to ``p_train`` is ``(p / p_train)^beta``) or ``p^beta`` (paper), normalised."""
    g = beta * log_likelihood_ratio(probs, prior)
    if prior is not None:
        g = g + torch.log(torch.as_tensor(prior, dtype=torch.float64))
    g = g - g.max(dim=-1, keepdim=True).values
    out = torch.exp(g)
    return out / out.sum(dim=-1, keepdim=True)


def reliability(confidence: Sequence[float], correct: Sequence[bool], bins: int = 10
                ) -> list[dict[str, float]]:
    """The bins of a reliability diagram: equal-width confidence bins over [0, 1].

    Args:
        confidence: the probability of each decision (e.g. the MAP belief).
        correct: whether each decision was right.
        bins: the number of bins.

    Returns:
        One row per non-empty bin: ``lo``, ``hi``, ``n``, ``confidence`` (mean),
        ``accuracy``.
    """
    c = np.asarray(confidence, dtype=float)
    r = np.asarray(correct, dtype=float)
    if c.shape != r.shape or c.ndim != 1:
        raise InvalidInputError(f"confidence and correct must be two equal 1-d sequences, "
                                f"got shapes {c.shape} and {r.shape}")
    if np.any((c < 0) | (c > 1)) or not np.all(np.isfinite(c)):
        raise InvalidInputError("confidence must be in [0, 1]")
    if bins < 1:
        raise ConfigError(f"bins must be >= 1, got {bins!r}")
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.searchsorted(edges, c, side="right") - 1, 0, bins - 1)
    rows = []
    for b in range(bins):
        m = which == b
        if m.any():
            rows.append({"lo": float(edges[b]), "hi": float(edges[b + 1]), "n": int(m.sum()),
                         "confidence": float(c[m].mean()), "accuracy": float(r[m].mean())})
    return rows


def expected_calibration_error(confidence: Sequence[float], correct: Sequence[bool],
                               bins: int = 10) -> float:
    """ECE: ``sum_b (n_b / n) |accuracy_b - confidence_b|`` over :func:`reliability`'s
    bins; NaN for no decisions."""
    rows = reliability(confidence, correct, bins)
    n = sum(r["n"] for r in rows)
    if n == 0:
        return float("nan")
    return float(sum(r["n"] / n * abs(r["accuracy"] - r["confidence"]) for r in rows))
