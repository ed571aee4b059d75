"""What the GP classifiers share: their options and defaults, the input and label checks,
feature standardisation, the ``NotFittedError`` both raise, and :class:`_GPClassifier`,
the scikit-learn face (``predict_proba`` / ``predict`` on top of
``predict_proba_tensor``). One module so that :class:`~tactgp.models.OneVsAllGPC` and
:class:`~tactgp.models.DirichletGPC` validate and answer alike.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import NotFittedError as _SklearnNotFittedError
from sklearn.utils.validation import column_or_1d, validate_data

from tactgp.errors import ConfigError, InvalidInputError

CLASSIFIER_MODES = ("mle", "fixed")
PRIOR_MEANS = ("class_share", "zero")
DIRICHLET_PROBABILITIES = ("sample", "moment")

#: Default Laplace grid of :class:`OneVsAllGPC`: lengthscales as multiples of
#: ``sqrt(d) C^(-1/d)`` (``class_spacing``, the default; ``sqrt(d)`` alone without it): on
#: standardised features ``sqrt(d)`` is the typical distance between two samples, and C
#: classes spread evenly over a d-dimensional range lie about ``C^(-1/d)`` of it apart, so
#: the grid reaches the spacing of the classes whatever d. Signal variances ``sf^2`` as
#: given (1 is scikit-learn's fixed value). 7 x 3 = 21 points per class. Chosen on the E3
#: training pool (docs/results/e3/pool; the E2 test set was not used): over 30 random
#: 5-object groups with 3 / 9 training samples per object, 1-D features need the small
#: lengthscales (stiffness 0.89 -> 1.00 accuracy at 3 samples, CoM eta 0.56 -> 0.61 and
#: 0.66 -> 0.73 at 3 / 9 samples), the 15-D texture is unchanged (0.78 -> 0.79, 0.93 ->
#: 0.93); the former grid, (0.35, 0.7, 1.4, 2.8) x sqrt(d), did not resolve 1-D features
#: (docs/method.md section 3, "Choice (the lengthscale grid)").
DEFAULT_LENGTHSCALE_FACTORS: tuple[float, ...] = (0.044, 0.0875, 0.175, 0.35, 0.7, 1.4, 2.8)
DEFAULT_OUTPUTSCALES: tuple[float, ...] = (1.0, 8.0, 64.0)

#: Default fine component of :class:`OneVsAllGPC`'s kernel: a second RBF of lengthscale
#: :data:`DEFAULT_FINE_LENGTHSCALE` (standardised-feature units, whatever d and C) whose
#: signal variance the marginal likelihood picks from :data:`DEFAULT_FINE_OUTPUTSCALES`
#: (0: no fine component, the single RBF). Why: the CoM feature eta is a binary search's
#: last position over a touched length, so an object's searches repeat a few exact values
#: (to 1e-4) that interleave with other objects' (docs/method.md section 3, "Choice (the
#: two-scale kernel)"). The broad RBF alone cannot follow values 0.001 apart, the fine one
#: alone knows nothing between them; their sum does both. Chosen on E3 training pools
#: only (the E2 test set was not used): 30 random 5-object groups with 3 / 9 training
#: samples per object, test accuracy (mean held-out log likelihood). On the pool of
#: 2026-12-23 (docs/results/e3/pool), eta with the paper's gamma (E3's CoM feature):
#: the broad RBF alone 0.604 (-1.19) / 0.728 (-0.94); with ``sg^2`` from (0, 1) 0.638
#: (-1.16) / 0.761 (-0.89); from (0, 1, 8) 0.645 (-1.15) / 0.791 (-0.85); 1-NN 0.647 /
#: 0.767. eta without gamma: 0.799 / 0.884, 0.834 / 0.914, 0.840 / 0.934; 1-NN 0.839 /
#: 0.920. On the pool of 2026-12-14, eta: 0.637 / 0.745, 0.685 / 0.830, 0.690 / 0.853;
#: 1-NN 0.689 / 0.790. (0, 1, 8) costs about 1.5x (0, 1) and 3x the single RBF on a
#: 1-D feature. Stiffness and the 21-D texture are unchanged: the evidence never picks
#: the fine component there. The fine lengthscale matters little (0.0002-0.005 gave
#: 0.847-0.858 with ``sg^2 = 8`` fixed, old pool, eta, 9 samples).
DEFAULT_FINE_LENGTHSCALE: float = 0.0005
DEFAULT_FINE_OUTPUTSCALES: tuple[float, ...] = (0.0, 1.0, 8.0)


class NotFittedError(InvalidInputError, _SklearnNotFittedError):
    """A classifier was used before ``fit``: tactgp's :class:`InvalidInputError` and
    scikit-learn's ``NotFittedError`` (which its model-selection tools recognise)."""


