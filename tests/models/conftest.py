"""Shared setup of the model tests."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Run each model test on one torch thread, then restore the setting.

    The matrices here are tiny (at most a few hundred rows); a second OpenMP thread buys
    nothing and, on a shared 2-core runner, a busy-waiting thread pool made the SVGP fit
    ten times slower.
    """
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
