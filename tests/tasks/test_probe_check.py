"""The geometric probe stands for the simulated one on whole explorations (slow: each scene
is explored with E1's budgets twice, once with every probe simulated)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from tactgp.config import compose_config
from tactgp.errors import ConfigError
from tactgp.robot.objects import load_catalogue
from tactgp.robot.scene import generate_scene
from tactgp.tasks.from_config import make_workspace
from tactgp.tasks.probe_check import compare_probe_modes

# Scenes 0, 1 and 2 are the test's scenes from before the probe changes (1 and 2 were then
# strict xfails: oblique contacts on compliant pads went 3.1 / 4.2 mm deeper in the dynamic
# probe, which took the contact at the threshold sample, and its leading point ran up to
# 0.7 mm off the line). With the contact taken at the touch's onset and the arm servos
# given a controller's feed-forward (tactgp/robot/probe.py), measured 2026-12-17 (with
# select_discrete's tie tolerance): every dynamic contact lies within 0.42 mm of the swept
# probe's against the objects where they then were (in situ), and scenes 0 and 1 agree in
# everything. Scene 2 does not, for two reasons that are not the probe's; the figures are
# in docs/simulation.md, "The geometric probe on whole explorations". Re-run 2026-12-25 with
# the probe on its joint path behind the arm's repeatability wrapper and contacts in the
# robot's own frame (docs/simulation.md, "The probe behind the repeatability wrapper"):
# the same outcomes, every figure within 0.45 mm of the first run's.
_DRIFT_ON_A_GRAZING_FACE = pytest.mark.xfail(
    strict=True, reason="scene 2: plastic_box drifts 0.51 mm over the 220 dynamic probes "
    "(pushes far below the 2 mm per-probe limit), and its Y+ probes at x = 0.5 m meet an "
    "end face 10.5 degrees off the path, where the swept depth changes 5.4 mm per mm of "
    "sideways shift: one pair of contacts lies 2.7 mm apart")
_MERGE_ON_A_KNIFE_EDGE = pytest.mark.xfail(
    strict=True, reason="scene 2: the localisation merges rubber_bar_ribbed's and "
    "rubber_block's fragments in the geometric run (5 clusters) and not in the dynamic one "
    "(6), on contacts within 0.23 mm of each other in situ; neither run localises")

SEEDS = [0, 1, 2]


@functools.cache
def _compare(seed: int) -> dict:
    cfg = compose_config([f"seed={seed}", "run.rerun=false"])
    assert (cfg.explore.budget_x, cfg.explore.budget_y) == (60, 40)
    scene = generate_scene(load_catalogue(), 5, seed, make_workspace(cfg))
    return compare_probe_modes(cfg, scene)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_dynamic_and_geometric_probes_agree_on_whole_explorations(seed) -> None:
    """E1's budgets (60 / 40 after the initial grids, 220 probes): the same candidates in
    the same order, the same probes touching the same objects, every contact felt by
    finger A, each dynamic contact within 2 mm of the swept probe's against the objects
    where they then were, and no object moved by any of the 220 simulated probes."""
    out = _compare(seed)
    assert out["probes"] == 220 and out["same_order"]
    assert out["contact_mismatch"] == 0 and out["contacts"] > 60
    assert out["in_situ_distance"]["max"] < 2e-3
    assert out["fingers"]["dynamic"] == out["fingers"]["geometric"] == {"A": out["contacts"]}
    assert out["moved"]["moves"] == 0 and out["moved"]["actions_checked"] == 220


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, pytest.param(2, marks=_DRIFT_ON_A_GRAZING_FACE)])
def test_the_two_runs_contacts_agree_within_2mm(seed) -> None:
    """Probe by probe, the dynamic run's contacts within 2 mm of the geometric run's (whose
    objects never move)."""
    out = _compare(seed)
    assert out["contact_mismatch"] == 0
    assert out["contact_distance"]["max"] < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, pytest.param(2, marks=_MERGE_ON_A_KNIFE_EDGE)])
def test_the_two_runs_localise_alike(seed) -> None:
    """The same clusters, both runs localising the same objects, with the same boxes."""
    out = _compare(seed)
    assert out["same_clusters"]
    assert out["objects"]["dynamic"] == out["objects"]["geometric"]
    assert out["localised"]["dynamic"] == out["localised"]["geometric"]
    # The box fit may turn a contact within its fit tolerance in or out of a face: the
    # boxes agree to a fraction of the localisation criterion (30 mm / 15 degrees).
    for name, diff in out["box_differences"].items():
        assert diff["centre"] < 0.01 and diff["yaw"] < np.radians(3.0), (name, diff)


def test_the_comparison_needs_fixed_hyperparameters() -> None:
    cfg = compose_config(["model/regression=exact"])
    scene = generate_scene(load_catalogue(), 2, 0, make_workspace(cfg))
    with pytest.raises(ConfigError, match="fixed GP hyperparameters"):
        compare_probe_modes(cfg, scene)