def _numpy(value: Any) -> Any:
    """A torch tensor as a numpy array (anything else unchanged, for scikit-learn's
    ``validate_data`` to convert and check)."""
    if isinstance(value, torch.Tensor):
        return value.detach().cpu().numpy()
    return value


def _check_features(est: BaseEstimator, X: Any, *, reset: bool) -> torch.Tensor:
    """``X`` as an `n x d` float64 tensor, checked by scikit-learn's ``validate_data``
    (2-d, numeric, dense, non-empty; with ``reset=False`` the training ``d``), then for
    NaN/inf here so that the message names the first bad entry.

    A non-empty 2-d real array or tensor, the active loops' input, takes a shortcut with
    the same checks and messages: ``validate_data`` costs ~0.2 ms a call (mostly its
    DataFrame detection), against ~15 ms for a whole OneVsAllGPC fit."""
    X = _numpy(X)
    d = est.__dict__.get("n_features_in_")
    if (type(X) is np.ndarray and X.ndim == 2 and X.dtype.kind in "fiu" and min(X.shape) > 0
            and "feature_names_in_" not in est.__dict__):
        Xa = np.asarray(X, dtype=np.float64)
        if reset:
            est.n_features_in_ = Xa.shape[1]
        elif Xa.shape[1] != d:
            raise InvalidInputError(
                f"X has {Xa.shape[1]} features, but {type(est).__name__} is expecting {d} "
                f"features as input."
            )
    else:
        try:
            Xa = validate_data(est, X, reset=reset, dtype=np.float64, ensure_all_finite=False)
        except ValueError as exc:  # its messages name the bad shape or value
            raise InvalidInputError(str(exc)) from None
    bad = ~np.isfinite(Xa)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidInputError(
            f"X must be finite (no NaN or inf), but X[{', '.join(map(str, idx))}] = "
            f"{float(Xa[idx])}"
        )
    # A C-ordered copy (Xa may be read-only; a Fortran-ordered X, as from a DataFrame,
    # would change the reductions' rounding at 1e-14).
    return torch.tensor(np.ascontiguousarray(Xa), dtype=torch.float64)


