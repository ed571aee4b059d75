"""The probe (exploratory action t_n of Algorithm 1), simulated: the dynamic probe.

One probe (docs/method.md section 1, Kaboli et al. 2018 §4): finger A stretched out, B and C
closed and folded up under the palm (:data:`tactgp.robot.gripper.PROBING_POSTURE`), tool
axis straight down, finger A's sensor facing the direction d. Its leading point (the point
of the fingertip dome that leads along d) is placed at p_start on the start plane and moved
in a straight line towards p_target. Every fingertip sensor is watched: contact is declared
at the first sensor sample (333 Hz) at which any finger's resultant |f_res| exceeds
delta = 0.5 N, and the result names the finger (in this posture only A's dome can meet an
object: B and C are folded 127 mm above it, and every phalanx lies behind its dome, no
wider than it). The contact point is that dome's leading point along d (not the sensor's
centre, 10 mm behind it) at the touch's onset (below), and the depth is its distance from
the start plane along d. The finger then retreats to p_start. Without contact the depth
is the workspace's full width and the contact is None.

**Choice (the contact point at the onset).** The paper takes the fingertip's position
"the moment" |f_res| exceeds delta. On the catalogue's compliant pads (500-8000 N/m) the
dome travels on after the first touch until the force reaches 0.5 N: by delta / K along
the face's normal, and by several times that on an oblique face, where the dome also
slides along the pad (its force dropping to noise for a sample or two at a time). In
whole explorations the leading point at the threshold sample lay up to 3.1 / 4.2 mm
(scenes 1 / 2 of tests/tasks/test_probe_check.py) beyond the first touch. The robot
knows more than the threshold sample: it records every sensor sample and, from its
encoders, where each dome was at that sample. So the contact point is the leading point
at the first sample of the touch (:func:`_contact_onset`): walking back from the
threshold sample over the samples at which the finger's force, tared by the settling
samples, exceeds :attr:`ProbeConfig.onset_level` (0.1 N, five times the sensor's noise),
until :attr:`ProbeConfig.onset_quiet` (5) samples in a row lie at or below it. Contact
is still declared, and the arm still stops, at delta. The threshold sample's point is
kept in the probe's ``events["contact_onset"]``.

:func:`dynamic_probe` simulates this at :attr:`ProbeConfig.speed` (0.02 m/s): the arm's
joint path for the straight line is solved by the closed-form IK every
:attr:`ProbeConfig.path_resolution` metres (:class:`ProbeJointPath`, lazily, on
:data:`PROBE_BRANCH`) and interpolated in joint space at every sensor sample, which keeps
the servo targets within micrometres of the line and avoids an IK solve per sample. The
servos get the feed-forward of a real controller (:class:`_ServoFeedForward`: the hand's
weight and the joints' damping at the path's velocity), which keeps the leading point
within 0.02 mm of the line (0.7 mm without). On
contact the arm stops (its target jumps :attr:`ProbeConfig.stop_backoff` behind the
threshold sample's point) and retreats at :attr:`ProbeConfig.retreat_speed` (0.2 m/s). The
transit between probes is
not simulated: the arm is placed at the start pose at once (the real robot lifts over the
workspace in between), then settles for :attr:`ProbeConfig.settle_time`. Finger A's
force samples of the settling, the approach and the retreat are returned. The probe's
physics step is 1.5 ms (:attr:`ProbeConfig.timestep`), restored afterwards; the physics
runs :attr:`SensorModel.decimation` steps per ``mj_step`` call, one call per sample.

The geometric stand-in is :mod:`tactgp.robot.geometric_probe`; the segments' reachability
is :mod:`tactgp.robot.reach`.

Units: SI (metres, seconds, newtons, radians).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from tactgp.errors import ConfigError, RobotError
from tactgp.robot import gripper as gripper_mod
from tactgp.robot.kinematics import (
    WORKING_BRANCHES,
    ArmKinematics,
    ArmToolDriver,
    wrap_near,
)
from tactgp.robot.repeatability import RepeatableTool, visit_offset
from tactgp.robot.sensors import SensorConfig, SensorModel
from tactgp.robot.signals import FINGERS, ProbeSignals
from tactgp.robot.sim import check_placement
from tactgp.robot.workspace import Workspace
from tactgp.robot.world import World, probing_wrist_pose, probing_wrist_rotation

#: Contact threshold on finger A's resultant force, delta of docs/method.md (N).
CONTACT_THRESHOLD = 0.5

#: The IK branch the probes use (row of :meth:`ArmKinematics.ik_all`): shoulder +, wrist
#: flipped, elbow up. It is valid along all 328 segments (docs/reachability.md); the
#: other branch that is (row 5) is the same arm posture with q4, q5, q6 re-expressed.
PROBE_BRANCH = WORKING_BRANCHES[0]

#: The onset level is at least this many times the sensor's noise std per axis: the
#: norm of 3-axis Gaussian noise exceeds 5 sigma in 1.5e-5 of the samples.
ONSET_NOISE_SIGMAS = 5.0

#: Sensor samples between two divergence checks of the dynamic probe (30 ms at 1 ms).
CHECK_EVERY = 10


@dataclass(frozen=True)
class ProbeConfig:
    """Settings of the dynamic probe.

    Attributes:
        speed: approach speed of the leading point along d (m/s). At 0.02 m/s the tip
            moves 0.06 mm between two 333 Hz samples, the contact force peaks at 1-3 N and
            a probe pushes the object it meets by 0.03-0.07 mm; at 0.05 m/s the peak was
            4-5 N and the push 0.2-0.5 mm, which over the dozens of probes an object
            takes in an exploration would move it by centimetres.
        retreat_speed: speed of the retreat to p_start (m/s).
        threshold: contact threshold delta on |f_res| of finger A (N).
        settle_time: time at rest at the start pose before moving (s); its samples also
            tare the sensors for the contact onset.
        path_resolution: spacing of the IK samples of the joint path (m).
        stop_backoff: on contact the target jumps this far behind the contact point along
            d before the retreat (m).
        timestep: physics timestep during the probe (s), restored afterwards. 1.5 ms
            costs a third of the 0.5 ms that slides need (the 333 Hz sensor is then every
            2nd step); the probe tests show contacts within 2 mm at this step.
        onset_level: the contact point is taken at the touch's onset, not at the
            threshold sample (see :func:`_contact_onset`): the first sample of the touch
            at which the tared |f| of the finger that crossed delta exceeds this level
            (N), or ``max(onset_level, ONSET_NOISE_SIGMAS * noise_std)`` with a noisier
            sensor. 0.1 N is 5 times the default sensor noise per axis. None reports the
            leading point at the threshold sample (the paper's literal reading).
        onset_quiet: samples in a row at or below the onset level that end the search
            back from the threshold sample (a stretch without touch): on a compliant pad
            the dome's force drops to noise for 1-2 samples at a time while it slides.
        servo_feedforward: add the hand's weight and the joints' damping at the path's
            velocity to the arm servos' targets (:class:`_ServoFeedForward`), as a real
            UR10 controller does; without it the leading point runs up to 0.7 mm off the
            line, which on faces nearly parallel to the path moves contacts by 4-5 mm.
    """

    speed: float = 0.02
    retreat_speed: float = 0.2
    threshold: float = CONTACT_THRESHOLD
    settle_time: float = 0.03
    path_resolution: float = 0.01
    stop_backoff: float = 0.002
    timestep: float = 0.0015
    onset_level: float | None = 0.1
    onset_quiet: int = 5
    servo_feedforward: bool = True

    def __post_init__(self) -> None:
        for name in ("speed", "retreat_speed", "threshold", "path_resolution", "timestep"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigError(f"probe {name} must be positive, got {v!r}")
        if not (np.isfinite(self.settle_time) and self.settle_time >= 0):
            raise ConfigError(f"probe settle_time must be >= 0 s, got {self.settle_time!r}")
        v = self.onset_level
        if v is not None and not (isinstance(v, (int, float)) and np.isfinite(v)
                                  and 0 < v <= self.threshold):
            raise ConfigError(f"probe onset_level must be None or in (0, threshold = "
                              f"{self.threshold}] N, got {v!r}")
        q = self.onset_quiet
        if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or q < 1:
            raise ConfigError(f"probe onset_quiet must be a whole number of samples >= 1, "
                              f"got {q!r}")

    def onset(self, sensor: SensorConfig) -> float | None:
        """The onset level used with ``sensor`` (N), or None (contact at the threshold)."""
        if self.onset_level is None:
            return None
        return max(float(self.onset_level), ONSET_NOISE_SIGMAS * sensor.noise_std)


def probe_segment(ws: Workspace, direction: str, candidate: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A probe's segment: its start (on the start plane) and target points `3`, the unit
    direction d `3` and the workspace's width along d (m)."""
    c = np.asarray(candidate, dtype=float)
    return (ws.start_point(direction, c), ws.target_point(direction, c),
            ws.direction_vector(direction), ws.width(direction))


def flange_line(direction: str | np.ndarray, start: np.ndarray, target: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flange start, flange end `3` and rotation `3 x 3` for a leading-point segment;
    ``direction`` a workspace direction's name or a horizontal vector."""
    v = (Workspace.direction_vector(direction) if isinstance(direction, str)
         else np.asarray(direction, dtype=float))
    R = probing_wrist_rotation(v)
    lead, _ = gripper_mod.probing_tip_in_wrist()
    return start - R @ lead, target - R @ lead, R


class ProbeJointPath:
    """Joints along a probe segment on :data:`PROBE_BRANCH`, solved lazily.

    Samples (every ``resolution`` metres of the segment, ends included) are solved by the
    closed-form IK when first needed, each continuous with the one before, so a probe that
    stops early pays only for the part it travelled.

    Args:
        kin: the arm's kinematics.
        direction: the probe direction.
        start: `3` leading-point start.
        target: `3` leading-point target.
        n: number of samples.

    Raises:
        RobotError: if the start is out of reach on the probing branch.
    """

    def __init__(self, kin: ArmKinematics, direction: str | np.ndarray, start: np.ndarray,
                 target: np.ndarray, n: int) -> None:
        self.kin, self.direction, self.n = kin, direction, n
        self.start, self.target = start, target
        self._f0, self._f1, self._R = flange_line(direction, start, target)
        q0 = kin.ik_all(self._f0, self._R, (PROBE_BRANCH,))[PROBE_BRANCH]
        if np.isnan(q0).any():
            raise RobotError(
                f"probe start {np.round(start, 4).tolist()} facing {direction} is out of "
                "the arm's reach on the probing branch"
            )
        self._q = [wrap_near(q0, np.zeros(6))]

    def __getitem__(self, i: int) -> np.ndarray:
        while len(self._q) <= i:
            k = len(self._q)
            p = self._f0 + (self._f1 - self._f0) * k / (self.n - 1)
            try:
                q = self.kin.ik_branch(p, self._R, PROBE_BRANCH, self._q[-1], max_jump=0.2)
            except RobotError as exc:
                raise RobotError(
                    f"probe segment {np.round(self.start, 4).tolist()} -> "
                    f"{np.round(self.target, 4).tolist()} ({self.direction}) cannot be "
                    f"followed: {exc}"
                ) from None
            self._q.append(q)
        return self._q[i]

    def at(self, u: float) -> np.ndarray:
        """`6` joints at fraction ``u`` in [0, 1] of the segment (linear between samples)."""
        x = u * (self.n - 1)
        i = min(int(x), self.n - 2)
        return self[i] + (x - i) * (self[i + 1] - self[i])

    def all(self) -> np.ndarray:
        """`n x 6` every sample."""
        return np.asarray([self[i] for i in range(self.n)])


class _ServoFeedForward:
    """The arm servos' feed-forward: target offsets for the hand's weight and for the
    joints' damping, as a real UR10 controller compensates its configured payload and
    tracks a trajectory without lag.

    Weight. The arm's links are gravity-compensated (:mod:`tactgp.robot.arm`), the hand
    (1.65 kg) is not: its weight bends the stiff position servos by up to 0.37 mrad, which
    held finger A's leading point 0.3-0.55 mm below a probe's start and up to 0.3 mm
    beside it (0.63 mm in all at X- (0.74, 0.015)). On a face 8 degrees off the path,
    0.5 mm across the face is 4 mm along it: a dynamic contact came 4.1 mm before the swept
    one (scene 2, Y+ at (0.18, 0.06)). The hand's gravity torque on the arm's joints (its
    subtree mass at its centre of mass, through the arm's Jacobian, in the current posture)
    divided by the servos' stiffness is added to their targets (:meth:`offset`); at rest
    the leading point then stays within 1e-5 m of its place.

    Lag. Moving at a joint velocity qdot, a servo of stiffness kp on a joint of damping b
    trails its target by (b / kp) qdot: 17-30 ms, different per joint, so the leading
    point left the line by 0.1-0.25 mm (median 0.13 mm over scene 2's probes) and a
    grazing contact came 5 mm late (scene 0, X+ at (0.30, 0.06)). :attr:`lag` times the
    path's joint velocity is added to the targets; the leading point then stays within
    0.02 mm of the line.
    """

    def __init__(self, world: World) -> None:
        m = world.sim.model
        self.model, self.data, self.body = m, world.sim.data, world.hand.palm_body
        self.dofs = np.array([m.joint(j).dofadr[0] for j in world.arm.joints])
        act = [m.actuator(a).id for a in world.arm.actuators]
        self.kp = m.actuator_gainprm[act, 0].copy()
        self.weight = m.body_subtreemass[self.body] * m.opt.gravity
        #: `6` each servo's lag (s): its joint's damping over its stiffness
        self.lag = m.dof_damping[self.dofs] / self.kp
        self._jac = np.zeros((3, m.nv))

    def offset(self) -> np.ndarray:
        """`6` target offsets (rad) for the current posture."""
        mujoco.mj_jacSubtreeCom(self.model, self.data, self._jac, self.body)
        return -(self._jac[:, self.dofs].T @ self.weight) / self.kp


def _touched_object(world: World, finger: str = "A") -> str | None:
    """The object a finger's dome touches now: the one with the largest normal force on
    the dome among its contacts (ground truth for evaluation), or None."""
    m, data = world.sim.model, world.sim.data
    dome = world.hand.tip_geom[finger]
    best, best_force = None, 0.0
    wrench = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if dome not in (c.geom1, c.geom2):
            continue
        other = c.geom2 if c.geom1 == dome else c.geom1
        mujoco.mj_contactForce(m, data, i, wrench)
        if world.geom_objects[other] is not None and wrench[0] > best_force:
            best, best_force = world.geom_objects[other], float(wrench[0])
    return best


def dynamic_probe(
    world: World,
    direction: str,
    candidate: np.ndarray,
    *,
    sensor: SensorModel | None = None,
    config: ProbeConfig | None = None,
) -> ProbeSignals:
    """Simulate one probe from the start plane of ``direction`` at ``candidate``.

    Args:
        world: the world (arm or mocap mount).
        direction: one of :data:`tactgp.robot.workspace.DIRECTIONS`.
        candidate: `2` start-plane coordinates (see :meth:`Workspace.candidates`).
        sensor: the fingertip sensor model (noise, range); noise-free when omitted.
        config: speeds and threshold.

    Returns:
        The probe's signals: finger A's force samples (sensor frame) over the approach
        and retreat, the contact point (or None), the depth and the finger that felt it.

    Raises:
        RobotError: if the segment is out of reach.
        PhysicsDivergenceError: if the simulation diverges (no data is returned).
    """
    cfg = config if config is not None else ProbeConfig()
    sensor = sensor if sensor is not None else SensorModel(SensorConfig(noise_std=0.0))
    saved_timestep = world.sim.model.opt.timestep
    world.sim.model.opt.timestep = cfg.timestep
    try:
        return _dynamic_probe(world, direction, candidate, sensor, cfg)
    finally:
        world.sim.model.opt.timestep = saved_timestep


def probe_line(
    world: World,
    start: np.ndarray,
    direction: np.ndarray,
    length: float,
    *,
    sensor: SensorModel | None = None,
    config: ProbeConfig | None = None,
) -> ProbeSignals:
    """A dynamic probe along any horizontal line: finger A's leading point from ``start``
    along the unit ``direction`` for at most ``length`` metres, contact and retreat as
    :func:`dynamic_probe` (the end-face touches of :mod:`tactgp.robot.ends` use it).

    Raises:
        ConfigError: a direction that is not horizontal, or a length <= 0.
        RobotError: if the line is out of reach.
    """
    d = np.asarray(direction, dtype=float)
    if d.shape != (3,) or abs(d[2]) > 1e-9 or not np.isclose(np.linalg.norm(d), 1.0):
        raise ConfigError(f"a probe direction must be a horizontal unit vector, got {d!r}")
    if not length > 0:
        raise ConfigError(f"a probe length must be positive (m), got {length!r}")
    cfg = config if config is not None else ProbeConfig()
    sensor = sensor if sensor is not None else SensorModel(SensorConfig(noise_std=0.0))
    start = np.asarray(start, dtype=float)
    return _probe_line(world, d, start, start + length * d, d, float(length), sensor, cfg,
                       check=True)


def _dynamic_probe(world: World, direction: str, candidate: np.ndarray,
                   sensor: SensorModel, cfg: ProbeConfig) -> ProbeSignals:
    start, target, d, width = probe_segment(world.workspace, direction, candidate)
    return _probe_line(world, direction, start, target, d, width, sensor, cfg)


def _probe_line(world: World, direction: str | np.ndarray, start: np.ndarray,
                target: np.ndarray, d: np.ndarray, width: float, sensor: SensorModel,
                cfg: ProbeConfig, check: bool = False) -> ProbeSignals:
    sim, hand = world.sim, world.hand
    dec = sensor.decimation(sim.timestep)
    dt = dec * sim.timestep
    onset_level = cfg.onset(sensor.config)

    arm_path = None
    # The arm behind the repeatability wrapper too: its visit's offset shifts the whole
    # joint path (the wrapper's set_target would solve every tick nearest the last
    # targets instead, without the path's continuity or the servos' feed-forward). The
    # robot does not know the offset: its encoders' forward kinematics put the fingertips
    # where it commanded them: the true positions minus the offset.
    tool = world.tool
    repeatable = isinstance(tool, RepeatableTool)
    off = np.zeros(3)
    if isinstance(tool.inner if repeatable else tool, ArmToolDriver):
        if repeatable:
            off = tool.new_visit()
        n = int(np.ceil(width / cfg.path_resolution)) + 1
        arm_path = ProbeJointPath(world.kinematics, direction, start + off, target + off, n)
        world.tool.set_joints(arm_path[0], PROBE_BRANCH)
    else:
        world.place_wrist(*probing_wrist_pose(d, start))  # a wrapper's reset: a new visit
        off = visit_offset(tool)
    hand.set_posture(sim.data, gripper_mod.PROBING_POSTURE)
    sim.forward()
    if check:  # a line inside the workspace may start where the hand meets something
        check_placement(sim.model, sim.data, f"placed at {np.round(start, 4).tolist()}")

    model, data = sim.model, sim.data
    if arm_path is not None:
        # ProbeJointPath.at with the interval's joints cached (one multiply-add a
        # sample), plus the feed-forward (the weight's part computed once an interval).
        tool, last = world.tool, arm_path.n - 2
        seg = [-1, None, None, None]
        hold = _ServoFeedForward(world) if cfg.servo_feedforward else None

        per_metre = (arm_path.n - 1) / width
        lag = hold.lag if hold is not None else None

        def command(s: float, v: float = 0.0) -> None:
            x = s * per_metre
            i = min(int(x), last)
            if i != seg[0]:
                seg[0], seg[1] = i, arm_path[i]
                seg[2] = arm_path[i + 1] - seg[1]
                if hold is not None:
                    seg[1] = seg[1] + hold.offset()
                    seg[3] = lag * seg[2] * per_metre
            if lag is None:
                tool.command_joints(seg[1] + (x - i) * seg[2])
            else:
                tool.command_joints(seg[1] + (x - i) * seg[2] + v * seg[3])
    else:
        def command(s: float, v: float = 0.0) -> None:
            world.tool.set_target(*probing_wrist_pose(d, start + s * d))

    # Per sample: the time, every finger's reading and, while approaching, the tip sites'
    # positions as the robot knows them (the encoders' forward kinematics: where each
    # dome was at that sample, less the visit's offset the robot cannot see).
    times: list[float] = []
    forces: list[np.ndarray] = []
    tips: list[np.ndarray] = []
    threshold2 = cfg.threshold ** 2
    h = model.opt.timestep
    sensordata, site_xpos = data.sensordata, data.site_xpos
    sensor_index, site_index = hand.sensor_index, hand.site_index
    read, step = sensor.read, mujoco.mj_step
    shape = (len(FINGERS), 3)

    def tick() -> np.ndarray:
        # Sim.check costs about as much as the physics steps of one sample: it runs
        # every CHECK_EVERY samples, at contact and at the end. A divergence leaves its
        # warning counter (or NaN) behind, so it is still caught before the probe
        # returns anything, and before a contact is accepted.
        step(model, data, dec)
        if len(times) % CHECK_EVERY == 0:
            sim.check()
        f = read(sensordata[sensor_index].reshape(shape))
        # mj_step evaluates the sensors before it integrates: the sample belongs to the
        # state one step before data.time.
        times.append(data.time - h)
        forces.append(f)
        return f

    command(0.0)
    for _ in range(round(cfg.settle_time / dt)):
        tick()
    n_settle = len(times)
    contact = None
    contact_object = None
    finger = None
    events: dict = {}
    s = 0.0
    t0 = data.time
    while True:
        s = min(cfg.speed * (data.time - t0 + dt), width)
        command(s, cfg.speed)
        f = tick()
        tips.append(site_xpos[site_index] - off)
        a, b, c, e, g, k, m, p, q = f.ravel().tolist()
        if a * a + b * b + c * c > threshold2 or e * e + g * g + k * k > threshold2 or (
                m * m + p * p + q * q > threshold2):
            sim.check()
            i = int(np.argmax(np.einsum("fi,fi->f", f, f)))
            finger = FINGERS[i]
            at_threshold = tips[-1][i] + gripper_mod.DOME_RADIUS * d
            contact_object = _touched_object(world, finger)
            contact, onset = _contact_onset(forces, n_settle, i, at_threshold, tips, d,
                                            onset_level, cfg.onset_quiet)
            events["contact_onset"] = {
                "level": onset_level, "samples_before_threshold": onset,
                "threshold_contact": at_threshold.tolist(),
                "threshold_depth": float(np.dot(at_threshold - start, d))}
            # Stop on contact, as a real arm's contact stop does: the servo targets run
            # ahead of the arm by its tracking lag (0.4 mm at 0.02 m/s), and the stiff
            # servos would press that far into the object, tens of newtons.
            s = max(float(np.dot(at_threshold - start, d)) - cfg.stop_backoff, 0.0)
            break
        if s >= width:
            break
    # Retreat along the line to the start plane.
    while s > 0.0:
        s = max(s - cfg.retreat_speed * dt, 0.0)
        command(s, -cfg.retreat_speed)
        tick()
    sim.check()
    depth = width if contact is None else float(np.dot(contact - start, d))
    return ProbeSignals(
        start=start, direction=d, target=target, contact=contact, depth=depth,
        time=np.asarray(times), forces=np.asarray(forces)[:, 0].reshape(-1, 3),
        mode="dynamic", contact_object=contact_object, finger=finger, events=events,
    )


def _contact_onset(forces: list[np.ndarray], n_settle: int, finger: int,
                   at_threshold: np.ndarray, tips: list[np.ndarray], d: np.ndarray,
                   level: float | None, quiet: int) -> tuple[np.ndarray, int]:
    """The contact point at the touch's onset, and how many samples before the threshold
    sample that was.

    Walking back from the threshold sample, the onset is the earliest sample whose force
    exceeds ``level`` before ``quiet`` samples in a row at or below it; the contact point
    is the touching finger's leading point at that sample (its tip site's position, which
    a real robot has from its encoders' forward kinematics). The force is that finger's
    reading minus the mean of the settling samples (the tare a real sensor is given before
    each action; it also removes a constant bias and the dome's own weight).

    Why: with delta = 0.5 N the leading point at the threshold sample lay beyond the
    swept first touch by a median of 0.2 mm and up to 3.1 mm (scene 1) and 4.2 mm (scene
    2) in whole explorations (tests/tasks/test_probe_check.py); the dome slides along an
    oblique compliant pad while the force builds up, and its force drops to noise for a
    sample or two at a time (so a run that must stay above the level all the way stopped
    short: up to 3.0 mm). At the onset, 0.1 N and 5 quiet samples, the same explorations
    agree to within the figures of docs/simulation.md ("The geometric probe on whole
    explorations"). Over scenes 1 and 2, levels of 0.07-0.1 N with 3-10 quiet samples
    gave largest distances within 0.1 mm of one another; 0.15-0.2 N left up to 0.3 mm
    more. Noise alone exceeds 5 sigma in 1.5e-5 of the samples, so the level (at least 5
    sigma, :meth:`ProbeConfig.onset`) does not extend the touch back into free motion.
    """
    if level is None:
        return at_threshold, 0
    tare = (np.mean([f[finger] for f in forces[:n_settle]], axis=0) if n_settle
            else np.zeros(3))
    n = len(tips) - 1
    j, run = n, 0
    for t in range(n - 1, -1, -1):
        if np.linalg.norm(forces[n_settle + t][finger] - tare) > level:
            j, run = t, 0
        else:
            run += 1
            if run >= quiet:
                break
    return tips[j][finger] + gripper_mod.DOME_RADIUS * d, n - j
