"""The physics stepping loop shared by every action, and the tool-driver protocol.

Every action steps the simulation through :class:`Sim`, which checks after each step
that the physics has not diverged (MuJoCo warnings, NaN or inf in the state) and raises
:class:`tactgp.errors.PhysicsDivergenceError` rather than letting a diverged state turn
into data.

Actions move the gripper's mounting frame (the "wrist": the arm's flange) through a
:class:`ToolDriver`. The full robot drives it with the arm's joints (inverse kinematics,
position servos); tests of the gripper alone may use :class:`MocapToolDriver`, which
moves a mocap body welded to the wrist. Units: SI; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from typing import Protocol

import mujoco
import numpy as np

from tactgp.errors import PhysicsDivergenceError, PlacementError

#: Deepest penetration (m) a placed (teleported) robot may have with anything: deeper, and
#: stepping on would blow the contact apart.
MAX_PLACEMENT_PENETRATION = 0.002


def check_placement(model: mujoco.MjModel, data: mujoco.MjData, where: str) -> None:
    """Refuse a pose just placed (after ``mj_forward``) in which any two geoms penetrate
    by more than :data:`MAX_PLACEMENT_PENETRATION`; ``where`` begins the message.

    Raises:
        PlacementError: naming the two bodies and the depth.
    """
    for c in data.contact[: data.ncon]:
        if c.dist < -MAX_PLACEMENT_PENETRATION:
            a, b = (model.body(model.geom_bodyid[g]).name for g in c.geom)
            raise PlacementError(
                f"{where}, {a!r} penetrates {b!r} by {-c.dist * 1e3:.1f} mm: the pose is not "
                "reachable without collision"
            )

# Warnings that mean the simulation can no longer be trusted.
_DIVERGENCE_WARNINGS = tuple(int(w) for w in (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
))
# They are consecutive (1-5 in MuJoCo 3-4): one slice of the counters covers them all.
_WARNING_SLICE = slice(min(_DIVERGENCE_WARNINGS), max(_DIVERGENCE_WARNINGS) + 1)
if sorted(_DIVERGENCE_WARNINGS) != list(range(_WARNING_SLICE.start, _WARNING_SLICE.stop)):
    raise ImportError("MuJoCo's divergence warnings are no longer consecutive: check Sim.check")


class Sim:
    """A MuJoCo model and its data, stepped with divergence checks.

    Args:
        model: the compiled model.
        data: its data; a new one is made when omitted.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None) -> None:
        self.model = model
        self.data = data if data is not None else mujoco.MjData(model)

    @property
    def data(self) -> mujoco.MjData:
        """The simulation state."""
        return self._data

    @data.setter
    def data(self, data: mujoco.MjData) -> None:
        self._data = data
        # Views into mjData (its arrays never move), fetched once per data: the check
        # runs after every step of every action, and each attribute access costs ~0.5 us.
        self._warning_number = data.warning.number
        self._sensordata = data.sensordata

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def forward(self) -> None:
        """Recompute positions, sensors and contacts without advancing time."""
        mujoco.mj_forward(self.model, self.data)
        self.check()

    def step(self, nsteps: int = 1) -> None:
        """Advance ``nsteps`` physics steps; raise if the state diverges.

        MuJoCo's warning counters accumulate over the steps, so one check after all of
        them still catches a divergence in any.
        """
        mujoco.mj_step(self.model, self._data, nsteps)
        self.check()

    def check(self) -> None:
        """Raise :class:`PhysicsDivergenceError` on a divergence warning or non-finite state.

        MuJoCo checks qpos, qvel and qacc itself inside every step (NaN, inf or beyond
        1e10), raises the matching warning and resets the state; counting those warnings
        catches every such divergence, so only the sensor readings are checked here. This
        runs after every step of every action, so it is kept to a few microseconds.
        """
        # one read of the counters (a list of 5 ints: cheaper than numpy's any on them)
        if any(self._warning_number[_WARNING_SLICE].tolist()):
            warning = self.data.warning
            w = next(w for w in _DIVERGENCE_WARNINGS if warning[w].number)
            warning[w].number = 0
            raise PhysicsDivergenceError(
                f"MuJoCo reported {mujoco.mjtWarning(w).name} at t = {self.time:.4f} s: "
                "the simulation diverged; no data is returned from this action"
            )
        # a sum is finite only if every term is (NaN and inf propagate, inf - inf is NaN);
        # a Python sum of the few readings costs less than numpy's
        if not math.isfinite(sum(self._sensordata.tolist())):
            raise PhysicsDivergenceError(
                f"non-finite sensor data at t = {self.time:.4f} s: the simulation "
                "diverged; no data is returned from this action"
            )


class ToolDriver(Protocol):
    """Moves the wrist (gripper mounting frame) of a robot in a :class:`Sim`.

    Actions interpolate straight-line paths themselves and call :meth:`set_target` at
    every control tick; the driver turns the target into actuator commands.
    """

    sim: Sim

    def reset(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Place the wrist at the pose at once (no dynamics), e.g. between actions."""

    def set_target(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Command the wrist towards the pose; takes effect on the following steps."""

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrist's current (position `3`, quaternion `4`) in the world frame."""


class MocapToolDriver:
    """Drives a mocap body; the wrist body is welded to it in the model.

    Args:
        sim: the simulation.
        mocap_body: name of the mocap body.
        wrist_body: name of the wrist body whose pose :meth:`pose` reports.
    """

    def __init__(self, sim: Sim, mocap_body: str, wrist_body: str) -> None:
        self.sim = sim
        bid = sim.model.body(mocap_body).id
        self._mocap_id = int(sim.model.body_mocapid[bid])
        if self._mocap_id < 0:
            raise ValueError(f"body {mocap_body!r} is not a mocap body")
        self._wrist_id = sim.model.body(wrist_body).id

    def reset(self, position: np.ndarray, quat: np.ndarray) -> None:
        self.set_target(position, quat)
        self.sim.forward()

    def set_target(self, position: np.ndarray, quat: np.ndarray) -> None:
        self.sim.data.mocap_pos[self._mocap_id] = np.asarray(position, dtype=float)
        self.sim.data.mocap_quat[self._mocap_id] = np.asarray(quat, dtype=float)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.sim.data
        return d.xpos[self._wrist_id].copy(), d.xquat[self._wrist_id].copy()
