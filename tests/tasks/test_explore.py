"""Algorithm 1 (tactgp.tasks.explore): the loop on a fake probe, and on the robot."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tactgp.acquisition.base import tie_tolerance
from tactgp.config import compose_config
from tactgp.errors import ConfigError
from tactgp.models import IncrementalGPR
from tactgp.robot.objects import load_catalogue
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ProbeSignals
from tactgp.robot.workspace import Workspace
from tactgp.tasks.explore import (
    ReferenceGP,
    explore,
    explore_direction,
    initial_grid,
    localise_exploration,
)

WS = Workspace()


def node(group: str, option: str):
    cfg = compose_config([f"{group}={option}"])
    return cfg.model.regression if group.startswith("model") else cfg.acquisition.probe


def fake_probe(direction: str, c: np.ndarray) -> ProbeSignals:
    """A wall at depth 0.3 m for the first start-plane coordinate below 0.5, else nothing."""
    start = WS.start_point(direction, c)
    d = WS.direction_vector(direction)
    hit = c[0] < 0.5
    depth = 0.3 if hit else WS.width(direction)
    return ProbeSignals(start=start, direction=d, target=WS.target_point(direction, c),
                        contact=start + depth * d if hit else None, depth=depth,
                        mode="geometric", contact_object="wall" if hit else None)


@pytest.mark.parametrize(("direction", "m", "n", "count"), [("X+", 3, 2, 6), ("Y-", 2, 2, 4)])
def test_initial_grid_has_the_corners(direction, m, n, count) -> None:
    C = WS.candidates(direction)
    idx = initial_grid(C, m, n)
    assert len(idx) == count
    lo, hi = C.min(0), C.max(0)
    for corner in ([lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]):
        assert np.any(np.all(np.isclose(C[idx], corner), axis=1))
    if m == 3:  # the middle column of the 3 x 2 grid: y = (0.02 + 0.98) / 2, a grid point
        assert np.sum(np.isclose(C[idx][:, 0], 0.50)) == 2


def test_max_variance_loop_probes_each_point_once_and_variance_falls() -> None:
    r = explore_direction(fake_probe, WS, "X+", node("model/regression", "incremental"),
                          node("acquisition/probe", "max_variance"), budget=30)
    assert len(r.order) == 36 and len(set(r.order)) == 36
    assert r.n_initial == 6
    assert len(r.reference_variance) == 31
    # fixed hyperparameters: an observation never raises the total variance
    assert np.all(np.diff(r.reference_variance) <= 1e-12)
    # with the reference's own hyperparameters the two totals coincide
    np.testing.assert_allclose(r.total_variance, r.reference_variance, rtol=1e-9)
    # the recorded total equals a from-scratch GP on the probed points
    C = torch.as_tensor(r.candidates)
    ref = ReferenceGP()
    gp = IncrementalGPR(C[r.order], torch.as_tensor(r.depths), lengthscale=ref.lengthscale,
                        outputscale=ref.outputscale, noise=ref.noise, candidates=C)
    assert float(gp.total_variance()) == pytest.approx(r.reference_variance[-1], rel=1e-9)
    # contacts are where the wall is
    cloud = r.tactile_point_cloud
    assert len(cloud) == sum(1 for i in r.order if r.candidates[i, 0] < 0.5)
    np.testing.assert_allclose(cloud[:, 0], 0.3)


@pytest.mark.parametrize("probe_option", ["max_variance", "ivr"])
def test_exact_mle_loop_records_the_models_own_posterior(probe_option) -> None:
    """The loop's total variance of the exact MLE model (E1's) is its posterior's, and
    each probe is the acquisition's argmax over the points not yet probed; both checked
    against BoTorch's ``model.posterior`` at every step."""
    seen = []

    def observer(result, model, ref) -> None:
        C = torch.as_tensor(result.candidates)
        with torch.no_grad():
            var = model.posterior(C).variance.reshape(-1)
        seen.append((float(var.sum()), result.total_variance[-1], var, list(result.order)))

    r = explore_direction(fake_probe, WS, "Y-", node("model/regression", "exact"),
                          node("acquisition/probe", probe_option), budget=6,
                          observer=observer)
    assert len(seen) == 7 and len(r.order) == 10
    for total, recorded, _, _ in seen:
        assert recorded == pytest.approx(total, rel=1e-12)
    if probe_option == "max_variance":
        for (_, _, var, order), nxt in zip(seen, r.order[r.n_initial:]):
            free = torch.ones_like(var, dtype=torch.bool)
            free[order] = False
            masked = torch.where(free, var, -torch.inf)
            best = float(masked.max())
            # the argmax, ties (within round-off of the best) going to the lowest index
            tied = torch.nonzero(masked >= best - tie_tolerance(best)).reshape(-1)
            assert nxt == int(tied[0])
            assert float(var[nxt]) == pytest.approx(best, rel=1e-12)


