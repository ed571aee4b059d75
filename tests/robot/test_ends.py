"""Touching the end faces (tactgp/robot/ends.py) on the simulated robot: the touched
length and centre against the simulator's true pose."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError, RobotError
from tactgp.robot.ends import AroundTouchOptions, EndTouchOptions, GapTouchOptions
from tactgp.robot.probe import probe_line
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate


def _robot(name: str, yaw: float) -> TactileRobot:
    return TactileRobot(Scene([PlacedObject(name, (0.32, 0.5), yaw)]), seed=0)


@pytest.mark.parametrize("name, yaw, shift, stretch", [
    ("glass_block", 1.3, 0.006, 0.004), ("sponge_bar", 0.4, -0.009, -0.006)])
def test_touched_ends_give_the_true_length_and_centre(name, yaw, shift, stretch):
    robot = _robot(name, yaw)
    true = robot.true_estimate(name)
    u = np.array([np.cos(true.yaw), np.sin(true.yaw), 0.0])
    est = ObjectEstimate(centre=true.centre + shift * u, size=true.size + np.array([stretch, 0, 0]),
                         yaw=true.yaw)
    r = robot.touch_ends(est)
    assert r.estimate.size[0] == pytest.approx(true.size[0], abs=3e-4)
    assert np.dot(r.estimate.centre - true.centre, u) == pytest.approx(0.0, abs=3e-4)
    assert r.shift == pytest.approx(-shift, abs=3e-4)
    assert r.length_change == pytest.approx(-stretch, abs=3e-4)
    # only the length and the centre along it change
    assert np.array_equal(r.estimate.size[1:], est.size[1:]) and r.estimate.yaw == est.yaw
    assert robot.disturbances == []


@pytest.mark.parametrize("stretch", [-0.09, 0.12])
def test_ends_far_from_a_bad_box_are_found(stretch):
    # A box 45 mm too short per end (the start at 30 mm lies inside the bar: the far start
    # is used) and one 60 mm too long per end (the probe reaches 80 mm past the estimate).
    robot = _robot("wood_bar_grooved", 0.5)
    true = robot.true_estimate("wood_bar_grooved")
    est = ObjectEstimate(centre=true.centre, size=true.size + np.array([stretch, 0, 0]),
                         yaw=true.yaw)
    r = robot.touch_ends(est)
    assert r.estimate.size[0] == pytest.approx(true.size[0], abs=5e-4)
    assert np.linalg.norm(r.estimate.centre[:2] - true.centre[:2]) < 5e-4
    assert robot.disturbances == []


def test_a_touch_far_from_its_estimate_is_refused():
    robot = _robot("glass_block", 0.0)
    true = robot.true_estimate("glass_block")
    # a box 40 mm too long on both ends: no face within reach past either estimated end
    est = ObjectEstimate(centre=true.centre, size=true.size + np.array([0.08, 0, 0]), yaw=true.yaw)
    with pytest.raises(RobotError, match=r"end touch \(\+ end\)"):
        robot.touch_ends(est, EndTouchOptions(reach=0.02))


def test_bad_settings_name_themselves():
    with pytest.raises(ConfigError, match="end touch clearance must be positive"):
        EndTouchOptions(clearance=0.0)
    with pytest.raises(ConfigError, match="height_fraction must be in"):
        EndTouchOptions(height_fraction=1.0)
    robot = _robot("glass_block", 0.0)
    with pytest.raises(ConfigError, match="horizontal unit vector"):
        probe_line(robot.world, np.array([0.2, 0.5, 0.03]), np.array([0.0, 0.0, 1.0]), 0.05)


def test_com_search_over_the_touched_length_recovers_eta():
    from tactgp.robot.objects import load_catalogue
    from tactgp.tasks.perceive import measure_com

    name = "wood_bar_weighted"
    robot = _robot(name, 0.7)
    true = robot.true_estimate(name)
    u = np.array([np.cos(true.yaw), np.sin(true.yaw), 0.0])
    # an estimate 8 mm off along the length and 6 mm too long
    est = ObjectEstimate(centre=true.centre + 0.008 * u, size=true.size + np.array([0.006, 0, 0]),
                         yaw=true.yaw)
    plain = measure_com(robot, est)
    touched = measure_com(_robot(name, 0.7), est, touch_ends=True)
    assert touched.ends is not None and "refused" not in touched.ends
    assert plain.ends is None
    assert touched.length == pytest.approx(true.size[0], abs=5e-4)
    expect = load_catalogue()[name].eta  # the catalogue's l_s / l_l
    assert abs(touched.eta - expect) < 0.02
    assert abs(touched.eta - expect) < abs(plain.eta - expect) - 0.02


@pytest.mark.parametrize("name, yaw, across, narrower", [
    ("foam_ribbed", 0.3, 0.008, 0.025), ("glass_block", 1.9, -0.012, 0.030)])
def test_touched_sides_give_the_true_width_and_centre(name, yaw, across, narrower):
    # The localisation's worst boxes: too narrow (a split bar) and off across the width.
    robot = _robot(name, yaw)
    true = robot.true_estimate(name)
    n = np.array([-np.sin(true.yaw), np.cos(true.yaw), 0.0])
    est = ObjectEstimate(centre=true.centre + across * n,
                         size=true.size - np.array([0, narrower, 0]), yaw=true.yaw)
    r = robot.touch_sides(est)
    assert r.estimate.size[1] == pytest.approx(true.size[1], abs=5e-4)
    assert np.dot(r.estimate.centre - true.centre, n) == pytest.approx(0.0, abs=3e-4)
    assert r.length_change == pytest.approx(narrower, abs=5e-4)
    assert r.estimate.size[0] == est.size[0] and r.estimate.yaw == est.yaw
    assert robot.disturbances == []


def test_side_touch_over_empty_table_is_refused():
    robot = _robot("glass_block", 0.0)
    true = robot.true_estimate("glass_block")
    est = ObjectEstimate(centre=true.centre + np.array([0.0, 0.15, 0.0]), size=true.size,
                         yaw=true.yaw)
    with pytest.raises(RobotError, match=r"side touch \(\+ side\): no face"):
        robot.touch_sides(est)


def test_bad_around_settings_name_themselves():
    with pytest.raises(ConfigError, match="touch_around directions must be an integer >= 4"):
        AroundTouchOptions(directions=3)
    with pytest.raises(ConfigError, match="touch_around overshoot must be positive"):
        AroundTouchOptions(overshoot=-0.01)
    with pytest.raises(ConfigError, match="touch_around height_fraction"):
        AroundTouchOptions(height_fraction=0.0)


def test_touching_around_empty_table_is_refused():
    robot = TactileRobot(Scene([PlacedObject("glass_block", (0.15, 0.2), 0.0)]), seed=0)
    est = ObjectEstimate(centre=np.array([0.45, 0.7, 0.035]),
                         size=np.array([0.12, 0.05, 0.07]), yaw=0.0)
    with pytest.raises(RobotError, match="no probe of 6 met anything"):
        robot.touch_around(est, AroundTouchOptions(directions=6))


@pytest.mark.parametrize("gap, yaw", [(0.025, 1.9), (0.030, 0.4)])
def test_the_faces_across_a_gap_are_touched(gap, yaw):
    """A 240 x 40 mm bar and a 200 x 70 mm bar side by side ``gap`` apart, one box around
    both: the finger found in the gap touches the bar's face and its neighbour's, each at
    its true position across (the scene's geometry) within 1 mm."""
    u = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-u[1], u[0]])
    c = np.array([0.32, 0.5])
    robot = TactileRobot(Scene([
        PlacedObject("rubber_bar_ribbed", tuple(c - n * (0.02 + gap / 2)), yaw),
        PlacedObject("glass_ribbed", tuple(c + n * (0.035 + gap / 2)), yaw)]), seed=0)
    mid = c + n * (0.035 - 0.02) / 2   # the middle of the 40 + gap + 70 mm box
    box = ObjectEstimate(centre=np.r_[mid, 0.035], size=np.array([0.24, 0.11 + gap, 0.07]),
                         yaw=yaw + 0.03)
    g = robot.touch_gap(box, 0)
    assert len(g.contacts) == 4 and len(g.starts) == 4
    across = (g.contacts[:, :2] - c) @ n
    way = g.directions @ n
    np.testing.assert_allclose(across[way < 0], -gap / 2, atol=0.001)
    np.testing.assert_allclose(across[way > 0], gap / 2, atol=0.001)
    assert set(g.objects) == {"rubber_bar_ribbed", "glass_ribbed"}


def test_no_gap_inside_one_object():
    robot = TactileRobot(Scene([PlacedObject("rubber_grip_bar", (0.32, 0.5), 0.7)]), seed=0)
    true = robot.true_estimate("rubber_grip_bar")
    for axis in (0, 1):
        with pytest.raises(RobotError, match="finger A fits nowhere inside the 260 x 45 mm"):
            robot.touch_gap(true, axis)


def test_bad_gap_settings_name_themselves():
    robot = TactileRobot(Scene([PlacedObject("glass_block", (0.32, 0.5), 0.0)]), seed=0)
    with pytest.raises(ConfigError, match=r"touch_gap axis must be 0 .* got 2"):
        robot.touch_gap(robot.true_estimate("glass_block"), 2)
    with pytest.raises(ConfigError, match="touch_gap step must be positive"):
        GapTouchOptions(step=0.0)
    with pytest.raises(ConfigError, match=r"touch_gap along must be fractions in \(-0.5, 0.5\)"):
        GapTouchOptions(along=(0.6,))
