"""Test doubles shared by the learning and recognition tests."""

from __future__ import annotations

import numpy as np
import torch


class ProbaStub:
    """Outputs each feature vector (normalised) as ``p(o | z)``; fit only sets classes_."""

    def fit(self, X, y) -> ProbaStub:
        self.classes_ = np.unique(np.asarray(y))
        return self

    def predict_proba(self, X) -> torch.Tensor:
        X = torch.as_tensor(X, dtype=torch.float64)
        return X / X.sum(-1, keepdim=True)
