"""Exceptions a user of tactgp can cause, each naming the bad value.

Every error a user can trigger (a tensor, a config value, a scene file) is raised as one
of these, with a message that names the value and says what would be valid.
"""

from __future__ import annotations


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


class PhysicsDivergenceError(RobotError):
    """The simulation diverged (MuJoCo warning, NaN/inf in the state); no data is returned."""


class ActionFailedError(RobotError):
    """An exploratory action failed on an object during an active loop.

    A ``sample`` callable raises it to end :func:`tactgp.tasks.learn.learn_objects` early
    (``stopped_by = "action_failed"``) or to stop examining one object in
    :func:`tactgp.tasks.recognise.discriminate` / ``search_target`` (decided on the belief
    so far), instead of aborting the whole run.
    """
