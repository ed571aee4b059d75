"""Touching an object's two end faces (its length and its centre along the length) or
its two long faces (its width and its centre across the width, :func:`touch_sides`).

Why. The touch refinement before every grasping action (:mod:`tactgp.robot.refine`)
corrects the yaw and the centre across the width; it says nothing about the position
along the length, so the localisation's error there stays. The CoM feature depends on
it: eta = l_s / l_l is measured on the estimated length about the estimated centre, so a
centre error delta moves it by about 4 delta / l (5 mm on a 150 mm bar: 1 -> 0.87), and
the same object gave eta 0.26 in one layout and 0.71 in another (the demo, tuning seed
102). Two touches of the end faces measure both.

How. Finger A, in the probing posture (B and C folded back, as when exploring), probes
along the object's axis towards each end face (:func:`tactgp.robot.probe.probe_line`):
from ``clearance`` beyond the estimated end (``far_clearance`` where that start pose
intersects something: the object reaches further), at half the object's estimated
height, for at most ``clearance + reach``. The contact (A's leading point at the touch's onset) is
the end face. The new centre along the length is midway between the two, the new length
their distance; yaw, width, height and the centre across the width are kept.

A touch is refused (``RobotError``; the caller keeps the estimate it had) when the start
pose meets anything, when no face is met, when a finger other than A touches, or when a
face is more than ``max_correction`` from where it was estimated (then something else
was touched).

The side touch is the same pair of probes across the width, at the estimated centre
along the length: the re-localisation of an object whose box an action found wrong (a
fingertip met the object on the way down: the box is narrower than the object, as when
one bar is localised as two boxes 18-22 mm wide). It starts further out
(:data:`SIDE_TOUCH`).

The touches all around (:func:`touch_around`) probe towards the estimated centre from
12 bearings, and :func:`touch_gap` looks for free space inside a box where finger A fits
and touches the two faces across it: the re-localisations of last resort, where two
objects were touched as one.

Units: SI (metres, radians).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tactgp.errors import ConfigError, PhysicsDivergenceError, PlacementError, RobotError
from tactgp.robot.probe import ProbeConfig, probe_line
from tactgp.robot.sensors import SensorModel
from tactgp.robot.signals import ObjectEstimate, ProbeSignals
from tactgp.robot.world import World


def _check_touch_options(options: object, what: str, lengths: tuple[str, ...]) -> None:
    """Fail on a length among ``lengths`` that is not positive, or a ``height_fraction``
    outside (0, 1), naming the value."""
    for name in lengths:
        v = getattr(options, name)
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise ConfigError(f"{what} {name} must be positive (m), got {v!r}")
    h = options.height_fraction  # type: ignore[attr-defined]
    if not 0 < h < 1:
        raise ConfigError(f"{what} height_fraction must be in (0, 1), got {h!r}")


@dataclass(frozen=True)
class EndTouchOptions:
    """Settings of :func:`touch_ends`.

    Attributes:
        clearance: how far beyond the estimated end face the leading point starts (m).
            Localisation's errors along the length are mostly under 10 mm; 30 mm clears
            them and keeps the hand off E1's 20 mm neighbours' faces' far side.
        reach: how far past the estimated end face the probe goes at most (m): a box
            too long by up to this per end (a cluster that took in stray contacts, or
            a neighbour's: 100 mm too long in the demo) still finds the face.
        max_correction: the largest accepted distance between an estimated and a touched
            end face (m).
        far_clearance: where the probe starts instead when the start at ``clearance``
            intersects something (m): the box is too short (one bar split into two
            boxes) and the start lay inside the object.
        height_fraction: the probe's height above the table, as a fraction of the
            estimated height.
        probe: the probe's speeds and thresholds (:class:`~tactgp.robot.probe.ProbeConfig`).
    """

    clearance: float = 0.03
    reach: float = 0.08
    max_correction: float = 0.08
    height_fraction: float = 0.5
    far_clearance: float = 0.08
    probe: ProbeConfig = field(default_factory=ProbeConfig)

    def __post_init__(self) -> None:
        _check_touch_options(self, "end touch",
                             ("clearance", "reach", "max_correction", "far_clearance"))


@dataclass
class EndTouch:
    """What :func:`touch_ends` measured.

    Attributes:
        estimate: the estimate with the touched centre along the length and length.
        ends: the two touched end positions along the axis from the old centre (m),
            (+ end, - end).
        shift: the centre's move along the length (m); length_change: new - old (m).
        probes: the two probes' signals.
    """

    estimate: ObjectEstimate
    ends: tuple[float, float]
    shift: float
    length_change: float
    probes: list[ProbeSignals]


def _touch_pair(world: World, sensor: SensorModel, estimate: ObjectEstimate, axis: np.ndarray,
                half: float, o: EndTouchOptions, what: str, face: str
                ) -> tuple[tuple[float, float], list[ProbeSignals]]:
    """Touch the two faces of ``estimate`` that face +-``axis`` (horizontal unit vector),
    each estimated ``half`` from the centre, probing inwards from ``clearance`` beyond it.

    Returns:
        ((+ face, - face) positions along ``axis`` from the estimated centre (m), the two
        probes' signals).
    """
    c = np.asarray(estimate.centre, dtype=float)
    z = world.workspace.lower[2] + o.height_fraction * float(estimate.size[2])
    faces, probes = [], []
    for sign in (1.0, -1.0):
        for clearance in (o.clearance, o.far_clearance):
            start = c + sign * (half + clearance) * axis
            start[2] = z
            try:
                res = probe_line(world, start, -sign * axis, clearance + o.reach,
                                 sensor=sensor, config=o.probe)
                break
            except PlacementError:
                if clearance >= o.far_clearance:
                    raise
        probes.append(res)
        label = f"{what} ({'+' if sign > 0 else '-'} {face})"
        if res.contact is None:
            raise RobotError(f"{label}: no face within {o.reach * 1e3:.0f} mm past the "
                             f"estimated {face}")
        if res.finger != "A":
            raise RobotError(f"{label}: finger {res.finger} touched first, not A: "
                             "something beside the line")
        along = float(np.dot(res.contact - c, axis))
        off = abs(along - sign * half)
        if off > o.max_correction:
            raise RobotError(f"{label}: the face is {off * 1e3:.1f} mm from its estimate, "
                             f"beyond {o.max_correction * 1e3:.0f} mm")
        faces.append(along)
    return (faces[0], faces[1]), probes


def touch_ends(world: World, sensor: SensorModel, estimate: ObjectEstimate,
               options: EndTouchOptions | None = None) -> EndTouch:
    """Touch both end faces of the object believed at ``estimate`` (module docstring).

    Raises:
        RobotError: a touch was refused (module docstring); the message says which end and
            why.
    """
    o = options if options is not None else EndTouchOptions()
    size = np.asarray(estimate.size, dtype=float)
    u = np.array([np.cos(estimate.yaw), np.sin(estimate.yaw), 0.0])
    ends, probes = _touch_pair(world, sensor, estimate, u, size[0] / 2, o, "end touch", "end")
    length = ends[0] - ends[1]
    mid = (ends[0] + ends[1]) / 2
    new_size = size.copy()
    new_size[0] = length
    new = ObjectEstimate(centre=np.asarray(estimate.centre, dtype=float) + mid * u,
                         size=new_size, yaw=float(estimate.yaw), points=estimate.points)
    return EndTouch(estimate=new, ends=ends, shift=float(mid),
                    length_change=float(length - size[0]), probes=probes)


#: The side touch's settings: the localisation's width errors are larger than its length
#: errors where it went wrong (a bar split into two boxes 18-22 mm wide, 33-60 mm objects),
#: so it starts further out and accepts larger corrections.
SIDE_TOUCH = EndTouchOptions(clearance=0.035, reach=0.035, max_correction=0.035,
                             far_clearance=0.07)


def touch_sides(world: World, sensor: SensorModel, estimate: ObjectEstimate,
                options: EndTouchOptions | None = None) -> EndTouch:
    """Touch both long faces from outside, across the width at the estimated centre: the
    re-localisation after an action found the estimate off (a finger met the object on
    the way down, or the touch refinement found no faces where they were estimated).

    The new centre across the width is midway between the two faces, the new width their
    distance; yaw, length, height and the
    centre along the length are kept. ``EndTouch.ends`` are then the two faces and
    ``length_change`` the width's change.

    Raises:
        RobotError: a touch was refused (as :func:`touch_ends`).
    """
    o = options if options is not None else SIDE_TOUCH
    size = np.asarray(estimate.size, dtype=float)
    n = np.array([-np.sin(estimate.yaw), np.cos(estimate.yaw), 0.0])
    faces, probes = _touch_pair(world, sensor, estimate, n, size[1] / 2, o, "side touch", "side")
    width = faces[0] - faces[1]
    mid = (faces[0] + faces[1]) / 2
    new_size = size.copy()
    new_size[1] = width
    if new_size[1] > new_size[0]:
        raise RobotError(f"side touch: the faces are {width * 1e3:.1f} mm apart, more than "
                         f"the estimated length {size[0] * 1e3:.1f} mm: not one object's "
                         "long faces")
    new = ObjectEstimate(centre=np.asarray(estimate.centre, dtype=float) + mid * n,
                         size=new_size, yaw=float(estimate.yaw), points=estimate.points)
    return EndTouch(estimate=new, ends=faces, shift=float(mid),
                    length_change=float(width - size[1]), probes=probes)


@dataclass(frozen=True)
class AroundTouchOptions:
    """Settings of :func:`touch_around`.

    Attributes:
        directions: how many probes, evenly spaced in bearing around the estimated
            centre, the first along the estimated yaw. 12 (30 degrees apart) put at least
            two on every face of a 120 x 50 mm block, the catalogue's smallest footprint,
            and two run along the estimated axis onto the end faces, which a bar's far
            ends (40 mm wide, 110 mm out) offer only +-10 degrees of bearing.
        clearance: how far beyond the estimate's half-diagonal the first start lies (m).
        min_radius: the least distance of a start from the centre (m): a fragment's box
            is small, and the object it belongs to reaches beyond it.
        further: how much further out a start is tried, in turn, when one intersects
            something (m): the object or a neighbour reaches past it. Up to 250 mm, so
            that from a box at one end of the catalogue's longest object (260 mm) a start
            clears its far end (100 + 250 mm out).
        overshoot: how far past the estimated centre a probe goes at most (m).
        height_fraction: the probes' height above the table, as a fraction of the
            estimated height.
        inside_step: on a bearing through a neighbour's box, the spacing of the starts
            tried between it and the object (m): 4 mm, as :class:`GapTouchOptions`.
        inside_reach: ... and how far from the neighbour's face they go (m): 40 mm, a
            neighbour's box off by up to 20 mm and a gap of 20 mm.
        probe: the probes' speeds and thresholds.
    """

    directions: int = 12
    clearance: float = 0.03
    min_radius: float = 0.10
    further: tuple[float, ...] = (0.05, 0.10, 0.15, 0.20, 0.25)
    overshoot: float = 0.03
    height_fraction: float = 0.5
    inside_step: float = 0.004
    inside_reach: float = 0.04
    probe: ProbeConfig = field(default_factory=ProbeConfig)

    def __post_init__(self) -> None:
        if isinstance(self.directions, bool) or not isinstance(self.directions, int) or (
                self.directions < 4):
            raise ConfigError(f"touch_around directions must be an integer >= 4, got "
                              f"{self.directions!r}")
        _check_touch_options(self, "touch_around", ("clearance", "min_radius", "overshoot",
                                                    "inside_step", "inside_reach"))


@dataclass
class AroundTouch:
    """What :func:`touch_around` measured.

    Attributes:
        contacts: `k x 3` finger A's leading point at each touch's onset (m), one per
            probe that met something with A.
        directions: `k x 2` each of those probes' motion (horizontal unit vectors).
        objects: per contact the simulation's touched object (for scoring only).
        probes: every probe's signals, those that met nothing included.
    """

    contacts: np.ndarray
    directions: np.ndarray
    objects: list[str | None]
    probes: list[ProbeSignals]


def _ray_entry(c: np.ndarray, out: np.ndarray, box: ObjectEstimate) -> float | None:
    """How far along the ray ``c + r out`` (r > 0) it enters ``box``'s footprint (m);
    None where it misses the box or starts inside it."""
    cb = np.asarray(box.centre, dtype=float)[:2]
    u = np.array([np.cos(box.yaw), np.sin(box.yaw)])
    axes = (u, np.array([-u[1], u[0]]))
    half = 0.5 * np.asarray(box.size, dtype=float)[:2]
    near, far = -np.inf, np.inf
    for k in (0, 1):
        p = float(np.dot(c[:2] - cb, axes[k]))
        d = float(np.dot(out[:2], axes[k]))
        if abs(d) < 1e-12:
            if abs(p) > half[k]:
                return None
            continue
        a, b = (-half[k] - p) / d, (half[k] - p) / d
        near, far = max(near, min(a, b)), min(far, max(a, b))
    if far < near or near <= 0:
        return None
    return near


def touch_around(world: World, sensor: SensorModel, estimate: ObjectEstimate,
                 options: AroundTouchOptions | None = None,
                 neighbours: Sequence[ObjectEstimate] = ()) -> AroundTouch:
    """Probe towards the estimated centre from evenly spaced bearings all around it (the
    first along the estimated yaw) with finger A in the probing posture: the
    re-localisation of last resort, when a side touch found no faces where the box put
    them (a box fitted to a few contacts of one face, an object the exploration saw from
    one side only). Each probe starts outside the
    estimate (further out where that start intersects something) at half the estimated
    height and goes at most ``overshoot`` past the centre; its first contact, if finger A
    made it, is a point on whatever stands nearest on that bearing: the object, or a
    neighbour (the caller sorts them out). A bearing the arm cannot reach is skipped.

    ``neighbours``: other objects' boxes. On a bearing that enters one of them before
    its start, the probe is first started between that neighbour and the object: from
    the neighbour's near face towards the centre every ``inside_step``, up to
    ``inside_reach``, at the first start where the finger fits (a gap wider than about
    21 mm). Otherwise it would start beyond the neighbour and touch it, not the object.

    Raises:
        RobotError: no probe met anything with finger A.
    """
    o = options if options is not None else AroundTouchOptions()
    c = np.asarray(estimate.centre, dtype=float)
    size = np.asarray(estimate.size, dtype=float)
    radius = max(o.min_radius, 0.5 * float(np.hypot(size[0], size[1])) + o.clearance)
    z = world.workspace.lower[2] + o.height_fraction * float(size[2])
    contacts, dirs, objects, probes = [], [], [], []
    for k in range(o.directions):
        bearing = float(estimate.yaw) + 2 * np.pi * k / o.directions
        out = np.array([np.cos(bearing), np.sin(bearing), 0.0])
        res = None
        entries = [e for b in neighbours if (e := _ray_entry(c, out, b)) is not None
                   and e < radius + o.further[-1]]
        inside: list[float] = []
        if entries:
            near = min(entries)
            inside = [near - s for s in np.arange(0.0, o.inside_reach + 1e-9,
                                                  o.inside_step) if near - s > o.inside_step]
        for r in (*inside, radius, *(radius + f for f in o.further)):
            start = c + r * out
            start[2] = z
            try:
                res = probe_line(world, start, -out, r + o.overshoot, sensor=sensor,
                                 config=o.probe)
                break
            except PlacementError:
                continue
            except PhysicsDivergenceError:
                raise
            except RobotError:   # out of the arm's reach on this bearing: the next one
                break
        if res is None:
            continue
        probes.append(res)
        if res.contact is not None and res.finger == "A":
            contacts.append(np.asarray(res.contact, dtype=float))
            dirs.append(-out[:2])
            objects.append(res.contact_object)
    if not contacts:
        raise RobotError(f"touch around {c[:2].round(3).tolist()}: no probe of "
                         f"{o.directions} met anything with finger A")
    return AroundTouch(np.array(contacts), np.array(dirs), objects, probes)


@dataclass(frozen=True)
class GapTouchOptions:
    """Settings of :func:`touch_gap`.

    Attributes:
        step: the spacing of the trial starts across the box (m). A start is free only
            where finger A, its 20 mm dome leading, fits between two objects: on six
            made side-by-side pairs, gaps of 22-30 mm gave free starts on both sides at
            4 mm steps, a 21 mm gap on one side only (docs/method.md section 2).
        edge: no start nearer the box's faces than this (m): a gap between two objects
            lies inside the box they were touched as, and the narrowest catalogue object
            is 40 mm wide.
        along: where along the gap the faces are touched, as fractions of the box's
            extent along it from its centre: two points on each face give its direction.
        overshoot: how far past the box's face a probe goes at most (m).
        height_fraction: the probes' height above the table, as a fraction of the box's
            height.
        probe: the probes' speeds and thresholds.
    """

    step: float = 0.004
    edge: float = 0.020
    along: tuple[float, ...] = (-0.25, 0.25)
    overshoot: float = 0.01
    height_fraction: float = 0.5
    probe: ProbeConfig = field(default_factory=ProbeConfig)

    def __post_init__(self) -> None:
        _check_touch_options(self, "touch_gap", ("step", "edge", "overshoot"))
        if not self.along or any(isinstance(f, bool) or not isinstance(f, (int, float))
                                 or not -0.5 < f < 0.5 for f in self.along):
            raise ConfigError(f"touch_gap along must be fractions in (-0.5, 0.5), got "
                              f"{self.along!r}")


@dataclass
class GapTouch:
    """What :func:`touch_gap` measured.

    Attributes:
        axis: the gap's direction (horizontal unit 2-vector): the box's length axis for
            two objects side by side, its width axis for two end to end.
        across: the unit 2-vector across the gap (the box's other axis).
        starts: `m x 2` the free starts found, one per position along the gap and way
            across it at most.
        contacts: `k x 3` finger A's leading point at each touch's onset (m).
        directions: `k x 2` each of those probes' motion.
        objects: per contact the simulation's touched object (for scoring only).
        probes: every probe's signals.
    """

    axis: np.ndarray
    across: np.ndarray
    starts: np.ndarray
    contacts: np.ndarray
    directions: np.ndarray
    objects: list[str | None]
    probes: list[ProbeSignals]


def touch_gap(world: World, sensor: SensorModel, box: ObjectEstimate, axis: int,
              options: GapTouchOptions | None = None) -> GapTouch:
    """Look for a gap through ``box`` along its axis ``axis`` (0: the length, two objects
    side by side; 1: the width, two objects end to end) and touch the faces on both
    sides of it: the re-localisation of a box that touches all around gave around two
    objects.

    At each position along the gap (``along``) and for each way across it, finger A is
    lowered at starts across the box, from its centre line outwards every ``step`` (the
    start pose meets something where an object stands there: the next start); from the
    first free start it probes across the gap that way, for at most the distance to the
    box's face plus ``overshoot``. Its first contact, if finger A made it, lies on the
    face across the gap. The finger with its 20 mm dome fits only in gaps wider than
    about 21 mm; a free start there lies next to the face the probe goes to, and the
    probe touches it at once.

    Raises:
        ConfigError: ``axis`` not 0 or 1.
        RobotError: no free start inside the box (no gap wide enough for the finger).
    """
    if axis not in (0, 1) or isinstance(axis, bool):
        raise ConfigError(f"touch_gap axis must be 0 (the length) or 1 (the width), "
                          f"got {axis!r}")
    o = options if options is not None else GapTouchOptions()
    c = np.asarray(box.centre, dtype=float)
    size = np.asarray(box.size, dtype=float)
    u = np.array([np.cos(box.yaw), np.sin(box.yaw), 0.0])
    n = np.array([-u[1], u[0], 0.0])
    g, a = (u, n) if axis == 0 else (n, u)
    ext_g, ext_a = (size[0], size[1]) if axis == 0 else (size[1], size[0])
    z = world.workspace.lower[2] + o.height_fraction * float(size[2])
    half = 0.5 * ext_a - o.edge
    offsets = np.arange(-half, half + 1e-9, o.step) if half > 0 else np.zeros(0)
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    starts, contacts, dirs, objects, probes = [], [], [], [], []
    for frac in o.along:
        for sign in (-1.0, 1.0):
            for y in offsets:
                start = c + float(frac) * ext_g * g + float(y) * a
                start[2] = z
                try:
                    res = probe_line(world, start, sign * a,
                                     0.5 * ext_a - sign * float(y) + o.overshoot,
                                     sensor=sensor, config=o.probe)
                except PlacementError:
                    continue   # something stands where the finger would: the next start
                except PhysicsDivergenceError:
                    raise
                except RobotError:   # out of the arm's reach: the next position
                    break
                starts.append(start[:2].copy())
                probes.append(res)
                if res.contact is not None and res.finger == "A":
                    contacts.append(np.asarray(res.contact, dtype=float))
                    dirs.append(sign * a[:2])
                    objects.append(res.contact_object)
                break
    if not starts:
        raise RobotError(f"touch gap across {c[:2].round(3).tolist()}: finger A fits "
                         f"nowhere inside the {size[0] * 1e3:.0f} x {size[1] * 1e3:.0f} mm "
                         f"box along its {'length' if axis == 0 else 'width'}")
    return GapTouch(axis=g[:2].copy(), across=a[:2].copy(), starts=np.array(starts),
                    contacts=np.array(contacts).reshape(-1, 3),
                    directions=np.array(dirs).reshape(-1, 2), objects=objects,
                    probes=probes)
