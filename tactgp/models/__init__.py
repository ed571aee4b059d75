"""Gaussian process models of tactgp (Kaboli et al., Autonomous Robots 2018, §4, §6, §7).

Regressors are BoTorch ``Model`` s (``posterior(X)``, ``noise_variance``) built as
``Cls(train_X, train_Y, **options)``; classifiers have scikit-learn's ``fit`` /
``predict_proba`` / ``predict``. See ``docs/extending-models.md`` for adding a model.
"""

from __future__ import annotations

from tactgp.models.classification import DirichletGPC, OneVsAllGPC
from tactgp.models.fitting import CVResult, cross_validate_rbf, fit_mle, kfold_indices
from tactgp.models.regression import ExactGPR, IncrementalGPR
from tactgp.models.sparse import SGPR, SVGP

__all__ = [
    "SGPR",
    "SVGP",
    "CVResult",
    "DirichletGPC",
    "ExactGPR",
    "IncrementalGPR",
    "OneVsAllGPC",
    "cross_validate_rbf",
    "fit_mle",
    "kfold_indices",
]
