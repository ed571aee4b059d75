"""Tests of the workspace grid, directions and start/target planes."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError
from tactgp.robot.workspace import DIRECTIONS, Workspace


def test_grid_sizes_and_values():
    ws = Workspace()
    assert ws.x_grid.shape == (16,)
    assert ws.y_grid.shape == (25,)
    np.testing.assert_allclose(ws.x_grid, 0.02 + 0.04 * np.arange(16))
    np.testing.assert_allclose(ws.y_grid, 0.02 + 0.04 * np.arange(25))
    np.testing.assert_allclose(ws.z_grid, [0.015, 0.03, 0.045, 0.06])


def test_directions_order_and_vectors():
    assert DIRECTIONS == ("X+", "Y-", "X-", "Y+")
    assert Workspace.DIRECTIONS == DIRECTIONS
    np.testing.assert_array_equal(Workspace.direction_vector("X+"), [1, 0, 0])
    np.testing.assert_array_equal(Workspace.direction_vector("Y-"), [0, -1, 0])
    np.testing.assert_array_equal(Workspace.direction_vector("X-"), [-1, 0, 0])
    np.testing.assert_array_equal(Workspace.direction_vector("Y+"), [0, 1, 0])


def test_candidate_counts_total_328():
    ws = Workspace()
    counts = {d: len(ws.candidates(d)) for d in DIRECTIONS}
    assert counts == {"X+": 100, "Y-": 64, "X-": 100, "Y+": 64}
    assert len(ws.all_candidates()) == 328


def test_candidates_raster_order_z_inner():
    c = Workspace().candidates("X+")
    np.testing.assert_allclose(c[:4, 0], 0.02)
    np.testing.assert_allclose(c[:4, 1], [0.015, 0.03, 0.045, 0.06])
    np.testing.assert_allclose(c[4, 0], 0.06)


@pytest.mark.parametrize("d", DIRECTIONS)
def test_start_target_planes_are_opposite_faces(d):
    ws = Workspace()
    c = ws.candidates(d)
    s, t = ws.start_point(d, c), ws.target_point(d, c)
    v = ws.direction_vector(d)
    np.testing.assert_allclose((t - s) @ v, ws.width(d))
    # The start and target differ only along d.
    np.testing.assert_allclose((t - s) - np.outer((t - s) @ v, v), 0.0, atol=1e-12)
    assert np.all(ws.contains_xy(s)) and np.all(ws.contains_xy(t))
    h_axis, z_axis = ws.plane_axes(d)
    np.testing.assert_allclose(s[:, h_axis], c[:, 0])
    np.testing.assert_allclose(s[:, z_axis], c[:, 1])


def test_start_points_specific():
    ws = Workspace()
    np.testing.assert_allclose(ws.start_point("X+", [0.5, 0.03]), [0.0, 0.5, 0.03])
    np.testing.assert_allclose(ws.start_point("X-", [0.5, 0.03]), [0.64, 0.5, 0.03])
    np.testing.assert_allclose(ws.start_point("Y-", [0.3, 0.03]), [0.3, 1.0, 0.03])
    np.testing.assert_allclose(ws.target_point("Y-", [0.3, 0.03]), [0.3, 0.0, 0.03])
    np.testing.assert_allclose(ws.start_point("Y+", [0.3, 0.03]), [0.3, 0.0, 0.03])
    assert ws.width("X+") == pytest.approx(0.64)
    assert ws.width("Y+") == pytest.approx(1.0)


def test_origin_shifts_everything():
    ws = Workspace(origin=(1.0, 2.0, 0.5))
    np.testing.assert_allclose(ws.x_grid[0], 1.02)
    np.testing.assert_allclose(ws.start_point("X+", [2.5, 0.53]), [1.0, 2.5, 0.53])


def test_contains_xy_margin():
    ws = Workspace()
    pts = np.array([[0.01, 0.5], [0.32, 0.5], [0.7, 0.5]])
    np.testing.assert_array_equal(ws.contains_xy(pts), [True, True, False])
    np.testing.assert_array_equal(ws.contains_xy(pts, margin=0.02), [False, True, False])


@pytest.mark.parametrize(
    "kwargs, bad",
    [
        ({"size": (0.64, 0.0, 0.1)}, "size"),
        ({"size": (-1.0, 1.0, 0.1)}, "size"),
        ({"step_xy": 2.0}, "2.0"),
        ({"step_xy": 0.0}, "step_xy"),
        ({"z_levels": (0.2,)}, "z_levels"),
    ],
)
def test_invalid_config_raises(kwargs, bad):
    with pytest.raises(ConfigError, match=bad):
        Workspace(**kwargs)


def test_unknown_direction_raises():
    with pytest.raises(ConfigError, match="Z\\+"):
        Workspace().candidates("Z+")
