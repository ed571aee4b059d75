"""The one-vs-all GP classifier of Kaboli et al. (2018), §6-§7 (:class:`OneVsAllGPC`):
one binary GPC per class with a batched Laplace approximation written in torch, because
ATOL refits it tens of thousands of times. Apart from :class:`DirichletGPC` because its
inference (Laplace, grid search over the hyperparameters) is its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch

from tactgp.errors import ConfigError
from tactgp.models._kernels import squared_distances
from tactgp.models.classification._base import (
    CLASSIFIER_MODES,
    DEFAULT_FINE_LENGTHSCALE,
    DEFAULT_FINE_OUTPUTSCALES,
    DEFAULT_LENGTHSCALE_FACTORS,
    DEFAULT_OUTPUTSCALES,
    PRIOR_MEANS,
    _check_int,
    _check_option,
    _check_positive,
    _GPClassifier,
    _per_class,
    _positive_grid,
)


class OneVsAllGPC(_GPClassifier):
    """One-vs-all GP classifier with a batched Laplace approximation.

    For each class ``c`` a binary GP ``f_c`` with the two-scale RBF kernel
    ``sf_c^2 exp(-|a - b|^2 / (2 l_c^2)) + sg_c^2 exp(-|a - b|^2 / (2 lg^2))`` on the
    standardised features (``lg = fine_lengthscale``, small; ``sg_c^2 = 0`` is the usual
    single RBF: docs/method.md section 3, "Choice (the two-scale kernel)") and the logistic
    likelihood ``p(t | f) = sigmoid(t f)``, ``t = +1`` for ``c`` and ``-1`` otherwise.
    The posterior mode is found by Newton's method (Rasmussen & Williams 2006, Alg. 3.1,
    with step halving whenever the objective would fall), for all classes and all
    hyperparameter candidates at once: one batch of `n x n` Cholesky factors per
    iteration. Prediction follows Alg. 3.2: latent mean and variance at the test point,
    then MacKay's probit approximation
    ``pi_c = sigmoid(mu / sqrt(1 + pi var / 8))``; the class probabilities are the
    ``pi_c`` divided by their sum (the paper's normalisation of the binary outputs).

    Prior mean (``prior_mean``): ``"zero"`` (default) is the usual zero mean, whose
    outputs fall back to 1/2 per class far from the data, i.e. to uniform class
    probabilities. ``"class_share"`` gives ``f_c`` the constant prior mean
    ``m_c = logit(p_c) sqrt(1 + pi (sf_c^2 + sg_c^2) / 8)``, ``p_c`` class ``c``'s share of
    the training samples, so that far from the data (latent mean ``m_c``, variance
    ``sf_c^2 + sg_c^2``)
    ``pi_c = p_c`` and the class probabilities fall back to the training shares. Why offer
    it: the recognition loops correct the classifier's output by the training shares,
    ``p(z | o) ∝ p(o | z) / p_train(o)`` (docs/method.md section 4); that is Bayes' rule only if
    ``p(o | z)`` carries ``p_train`` where the features say nothing, which a zero-mean GPC
    does not (it then pushes an object unlike anything learned towards the rarest class:
    in target search, the target). With the class-share mean an uninformative
    observation leaves the belief unchanged under the corrected update. Why it is not the
    default: it costs accuracy. On tests/models' 5-class tactile-like problems (9 samples
    per class) its test accuracy was 0.835 / 0.455 / 0.615 / 0.90 / 0.675 / 0.63 against
    the zero mean's 0.84 / 0.71 / 0.79 / 0.89 / 0.88 / 0.915 (seeds 0-5): the strongly
    negative means (-7 at ``sf^2 = 64``) flatten every output between the clusters and
    change which hyperparameters the evidence picks.

    Hyperparameters:

    * ``"mle"`` (default): for each class independently (as scikit-learn's one-vs-rest
      does), the grid point ``(l, sf^2, sg^2)`` of largest Laplace approximate log
      marginal likelihood ``log q(y | X)`` (R&W Eq. 3.32). The grid is
      ``lengthscale_factors x sqrt(d) x C^(-1/d)`` (``class_spacing``; without it
      ``lengthscale_factors x sqrt(d)``) by ``outputscales`` by ``fine_outputscales``, C
      the number of classes:
      the classes' spacing along a 1-D feature is far below the typical distance
      ``sqrt(d)`` (:data:`~tactgp.models.classification.DEFAULT_LENGTHSCALE_FACTORS`). A
      grid instead of gradient steps because one batched pass is cheaper than a few
      sequential ones at this size.
    * ``"fixed"``: ``lengthscale``, ``outputscale`` and ``fine_outputscale`` (a float, or
      one per class in the order of ``classes_``; ``fine_outputscale`` None is 0). To
      warm-start a refit on a grown training set at a fraction of the cost, pass
      :meth:`warm_start_params` of the previous fit to ``set_params``.

    The arguments are stored as given and checked by ``fit`` (a bad one raises
    :class:`~tactgp.errors.ConfigError` there), as scikit-learn's ``clone`` and
    ``set_params`` require.

    Args:
        hyperparameters: ``"mle"`` or ``"fixed"``.
        lengthscale: ``l`` (standardised-feature units) for ``"fixed"``.
        outputscale: ``sf^2`` for ``"fixed"``.
        lengthscale_factors: grid of ``l / (sqrt(d) C^(-1/d))`` for ``"mle"`` (of
            ``l / sqrt(d)`` without ``class_spacing``).
        class_spacing: scale the lengthscale grid by ``C^(-1/d)`` as well (above).
        outputscales: grid of ``sf^2`` for ``"mle"``.
        fine_lengthscale: ``lg``, the fine component's lengthscale (standardised-feature
            units, not scaled by d or C).
        fine_outputscales: grid of ``sg^2`` for ``"mle"`` (``>= 0``; ``(0,)``: the single
            RBF).
        fine_outputscale: ``sg^2`` for ``"fixed"`` (None: 0).
        max_newton_iter: cap on Newton iterations.
        tol: convergence threshold on the change of the Laplace objective.
        prior_mean: ``"class_share"`` or ``"zero"`` (above).

    Attributes (after ``fit``):
        classes_: `N` sorted labels, as given to ``fit``.
        n_features_in_: ``d``.
        lengthscale_: `N` chosen lengthscales; outputscale_: `N` chosen ``sf^2``;
        fine_outputscale_: `N` chosen ``sg^2``.
        log_marginal_likelihood_: `N` Laplace log marginal likelihoods.
        prior_mean_: `N` the latent prior means ``m_c``.
        feature_mean_, feature_std_: `d` standardisation of the features.

    Example:
        >>> X = torch.randn(45, 15, dtype=torch.float64)
        >>> y = torch.arange(45) % 5
        >>> clf = OneVsAllGPC().fit(X, y)
        >>> clf.predict_proba(X[:3]).shape
        (3, 5)
        >>> clf.predict_proba_tensor(X[:3]).dtype
        torch.float64
    """

    def __init__(
        self,
        *,
        hyperparameters: str = "mle",
        lengthscale: float | Sequence[float] | None = None,
        outputscale: float | Sequence[float] | None = None,
        lengthscale_factors: Sequence[float] = DEFAULT_LENGTHSCALE_FACTORS,
        outputscales: Sequence[float] = DEFAULT_OUTPUTSCALES,
        max_newton_iter: int = 50,
        tol: float = 1e-8,
        prior_mean: str = "zero",
        class_spacing: bool = True,
        fine_lengthscale: float = DEFAULT_FINE_LENGTHSCALE,
        fine_outputscales: Sequence[float] = DEFAULT_FINE_OUTPUTSCALES,
        fine_outputscale: float | Sequence[float] | None = None,
    ) -> None:
        self.hyperparameters = hyperparameters
        self.lengthscale = lengthscale
        self.outputscale = outputscale
        self.lengthscale_factors = lengthscale_factors
        self.outputscales = outputscales
        self.max_newton_iter = max_newton_iter
        self.tol = tol
        self.prior_mean = prior_mean
        self.class_spacing = class_spacing
        self.fine_lengthscale = fine_lengthscale
        self.fine_outputscales = fine_outputscales
        self.fine_outputscale = fine_outputscale

    def _check_params(self) -> tuple[int, float]:
        """Check the constructor's arguments; ``(max_newton_iter, tol)``."""
        _check_option(self.prior_mean, "prior_mean", PRIOR_MEANS)
        _check_option(self.hyperparameters, "hyperparameters", CLASSIFIER_MODES)
        if not isinstance(self.class_spacing, bool):
            raise ConfigError(f"class_spacing must be true or false, got {self.class_spacing!r}")
        _check_positive(self.fine_lengthscale, "fine_lengthscale")
        if self.hyperparameters == "fixed":
            missing = [k for k in ("lengthscale", "outputscale") if getattr(self, k) is None]
            if missing:
                raise ConfigError(f"hyperparameters='fixed' needs {', '.join(missing)}")
        return (_check_int(self.max_newton_iter, "max_newton_iter", 1),
                _check_positive(self.tol, "tol"))

    # ------------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> OneVsAllGPC:
        """Fit the N binary GPs.

        Args:
            X: `n x d` features.
            y: `n` labels (ints or strings), at least two distinct.

        Returns:
            ``self``.
        """
        max_iter, tol = self._check_params()
        Xt, classes, codes = self._fit_data(X, y)
        C, d = classes.size, Xt.shape[-1]
        Z = self._fit_scale(Xt)
        codes_t = torch.as_tensor(codes)
        t = torch.where(
            codes_t.unsqueeze(0) == torch.arange(C).unsqueeze(-1), 1.0, -1.0
        ).to(torch.float64)  # `C x n`

        if self.hyperparameters == "fixed":
            ls = _per_class(self.lengthscale, "lengthscale", C).unsqueeze(0)  # 1 x C
            sf2 = _per_class(self.outputscale, "outputscale", C).unsqueeze(0)
            sg2 = (torch.zeros(C, dtype=torch.float64) if self.fine_outputscale is None
                   else _per_class(self.fine_outputscale, "fine_outputscale", C, zero=True)
                   ).unsqueeze(0)
        else:
            scale = math.sqrt(d) * (C ** (-1.0 / d) if self.class_spacing else 1.0)
            ls_g, sf2_g, sg2_g = torch.meshgrid(
                _positive_grid(self.lengthscale_factors, "lengthscale_factors") * scale,
                _positive_grid(self.outputscales, "outputscales"),
                _positive_grid(self.fine_outputscales, "fine_outputscales", zero=True),
                indexing="ij",
            )
            ls = ls_g.reshape(-1, 1).expand(-1, C)  # G x C
            sf2 = sf2_g.reshape(-1, 1).expand(-1, C)
            sg2 = sg2_g.reshape(-1, 1).expand(-1, C)
        D = squared_distances(Z, Z)
        K = self._kernel(D, ls, sf2, sg2)
        if self.prior_mean == "class_share":
            share = ((t > 0).sum(-1).to(torch.float64) / t.shape[-1])  # C
            m = torch.logit(share) * torch.sqrt(1 + math.pi * (sf2 + sg2) / 8)  # G x C
        else:
            m = torch.zeros_like(sf2)
        state = self._laplace(K, t, m, max_iter, tol)
        best = torch.argmax(state["lml"], dim=0)  # C
        cols = torch.arange(C)
        self.lengthscale_ = ls[best, cols].clone()
        self.outputscale_ = sf2[best, cols].clone()
        self.fine_outputscale_ = sg2[best, cols].clone()
        self.log_marginal_likelihood_ = state["lml"][best, cols].clone()
        self.prior_mean_ = m[best, cols].clone()
        self._grad = state["grad"][best, cols]  # C x n
        self._sW = state["sW"][best, cols]
        self._L = state["L"][best, cols]  # C x n x n
        self._Z = Z
        self.classes_ = classes
        return self

    def _kernel(self, D: torch.Tensor, ls: torch.Tensor, sf2: torch.Tensor,
                sg2: torch.Tensor) -> torch.Tensor:
        """The two-scale kernel on squared distances ``D`` (`n x m`) for every grid point
        and class (``ls``, ``sf2``, ``sg2``: `G x C`): `G x C x n x m`."""
        K = sf2[..., None, None] * torch.exp(-0.5 * D / ls[..., None, None] ** 2)
        if bool((sg2 > 0).any()):
            fine = torch.exp(-0.5 * D / float(self.fine_lengthscale) ** 2)
            K = K + sg2[..., None, None] * fine
        return K

    def warm_start_params(self) -> dict[str, Any]:
        """The ``set_params`` arguments that refit with this fit's hyperparameters
        (``hyperparameters="fixed"`` and the chosen values): the warm start of the
        learning loops and of the calibration's held-out refits."""
        self._check_fitted()
        return {"hyperparameters": "fixed", "lengthscale": self.lengthscale_.tolist(),
                "outputscale": self.outputscale_.tolist(),
                "fine_outputscale": self.fine_outputscale_.tolist()}

    @staticmethod
    def _laplace(K: torch.Tensor, t: torch.Tensor, m: torch.Tensor, max_iter: int,
                 tol: float) -> dict[str, torch.Tensor]:
        """Newton iterations of R&W Alg. 3.1 on a batch of binary problems, with a
        constant prior mean (``f = m + K a`` at the mode).

        Args:
            K: `G x C x n x n` prior covariances.
            t: `C x n` targets in {-1, +1}.
            m: `G x C` prior means.
            max_iter: cap on Newton iterations; tol: their convergence threshold.

        Returns:
            dict of the mode's quantities: ``lml`` `G x C`, ``grad`` (d log p / df)
            `G x C x n`, ``sW`` (sqrt of W) `G x C x n`, ``L`` (Cholesky of
            ``I + sW K sW``) `G x C x n x n`.
        """
        batch, n = K.shape[:-2], K.shape[-1]
        tb = t.expand(*batch, n)
        eye = torch.eye(n, dtype=K.dtype)
        target01 = (tb + 1) / 2

        mb = m.unsqueeze(-1)  # G x C x 1

        def objective(a: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
            # Psi = -a^T (f - m) / 2 + sum log sigmoid(t f)  (R&W Eq. 3.12, f - m = K a)
            return (-0.5 * (a * (f - mb)).sum(-1)
                    + torch.nn.functional.logsigmoid(tb * f).sum(-1))

        def at_mode(f: torch.Tensor) -> tuple[torch.Tensor, ...]:
            pi = torch.sigmoid(f)
            W = pi * (1 - pi)
            sW = W.sqrt()
            # B = I + sW K sW has eigenvalues >= 1: always PD, no error check needed.
            L = torch.linalg.cholesky_ex(eye + sW.unsqueeze(-1) * K * sW.unsqueeze(-2))[0]
            return W, sW, L, target01 - pi

        a = torch.zeros(*batch, n, dtype=K.dtype)
        f = mb.expand(*batch, n).clone()
        psi = objective(a, f)
        for _ in range(max_iter):
            W, sW, L, grad = at_mode(f)
            b = W * (f - mb) + grad
            c = torch.linalg.solve_triangular(
                L, (sW * (K @ b.unsqueeze(-1)).squeeze(-1)).unsqueeze(-1), upper=False
            )
            a_new = b - sW * torch.linalg.solve_triangular(
                L.transpose(-1, -2), c, upper=True
            ).squeeze(-1)
            f_new = (K @ a_new.unsqueeze(-1)).squeeze(-1) + mb
            psi_new = objective(a_new, f_new)
            # Step halving where the full Newton step overshoots (large sf^2).
            for _ in range(10):
                worse = psi_new < psi - tol
                if not bool(worse.any()):
                    break
                a_new = torch.where(worse.unsqueeze(-1), 0.5 * (a + a_new), a_new)
                f_new = (K @ a_new.unsqueeze(-1)).squeeze(-1) + mb
                psi_new = objective(a_new, f_new)
            converged = bool(((psi_new - psi).abs() < tol).all())
            a, f, psi = a_new, f_new, psi_new
            if converged:
                break
        W, sW, L, grad = at_mode(f)
        lml = psi - torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
        return {"lml": lml, "grad": grad, "sW": sW, "L": L}

    # --------------------------------------------------------------- prediction
    def positive_proba(self, X: Any) -> torch.Tensor:
        """The N binary "positive" probabilities before normalisation.

        Args:
            X: `m x d` features.

        Returns:
            `m x N` float64 tensor of the probabilities ``pi_c(x)``, each in (0, 1).
        """
        Zs = self._standardise(self._predict_data(X))
        Ks = self._kernel(squared_distances(self._Z, Zs), self.lengthscale_[None],
                          self.outputscale_[None], self.fine_outputscale_[None])[0]  # C x n x m
        mean = self.prior_mean_[:, None] + (Ks * self._grad.unsqueeze(-1)).sum(-2)  # C x m
        v = torch.linalg.solve_triangular(self._L, self._sW.unsqueeze(-1) * Ks, upper=False)
        prior_var = self.outputscale_ + self.fine_outputscale_
        var = (prior_var[:, None] - (v * v).sum(-2)).clamp_min(0.0)
        pi = torch.sigmoid(mean / torch.sqrt(1 + math.pi * var / 8))
        return pi.T

    def predict_proba_tensor(self, X: Any) -> torch.Tensor:
        """Class probabilities ``p(o | s)``: the binary positives normalised to sum to 1.

        Args:
            X: `m x d` features.

        Returns:
            `m x N` float64 tensor, rows summing to 1, columns in ``classes_`` order.
        """
        pi = self.positive_proba(X)
        return pi / pi.sum(-1, keepdim=True)
