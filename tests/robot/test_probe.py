"""Tests of the dynamic and geometric probes and of the segments' reachability."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError, RobotError
from tactgp.robot.kinematics import ArmKinematics
from tactgp.robot.objects import PAD_INSET
from tactgp.robot.probe import (
    ProbeConfig,
    dynamic_probe,
    geometric_probe,
    reachability,
)
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.sensors import SensorConfig, SensorModel
from tactgp.robot.workspace import Workspace
from tactgp.robot.world import build_world

# glass_block: 0.12 x 0.05 x 0.07 m, the stiffest pads (8000 N/m).
GLASS = PlacedObject("glass_block", (0.3, 0.5), 0.0)


@pytest.fixture(scope="module")
def glass_world():
    return build_world(Scene([GLASS]))


@pytest.fixture(scope="module")
def mixed_world():
    scene = Scene([
        PlacedObject("glass_block", (0.2, 0.25), 0.4),
        PlacedObject("rubber_block", (0.42, 0.55), 1.2),
        PlacedObject("wood_block", (0.25, 0.8), -0.3),
    ])
    return build_world(scene)


# (direction, candidate, true depth of the glass block's face along the probe line)
FACES = [
    ("X+", (0.5, 0.03), 0.3 - 0.06),
    ("Y-", (0.3, 0.045), 1.0 - (0.5 + 0.025)),
    ("X-", (0.5, 0.06), 0.64 - (0.3 + 0.06)),
]


@pytest.mark.parametrize("direction, candidate, depth", FACES)
def test_dynamic_probe_contact_within_2mm_of_surface(glass_world, direction, candidate, depth):
    sensor = SensorModel(SensorConfig(noise_std=0.02), seed=1)
    p = dynamic_probe(glass_world, direction, candidate, sensor=sensor)
    assert p.mode == "dynamic" and p.contact is not None
    assert abs(p.depth - depth) < 2e-3
    # The contact point lies on the probe line, at the reported depth.
    np.testing.assert_allclose(p.contact, p.start + p.depth * p.direction, atol=2e-3)
    # Contact was declared at the first sample over delta = 0.5 N.
    f = np.linalg.norm(p.forces, axis=1)
    first = int(np.argmax(f > 0.5))
    assert first > 0 and np.all(f[:first] <= 0.5)
    assert np.all(np.diff(p.time) > 0)


def test_dynamic_probe_no_contact_in_free_space(glass_world):
    ws = glass_world.workspace
    p = dynamic_probe(glass_world, "X+", (0.9, 0.015))
    assert p.contact is None
    assert p.depth == pytest.approx(ws.width("X+"))
    np.testing.assert_allclose(p.target, [0.64, 0.9, 0.015])
    assert np.linalg.norm(p.forces, axis=1).max() < 0.5


@pytest.fixture()
def fresh_glass_world():
    return build_world(Scene([GLASS]))


@pytest.mark.parametrize("direction, candidate, depth", FACES)
def test_geometric_probe_hits_faces_exactly(fresh_glass_world, direction, candidate, depth):
    g = geometric_probe(fresh_glass_world, direction, candidate)
    assert g.mode == "geometric"
    assert g.depth == pytest.approx(depth, abs=1e-6)


def test_geometric_probe_sweeps_the_dome_past_edges(fresh_glass_world):
    # 5 mm beside the block's side face (y = 0.525), the dome (r = 10 mm) still clips the
    # vertical edge of the side pad, whose end is PAD_INSET short of the end face: the
    # leading point is then r - sqrt(r^2 - 5 mm^2) past that end.
    g = geometric_probe(fresh_glass_world, "X+", (0.530, 0.03))
    r = 0.010
    expected = 0.24 + PAD_INSET + r - np.sqrt(r**2 - 0.005**2)
    assert g.depth == pytest.approx(expected, abs=1e-6)
    assert geometric_probe(fresh_glass_world, "X+", (0.540, 0.03)).contact is None


def test_geometric_agrees_with_dynamic_within_2mm(mixed_world):
    probes = [("X+", (0.25, 0.03)), ("X-", (0.55, 0.045)), ("Y-", (0.25, 0.015)),
              ("Y+", (0.42, 0.06)), ("X+", (0.8, 0.03)), ("Y+", (0.62, 0.03))]
    hits = 0
    for d, c in probes:
        dyn = dynamic_probe(mixed_world, d, c)
        geo = geometric_probe(mixed_world, d, c)
        assert (dyn.contact is None) == (geo.contact is None), (d, c)
        assert abs(dyn.depth - geo.depth) < 2e-3, (d, c, dyn.depth, geo.depth)
        hits += dyn.contact is not None
    assert hits >= 4


def test_all_328_segments_reachable():
    reach = reachability(ArmKinematics(), Workspace(), n=26)
    assert len(reach) == 328
    bad = [(r.direction, r.candidate.tolist(), r.reason) for r in reach if not r.reachable]
    assert bad == []
    assert min(r.min_palm_z for r in reach) > 0.075


@pytest.mark.slow
def test_all_328_segments_reachable_fine():
    assert all(r.reachable for r in reachability(ArmKinematics(), Workspace(), n=101))


def test_unreachable_probe_raises_naming_the_segment():
    world = build_world()
    # A workspace 2 m away from the arm: its segments are out of reach.
    world.workspace = Workspace(origin=(2.0, 0.0, 0.0))
    with pytest.raises(RobotError, match=r"\[2\.0, 0\.5, 0\.03\]"):
        dynamic_probe(world, "X+", (0.5, 0.03))


def test_probe_config_validation():
    with pytest.raises(ConfigError, match="speed"):
        ProbeConfig(speed=0.0)


def test_mocap_mount_probe_and_timestep_restored():
    world = build_world(Scene([GLASS]), mount="mocap")
    dt = world.sim.model.opt.timestep
    p = dynamic_probe(world, "X+", (0.5, 0.03))
    assert abs(p.depth - 0.24) < 2e-3
    assert world.sim.model.opt.timestep == dt


def test_contact_object_names_the_touched_object(mixed_world):
    # Y+ at x = 0.42 meets rubber_block (centre (0.42, 0.55)); X+ at y = 0.8 wood_block.
    for d, c, name in [("Y+", (0.42, 0.03), "rubber_block"), ("X+", (0.8, 0.03), "wood_block")]:
        for mode in ("geometric", "dynamic"):
            probe = dynamic_probe if mode == "dynamic" else geometric_probe
            p = probe(mixed_world, d, c)
            assert p.contact_object == name, (d, c, mode, p.contact_object)
    assert geometric_probe(mixed_world, "X+", (0.98, 0.03)).contact_object is None
