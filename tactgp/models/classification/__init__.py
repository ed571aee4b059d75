"""GP classifiers: the observation models of active touch object learning.

Kaboli et al. (Autonomous Robots 2018), §6 (ATOL, Algorithm 2) and §7 (ATOR), model each
tactile property (stiffness, texture, centre of mass) with a one-vs-all (OVA) Gaussian
process classifier: one binary GPC per object, class ``c``'s targets ``+1`` for ``c`` and
``-1`` otherwise, RBF kernel on standardised features, and class probabilities
``p(o | s)`` the binary "positive" probabilities normalised to sum to one. Target search
(§7.3) uses the same with two classes (target vs non-target).

:class:`OneVsAllGPC` implements that model with a batched Laplace approximation written
in torch, because ATOL refits it tens of thousands of times (~45 samples x 15 features x
5 classes). :class:`DirichletGPC` is the alternative of Milios et al. (NeurIPS 2018):
GP regression on Dirichlet-transformed labels, gpytorch's
``DirichletClassificationLikelihood`` with a batched exact GP.

Both are scikit-learn estimators (``ClassifierMixin``, ``BaseEstimator``): the
constructor stores its arguments as given and ``fit(X, y)`` validates them and sets the
trailing-underscore attributes (``classes_`` any sortable labels, mapped internally to
``0..C-1``; ``n_features_in_``), so ``clone``, ``GridSearchCV``, ``cross_val_score``,
``cross_val_predict`` and pipelines work on them. ``predict_proba`` / ``predict`` return
numpy arrays; ``predict_proba_tensor`` returns the same probabilities as a float64 torch
tensor, for the active loops (the acquisition layer works in torch). Both pass
scikit-learn's ``check_estimator``, but for two batch-invariance checks that
:class:`DirichletGPC`'s ``"sample"`` mode fails by design (tests/models/test_sklearn_api.py
says why).

Layout: :mod:`~tactgp.models.classification.ova` (:class:`OneVsAllGPC`),
:mod:`~tactgp.models.classification.dirichlet` (:class:`DirichletGPC`) and
:mod:`~tactgp.models.classification._base` (the options, checks and scikit-learn face
both share); the public names are importable from this package as before.
"""

from __future__ import annotations

from tactgp.models.classification._base import (
    CLASSIFIER_MODES,
    DEFAULT_FINE_LENGTHSCALE,
    DEFAULT_FINE_OUTPUTSCALES,
    DEFAULT_LENGTHSCALE_FACTORS,
    DEFAULT_OUTPUTSCALES,
    DIRICHLET_PROBABILITIES,
    PRIOR_MEANS,
    NotFittedError,
)
from tactgp.models.classification.dirichlet import DirichletGPC
from tactgp.models.classification.ova import OneVsAllGPC

__all__ = [
    "CLASSIFIER_MODES",
    "DEFAULT_FINE_LENGTHSCALE",
    "DEFAULT_FINE_OUTPUTSCALES",
    "DEFAULT_LENGTHSCALE_FACTORS",
    "DEFAULT_OUTPUTSCALES",
    "DIRICHLET_PROBABILITIES",
    "PRIOR_MEANS",
    "DirichletGPC",
    "NotFittedError",
    "OneVsAllGPC",
]
