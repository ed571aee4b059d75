"""Shared test setup."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True)
def _restore_torch_threads():
    """Experiments set one torch thread per worker; keep that from leaking into later
    tests, whose numerics (BoTorch's L-BFGS-B line search) can depend on it."""
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)
