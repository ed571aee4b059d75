"""The arm's position repeatability: each visit lands a little off the commanded pose.

A manipulator sent to the same commanded pose again and again stops at positions
scattered about a mean (ISO 9283's *position repeatability* RP: the mean distance of the
attained positions from their barycentre plus three standard deviations of it). The
simulated arm's joint servos reach the IK solution exactly; :class:`RepeatableTool` adds
what the real arm's do not: at every visit (:meth:`reset`, the transit that starts each
action and each probe) it draws one offset, isotropic Gaussian in 3-D, and the whole
visit's wrist targets are shifted by it. The robot does not know: :meth:`pose` reports
the pose it commanded (its encoders'), the true pose minus the offset.

For an isotropic Gaussian of standard deviation s per axis the distance from the mean
follows a Maxwell distribution, mean 2 s sqrt(2/pi) = 1.596 s and standard deviation
s sqrt(3 - 8/pi) = 0.673 s, so RP = 3.616 s (:data:`RP_PER_SIGMA`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tactgp.errors import InvalidInputError
from tactgp.robot.sim import ToolDriver

#: RP / s for an isotropic 3-D Gaussian (see the module docstring).
RP_PER_SIGMA = 2 * math.sqrt(2 / math.pi) + 3 * math.sqrt(3 - 8 / math.pi)


class RepeatableTool:
    """A :class:`~tactgp.robot.sim.ToolDriver` whose every visit lands off the commanded
    pose by a fresh random offset of repeatability ``repeatability`` (m, ISO 9283 RP).

    Args:
        inner: the driver that moves the wrist.
        repeatability: RP (m), >= 0; 0 is the inner driver itself.
        seed: the offsets' seed.

    Raises:
        InvalidInputError: a negative or non-finite ``repeatability``.
    """

    def __init__(self, inner: ToolDriver, repeatability: float, seed: int = 0) -> None:
        if not (math.isfinite(repeatability) and repeatability >= 0):
            raise InvalidInputError(
                f"arm repeatability must be a finite distance >= 0 (m), got {repeatability!r}")
        self.inner = inner
        self.sim = inner.sim
        self.sigma = float(repeatability) / RP_PER_SIGMA
        self.rng = np.random.default_rng(seed)
        self.offset = np.zeros(3)

    def new_visit(self) -> np.ndarray:
        """Draw a new visit's offset (m) and return it: for a caller that places the arm
        itself, by joints solved for the commanded pose shifted by it (a probe's joint
        path, :class:`tactgp.robot.probe.ProbeJointPath`)."""
        self.offset = self.rng.normal(0.0, self.sigma, 3) if self.sigma > 0 else np.zeros(3)
        return self.offset.copy()

    def reset(self, position: np.ndarray, quat: np.ndarray) -> None:
        """A new visit: draw its offset, and place the wrist there at once."""
        self.new_visit()
        self.inner.reset(np.asarray(position, dtype=float) + self.offset, quat)

    def set_target(self, position: np.ndarray, quat: np.ndarray) -> None:
        self.inner.set_target(np.asarray(position, dtype=float) + self.offset, quat)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The pose as the robot knows it: the true pose minus this visit's offset."""
        p, q = self.inner.pose()
        return p - self.offset, q

    def __getattr__(self, name: str) -> Any:
        # the inner driver's own methods (set_joints, kinematics, ...)
        return getattr(self.inner, name)


def visit_offset(tool: Any) -> np.ndarray:
    """The current visit's offset of ``tool`` from its commanded pose (m): what the robot's
    encoders do not see. A position measured by the simulation (a site's ``xpos``) minus
    it is the position as the robot knows it. Zero for a tool without the wrapper."""
    if isinstance(tool, RepeatableTool):
        return tool.offset.copy()
    return np.zeros(3)
