"""Tests of the gripper model: names, counts, postures, geometry, sensor frames."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tactgp.errors import InvalidInputError
from tactgp.robot import gripper as gr
from tactgp.robot.actions import wrist_quat_for_yaw
from tactgp.robot.signals import FINGERS
from tests.robot.hand_world import build_hand_world


@pytest.fixture(scope="module")
def world():
    return build_hand_world()


def _in_wrist(world, points: np.ndarray) -> np.ndarray:
    d = world.sim.data
    wid = world.sim.model.body("wrist").id
    rot = d.xmat[wid].reshape(3, 3)
    return (points - d.xpos[wid]) @ rot


def test_handles_find_every_element(world):
    h = world.hand
    assert set(h.site) == set(FINGERS)
    m = world.sim.model
    for f in FINGERS:
        assert m.site(h.site[f]).name == f"gripper/{gr.TIP_SITE[f]}"
        assert m.sensor_type[m.sensor(f"gripper/{gr.FORCE_SENSOR[f]}").id] == (
            mujoco.mjtSensor.mjSENS_FORCE
        )
    with pytest.raises(InvalidInputError, match="prefix 'nohand'"):
        gr.GripperHandles.from_model(m, "nohand")


def test_counts_mapping_round_trip_and_range():
    assert gr.counts_to_position(0) == 0.0
    assert gr.counts_to_position(255) == pytest.approx(gr.FINGER_TRAVEL)
    c = np.array([0.0, 17.0, 128.0, 255.0])
    np.testing.assert_allclose(gr.position_to_counts(gr.counts_to_position(c)), c)
    with pytest.raises(InvalidInputError, match="counts"):
        gr.counts_to_position(256)


@pytest.mark.parametrize("counts", [0, 70, 255])
def test_site_poses_match_the_published_geometry(world, counts):
    d = world.sim.data
    world.tool.reset(np.array([0.0, 0.0, 0.5]), np.array([0.0, 1.0, 0.0, 0.0]))
    world.hand.set_posture(d, {f: counts for f in FINGERS})
    world.sim.forward()
    pos, rot = world.hand.tip_poses(d)
    local = _in_wrist(world, pos)
    wrist_rot = d.xmat[world.sim.model.body("wrist").id].reshape(3, 3)
    for i, f in enumerate(FINGERS):
        p, r = gr.tip_frame_in_wrist(f, counts)
        np.testing.assert_allclose(local[i], p, atol=1e-9)
        np.testing.assert_allclose(wrist_rot.T @ rot[i], r, atol=1e-9)
    # Pinch mode: B and C side by side, equal x, symmetric about A's line.
    assert local[1, 0] == pytest.approx(local[2, 0])
    assert local[1, 1] == pytest.approx(-local[2, 1])
    assert local[1, 1] - local[2, 1] >= gr.FINGER_WIDTH


def test_probing_tip_geometry():
    point, normal = gr.probing_tip_in_wrist()
    np.testing.assert_allclose(normal, [1.0, 0.0, 0.0])
    assert 0.18 <= point[2] <= 0.25  # below the flange along the tool axis
    assert 0.05 <= point[0] <= 0.12  # ahead of the tool axis
    assert point[0] > gr.PALM_HALF[0]  # leads the palm
    site, rot = gr.tip_frame_in_wrist("A", gr.PROBING_POSTURE["A"])
    np.testing.assert_allclose(point - site, gr.DOME_RADIUS * rot[:, 2])
    # B and C are behind the tool axis in the probing posture.
    for f in ("B", "C"):
        assert gr.tip_frame_in_wrist(f, gr.PROBING_POSTURE[f])[0][0] < 0


def test_fingers_never_touch_each_other(world):
    """Closing fully, A passes B and C with no contact inside the hand."""
    d = world.sim.data
    world.tool.reset(np.array([0.3, 0.3, 0.5]), np.array([0.0, 1.0, 0.0, 0.0]))
    world.hand.set_posture(d, gr.OPEN_POSTURE)
    world.hand.command(d, gr.PROBING_POSTURE)
    m = world.sim.model
    hand_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith("gripper/")}
    for _ in range(200):
        world.sim.step(10)
        for c in d.contact[: d.ncon]:
            assert not {m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]} <= hand_bodies
    assert world.hand.counts(d)["A"] == pytest.approx(gr.MAX_COUNT, abs=0.5)


def test_pinch_counts_and_opening():
    c = gr.pinch_counts_for_width(0.05)
    for f, x in (("A", -0.025), ("B", 0.025)):
        site, rot = gr.tip_frame_in_wrist(f, c)
        assert site[0] + gr.DOME_RADIUS * rot[0, 2] == pytest.approx(x)
    with pytest.raises(InvalidInputError, match="wider than the gripper's opening"):
        gr.pinch_counts_for_width(gr.max_opening() + 0.001)


def test_force_sensor_sign_pressing_reads_positive_z(world):
    """Closing onto an object gives fz > 0: the force the fingertip applies to it."""
    d = world.sim.data
    est = world.estimate()
    world.tool.reset(
        np.array([*est.centre[:2], 0.03 + gr.SENSOR_Z]), wrist_quat_for_yaw(world.yaw)
    )
    pre = gr.pinch_counts_for_width(world.spec.width, 0.002)
    world.hand.set_posture(d, {f: pre for f in FINGERS})
    world.hand.command(d, {f: pre + 6 for f in FINGERS})
    world.sim.step(1000)
    forces = world.hand.raw_forces(d)
    assert np.all(forces[:, 2] > 1.0)
    assert np.all(np.abs(forces[:, :2]) < 0.5 * forces[:, 2:3])
