"""Two clusters that one box explains: touch the gap between them, and join them if the
object runs through it (issue 13's active re-localisation, before the robot acts).

Why. The tactile localisation sometimes splits one long object into two clusters (a
218 mm bar as a 124 mm box 70 mm off and a 74 x 14 mm sliver: the demo, tuning seed
110). Each piece is then learned as an object of its own, on a box that is not the
object's, and in recognition the bar was decided as its own other half.

Which pairs. Two estimates are *candidates* when they could be the two ends of one
straight object: the line through their centres lies within :data:`MAX_AXIS_DEG` of each
one's long axis (a piece whose box is nearly square, length / width below
:data:`MIN_ELONGATION`, has no axis to check), the gap between their facing ends along
that line is at most :data:`MAX_GAP`, their heights differ by at most :data:`MAX_DH`, and
the joined box would be at most :data:`MAX_LENGTH` long.

The touch. Finger A touches the long faces from outside (:func:`tactgp.robot.ends.
touch_sides`) across the line at three places: each piece's centre and the middle of the
gap. If the gap is free (no face within reach there, the usual case for two objects at
least 20 mm apart) or the three touched widths differ by more than :data:`WIDTH_TOL`
(the dome meeting two objects' corners reads wider than one object's faces), the pair is
left alone. If the object runs through the gap with one width, the two estimates become
one: along the line from the outermost end of either box to the other's, across it
between the touched faces, the taller height. Any touch the robot refuses leaves the
pair alone. The joined box's length is then measured by the CoM search's end touch
(``robot.touch_ends``), as for every object.

The thresholds are set from the geometry: the fingertip dome is 20 mm wide
(:data:`tactgp.robot.gripper.DOME_RADIUS`), E1's layouts keep footprints 20 mm apart,
the catalogue's longest object is 260 mm. The line check and the 4 mm tolerances were
added after the false join of tuning seed 113 (6 mm and no line check before).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tactgp.errors import RobotError
from tactgp.robot.signals import ObjectEstimate

#: The largest angle between the line through two centres and either piece's axis.
MAX_AXIS_DEG = 20.0
#: Below this length / width a box's yaw says nothing about the object's axis.
MIN_ELONGATION = 1.5
#: The largest gap between the pieces' facing ends along the line (m).
MAX_GAP = 0.10
#: The largest height difference of two pieces of one object (m): two z levels' step.
MAX_DH = 0.015
#: The longest joined box (m): the catalogue's longest object (260 mm) plus the
#: localisation's length errors.
MAX_LENGTH = 0.32
#: The largest spread of the three touched widths for one object (m): one object crossed
#: three times on one line reads one width to about 1 mm; a dome 9.8 mm or less from a
#: corner reads at least 4 mm wider than the faces.
WIDTH_TOL = 0.004
#: The largest distance of the gap's touched centre from the line through the two
#: pieces' touched centres (m).
LINE_TOL = 0.004


@dataclass(frozen=True)
class Join:
    """Two estimates the robot found to be one object: ``kept`` became ``estimate``,
    ``dropped`` was removed; ``widths`` are the three touched widths (m)."""

    kept: int
    dropped: int
    estimate: ObjectEstimate
    widths: tuple[float, float, float]


def axis_angle(a: float, b: float) -> float:
    """The angle between two undirected axes (rad), in [0, pi / 2]."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def _extent(est: ObjectEstimate, u: np.ndarray) -> float:
    """Half the box's extent along the unit vector ``u`` (horizontal)."""
    c, s = math.cos(est.yaw), math.sin(est.yaw)
    half = np.asarray(est.size, dtype=float)[:2] / 2
    return float(abs(half[0] * (c * u[0] + s * u[1])) + abs(half[1] * (-s * u[0] + c * u[1])))


def candidate(a: ObjectEstimate, b: ObjectEstimate) -> tuple[float, float, float] | None:
    """(the line's yaw in [0, pi), the gap between the facing ends along it, the joined
    length) if ``a`` and ``b`` could be pieces of one straight object, else None (module
    docstring, "Which pairs")."""
    ca, cb = np.asarray(a.centre, dtype=float), np.asarray(b.centre, dtype=float)
    d = cb[:2] - ca[:2]
    dist = float(np.hypot(*d))
    if dist < 1e-9:
        return None
    theta = math.atan2(d[1], d[0]) % math.pi
    for e in (a, b):
        s = np.asarray(e.size, dtype=float)
        elongated = s[0] >= MIN_ELONGATION * max(s[1], 1e-9)
        if elongated and axis_angle(e.yaw, theta) > math.radians(MAX_AXIS_DEG):
            return None
    if abs(float(a.size[2]) - float(b.size[2])) > MAX_DH:
        return None
    u = np.array([math.cos(theta), math.sin(theta)])
    ea, eb = _extent(a, u), _extent(b, u)
    gap = dist - ea - eb
    length = dist + ea + eb
    if gap > MAX_GAP or length > MAX_LENGTH:
        return None
    return theta, gap, length


