"""The simulated tactile robot: the one face the algorithms act through.

:class:`TactileRobot` owns a MuJoCo world (:func:`tactgp.robot.world.build_world`: table,
UR10, 3-finger gripper with fingertip force sensors, the scene's objects) and offers the
four exploratory actions of Kaboli et al. (Autonomous Robots 2018): :meth:`probe`
(Algorithm 1's t_n, :mod:`tactgp.robot.probe`), :meth:`press`, :meth:`slide` and
:meth:`lift` (§5, :mod:`tactgp.robot.actions`), and :meth:`refine`, the touch that
re-centres the gripper on an object before a grasping action (:mod:`tactgp.robot.refine`).
Each returns raw signals only (:class:`ProbeSignals`, :class:`ActionSignals`); the robot
knows nothing of GPs.

A physics divergence (a MuJoCo warning such as bad accelerations, or NaN/inf in the state)
is detected by :class:`tactgp.robot.sim.Sim` after every step and raised as
:class:`tactgp.errors.PhysicsDivergenceError`; the action returns nothing, so a diverged
state never becomes data.

The method assumes that the objects stay where the exploration found them (Kaboli et al.
§9). :class:`DisturbanceCheck` watches that in the simulation: after every probe, press,
slide, lift and refinement it compares each object's pose with its pose before the action,
and a move beyond its limits (2 mm, 2 degrees by default: ``robot.disturbance`` in the
configs) is recorded in the action's ``events["disturbed"]`` and in
:attr:`TactileRobot.disturbances`, which every run's summary counts. Like the divergence
detector it reads the simulator's ground truth only to check the simulation; no algorithm
reads it.

Example:
    >>> from tactgp.robot.scene import PlacedObject, Scene
    >>> robot = TactileRobot(Scene([PlacedObject("glass_block", (0.3, 0.5), 0.0)]))
    >>> robot.probe("X+", (0.5, 0.03), mode="geometric").depth  # doctest: +ELLIPSIS
    0.24...

Units: SI (metres, newtons, seconds, radians).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from tactgp.errors import ConfigError
from tactgp.robot import actions as actions_mod
from tactgp.robot import objects as objects_mod
from tactgp.robot.ends import (
    AroundTouch,
    AroundTouchOptions,
    EndTouch,
    EndTouchOptions,
    GapTouch,
    GapTouchOptions,
    touch_around,
    touch_ends,
    touch_gap,
    touch_sides,
)
from tactgp.robot.geometric_probe import geometric_probe
from tactgp.robot.probe import ProbeConfig, dynamic_probe
from tactgp.robot.refine import Refinement, RefineOptions, refine_estimate
from tactgp.robot.repeatability import RepeatableTool
from tactgp.robot.scene import Scene
from tactgp.robot.sensors import SensorConfig, SensorModel
from tactgp.robot.signals import ActionSignals, ObjectEstimate, ProbeSignals
from tactgp.robot.sim import Sim
from tactgp.robot.workspace import Workspace
from tactgp.robot.world import World, build_world


class RobotObserver(Protocol):
    """What the robot tells whoever watches it: the scene once, then every probe and
    every action as it ends.

    The robot knows nothing of how that is kept; :class:`tactgp.recording.RobotLogger`
    (a Rerun recording) is one observer, a test's list of calls another. Defining the
    protocol here keeps the imports running one way: the recording imports the robot,
    never the reverse.
    """

    def log_scene(self, world: World) -> None:
        """The world as built, before the first action."""

    def log_probe(self, world: World, signals: ProbeSignals, start_time: float) -> None:
        """One probe, ``start_time`` being the simulation time it began at (s)."""

    def log_action(self, world: World, signals: ActionSignals) -> None:
        """One press, slide, lift or touch refinement."""

#: Probe modes.
PROBE_MODES = ("dynamic", "geometric")


@dataclass(frozen=True)
class DisturbanceCheck:
    """How far an object may move during one action before the move is recorded.

    Attributes:
        shift: largest displacement of an object's centre (m).
        turn: largest rotation of an object (rad, any axis: a tilt counts as a turn).
    """

    shift: float = 0.002
    turn: float = float(np.radians(2.0))

    def __post_init__(self) -> None:
        for name in ("shift", "turn"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"robot.disturbance {name} must be positive, got {v!r}")


class TactileRobot:
    """A UR10 with a 3-finger gripper and fingertip 3-axis force sensors, in a scene.

    Args:
        scene: the objects on the table (None: an empty table).
        catalogue: the objects by name (the package catalogue when omitted).
        workspace: the workspace (default :class:`Workspace`).
        sensor: the fingertip sensors' settings, or a ready :class:`SensorModel`.
        seed: seeds the sensor noise when ``sensor`` is not a model.
        probe_config: speeds and threshold of the dynamic probe.
        mount: "arm" (the UR10) or "mocap" (the hand on a mocap wrist, for tests).
        observer: told of the scene and of every probe and action
            (:class:`RobotObserver`; for example :class:`tactgp.recording.RobotLogger`,
            a Rerun recording); None: nobody watches.
        min_gap: the smallest gap between objects the scene check accepts (m); the
            scene module's default (20 mm) when None, 0 for touching objects.
        disturbance: the limits of :class:`DisturbanceCheck` (its defaults when None).
        arm_repeatability: the arm's position repeatability (m, ISO 9283 RP): each
            visit lands off the commanded pose (:class:`tactgp.robot.repeatability.
            RepeatableTool`, its own seed derived from ``seed``); 0: exactly on it.

    Attributes:
        world: the MuJoCo world and its handles.
        sensor: the sensor model every action reads through.
        disturbances: every recorded move so far, in order: the action (kind and its
            index among this robot's actions), the object, its shift (m) and turn (rad).
        actions_done: how many actions the robot has done (probes included).
    """

    def __init__(
        self,
        scene: Scene | None = None,
        *,
        catalogue: Mapping[str, objects_mod.ObjectSpec] | None = None,
        workspace: Workspace | None = None,
        sensor: SensorConfig | SensorModel | None = None,
        seed: int = 0,
        probe_config: ProbeConfig | None = None,
        mount: str = "arm",
        observer: RobotObserver | None = None,
        min_gap: float | None = None,
        disturbance: DisturbanceCheck | None = None,
        arm_repeatability: float = 0.0,
    ) -> None:
        self.catalogue = catalogue if catalogue is not None else objects_mod.load_catalogue()
        self.scene = scene
        gap = {} if min_gap is None else {"min_gap": min_gap}
        self.world: World = build_world(
            scene, catalogue=self.catalogue, workspace=workspace, mount=mount, **gap
        )
        if arm_repeatability:
            # every visit lands off the commanded pose (tactgp.robot.repeatability); its
            # own seed, apart from the sensor noise's
            self.world.tool = RepeatableTool(self.world.tool, float(arm_repeatability),
                                             seed=int(np.random.SeedSequence([seed, 1])
                                                      .generate_state(1)[0]))
        if isinstance(sensor, SensorModel):
            self.sensor = sensor
        else:
            self.sensor = SensorModel(sensor if sensor is not None else SensorConfig(), seed=seed)
        self.probe_config = probe_config if probe_config is not None else ProbeConfig()
        self.observer = observer
        self.disturbance = disturbance if disturbance is not None else DisturbanceCheck()
        self.disturbances: list[dict[str, Any]] = []
        self.actions_done = 0
        model = self.sim.model
        self._object_roots = {
            n: int(model.body_rootid[model.geom_bodyid[g[0]]])
            for n, g in self.world.object_geoms.items()}
        if observer is not None:
            observer.log_scene(self.world)

    def _object_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        d = self.sim.data
        return {n: (d.xpos[b].copy(), d.xquat[b].copy()) for n, b in self._object_roots.items()}

    def _checked(self, kind: str, act: Callable[[], Any], events: Callable[[Any], dict]
                 ) -> Any:
        """Run one action; record every object it moved beyond the limits (in the
        action's events, under ``disturbed``, and in :attr:`disturbances`)."""
        before = self._object_poses()
        index = self.actions_done
        self.actions_done += 1
        try:
            result = act()
        except Exception:
            # A failed action's moves count too (a lift that fails may have toppled it).
            self.disturbances.extend(self._moves(kind, index, before, failed=True))
            raise
        moved = self._moves(kind, index, before)
        events(result)["disturbed"] = moved
        self.disturbances.extend(moved)
        return result

    def _moves(self, kind: str, index: int, before: dict, failed: bool = False
               ) -> list[dict[str, Any]]:
        moved = []
        for name, (p1, q1) in self._object_poses().items():
            p0, q0 = before[name]
            shift = float(np.linalg.norm(p1 - p0))
            turn = float(2 * np.arccos(min(abs(float(np.dot(q0, q1))), 1.0)))
            if shift > self.disturbance.shift or turn > self.disturbance.turn:
                moved.append({"action": kind, "index": index, "object": name,
                              "shift": shift, "turn": turn, "failed": failed})
        return moved

    def disturbance_summary(self) -> dict[str, Any]:
        """The recorded moves, counted: actions checked, moves, and per object the count
        and the largest shift (m) and turn (rad)."""
        per: dict[str, dict[str, float]] = {}
        for m in self.disturbances:
            o = per.setdefault(m["object"], {"moves": 0, "max_shift": 0.0, "max_turn": 0.0})
            o["moves"] += 1
            o["max_shift"] = max(o["max_shift"], m["shift"])
            o["max_turn"] = max(o["max_turn"], m["turn"])
        return {"actions_checked": self.actions_done, "moves": len(self.disturbances),
                "limits": {"shift": self.disturbance.shift, "turn": self.disturbance.turn},
                "objects": per}

    @property
    def workspace(self) -> Workspace:
        """The workspace and its grid."""
        return self.world.workspace

    @property
    def sim(self) -> Sim:
        """The simulation (model, data)."""
        return self.world.sim

    def probe(self, direction: str, candidate: np.ndarray, mode: str = "dynamic"
              ) -> ProbeSignals:
        """Probe from the start plane of ``direction`` at start-plane coordinates ``candidate``.

        Args:
            direction: one of "X+", "Y-", "X-", "Y+".
            candidate: `2` start-plane coordinates ((y, z) for X+/X-, (x, z) for Y-/Y+).
            mode: "dynamic" (simulated, the reference) or "geometric" (swept dome).

        Raises:
            ConfigError: for an unknown mode or direction.
            RobotError: if the segment is out of reach.
            PhysicsDivergenceError: if the simulation diverges.
        """
        if mode not in PROBE_MODES:
            raise ConfigError(f"probe mode must be one of {PROBE_MODES}, got {mode!r}")
        start_time = self.sim.time
        if mode == "dynamic":
            result = self._checked("probe", lambda: dynamic_probe(
                self.world, direction, candidate, sensor=self.sensor,
                config=self.probe_config), lambda r: r.events)
        else:
            result = self._checked("probe", lambda: geometric_probe(
                self.world, direction, candidate), lambda r: r.events)
        if self.observer is not None:
            self.observer.log_probe(self.world, result, start_time)
        return result

    def _action(self, name: str, obj: ObjectEstimate, **kwargs) -> ActionSignals:
        fn = getattr(actions_mod, name)
        signals = self._checked(name, lambda: fn(
            self.sim, self.world.tool, self.world.hand, self.sensor, obj, **kwargs),
            lambda s: s.events)
        if self.observer is not None:
            self.observer.log_action(self.world, signals)
        return signals

    def refine(self, obj: ObjectEstimate, options: RefineOptions | None = None) -> Refinement:
        """Touch the object's long faces finger by finger and correct its yaw and its
        centre across the width (:func:`tactgp.robot.refine.refine_estimate`); the
        refined pose is ``.estimate``."""
        result = self._checked("refine", lambda: refine_estimate(
            self.sim, self.world.tool, self.world.hand, self.sensor, obj, options),
            lambda r: r.signals.events)
        if self.observer is not None:
            self.observer.log_action(self.world, result.signals)
        return result

    def touch_ends(self, obj: ObjectEstimate, options: EndTouchOptions | None = None
                   ) -> EndTouch:
        """Touch the object's two end faces with finger A and correct its length and its
        centre along the length (:func:`tactgp.robot.ends.touch_ends`); the corrected
        pose is ``.estimate``."""
        return self._touch("touch_ends",
                           lambda: touch_ends(self.world, self.sensor, obj, options))

    def touch_sides(self, obj: ObjectEstimate, options: EndTouchOptions | None = None
                    ) -> EndTouch:
        """Touch the object's two long faces from outside with finger A and correct its
        width and its centre across the width (:func:`tactgp.robot.ends.touch_sides`, the
        re-localisation of an estimate an action found off); the corrected pose is
        ``.estimate``."""
        return self._touch("touch_sides",
                           lambda: touch_sides(self.world, self.sensor, obj, options))

    def touch_around(self, obj: ObjectEstimate, options: AroundTouchOptions | None = None,
                     neighbours: Sequence[ObjectEstimate] = ()) -> AroundTouch:
        """Probe towards the object's estimated centre from bearings all around it with
        finger A (:func:`tactgp.robot.ends.touch_around`, the re-localisation of last
        resort; a probe whose bearing runs through one of the ``neighbours``' boxes starts
        between it and the object where the finger fits): the touches, not a pose; the
        chain fits the box."""
        return self._touch(
            "touch_around",
            lambda: touch_around(self.world, self.sensor, obj, options, neighbours))

    def touch_gap(self, box: ObjectEstimate, axis: int, options: GapTouchOptions | None = None
                  ) -> GapTouch:
        """Find a gap through ``box`` along its ``axis`` (0 the length, 1 the width) where
        finger A fits, and touch the faces on both sides of it
        (:func:`tactgp.robot.ends.touch_gap`: a box the touches all around gave around two
        objects); the touches, not a pose."""
        return self._touch(
            "touch_gap", lambda: touch_gap(self.world, self.sensor, box, axis, options))

    def _touch(self, kind: str, touch: Callable[[], Any]) -> Any:
        """Run one touching action (its result has ``.probes``, the first of which holds
        the action's events), checked as every action is, and log its probes."""
        result = self._checked(kind, touch, lambda r: r.probes[0].events)
        if self.observer is not None:
            for p in result.probes:
                self.observer.log_probe(self.world, p, p.time[0] if len(p.time) else 0.0)
        return result

    def _refined(self, obj: ObjectEstimate, refine: bool | RefineOptions
                 ) -> tuple[ObjectEstimate, dict]:
        """The pose to act at, and the events that record a refinement (none if off)."""
        if refine is False:
            return obj, {}
        r = self.refine(obj, refine if isinstance(refine, RefineOptions) else None)
        return r.estimate, {"refined_estimate": r.estimate.to_dict(),
                            "yaw_correction": float(r.yaw_correction),
                            "shift": float(r.shift)}

    def press(self, obj: ObjectEstimate,
              options: actions_mod.PressOptions | None = None,
              refine: bool | RefineOptions = False) -> ActionSignals:
        """Press the object (stiffness, §5.1.1): light contact, then N_eps more counts.

        ``refine`` (True or a :class:`RefineOptions`) first re-centres on the object by
        touch (:meth:`refine`) and presses at the refined pose; the press's events then
        hold ``refined_estimate`` (centre, size, yaw as lists) and the refinement's
        ``yaw_correction`` and ``shift``.
        """
        target, events = self._refined(obj, refine)
        signals = self._action("press", target, options=options)
        signals.events.update(events)
        return signals

    def slide(self, obj: ObjectEstimate,
              options: actions_mod.SlideOptions | None = None,
              refine: bool | RefineOptions = False) -> ActionSignals:
        """Slide the fingertips 30 mm down the object's faces (texture, §5.1.2);
        ``refine`` as for :meth:`press`."""
        target, events = self._refined(obj, refine)
        signals = self._action("slide", target, options=options)
        signals.events.update(events)
        return signals

    def lift(self, obj: ObjectEstimate, position: float = 0.0,
             options: actions_mod.LiftOptions | None = None) -> ActionSignals:
        """Pinch-grasp at ``position`` along the length, lift 30 mm and hold (CoM, §5.1.3)."""
        return self._action("lift", obj, position=position, options=options)

    def true_estimate(self, name: str) -> ObjectEstimate:
        """The object's true pose and size now, as an :class:`ObjectEstimate` (ground
        truth for tests and evaluation; the algorithms use localisation's estimate).

        Raises:
            SceneError: for an object not in the scene.
        """
        geoms = objects_mod.object_geom_ids(self.sim.model, name)
        body = int(self.sim.model.geom_bodyid[geoms[0]])
        root = int(self.sim.model.body_rootid[body])
        spec = self.catalogue[name]
        d = self.sim.data
        xmat = d.xmat[root].reshape(3, 3)
        yaw = float(np.mod(np.arctan2(xmat[1, 0], xmat[0, 0]), np.pi))
        return ObjectEstimate(centre=d.xpos[root].copy(), size=spec.size.copy(), yaw=yaw)