def test_raster_follows_columns_after_the_initial_grid() -> None:
    r = explore_direction(fake_probe, WS, "Y-", node("model/regression", "incremental"),
                          node("acquisition/probe", "raster"), budget=5)
    chosen = r.order[r.n_initial:]
    expected = [i for i in range(len(r.candidates)) if i not in r.order[:r.n_initial]][:5]
    assert chosen == expected


def test_tau_stops_the_direction_early() -> None:
    r = explore_direction(fake_probe, WS, "Y+", node("model/regression", "incremental"),
                          node("acquisition/probe", "max_variance"), budget=60, tau=0.5)
    assert r.stopped_by == "tau"
    assert r.total_variance[-1] < 0.5 <= r.total_variance[-2]
    assert len(r.order) - r.n_initial == len(r.total_variance) - 1 < 60


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"budget": 0}, r"budget for X\+ must be a positive number of probes, got 0"),
    ({"budget": 5, "tau": -1.0}, r"tau must be >= 0 \(m\^2\), got -1.0"),
    ({"budget": 5, "initial": (0, 2)}, r"initial grid must be at least 1 x 1, got 0 x 2"),
])
def test_bad_settings_are_config_errors(kwargs, message) -> None:
    with pytest.raises(ConfigError, match=message):
        explore_direction(fake_probe, WS, "X+", node("model/regression", "incremental"),
                          node("acquisition/probe", "max_variance"), **kwargs)


def test_unknown_direction() -> None:
    with pytest.raises(ConfigError, match=r"unknown direction 'Z\+'"):
        explore(fake_probe, WS, node("model/regression", "incremental"),
                node("acquisition/probe", "max_variance"), directions=("Z+",),
                budgets={"Z+": 3})


# Three catalogue objects, far apart (more than the 0.12 m mean-shift bandwidth) and
# no taller than the top probe level, so every face is touched.
SEPARATED = Scene([
    PlacedObject("plastic_bar_fine", (0.20, 0.22), 0.3),
    PlacedObject("wood_block", (0.45, 0.55), 1.2),
    PlacedObject("glass_ribbed", (0.22, 0.80), 2.6),
])


def test_well_separated_scene_is_localised_by_touch() -> None:
    catalogue = load_catalogue()
    robot = TactileRobot(SEPARATED, catalogue=catalogue)
    result = explore(lambda d, c: robot.probe(d, c, mode="geometric"), WS,
                     node("model/regression", "incremental"),
                     node("acquisition/probe", "max_variance"),
                     budgets={"X+": 30, "Y-": 20, "X-": 30, "Y+": 20})
    report = localise_exploration(result, bandwidth=0.12, scene=SEPARATED,
                                  catalogue=catalogue)
    assert len(report["objects"]) == 3
    assert report["nmi"] == pytest.approx(1.0)
    assert report["localised"]
    for obj in report["objects"]:
        true = catalogue[obj["true_object"]]
        assert obj["centre_error"] < 0.020, obj
        assert np.degrees(obj["yaw_error"]) < 10, obj
        assert np.all(np.abs(obj["size_error"]) < 0.020), (obj, true.size)


def test_recut_option_localises_a_pair_side_by_side_on_the_robot() -> None:
    # The hard study's close-pair scene of tuning seed 205: wood_block (140 x 60 mm) and
    # wood_block_ribbed (180 x 50 mm) side by side, 18.5 mm apart; the paper's budgets and
    # grids. Without the re-cut the pair comes out as two near-square boxes across both.
    from tactgp.tasks.from_config import localisation_settings
    from tactgp.tasks.scene_families import family_scene

    catalogue = load_catalogue()
    scene = family_scene("close_pairs", catalogue, 205, WS)
    robot = TactileRobot(scene, catalogue=catalogue, min_gap=0.0)
    result = explore(lambda d, c: robot.probe(d, c, mode="geometric"), WS,
                     node("model/regression", "incremental"),
                     node("acquisition/probe", "max_variance"),
                     budgets={"X+": 60, "Y-": 40, "X-": 60, "Y+": 40},
                     initial={"X+": (3, 2), "X-": (3, 2), "Y-": (2, 2), "Y+": (2, 2)})
    reports = {}
    for recut in ("false", "true"):
        settings = localisation_settings(compose_config([f"localisation.recut={recut}"]))
        assert settings["recut"] is (recut == "true")
        reports[recut] = localise_exploration(result, scene=scene, catalogue=catalogue,
                                              workspace=WS, **settings)
    assert not reports["false"]["localised"]
    assert reports["true"]["localised"]  # 5 boxes, each within 30 mm / 15 degrees
    assert len(reports["true"]["objects"]) == 5
