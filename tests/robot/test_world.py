"""Tests of the world builder: table, arm or mocap mount, gripper, scene objects."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError, RobotError, SceneError
from tactgp.robot import gripper
from tactgp.robot.kinematics import ArmToolDriver, quat_to_mat
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.world import (
    build_world,
    home_wrist_pose,
    probing_wrist_pose,
)


@pytest.fixture(scope="module")
def arm_world():
    scene = Scene([PlacedObject("glass_block", (0.3, 0.5), 0.0)])
    return build_world(scene)


def test_world_options_and_contents(arm_world):
    w = arm_world
    m = w.sim.model
    assert m.opt.timestep == pytest.approx(gripper.TIMESTEP)
    assert m.opt.cone == 1  # elliptic
    assert m.opt.impratio == pytest.approx(1.0)
    assert isinstance(w.tool, ArmToolDriver)
    assert w.object_names == ["glass_block"]
    assert len(w.object_geoms["glass_block"]) >= 3
    # The table top is z = 0.
    tg = w.table_geom
    assert m.geom_pos[tg][2] + m.geom_size[tg][2] == pytest.approx(0.0)


def test_starts_at_home_pose_at_rest(arm_world):
    w = arm_world
    pos, quat = w.tool.pose()
    hp, hq = home_wrist_pose(w.workspace)
    np.testing.assert_allclose(pos, hp, atol=1e-9)
    np.testing.assert_allclose(quat_to_mat(quat), quat_to_mat(hq), atol=1e-9)
    w.sim.step(200)
    np.testing.assert_allclose(w.tool.pose()[0], hp, atol=1e-3)
    assert w.sim.data.ncon == 0 or all(
        w.sim.model.geom_bodyid[c.geom1] != w.wrist_body for c in w.sim.data.contact
    )


def test_probing_pose_puts_finger_a_lead_at_point(arm_world):
    w = arm_world
    d = np.array([0.0, -1.0, 0.0])
    p = np.array([0.3, 1.0, 0.03])
    w.tool.reset(*probing_wrist_pose(d, p))
    site = w.hand.site["A"]
    lead = w.sim.data.site_xpos[site] + gripper.DOME_RADIUS * d
    np.testing.assert_allclose(lead, p, atol=1e-6)
    # The sensor's normal faces the direction.
    np.testing.assert_allclose(w.sim.data.site_xmat[site].reshape(3, 3)[:, 2], d, atol=1e-9)


def test_mocap_mount_holds_the_hand():
    w = build_world(mount="mocap")
    hp, _ = home_wrist_pose(w.workspace)
    w.sim.step(400)
    np.testing.assert_allclose(w.tool.pose()[0], hp, atol=3e-3)


def test_bad_mount_and_scene_raise():
    with pytest.raises(ConfigError, match="legs"):
        build_world(mount="legs")
    with pytest.raises(SceneError, match="no_such_thing"):
        build_world(Scene([PlacedObject("no_such_thing", (0.3, 0.5), 0.0)]))


def test_arm_tool_driver_follows_a_straight_line(arm_world):
    w = arm_world
    d = np.array([1.0, 0.0, 0.0])
    start, end = np.array([0.05, 0.9, 0.08]), np.array([0.25, 0.9, 0.08])
    w.tool.reset(*probing_wrist_pose(d, start))
    worst = 0.0
    n = 400  # 1.2 s at 333 Hz: 0.17 m/s
    for i in range(n + 1):
        p = start + (end - start) * i / n
        pos, quat = probing_wrist_pose(d, p)
        w.tool.set_target(pos, quat)
        w.sim.step(6)
        flange = w.tool.pose()[0]
        off_line = (flange - pos) - np.dot(flange - pos, d) * d
        worst = max(worst, float(np.linalg.norm(off_line)))
    w.sim.step(200)
    np.testing.assert_allclose(w.tool.pose()[0], pos, atol=1e-3)
    # Tracking lags along the line, but the flange stays on it.
    assert worst < 2e-3


def test_arm_tool_driver_unreachable_target_raises(arm_world):
    _, quat = home_wrist_pose(arm_world.workspace)
    with pytest.raises(RobotError, match=r"3\.5"):
        arm_world.tool.set_target(np.array([3.5, 0.5, 0.3]), quat)