def _probe_estimate(centre_xy: np.ndarray, z: float, theta: float, length: float,
                    width: float, height: float) -> ObjectEstimate:
    return ObjectEstimate(centre=np.array([centre_xy[0], centre_xy[1], z]),
                          size=np.array([length, width, height]), yaw=float(theta))


def touch_join(robot, a: ObjectEstimate, b: ObjectEstimate
               ) -> tuple[ObjectEstimate, tuple[float, float, float]] | None:
    """Touch across the line through ``a`` and ``b`` at both centres and in the gap; the
    joined estimate and the three widths if one object runs through, else None."""
    cand = candidate(a, b)
    if cand is None:
        return None
    theta, _, length = cand
    ca, cb = np.asarray(a.centre, dtype=float), np.asarray(b.centre, dtype=float)
    u = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-u[1], u[0]])
    ea, eb = _extent(a, u), _extent(b, u)
    # Along the line from a's centre: a spans [-ea, ea], b [dist - eb, dist + eb].
    dist = float(np.dot(cb[:2] - ca[:2], u))
    gap_mid = (ea + dist - eb) / 2
    width = max(float(a.size[1]), float(b.size[1]))
    height = max(float(a.size[2]), float(b.size[2]))
    z = float(ca[2] + cb[2]) / 2
    widths, offsets = [], []
    for along in (0.0, gap_mid, dist):
        est = _probe_estimate(ca[:2] + along * u, z, theta, length, width, height)
        try:
            t = robot.touch_sides(est)
        except RobotError:
            return None
        widths.append(float(t.estimate.size[1]))
        offsets.append(float(t.shift))
    if max(widths) - min(widths) > WIDTH_TOL:
        return None
    # One straight object crossed by one line: the touched centres across it lie on a
    # straight line too (offset proportional to the distance along, for an object at an
    # angle to the line); two objects break it at the second one.
    t = gap_mid / dist
    if abs(offsets[1] - (offsets[0] + t * (offsets[2] - offsets[0]))) > LINE_TOL:
        return None
    lo, hi = min(-ea, dist - eb), max(ea, dist + eb)
    across = float(np.mean(offsets))
    centre = ca[:2] + (lo + hi) / 2 * u + across * n
    joined = _probe_estimate(centre, z, theta, hi - lo, float(np.mean(widths)), height)
    return joined, (widths[0], widths[1], widths[2])


def join_pieces(robot, estimates: Sequence[ObjectEstimate]
                ) -> tuple[list[ObjectEstimate | None], list[Join]]:
    """Touch every candidate pair (nearest first) and join those one object runs through.

    Returns:
        (the estimates, a joined pair's dropped one as None and its kept one the joined
        box; the joins, in the order made). A joined box is checked again against the
        others, so three pieces become one.
    """
    out: list[ObjectEstimate | None] = list(estimates)
    joins: list[Join] = []
    version = [0] * len(out)  # bumped when an estimate is joined: its pairs are new
    tried: set[tuple[int, int, int, int]] = set()
    while True:
        pairs = []
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                key = (i, j, version[i], version[j])
                if a is None or b is None or key in tried:
                    continue
                cand = candidate(a, b)
                if cand is not None:
                    pairs.append((cand[1], i, j))
        if not pairs:
            return out, joins
        progressed = False
        for _, i, j in sorted(pairs):
            tried.add((i, j, version[i], version[j]))
            res = touch_join(robot, out[i], out[j])
            if res is not None:
                out[i], out[j] = res[0], None
                version[i] += 1
                joins.append(Join(kept=i, dropped=j, estimate=res[0], widths=res[1]))
                progressed = True
                break
        if not progressed:
            return out, joins


__all__ = ["LINE_TOL", "MAX_AXIS_DEG", "MAX_DH", "MAX_GAP", "MAX_LENGTH", "MIN_ELONGATION",
           "WIDTH_TOL", "Join", "axis_angle", "candidate", "join_pieces", "touch_join"]