def _encode_labels(y: Any, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Labels as ``(classes_, codes)``: the sorted distinct labels as given and each
    sample's index ``0..C-1`` into them; at least two classes, one label per row of X."""
    ya = np.asarray(_numpy(y))
    if ya.ndim == 2 and ya.shape[1] == 1:
        ya = column_or_1d(ya, warn=True)  # scikit-learn's DataConversionWarning
    if ya.ndim != 1:
        raise InvalidInputError(f"y must be one label per sample, got shape {ya.shape}")
    if ya.shape[0] != n_samples:
        raise InvalidInputError(
            f"X and y must have the same number of rows: X has {n_samples}, "
            f"y has {ya.shape[0]}"
        )
    if ya.dtype.kind in "fc":
        bad = ~np.isfinite(ya)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(f"y must be finite, but y[{i}] = {ya[i]}")
        fractional = ya != np.round(ya.real)
        if fractional.any():
            i = int(np.flatnonzero(fractional)[0])
            raise InvalidInputError(
                f"Unknown label type: continuous. y must hold class labels (ints or "
                f"strings), but y[{i}] = {ya[i]}"
            )
    elif ya.dtype.kind == "O":
        for i, v in enumerate(ya):
            if v is None or (isinstance(v, numbers.Real) and not np.isfinite(v)):
                raise InvalidInputError(f"y must hold a label per sample, but y[{i}] = {v!r}")
    try:
        classes, codes = np.unique(ya, return_inverse=True)
    except TypeError:
        kinds = sorted({type(v).__name__ for v in ya.tolist()})
        raise InvalidInputError(
            f"y's labels must be comparable to sort them (ints or strings, not a mix), "
            f"got types {kinds}"
        ) from None
    if classes.size < 2:
        raise InvalidInputError(
            f"y must hold at least two classes, got only {classes.tolist()!r} "
            f"(1 class in {ya.shape[0]} samples)"
        )
    return classes, codes.reshape(-1)


def _check_int(value: Any, name: str, minimum: int) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_positive(value: Any, name: str) -> float:
    if (not isinstance(value, numbers.Real) or isinstance(value, bool)
            or not math.isfinite(value) or value <= 0):
        raise ConfigError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _check_option(value: Any, name: str, options: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"unknown {name} {value!r}; valid options: {', '.join(options)}")
    return value


def _feature_scale(X: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """`d` mean and standard deviation of the training features, for standardising.

    A constant feature carries no information; a scale of 1 keeps it at 0.
    """
    std = X.std(0, correction=0)
    return X.mean(0), torch.where(std > 0, std, torch.ones_like(std))


def _per_class(value: Any, name: str, n_classes: int, *, zero: bool = False
               ) -> torch.Tensor:
    """A positive float (``>= 0`` with ``zero``) or a length-``n_classes`` sequence of
    them as a `C` tensor."""
    kind, kinds = (("number >= 0", "numbers >= 0") if zero
                   else ("positive number", "positive numbers"))
    try:
        t = torch.as_tensor(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a {kind}, got {value!r}") from None
    if t.ndim == 0:
        t = t.expand(n_classes).clone()
    ok = (t >= 0) if zero else (t > 0)
    if t.shape != (n_classes,) or not bool(torch.all(torch.isfinite(t) & ok)):
        raise InvalidInputError(
            f"{name} must be a {kind} or {n_classes} {kinds} (one per class), got {value!r}"
        )
    return t


def _positive_grid(values: Sequence[float], name: str, *, zero: bool = False) -> torch.Tensor:
    """``values`` as a 1-d tensor, each finite and positive (or ``>= 0`` with ``zero``)."""
    try:
        t = torch.as_tensor(np.asarray(values, dtype=np.float64))
    except (TypeError, ValueError):
        t = torch.empty(0)
    ok = (t >= 0) if zero else (t > 0)
    if t.ndim != 1 or t.numel() == 0 or not bool(torch.all(torch.isfinite(t) & ok)):
        kind = "non-negative" if zero else "positive"
        raise ConfigError(f"{name} must be a non-empty list of {kind} numbers, got {values!r}")
    return t


class _Standardised:
    """Features standardised on the training data (docs/method.md section 2)."""

    feature_mean_: torch.Tensor
    feature_std_: torch.Tensor

    def _fit_scale(self, X: torch.Tensor) -> torch.Tensor:
        """Store ``X``'s per-feature mean and std; return ``X`` standardised."""
        self.feature_mean_, self.feature_std_ = _feature_scale(X)
        return self._standardise(X)

    def _standardise(self, X: torch.Tensor) -> torch.Tensor:
        return (X - self.feature_mean_) / self.feature_std_


class _GPClassifier(ClassifierMixin, _Standardised, BaseEstimator):
    """What both GP classifiers share: the input checks, the fitted check, and
    scikit-learn's ``predict_proba`` / ``predict`` on top of ``predict_proba_tensor``.
    (scikit-learn wants its mixins before ``BaseEstimator`` in the MRO.)"""

    classes_: np.ndarray

    def _fit_data(self, X: Any, y: Any) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
        """Checked training data: ``(X as an n x d tensor, classes_, codes 0..C-1)``;
        sets ``n_features_in_`` (and ``feature_names_in_`` for a DataFrame)."""
        if y is None:
            raise InvalidInputError(
                f"{type(self).__name__} requires y to be passed, but the target y is None"
            )
        Xt = _check_features(self, X, reset=True)
        classes, codes = _encode_labels(y, Xt.shape[0])
        return Xt, classes, codes

    def _check_fitted(self) -> None:
        if not hasattr(self, "classes_"):
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet: call fit(X, y) "
                f"first"
            )

    def _predict_data(self, X: Any) -> torch.Tensor:
        """Checked test features, `m x d`, ``d`` the training data's."""
        self._check_fitted()
        return _check_features(self, X, reset=False)

    def predict_proba_tensor(self, X: Any) -> torch.Tensor:
        """Class probabilities as a float64 tensor (the active loops' form).

        Args:
            X: `m x d` features.

        Returns:
            `m x N` float64 tensor, rows summing to 1, columns in ``classes_`` order.
        """
        raise NotImplementedError

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities, as :meth:`predict_proba_tensor` but a numpy array.

        Args:
            X: `m x d` features.

        Returns:
            `m x N` float64 array, rows summing to 1, columns in ``classes_`` order.
        """
        return self.predict_proba_tensor(X).numpy()

    def predict(self, X: Any) -> np.ndarray:
        """Most probable class of each row of ``X`` (`m x d`), as `m` labels from
        ``classes_``."""
        proba = self.predict_proba(X)  # first: it raises NotFittedError before fit
        return self.classes_[np.argmax(proba, axis=1)]
