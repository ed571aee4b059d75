"""Tests of the TactileRobot facade: probes, the grasping actions, divergence handling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tactgp.errors import ConfigError, PhysicsDivergenceError, SceneError
from tactgp.robot.objects import pad_joint_name
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ActionSignals, ProbeSignals


@pytest.fixture(scope="module")
def robot():
    return TactileRobot(Scene([PlacedObject("wood_block", (0.3, 0.5), 0.3)]), seed=0)


def test_probe_modes_return_probe_signals(robot):
    geo = robot.probe("Y-", (0.3, 0.03), mode="geometric")
    dyn = robot.probe("Y-", (0.3, 0.03))
    assert isinstance(dyn, ProbeSignals) and dyn.mode == "dynamic"
    assert geo.mode == "geometric" and len(geo.time) == 0
    assert dyn.contact is not None and abs(dyn.depth - geo.depth) < 2e-3
    with pytest.raises(ConfigError, match="sonar"):
        robot.probe("Y-", (0.3, 0.03), mode="sonar")
    with pytest.raises(ConfigError, match="Z-"):
        robot.probe("Z-", (0.3, 0.03))


def test_true_estimate(robot):
    est = robot.true_estimate("wood_block")
    np.testing.assert_allclose(est.centre[:2], [0.3, 0.5], atol=2e-3)
    assert est.yaw == pytest.approx(0.3, abs=0.01)


def test_press_delegates_to_actions_with_the_arm(robot):
    est = robot.true_estimate("wood_block")
    sig = robot.press(est)
    assert isinstance(sig, ActionSignals) and sig.kind == "press"
    assert sig.forces.shape[:2] == (3, 3) and sig.forces.shape[2] == len(sig.time)
    assert "press" in sig.phases


@pytest.mark.slow
def test_slide_and_lift_delegate(robot):
    est = robot.true_estimate("wood_block")
    assert robot.slide(est).kind == "slide"
    assert robot.lift(est, 0.0).kind == "lift"


def test_divergence_is_raised_not_returned():
    robot = TactileRobot(Scene([PlacedObject("glass_block", (0.3, 0.5), 0.0)]))
    m, d = robot.sim.model, robot.sim.data
    # A pad spring stiff beyond any timestep, released from a compressed position.
    j = m.joint(pad_joint_name("glass_block", 1)).id
    m.jnt_stiffness[j] = 1e30
    d.qpos[m.jnt_qposadr[j]] = -0.003
    with pytest.raises(PhysicsDivergenceError, match="diverged"):
        robot.probe("X+", (0.5, 0.03))


def test_touching_scene_needs_min_gap_zero():
    scene = Scene.from_yaml(
        Path(__file__).parents[2] / "tactgp/data/scenes/example_5_touching.yaml")
    with pytest.raises(SceneError, match=r"only 0.2 mm from object 0.*minimum gap is 20.0 mm"):
        TactileRobot(scene)
    robot = TactileRobot(scene, min_gap=0.0)
    assert len(robot.world.object_geoms) == 5
