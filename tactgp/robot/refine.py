"""Touch-based refinement of an object's pose before a grasping action.

Kaboli et al.'s robot "re-centred its gripper on the object" before pressing, sliding and
lifting. Localisation leaves errors of millimetres and degrees, and the grasping actions
tolerate far less: in pinch mode B and C share one position 50 mm apart, so a yaw error of
1 degree leaves one of them 0.9 mm short of the face while the other pushes the pad (a
500 N/m pad then bottoms out and the press reads 10-50 times its stiffness); a centring
error across the width makes one side touch first and push the object across the table.

:func:`refine_estimate` measures the two long faces with the fingertips and returns a
corrected :class:`~tactgp.robot.signals.ObjectEstimate`. Only what a real robot knows is
used: its wrist pose, its fingers' positions (encoders, through the hand's kinematics:
the recorded fingertip site poses) and its fingertip force sensors.

1. Place the hand above the estimated centre (as every action does) and descend with the
   fingers pre-closed to :attr:`GraspOptions.approach_clearance` off the estimated faces.
2. Close A, B and C each on its own (the Robotiq 3F's individual-finger mode), slowly
   (:attr:`RefineOptions.touch_speed`), each until its own |f_res| exceeds the light
   :attr:`RefineOptions.touch_force`; a finger that has touched backs off
   :attr:`RefineOptions.retreat_counts` at once, so no finger pushes the object while the
   others are still closing.
3. A finger's touch point is its dome's leading point (sensor site + dome radius along the
   sensor normal) at the first sample above the threshold. B's and C's give the direction
   of their face (the yaw), A's the opposite face; the new centre is midway between the two
   faces, on the line across the width through the old centre projected on the new axis
   (the touches say nothing about the position along the length). The size is kept.
4. Open and rise (phase "release").

Precision: at 11.8 mm/s and 333 Hz the fingertip moves 0.035 mm between samples; the
touch force compresses the pads by ``touch_force`` / K (0.3 mm at 500 N/m), equally for B
and C (one pad) and for A and B/C (equal pads), so it cancels from the yaw and the centre.

Units: SI (metres, newtons, seconds, radians).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tactgp.errors import RobotError
from tactgp.robot import gripper as gr
from tactgp.robot.actions.options import GraspOptions
from tactgp.robot.actions.runner import (
    action_physics,
    contact_z,
    guarded_descent,
    plan_grasp,
    release,
    start_action,
)
from tactgp.robot.gripper import GripperHandles
from tactgp.robot.repeatability import visit_offset
from tactgp.robot.sensors import SensorModel
from tactgp.robot.signals import FINGERS, ActionSignals, ObjectEstimate
from tactgp.robot.sim import Sim, ToolDriver


@dataclass(frozen=True)
class RefineOptions(GraspOptions):
    """Touch refinement settings.

    Attributes:
        touch_force: a finger has touched when its |f_res| exceeds this (N): well above the
            sensor noise (0.02 N per axis: the norm of pure noise stays below 0.1 N) and
            below what pushes the lightest object across the table.
        ticks_per_count: gripper ticks per count while closing; the servo target moves
            one count over that time, so the fingertip closes at
            ``COUNT_TO_METRE / (ticks_per_count * GRIPPER_PERIOD)`` (3: 11.8 mm/s;
            :data:`tactgp.robot.actions.runner.GRIPPER_PERIOD`).
        retreat_counts: counts a finger backs off once it has touched.
        contact_height: sensor-centre height above the object's base (m); None: h / 2.
        max_yaw_correction: largest yaw change accepted (rad); more means the touches
            were not on the two long faces.
        max_shift: largest centre shift across the width accepted (m).
        timestep: physics timestep (s). 1.5 ms: the fingers close through free space
            and stop at a 0.15 N touch; the touch points, taken at the 3 ms samples,
            came out the same at 0.5, 1 and 1.5 ms (10 catalogue objects, errors up to
            4 mm and 4 degrees: yaw within 0.058 degrees, the centre across within
            0.028 mm, at all three).
    """

    touch_force: float = 0.15
    ticks_per_count: int = 3
    retreat_counts: int = 2
    contact_height: float | None = None
    max_yaw_correction: float = math.radians(10.0)
    max_shift: float = 0.015
    timestep: float | None = 0.0015


@dataclass
class Refinement:
    """The outcome of :func:`refine_estimate`.

    Attributes:
        estimate: the refined pose (the input's size and height, new yaw and centre).
        touches: finger -> `3` touch point (world frame, m).
        yaw_correction: new yaw minus the input's (rad).
        shift: the centre's shift across the width (m, along the new face normal
            pointing from the B/C face to A's).
        width: the distance between the touched faces (m): the pad faces, compressed by
            the touch force.
        signals: the raw samples (kind "refine"; phases approach, touch, release).
    """

    estimate: ObjectEstimate
    touches: dict[str, np.ndarray]
    yaw_correction: float
    shift: float
    width: float
    signals: ActionSignals = field(repr=False)


def refine_estimate(
    sim: Sim,
    tool: ToolDriver,
    hand: GripperHandles,
    sensor: SensorModel,
    target: ObjectEstimate,
    options: RefineOptions | None = None,
) -> Refinement:
    """Touch the two long faces with each finger and correct yaw and centre.

    Args:
        sim: the simulation.
        tool: moves the wrist.
        hand: the gripper's handles.
        sensor: the fingertip sensor model.
        target: the estimated pose and size.
        options: refinement settings.

    Returns:
        The refined estimate with the touches it came from.

    Raises:
        RobotError: if the object is not met, or the correction exceeds
            ``max_yaw_correction`` or ``max_shift`` (the touches were not on the faces).
    """
    o = options if options is not None else RefineOptions()
    plan = plan_grasp(target, o)
    z = contact_z(plan, o, o.contact_height)
    with action_physics(sim, hand, o.timestep, tolerance=o.solver_tolerance):
        run = start_action(sim, tool, hand, sensor, plan, o)
        run.recorder.mark("approach")
        guarded_descent(run, plan, z, o)
        run.recorder.mark("touch")
        start = len(run.recorder)
        run.touch_each(o.touch_force, o.ticks_per_count, o.retreat_counts, o.contact_timeout,
                       plan.pre_counts)
        release(run, plan, o)
    signals = run.recorder.signals("refine", {})
    end = signals.phases["touch"][1]
    force = np.linalg.norm(signals.forces[:, :, start:end], axis=1)
    # where the robot knows its fingertips were: the simulated sites less the visit's
    # offset from the commanded pose (tactgp.robot.repeatability), which it cannot see
    off = visit_offset(tool)
    touches = {}
    for i, f in enumerate(FINGERS):
        k = start + int(np.argmax(force[i] > o.touch_force))
        normal = signals.tip_rotations[i, :, 2, k]
        touches[f] = signals.tip_positions[i, :, k] - off + gr.DOME_RADIUS * normal
    bc = touches["B"][:2] - touches["C"][:2]
    yaw = math.atan2(bc[1], bc[0])
    # B and C sit along the wrist's y, which points along +yaw (wrist_quat_for_yaw):
    # turn by pi if needed so the correction is the small one.
    dyaw = (yaw - target.yaw + math.pi / 2) % math.pi - math.pi / 2
    axis = np.array([math.cos(target.yaw + dyaw), math.sin(target.yaw + dyaw)])
    normal = np.array([-axis[1], axis[0]])
    a_side = float(normal @ (touches["A"][:2] - touches["B"][:2]))
    if a_side < 0:
        normal, a_side = -normal, -a_side
    centre = np.asarray(target.centre, dtype=float)
    mid = 0.5 * (normal @ touches["A"][:2] + normal @ (touches["B"][:2] + touches["C"][:2]) / 2)
    shift = float(mid - normal @ centre[:2])
    if abs(dyaw) > o.max_yaw_correction or abs(shift) > o.max_shift:
        raise RobotError(
            f"touch refinement asks for {math.degrees(dyaw):.1f} degrees and "
            f"{shift * 1e3:.1f} mm: beyond {math.degrees(o.max_yaw_correction):.1f} degrees "
            f"/ {o.max_shift * 1e3:.1f} mm, the touches were not on the object's long faces"
        )
    new_centre = centre.copy()
    new_centre[:2] = centre[:2] + shift * normal
    estimate = ObjectEstimate(
        centre=new_centre,
        size=np.asarray(target.size, dtype=float).copy(),
        yaw=float((target.yaw + dyaw) % math.pi),
        points=target.points,
    )
    signals.events.update(
        {"touch_points": touches, "yaw_correction": dyaw, "shift": shift, "width": a_side}
    )
    return Refinement(estimate, touches, dyaw, shift, a_side, signals)

