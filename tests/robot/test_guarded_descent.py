"""The guarded descent (tactgp/robot/actions/runner.py, ApproachBlockedError): a box too
narrow for the object puts the pre-closed fingers over its top; the descent must stop at
the first touch instead of pressing on, and leave the object where it stood."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ApproachBlockedError
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate


def _narrow(robot: TactileRobot, name: str, narrower: float) -> ObjectEstimate:
    true = robot.true_estimate(name)
    return ObjectEstimate(centre=true.centre.copy(),
                          size=true.size - np.array([0.0, narrower, 0.0]), yaw=true.yaw)


@pytest.mark.parametrize("action", ["refine", "press"])
def test_a_finger_over_the_top_stops_the_descent(action):
    name = "foam_ribbed"   # 70 mm wide; the fingers pre-close 10 mm off a 30 mm box's faces
    robot = TactileRobot(Scene([PlacedObject(name, (0.32, 0.5), 0.4)]), seed=0)
    true = robot.true_estimate(name)
    est = _narrow(robot, name, 0.040)
    with pytest.raises(ApproachBlockedError) as info:
        if action == "refine":
            robot.refine(est)
        else:
            robot.press(est, refine=False)
    err = info.value
    # it stopped on the object's top: the sensor centre (10 mm dome) above the top face
    top = true.centre[2] + true.size[2] / 2
    assert top < err.point[2] < top + 0.03
    assert robot.disturbances == []


def test_a_true_estimate_descends_untouched():
    name = "foam_ribbed"
    robot = TactileRobot(Scene([PlacedObject(name, (0.32, 0.5), 0.4)]), seed=0)
    r = robot.refine(robot.true_estimate(name))
    assert abs(r.yaw_correction) < np.radians(0.5)
    assert robot.disturbances == []
