"""Input checks shared by models and acquisition functions.

Each check raises :class:`tactgp.errors.InvalidInputError` with a message that names the
argument and the offending value, so users never see a bare traceback from deep inside
torch or gpytorch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from tactgp.errors import InvalidInputError


def as_tensor(
    value: object, name: str, dtype: torch.dtype = torch.float64
) -> torch.Tensor:
    """Convert ``value`` (tensor, array, list) to a tensor of ``dtype``.

    Raises:
        InvalidInputError: if it cannot be converted to numbers.
    """
    try:
        if isinstance(value, torch.Tensor):
            return value.to(dtype)
        return torch.as_tensor(np.asarray(value, dtype=np.float64), dtype=dtype)
    except (TypeError, ValueError, RuntimeError) as exc:
        raise InvalidInputError(
            f"{name} must be numeric (a tensor or array), got {type(value).__name__}: {exc}"
        ) from None


def check_finite(t: torch.Tensor, name: str) -> torch.Tensor:
    """Raise if ``t`` holds NaN or inf, naming the first bad index."""
    bad = ~torch.isfinite(t)
    if bad.any():
        idx = tuple(int(i) for i in torch.nonzero(bad)[0])
        raise InvalidInputError(
            f"{name} must be finite, but {name}[{', '.join(map(str, idx))}] = "
            f"{t[idx].item()}"
        )
    return t


def check_ndim(t: torch.Tensor, name: str, ndims: Sequence[int]) -> torch.Tensor:
    """Raise unless ``t.ndim`` is one of ``ndims``."""
    if t.ndim not in tuple(ndims):
        raise InvalidInputError(
            f"{name} must have {' or '.join(str(n) for n in ndims)} dimensions, "
            f"got shape {tuple(t.shape)}"
        )
    return t


def check_train_data(
    X: object, y: object, *, y_dtype: torch.dtype = torch.float64
) -> tuple[torch.Tensor, torch.Tensor]:
    """Check a training set: ``X`` is ``n x d`` (a 1-d ``X`` is read as ``n x 1``), ``y``
    has ``n`` entries, both finite, ``n >= 1``.

    Returns:
        ``(X, y)`` as tensors, ``X`` of shape `n x d`, ``y`` of shape `n`.
    """
    Xt = check_finite(as_tensor(X, "X"), "X")
    yt = check_finite(as_tensor(y, "y", dtype=torch.float64), "y")
    if Xt.ndim == 1:
        Xt = Xt.unsqueeze(-1)
    check_ndim(Xt, "X", (2,))
    if yt.ndim == 2 and yt.shape[-1] == 1:
        yt = yt.squeeze(-1)
    check_ndim(yt, "y", (1,))
    if Xt.shape[0] != yt.shape[0]:
        raise InvalidInputError(
            f"X and y must have the same number of rows: X has {Xt.shape[0]}, "
            f"y has {yt.shape[0]}"
        )
    if Xt.shape[0] == 0:
        raise InvalidInputError("X and y are empty: at least one observation is needed")
    return Xt, yt.to(y_dtype)


def check_in_range(
    value: float, name: str, lo: float, hi: float, *, lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Raise unless ``lo <(=) value <(=) hi``; the message names ``name`` and the range."""
    ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok or not np.isfinite(value):
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise InvalidInputError(f"{name} must be in {lb}{lo}, {hi}{rb}, got {value!r}")
    return value
