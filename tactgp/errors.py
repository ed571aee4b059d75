"""Exceptions a user of tactgp can cause, each naming the bad value.

Every error a user can trigger (a tensor, a config value, a scene file) is raised as one
of these, with a message that names the value and says what would be valid.
"""

from __future__ import annotations

import numpy as np


class TactgpError(Exception):
    """Base class of tactgp's own errors."""


class InvalidInputError(TactgpError, ValueError):
    """A tensor or argument has the wrong shape, type, or contains NaN/inf."""


class ConfigError(TactgpError, ValueError):
    """A configuration value is unknown or out of range."""


class SceneError(TactgpError, ValueError):
    """A scene is invalid: unknown object, outside the workspace, overlapping, unreachable."""


class RobotError(TactgpError, RuntimeError):
    """The robot cannot do what was asked (unreachable target, IK failure, failed grasp)."""


class PlacementError(RobotError):
    """A pose the robot was placed at intersects something (a start pose inside an object
    or through a neighbour): nothing was stepped."""


class ApproachBlockedError(RobotError):
    """A fingertip met something while the hand descended towards an object.

    The estimate is off (the object is wider or elsewhere than estimated, or a neighbour
    stands in the fingers' path): going on would press the finger into it and push or
    topple it. The descent stopped at the touch and the hand rose clear.

    Attributes:
        finger: the finger that touched.
        point: `3` its sensor centre when the descent stopped (world frame, m).
        force: its |f_res| then (N).
    """

    def __init__(self, finger: str, point: np.ndarray, force: float) -> None:
        self.finger, self.point, self.force = finger, np.asarray(point, dtype=float), force
        super().__init__(
            f"finger {finger} met something while descending (|f_res| {force:.2f} N with its "
            f"sensor at {np.round(self.point, 3).tolist()}): the estimate is off, so the "
            "action stopped there instead of pushing on")


class PhysicsDivergenceError(RobotError):
    """The simulation diverged (MuJoCo warning, NaN/inf in the state); no data is returned."""


class ActionFailedError(RobotError):
    """An exploratory action failed on an object during an active loop.

    A ``sample`` callable raises it to end :func:`tactgp.tasks.learn.learn_objects` early
    (``stopped_by = "action_failed"``) or to stop examining one object in
    :func:`tactgp.tasks.recognise.discriminate` / ``search_target`` (decided on the belief
    so far), instead of aborting the whole run.
    """


class PieceError(ActionFailedError):
    """Object ``index`` was found by touch to be a piece of object ``of`` (one object
    localised as two clusters) and is dropped: an :class:`ActionFailedError` that says
    which object it belongs to (the chain scores a true object matched to the piece by the
    decision on the object it belongs to)."""

    def __init__(self, message: str, index: int, of: int) -> None:
        super().__init__(message)
        self.index = int(index)
        self.of = int(of)
