"""Touch refinement of the object's pose (tactgp.robot.refine) and the press it makes
robust, on the UR10 robot (real simulation, no mocks)."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import RobotError
from tactgp.robot.actions import PressOptions
from tactgp.robot.refine import RefineOptions
from tactgp.robot.repeatability import visit_offset
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate
from tactgp.tasks.perceive import measure_stiffness

PLACE = (0.32, 0.50)
YAW = np.pi / 2


def _robot(name: str, yaw: float = YAW) -> TactileRobot:
    return TactileRobot(Scene([PlacedObject(name, PLACE, yaw)]), seed=0)


def _off(true: ObjectEstimate, along: float, across: float, dyaw: float) -> ObjectEstimate:
    c, s = np.cos(true.yaw), np.sin(true.yaw)
    centre = np.asarray(true.centre, dtype=float).copy()
    centre[:2] += along * np.array([c, s]) + across * np.array([-s, c])
    return ObjectEstimate(centre=centre, size=true.size.copy(), yaw=float(true.yaw + dyaw))


@pytest.mark.parametrize(
    ("name", "across", "dyaw_deg"),
    [("glass_block", 0.003, 3.0), ("foam_block", -0.003, -3.0), ("wood_bar_weighted", 0.005, 5.0)],
)
def test_refine_recovers_yaw_and_centre(name: str, across: float, dyaw_deg: float) -> None:
    """3-5 degrees and 3-5 mm off: back to within 0.2 degree and 0.2 mm, the position
    along the length and the size kept, the object not pushed (< 0.1 mm)."""
    robot = _robot(name, YAW + 0.1)
    true = robot.true_estimate(name)
    given = _off(true, 0.004, across, np.radians(dyaw_deg))
    r = robot.refine(given)
    after = robot.true_estimate(name)
    assert np.linalg.norm(after.centre[:2] - true.centre[:2]) < 1e-4
    c, s = np.cos(after.yaw), np.sin(after.yaw)
    error = r.estimate.centre[:2] - after.centre[:2]
    assert abs(np.degrees(r.estimate.yaw - after.yaw)) < 0.2
    assert abs(error @ np.array([-s, c])) < 2e-4
    assert abs(error @ np.array([c, s]) - 0.004) < 5e-4  # along: the touches cannot tell
    np.testing.assert_array_equal(r.estimate.size, given.size)
    assert r.estimate.centre[2] == given.centre[2]
    assert abs(np.degrees(r.yaw_correction) + dyaw_deg) < 0.2
    # the touched faces: the width less the touch force's compression of the pads
    assert true.size[1] - 0.0015 < r.width < true.size[1]
    assert r.signals.kind == "refine" and {"approach", "touch", "release"} <= set(r.signals.phases)


def test_refine_raises_where_nothing_is_touched() -> None:
    robot = _robot("glass_block")
    true = robot.true_estimate("glass_block")
    empty = _off(true, 0.0, 0.0, 0.0)
    empty.centre[:2] += np.array([0.25, 0.0])
    with pytest.raises(RobotError):
        robot.refine(empty, RefineOptions(contact_timeout=1.0))


def test_refined_press_survives_a_yaw_error_that_breaks_the_pinch() -> None:
    """rubber_grip_bar 1 degree off: the plain pinch press (without the press's own B/C
    balancing turn, which alone brings it to +5 %) reads S > 5 x (B or C short of the
    face, the pad behind the other bottoms out); refined, S is within 2 % of the press
    from the true pose."""
    name = "rubber_grip_bar"
    exact = measure_stiffness(_robot(name), _robot(name).true_estimate(name), refine=False)
    robot = _robot(name)
    off = _off(robot.true_estimate(name), 0.0, 0.0, np.radians(-1.0))
    plain = measure_stiffness(robot, off, PressOptions(balance_speed=None), refine=False)
    assert plain.stiffness > 5 * exact.stiffness
    robot = _robot(name)
    refined = measure_stiffness(robot, _off(robot.true_estimate(name), 0.0, 0.0, np.radians(-1.0)))
    assert abs(refined.stiffness / exact.stiffness - 1) < 0.02
    assert abs(np.degrees(refined.signals.events["yaw_correction"]) - 1.0) < 0.2


def test_stiff_press_does_not_rattle_after_a_pushed_contact() -> None:
    """glass_block, the estimate 1 mm off across the width, no refinement: light contact
    pushes the object and leaves 2-5 N of preload. The old press (1 ms throughout, the
    surfaces' soft contact, no B/C balancing) then rattled between the fingers (|f_res|
    0-25 N) and S halved (4.65 N against 8.48 N); the press's own settings (0.5 ms
    closing, 0.25 ms and the stiff pad contact from light contact on) keep S within 1 % of
    the exact press and the force still."""
    name = "glass_block"
    exact = measure_stiffness(_robot(name), _robot(name).true_estimate(name), refine=False)
    robot = _robot(name)
    pushed = measure_stiffness(robot, _off(robot.true_estimate(name), 0.0, 0.001, 0.0),
                               refine=False)
    assert abs(pushed.stiffness / exact.stiffness - 1) < 0.01
    s = pushed.signals
    i0, i1 = s.phases["after"]
    assert np.linalg.norm(s.forces[:, :, i0:i1], axis=1).std(axis=1).max() < 0.1
    robot = _robot(name)
    coarse = measure_stiffness(robot, _off(robot.true_estimate(name), 0.0, 0.001, 0.0),
                               PressOptions(timestep=0.001, measure_timestep=None,
                                            pad_solimp=None, balance_speed=None),
                               refine=False)
    assert coarse.stiffness < 0.7 * exact.stiffness


def test_refine_reports_the_pose_in_the_frame_the_robot_knows() -> None:
    """With the arm's repeatability (exaggerated to 2 mm RP: offsets of tenths of a
    millimetre), the touches are where the encoders put the fingertips: the refined
    centre across the width is the true one less the visit's offset across it, to within
    the 0.2 mm the refinement resolves (tactgp.robot.repeatability)."""
    name = "glass_block"
    shifts = []
    for seed in (1, 2):
        robot = TactileRobot(Scene([PlacedObject(name, PLACE, YAW + 0.1)]), seed=seed,
                             arm_repeatability=0.002)
        true = robot.true_estimate(name)
        r = robot.refine(_off(true, 0.004, 0.003, np.radians(3.0)))
        off = visit_offset(robot.world.tool)
        c, s = np.cos(true.yaw), np.sin(true.yaw)
        normal = np.array([-s, c])
        error = (r.estimate.centre[:2] - true.centre[:2]) @ normal
        assert error == pytest.approx(-(off[:2] @ normal), abs=2e-4), (error, off)
        shifts.append(abs(off[:2] @ normal))
    assert max(shifts) > 3e-4
