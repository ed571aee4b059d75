"""The toy demo runs on defaults and reports a falling total variance."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.demo import initial_grid, main, run, toy_depth
from tactgp.robot.workspace import Workspace


def test_initial_grid_is_3x2_with_corners() -> None:
    C = Workspace().candidates("X+")
    idx = initial_grid(C, 3, 2)
    assert len(idx) == 6
    pts = C[idx]
    lo, hi = C.min(0), C.max(0)
    for corner in ([lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]):
        assert np.any(np.all(np.isclose(pts, corner), axis=1))


def test_toy_depth_hits_the_boxes() -> None:
    C = np.array([[0.2, 0.015], [0.2, 0.09], [0.7, 0.03], [0.5, 0.03]])
    np.testing.assert_allclose(toy_depth(C, 0.64), [0.20, 0.64, 0.40, 0.64])


@pytest.mark.parametrize("option", ["max_variance", "ivr"])
def test_demo_total_variance_falls(option: str) -> None:
    _, curves = run([f"acquisition/probe={option}", "demo.budget=4"])
    for curve in curves.values():
        assert len(curve) == 4
        # with fixed hyperparameters an extra observation never raises the variance
        assert all(b <= a + 1e-12 for a, b in zip(curve, curve[1:]))


def test_demo_bad_budget_exits_with_one_message(capsys) -> None:
    with pytest.raises(SystemExit, match=r"demo.budget must be a positive.*got -1"):
        main(["demo.budget=-1"])
