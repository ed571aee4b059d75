"""The tactile localisation: mean-shift fragments checked and joined by what the robot
measured (docs/method.md section 1, "Choice (the tactile localisation)").

Fragments of a small-bandwidth mean-shift are split again when no box explains them,
merged when one box fits their union face by face and no free probe path crosses it;
contacts lying off their box are moved to a neighbour's; each cluster's box is fitted to
its faces using every contact's probe direction (:func:`fit_box_faces`). How it scores on
the stored E1 explorations is in docs/results/e1/README.md.

Units: SI (metres, radians); point clouds are `n x 3` world-frame arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from tactgp._validation import check_in_range
from tactgp.errors import InvalidInputError
from tactgp.perception.localisation._inputs import (
    _as_array,
    _as_float,
    _as_points,
    _check_bandwidth,
    _check_min_cluster_size,
)
from tactgp.perception.localisation.paper import (
    DEFAULT_MIN_CLUSTER_SIZE,
    _mean_shift,
    bounding_box,
)
from tactgp.robot.signals import ObjectEstimate

#: Unit vectors (XY) of the four probe directions' motion (docs/method.md section 1).
DIRECTION_VECTORS: dict[str, tuple[float, float]] = {
    "X+": (1.0, 0.0), "Y-": (0.0, -1.0), "X-": (-1.0, 0.0), "Y+": (0.0, 1.0),
}

#: Radius of the fingertip's dome (m): the robot's own geometry
#: (:data:`tactgp.robot.gripper.DOME_RADIUS`), not a property of the scene. A contact is the
#: dome's leading point; where the dome meets a face at an angle a from head-on the leading
#: point lies r (1 - cos a) outside the face, which :func:`fit_box_faces` subtracts.
DEFAULT_DOME_RADIUS: float = 0.010

#: Bandwidth of the tactile method's mean-shift (m). Smaller than the paper-method's
#: :data:`DEFAULT_BANDWIDTH`: here mean-shift only has to cut T_W into fragments that do not
#: mix two objects (objects stand >= 20 mm apart, one grid cell is 40 mm); a long bar cut
#: into pieces is put back together by :func:`merge_fragments`, which accepts a merge only
#: when one box explains the pieces. Chosen on the stored E1 max_variance explorations
#: (the E1 relocalise stage); the figures are in docs/results/e1/README.md.
DEFAULT_FRAGMENT_BANDWIDTH: float = 0.08

#: Fragments are candidates for merging when their nearest points are closer than this (m):
#: two grid steps, so that a face with one probe column missing still joins up.
DEFAULT_MERGE_DISTANCE: float = 0.125

#: A free probe path must not enter a box shrunk by this margin (m) on every side; the
#: margin absorbs the box's fitting error and the dome's graze of an edge.
DEFAULT_FREE_MARGIN: float = 0.010

#: Residuals (m) of contacts to their face lines are truncated at this value in the yaw
#: search; contacts within it are inliers.
DEFAULT_FIT_TOLERANCE: float = 0.008

#: A merged box must hold at least this fraction of its contacts as inliers.
DEFAULT_MIN_INLIER_FRACTION: float = 0.8

# A face counts as seen from a probe direction d when d . n < -_VISIBLE (n its outward
# normal): up to about 84 degrees from head-on.
_VISIBLE = 0.1
# Yaw search: a coarse grid over [0, pi / 2), then a fine one around the best.
_YAW_STEP = math.radians(1.0)
_YAW_FINE_STEP = math.radians(0.1)
_FIT_ITERATIONS = 4


def _truncated_squares(residuals: np.ndarray, tol: float) -> np.ndarray:
    """min(residual, ``tol``) squared; a residual of inf (no face the contact's probe could
    touch) counts as ``tol``."""
    return np.minimum(np.nan_to_num(residuals, posinf=tol), tol) ** 2


def _direction_vectors(directions: object, n: int) -> np.ndarray:
    """`n x 2` unit XY vectors of the probe motion, from names or vectors."""
    arr = np.asarray(directions)
    if arr.dtype.kind in "US" or arr.dtype == object:
        names = arr.reshape(-1)
        unknown = sorted({str(d) for d in names} - set(DIRECTION_VECTORS))
        if unknown:
            raise InvalidInputError(
                f"directions must be names of {sorted(DIRECTION_VECTORS)}, got {unknown}")
        vec = np.array([DIRECTION_VECTORS[str(d)] for d in names], dtype=float).reshape(-1, 2)
    else:
        vec = _as_array(arr, "directions")
        if vec.shape[1] not in (2, 3):
            raise InvalidInputError(
                f"directions must be names or n x 2 / n x 3 vectors, got shape {vec.shape}")
        vec = vec[:, :2]
        norm = np.linalg.norm(vec, axis=1, keepdims=True)
        if np.any(norm < 1e-9):
            raise InvalidInputError("directions must have a non-zero XY component")
        vec = vec / norm
    if len(vec) != n:
        raise InvalidInputError(f"directions must have one entry per point ({n}), got {len(vec)}")
    return vec


@dataclass
class FaceFit:
    """A rectangle fitted to contacts on its faces (see :func:`fit_box_faces`).

    Attributes:
        centre: `2` centre in XY (m).
        length: long side l (m).
        width: short side d (m).
        yaw: angle of the long side from +X in [0, pi) (rad).
        axes: `2 x 2` the rectangle's axes (rows, the first along the long side).
        half: `2` half extents along ``axes`` (m).
        residuals: `n` each contact's distance to the face line it was assigned to (m).
        faces_seen: how many of the 4 faces had contacts assigned.
    """

    centre: np.ndarray
    length: float
    width: float
    yaw: float
    axes: np.ndarray
    half: np.ndarray
    residuals: np.ndarray
    faces_seen: int


def _face_offsets(s: np.ndarray, corrected: np.ndarray, visible: np.ndarray, tol: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face offsets, assignments and residuals for a batch of yaws (and of point sets).

    Args:
        s: `... x n x 4` projections of the points on each face's outward normal (-inf
            for a point left out of its set).
        corrected: the same less the dome's offset.
        visible: `... x n x 4` whether the point's probe could touch the face (False for
            a point left out).
        tol: residual truncation (m).

    Returns:
        ``(offsets ... x 4, residuals ... x n, assigned ... x n x 4)``.
    """
    offsets = s.max(axis=-2)  # the points' support: the minimum-area rectangle's sides
    support = offsets.copy()
    for _ in range(_FIT_ITERATIONS):
        gap = np.abs(corrected - offsets[..., None, :])
        dist = np.where(visible, gap, np.inf)
        best = dist.argmin(axis=-1)
        res = np.take_along_axis(dist, best[..., None], axis=-1)[..., 0]
        assigned = (np.arange(4) == best[..., None]) & np.isfinite(res)[..., None]
        w = assigned & (gap <= 2 * tol)
        wsum = w.sum(axis=-2)
        mean = np.where(w, corrected, 0.0).sum(axis=-2) / np.maximum(wsum, 1)
        offsets = np.where(wsum > 0, mean, support)
    return offsets, res, assigned


def fit_box_faces(
    xy: object,
    directions: object,
    dome_radius: float = DEFAULT_DOME_RADIUS,
    fit_tolerance: float = DEFAULT_FIT_TOLERANCE,
) -> FaceFit:
    """A rectangle fitted to tactile contacts using each contact's probe direction.

    A probe moving along d can touch only faces whose outward normal n faces it
    (d . n < 0): a contact from an X+ probe lies on a face whose normal points roughly -X.
    For a trial yaw the rectangle has 4 face normals; each contact is assigned to the
    nearest face line it could have touched, and each face line is placed at the mean of
    its contacts (truncated at 2 ``fit_tolerance``, a few iterations from the points'
    support), the contacts first moved inwards by the dome's offset
    ``dome_radius * (1 + d . n)`` (zero head-on, the leading point of the dome being the
    contact). The yaw minimising the sum of squared residuals, truncated at
    ``fit_tolerance``, is searched over [0, pi / 2) (1 degree, then 0.1 degree). Faces
    that no contact was assigned to (hidden or never probed) fall back to the points'
    support along their normal, as the minimum-area rectangle would have it. Unlike the
    minimum-area rectangle, which turns when a corner is missing, the yaw here comes from
    the lines the faces' contacts form, and the size from the faces, not from the
    contacts that graze an edge from the side.

    Args:
        xy: `n x 2` (or `n x 3`) contacts (m), n >= 1.
        directions: `n` probe direction names ("X+", ...) or `n x 2` motion vectors.
        dome_radius: the fingertip dome's radius (m), >= 0.
        fit_tolerance: residual truncation (m), > 0.

    Returns:
        The fit.
    """
    pts = _as_array(xy, "xy")
    if pts.shape[1] not in (2, 3) or len(pts) == 0:
        raise InvalidInputError(f"xy must be a non-empty n x 2 or n x 3, got {pts.shape}")
    pts = pts[:, :2]
    dirs = _direction_vectors(directions, len(pts))
    r = check_in_range(_as_float(dome_radius, "dome_radius"), "dome_radius", 0.0, math.inf)
    tol = check_in_range(_as_float(fit_tolerance, "fit_tolerance"), "fit_tolerance", 0.0,
                         math.inf, lo_open=True)
    origin = pts.mean(0)
    local = pts - origin

    def evaluate(yaws: np.ndarray):
        ang = yaws[:, None] + np.arange(4)[None, :] * (math.pi / 2)
        normals = np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # t x 4 x 2
        s = np.einsum("nc,tkc->tnk", local, normals)
        dn = np.einsum("nc,tkc->tnk", dirs, normals)
        visible = dn < -_VISIBLE
        corrected = s - r * (1.0 + dn)
        offsets, res, assigned = _face_offsets(s, corrected, visible, tol)
        return _truncated_squares(res, tol).sum(axis=1), offsets, res, assigned

    coarse = np.arange(0.0, math.pi / 2, _YAW_STEP)
    cost, *_ = evaluate(coarse)
    best = coarse[int(np.argmin(cost))]
    fine = best + np.arange(-_YAW_STEP, _YAW_STEP + 1e-12, _YAW_FINE_STEP)
    cost, offsets, res, assigned = evaluate(fine)
    i = int(np.argmin(cost))
    theta, o = float(fine[i]), offsets[i]
    # x . n_k <= o_k: along n_0 from -o_2 to o_0, along n_1 from -o_3 to o_1.
    u = np.array([math.cos(theta), math.sin(theta)])
    v = np.array([-u[1], u[0]])
    ext = np.array([o[0] + o[2], o[1] + o[3]])
    mid = np.array([(o[0] - o[2]) / 2, (o[1] - o[3]) / 2])
    centre = origin + mid[0] * u + mid[1] * v
    ext = np.maximum(ext, 0.0)
    if ext[0] >= ext[1]:
        axes, half, long_axis = np.stack([u, v]), ext / 2, u
    else:
        axes, half, long_axis = np.stack([v, u]), ext[::-1] / 2, v
    yaw = math.atan2(long_axis[1], long_axis[0]) % math.pi
    if yaw >= math.pi:
        yaw -= math.pi
    return FaceFit(centre=centre, length=float(2 * half[0]), width=float(2 * half[1]),
                   yaw=float(yaw), axes=axes, half=half,
                   residuals=np.nan_to_num(res[i], posinf=np.inf),
                   faces_seen=int(assigned[i].any(axis=0).sum()))


def free_space_violations(
    fit: FaceFit, free_segments: np.ndarray, top: float, margin: float = DEFAULT_FREE_MARGIN
) -> int:
    """How many free probe paths cross a fitted box shrunk by ``margin`` on every side.

    A probe's leading point never enters an object: the path from the probe's start to its
    contact (or through the whole workspace when nothing was met) is free. Only paths at
    heights up to ``top`` (the highest contact of the box: the object reaches at least
    that high) count. A box thinner than 2 ``margin`` has no interior and no violations.

    Args:
        fit: the box's rectangle.
        free_segments: `m x 2 x 3` (start, end) of each free path (m).
        top: height up to which the box stands (m).
        margin: metres.
    """
    if len(free_segments) == 0:
        return 0
    half = fit.half - margin
    if np.any(half <= 0):
        return 0
    seg = free_segments[free_segments[:, 0, 2] <= top + 1e-9]
    if len(seg) == 0:
        return 0
    a = (seg[:, 0, :2] - fit.centre) @ fit.axes.T
    b = (seg[:, 1, :2] - fit.centre) @ fit.axes.T
    v = b - a
    t_in, t_out = np.zeros(len(a)), np.ones(len(a))
    for k in range(2):
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-half[k] - a[:, k]) / v[:, k]
            t2 = (half[k] - a[:, k]) / v[:, k]
        parallel = np.abs(v[:, k]) < 1e-12
        lo = np.where(parallel, np.where(np.abs(a[:, k]) <= half[k], -np.inf, np.inf),
                      np.minimum(t1, t2))
        hi = np.where(parallel, np.where(np.abs(a[:, k]) <= half[k], np.inf, -np.inf),
                      np.maximum(t1, t2))
        t_in, t_out = np.maximum(t_in, lo), np.minimum(t_out, hi)
    length = (t_out - t_in) * np.linalg.norm(v, axis=1)
    return int(np.sum(length > 1e-6))


def _consistent(points: np.ndarray, dirs: np.ndarray, free: np.ndarray, options: dict,
                fit: FaceFit | None = None) -> tuple[bool, FaceFit]:
    """Whether one box explains the points (``fit``: their :func:`fit_box_faces` with the
    options' dome radius and tolerance, when already made)."""
    if fit is None:
        fit = fit_box_faces(points, dirs, options["dome_radius"], options["fit_tolerance"])
    inliers = float(np.mean(fit.residuals <= options["fit_tolerance"]))
    bad = free_space_violations(fit, free, float(points[:, 2].max()), options["free_margin"])
    return (bad == 0 and inliers >= options["min_inlier_fraction"]), fit


def merge_fragments(
    points: np.ndarray,
    dirs: np.ndarray,
    labels: np.ndarray,
    free_segments: np.ndarray,
    merge_distance: float = DEFAULT_MERGE_DISTANCE,
    **options,
) -> np.ndarray:
    """Merge mean-shift fragments that one box explains (greedy, nearest pair first).

    Two fragments whose nearest contacts are closer than ``merge_distance`` are merged when
    the box fitted to their union (:func:`fit_box_faces`) holds at least
    ``min_inlier_fraction`` of the contacts within ``fit_tolerance`` of its faces and no
    free probe path crosses it (:func:`free_space_violations`): the contacts of one convex
    object lie on its faces, and no probe passes through it. Of the admissible pairs the
    one with the nearest contacts is merged first, and the search repeats until none is
    left.

    Returns:
        `n` new labels 0..k-1 (fragments renumbered in order of first appearance).
    """
    opts = _options(options)
    groups = [np.flatnonzero(labels == k) for k in np.unique(labels)]
    xy = points[:, :2]
    gap: dict[tuple[int, int], float] = {}
    verdict: dict[tuple[int, int], bool] = {}

    def pair_gap(i: int, j: int) -> float:
        d = xy[groups[i]][:, None, :] - xy[groups[j]][None, :, :]
        return float(np.sqrt((d**2).sum(-1).min()))

    alive = list(range(len(groups)))
    while True:
        best = None
        for a_i, i in enumerate(alive):
            for j in alive[a_i + 1:]:
                key = (i, j)
                if key not in gap:
                    gap[key] = pair_gap(i, j)
                if gap[key] >= merge_distance:
                    continue
                if key not in verdict:
                    idx = np.concatenate([groups[i], groups[j]])
                    verdict[key] = _consistent(points[idx], dirs[idx], free_segments, opts)[0]
                if verdict[key] and (best is None or gap[key] < gap[best]):
                    best = key
        if best is None:
            break
        i, j = best
        groups.append(np.concatenate([groups[i], groups[j]]))
        alive = [k for k in alive if k not in best] + [len(groups) - 1]
    out = np.empty(len(points), dtype=int)
    order = sorted(alive, key=lambda k: groups[k].min())
    for new, k in enumerate(order):
        out[groups[k]] = new
    return out


def _options(options: Mapping) -> dict:
    opts = {"dome_radius": DEFAULT_DOME_RADIUS, "fit_tolerance": DEFAULT_FIT_TOLERANCE,
            "free_margin": DEFAULT_FREE_MARGIN,
            "min_inlier_fraction": DEFAULT_MIN_INLIER_FRACTION}
    unknown = set(options) - set(opts)
    if unknown:
        raise InvalidInputError(f"unknown localisation options {sorted(unknown)}")
    opts.update({k: float(v) for k, v in options.items()})
    return opts


#: Mean-shift re-runs at half the bandwidth on a fragment no box explains, down to this (m).
_MIN_SPLIT_BANDWIDTH = 0.02


def _split_fragments(points: np.ndarray, dirs: np.ndarray, free: np.ndarray,
                     bandwidth: float, opts: dict) -> np.ndarray:
    """Mean-shift fragments; one that no box explains is clustered again at half the
    bandwidth (a fragment that spans two neighbours 20 mm apart), recursively."""
    labels = np.zeros(len(points), dtype=int)
    todo = [(np.arange(len(points)), bandwidth)]
    n = 0
    while todo:
        idx, bw = todo.pop()
        _, sub = _mean_shift(points[idx, :2], bw)
        for k in range(sub.max() + 1):
            part = idx[sub == k]
            if (bw / 2 >= _MIN_SPLIT_BANDWIDTH and len(part) > 1
                    and not _consistent(points[part], dirs[part], free, opts)[0]):
                todo.append((part, bw / 2))
            else:
                labels[part] = n
                n += 1
    return labels


def _face_distances(xy: np.ndarray, dirs: np.ndarray, fit: FaceFit,
                    along_weight: float = 1.0) -> np.ndarray:
    """`n` each point's distance to the nearest face segment of ``fit`` its probe could touch
    (with ``along_weight`` < 1, the distance beyond a segment's ends counts that much less:
    a face seen in part continues beyond its contacts)."""
    local = (xy - fit.centre) @ fit.axes.T
    dl = dirs @ fit.axes.T
    best = np.full(len(xy), np.inf)
    for axis in range(2):
        for sign in (1.0, -1.0):
            visible = sign * dl[:, axis] < -_VISIBLE
            other = 1 - axis
            along = np.clip(local[:, other], -fit.half[other], fit.half[other])
            dist = np.hypot(local[:, axis] - sign * fit.half[axis],
                            along_weight * (local[:, other] - along))
            best = np.where(visible, np.minimum(best, dist), best)
    return best


def reassign_points(points: np.ndarray, dirs: np.ndarray, labels: np.ndarray,
                    fit_tolerance: float = DEFAULT_FIT_TOLERANCE,
                    dome_radius: float = DEFAULT_DOME_RADIUS, iterations: int = 3
                    ) -> np.ndarray:
    """Move contacts that lie off their own cluster's box onto a box they lie on.

    Mean-shift labels by proximity, so a fragment can take a few contacts of a neighbour
    20 mm away. Each cluster's box is fitted (:func:`fit_box_faces`); a contact farther than
    ``fit_tolerance`` plus the dome radius from every face of its own box that its probe
    could touch, and within that distance of another box's, moves to that box; repeated
    ``iterations`` times or until nothing moves.
    """
    labels = labels.copy()
    tol = fit_tolerance + dome_radius
    for _ in range(iterations):
        ks = [k for k in np.unique(labels) if k >= 0 and np.sum(labels == k) >= 2]
        if len(ks) < 2:
            break
        dist = np.stack([
            _face_distances(points[:, :2], dirs, fit_box_faces(
                points[labels == k], dirs[labels == k], dome_radius, fit_tolerance))
            for k in ks], axis=1)
        own = np.array([ks.index(k) if k in ks else -1 for k in labels])
        own_dist = np.where(own >= 0, dist[np.arange(len(labels)), np.maximum(own, 0)],
                            np.inf)
        best = dist.argmin(axis=1)
        move = (own_dist > tol) & (dist[np.arange(len(labels)), best] <= tol)
        if not move.any():
            break
        labels[move] = np.asarray(ks)[best[move]]
    return labels


#: The re-cut's price of one more box, in contacts' worth of the fit's cost (units of
#: ``fit_tolerance`` squared; a contact off every face costs one unit). A partition into
#: k boxes costs the sum of its boxes' truncated squared residuals plus k times this.
#: Chosen on the hard study's tuning seeds (200..211, all three families, every strategy;
#: docs/results/hard/README.md): 2, 3, 4, 6 and 10 tried (4, 6 and 10 again with the
#: area's tie-break below), 6 the best and 4-10 about level.
DEFAULT_SPLIT_PENALTY: float = 6.0

#: Of partitions that explain the contacts equally well, the one with the smaller boxes:
#: each box also costs this many ``fit_tolerance`` squared per square decimetre of its
#: footprint (0.1 for a 200 x 50 mm bar). Where a face is hidden, a box can reach across
#: the gap into its neighbour at no other cost, and such a partition would tie.
_AREA_PRICE = 0.1

#: The re-cut's neighbours: clusters whose nearest contacts are closer than this (m). Wider
#: than the merge's :data:`DEFAULT_MERGE_DISTANCE`: where mean-shift cuts a pair side by
#: side across both objects, the pieces can be the pair's two ends, each holding both
#: objects' end faces, with the length of a bar between them (a 200 mm bar touched at its
#: ends only). Chosen on the hard study's tuning seeds (docs/results/hard/README.md):
#: 0.125 (the merge's), 0.2 and 0.3 tried (0.3 on seeds 212..241 only, equal to 0.2).
DEFAULT_RECUT_DISTANCE: float = 0.2

#: A re-cut never makes a cluster of fewer contacts than this.
_MIN_PART = 5
#: Cuts are tried only between contacts whose projections on the cut's normal are at least
#: this far apart (m): between two objects there is a gap (no contact lies in it).
_CUT_GAP = 0.003
#: The share-out move's refinements (0: each contact to the nearest face of the neighbours'
#: current boxes only).
_SHARE_REFITS = 2
#: The share-out also tries each contact to the face line it lies nearest, the distance
#: beyond the face's contacts counted this much (1: not tried).
_ALONG_WEIGHT = 0.25
#: The re-cut stops after this many moves (each lowers the cost; a guard only).
_MAX_MOVES = 50


def _normals(yaws: np.ndarray) -> np.ndarray:
    """`t x 4 x 2` the outward face normals of a rectangle at each yaw."""
    ang = yaws[:, None] + np.arange(4)[None, :] * (math.pi / 2)
    return np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def subset_costs(xy: np.ndarray, dirs: np.ndarray, yaws: np.ndarray, masks: np.ndarray,
                 dome_radius: float = DEFAULT_DOME_RADIUS,
                 fit_tolerance: float = DEFAULT_FIT_TOLERANCE) -> np.ndarray:
    """The face fit's cost of subsets of contacts, each at given yaws, in one batch.

    For subset c (``masks[c]``) and yaw t, the rectangle's face lines are placed as
    :func:`fit_box_faces` places them at that yaw, and the cost is the sum over the
    subset's contacts of min(residual, ``fit_tolerance``) squared (a contact no face could
    have been touched by costs ``fit_tolerance`` squared), plus the tie-break's price of
    the rectangle's area (:data:`_AREA_PRICE`).

    Args:
        xy: `n x 2` contacts (m).
        dirs: `n x 2` unit probe motion vectors.
        yaws: `t` yaws (rad).
        masks: `c x n` booleans.

    Returns:
        `c x t` costs (m^2).
    """
    tol = fit_tolerance
    normals = _normals(np.asarray(yaws, dtype=float))
    local = xy - xy.mean(axis=0)
    s = np.einsum("nc,tkc->tnk", local, normals)
    dn = np.einsum("nc,tkc->tnk", dirs, normals)
    inside = masks[:, None, :, None]
    offsets, res, _ = _face_offsets(
        np.where(inside, s[None], -np.inf), (s - dome_radius * (1.0 + dn))[None],
        (dn < -_VISIBLE)[None] & inside, tol)
    cost = _truncated_squares(res, tol)
    area = (np.maximum(offsets[..., 0] + offsets[..., 2], 0.0)
            * np.maximum(offsets[..., 1] + offsets[..., 3], 0.0))
    return np.where(masks[:, None, :], cost, 0.0).sum(axis=2) + _area_cost(area, tol)


def _area_cost(area, tol: float):
    """The tie-break's cost of a footprint of ``area`` m^2 (:data:`_AREA_PRICE`)."""
    return _AREA_PRICE * tol**2 * np.asarray(area) / 0.01


def box_cost(points: np.ndarray, dirs: np.ndarray, dome_radius: float = DEFAULT_DOME_RADIUS,
             fit_tolerance: float = DEFAULT_FIT_TOLERANCE) -> tuple[float, FaceFit]:
    """The cost of explaining contacts by one box: the sum of min(residual,
    ``fit_tolerance``) squared of :func:`fit_box_faces`, plus the tie-break's price of its
    area (:data:`_AREA_PRICE`) (m^2); and the fit."""
    fit = fit_box_faces(points, dirs, dome_radius, fit_tolerance)
    cost = np.sum(_truncated_squares(fit.residuals, fit_tolerance))
    return float(cost + _area_cost(fit.length * fit.width, fit_tolerance)), fit


def best_line_cut(xy: np.ndarray, dirs: np.ndarray, hint_yaws, dome_radius: float,
                  fit_tolerance: float) -> tuple[float, np.ndarray] | None:
    """The straight cut of a set of contacts into two that two boxes explain best.

    Cuts run along each hint yaw and across it (the gap between two objects side by side
    runs along their faces, and the boxes of the set and of its parts give those
    directions), between consecutive contacts at least :data:`_CUT_GAP` apart along the
    cut's normal, leaving at least :data:`_MIN_PART` contacts on each side. Each side is
    scored by :func:`subset_costs` at the same yaws, the best three cuts again at those
    yaws +- 2 degrees.

    Returns:
        ``(cost of the two sides, n booleans: the first side)``, or None when no cut
        leaves enough contacts on both sides.
    """
    yaws = np.unique(np.round(np.concatenate(
        [np.asarray(hint_yaws, dtype=float) % math.pi,
         (np.asarray(hint_yaws, dtype=float) + math.pi / 2) % math.pi]), 6))
    found = []
    for phi in yaws:
        proj = xy @ np.array([-math.sin(phi), math.cos(phi)])
        ps = np.sort(proj)
        i = np.arange(_MIN_PART - 1, len(ps) - _MIN_PART)
        i = i[ps[i + 1] - ps[i] >= _CUT_GAP]
        if len(i) == 0:
            continue
        masks = proj[None, :] < ((ps[i] + ps[i + 1]) / 2)[:, None]
        total = (subset_costs(xy, dirs, yaws, masks, dome_radius, fit_tolerance).min(axis=1)
                 + subset_costs(xy, dirs, yaws, ~masks, dome_radius, fit_tolerance).min(
                     axis=1))
        found += [(float(total[k]), masks[k]) for k in np.argsort(total)[:2]]
    if not found:
        return None
    found.sort(key=lambda f: f[0])
    fine = np.unique(np.concatenate([yaws + math.radians(d) for d in (-2, -1, 0, 1, 2)]))
    best = None
    for _, m in found[:3]:
        cost = float(subset_costs(xy, dirs, fine, np.stack([m, ~m]), dome_radius,
                                  fit_tolerance).min(axis=1).sum())
        if best is None or cost < best[0]:
            best = (cost, m)
    return best


def recut_clusters(
    points: np.ndarray,
    dirs: np.ndarray,
    labels: np.ndarray,
    free_segments: np.ndarray,
    split_penalty: float = DEFAULT_SPLIT_PENALTY,
    recut_distance: float = DEFAULT_RECUT_DISTANCE,
    **options,
) -> np.ndarray:
    """Re-partition clusters where fewer or different boxes explain the contacts better.

    The merge (:func:`merge_fragments`) accepts any union one box explains; it cannot tell
    a bar from two bars side by side whose union is also a box, nor undo mean-shift
    fragments that cut across two neighbours. Here a partition is scored as a whole: the
    sum over its clusters of :func:`box_cost` plus ``split_penalty`` ``fit_tolerance``
    squared per cluster, and moves that lower it are made, the best first, until none is
    left:

    - merge two neighbouring clusters (nearest contacts closer than ``recut_distance``);
    - cut the union of two neighbouring clusters into two by a straight line
      (:func:`best_line_cut`);
    - cut one cluster into two (only where its cost exceeds one box's price: otherwise no
      cut can pay for the box it adds);
    - share one cluster out among two or more of its neighbours, each contact to the
      neighbour with a box face nearest it (one its probe could have touched): a cluster
      made of the contacts of two objects, on the faces that face each other, or a
      piece of one object that mean-shift cut off with a neighbour's contacts.

    Every cluster a move makes must be an object the robot could have measured: at least
    :data:`_MIN_PART` contacts, contacts on two or more faces, both sides at least
    2 ``fit_tolerance`` (a single face is no object), and :func:`merge_fragments`'s test
    (contacts on its faces, no free probe path through it).

    Args:
        points: `n x 3` contacts (m).
        dirs: `n x 2` unit probe motion vectors.
        labels: `n` clusters (>= 0; -1 points are left alone).
        free_segments: `m x 2 x 3` free probe paths.
        split_penalty: a box's price in units of ``fit_tolerance`` squared, >= 0.
        recut_distance: clusters closer than this are neighbours (m), > 0.
        options: ``dome_radius``, ``fit_tolerance``, ``free_margin``,
            ``min_inlier_fraction``.

    Returns:
        `n` new labels 0..k-1 (-1 kept).
    """
    opts = _options(options)
    penalty = check_in_range(_as_float(split_penalty, "split_penalty"), "split_penalty",
                             0.0, math.inf)
    reach = check_in_range(_as_float(recut_distance, "recut_distance"), "recut_distance",
                           0.0, math.inf, lo_open=True)
    r, tol = opts["dome_radius"], opts["fit_tolerance"]
    price = penalty * tol**2
    labels = np.asarray(labels).copy()
    xy = points[:, :2]
    costs: dict[bytes, tuple[float, FaceFit]] = {}
    cuts: dict[tuple, tuple[float, np.ndarray] | None] = {}
    plausible: dict[bytes, bool] = {}
    gaps: dict[tuple[bytes, ...], float] = {}

    def gap_of(gi: np.ndarray, gj: np.ndarray) -> float:
        key = tuple(sorted((gi.tobytes(), gj.tobytes())))
        if key not in gaps:
            d = xy[gi][:, None, :] - xy[gj][None, :, :]
            gaps[key] = float(np.sqrt((d**2).sum(-1).min()))
        return gaps[key]

    def cost_of(idx: np.ndarray) -> tuple[float, FaceFit]:
        key = idx.tobytes()
        if key not in costs:
            costs[key] = box_cost(points[idx], dirs[idx], r, tol)
        return costs[key]

    def cut_of(idx: np.ndarray, hints: tuple[float, ...]) -> tuple[float, np.ndarray] | None:
        key = (idx.tobytes(), hints)
        if key not in cuts:
            cuts[key] = best_line_cut(xy[idx], dirs[idx], hints, r, tol)
        return cuts[key]

    def is_object(idx: np.ndarray) -> bool:
        key = idx.tobytes()
        if key not in plausible:
            fit = cost_of(idx)[1]
            plausible[key] = bool(
                len(idx) >= _MIN_PART and fit.faces_seen >= 2 and fit.width >= 2 * tol
                and _consistent(points[idx], dirs[idx], free_segments, opts, fit)[0])
        return plausible[key]

    def taken(gi: np.ndarray, gj: np.ndarray, mask: np.ndarray) -> np.ndarray:
        # neighbour gj with the contacts of gi that ``mask`` gives it
        return np.sort(np.concatenate([gj, gi[mask]]))

    def share_assignments(gi: np.ndarray, others: list[int], groups: dict
                          ) -> list[np.ndarray]:
        # each contact to the neighbour whose box has a face nearest it (one it could have
        # touched); with _SHARE_REFITS also each contact to the neighbour whose contacts
        # are nearest, and both refined by refitting the takers' boxes with what they took
        def by_faces(boxes: list[FaceFit], weight: float = 1.0) -> np.ndarray:
            return np.stack([_face_distances(xy[gi], dirs[gi], b, weight)
                             for b in boxes]).argmin(0)

        current = [cost_of(groups[j])[1] for j in others]
        first = by_faces(current)
        if not _SHARE_REFITS:
            return [first]
        nearest = np.stack([np.sqrt(((xy[gi][:, None, :] - xy[groups[j]][None]) ** 2)
                                    .sum(-1)).min(axis=1) for j in others]).argmin(0)
        starts = [first, nearest]
        if _ALONG_WEIGHT < 1.0:
            starts.append(by_faces(current, _ALONG_WEIGHT))
        out = list(starts)
        for to in starts:
            for _ in range(_SHARE_REFITS):
                boxes = [cost_of(taken(gi, groups[j], to == q))[1]
                         for q, j in enumerate(others)]
                new = by_faces(boxes)
                if np.array_equal(new, to):
                    break
                to = new
                out.append(to)
        unique: dict[bytes, np.ndarray] = {}
        for to in out:
            unique.setdefault(to.tobytes(), to)
        return list(unique.values())

    for _ in range(_MAX_MOVES):
        groups = {int(k): np.flatnonzero(labels == k) for k in np.unique(labels) if k >= 0}
        keys = sorted(groups)
        near = {i: [j for j in keys if j != i and gap_of(groups[i], groups[j]) < reach]
                for i in keys}
        moves: list[tuple[float, list[np.ndarray]]] = []  # (the cost it saves, new clusters)
        for i in keys:
            for j in (j for j in near[i] if j > i):
                gi, gj = groups[i], groups[j]
                now = cost_of(gi)[0] + cost_of(gj)[0] + 2 * price
                union = np.sort(np.concatenate([gi, gj]))
                whole, fit = cost_of(union)
                if whole + price < now and is_object(union):
                    moves.append((now - whole - price, [union]))
                hints = (round(cost_of(gi)[1].yaw, 6), round(cost_of(gj)[1].yaw, 6),
                         round(fit.yaw, 6))
                cut = cut_of(union, hints)
                if cut is not None and cut[0] + 2 * price < now:
                    parts = [union[cut[1]], union[~cut[1]]]
                    same = {p.tobytes() for p in parts} == {gi.tobytes(), gj.tobytes()}
                    if not same and all(is_object(p) for p in parts):
                        moves.append((now - cut[0] - 2 * price, parts))
        for i in keys:
            gi = groups[i]
            whole, fit = cost_of(gi)
            if whole <= price or len(gi) < 2 * _MIN_PART:
                continue
            cut = cut_of(gi, (round(fit.yaw, 6),))
            if cut is not None and cut[0] + price < whole:
                parts = [gi[cut[1]], gi[~cut[1]]]
                if all(is_object(p) for p in parts):
                    moves.append((whole - cut[0] - price, parts))
        for i in keys:
            gi, others = groups[i], near[i]
            if len(others) < 2:  # one neighbour: that is the merge above
                continue
            best_share = None
            for to in share_assignments(gi, others, groups):
                takers = [q for q in range(len(others)) if np.any(to == q)]
                if len(takers) < 2:
                    continue
                parts = [taken(gi, groups[others[q]], to == q) for q in takers]
                now = (cost_of(gi)[0] + sum(cost_of(groups[others[q]])[0] for q in takers)
                       + price)
                after = sum(cost_of(p)[0] for p in parts)
                if (after < now and (best_share is None or now - after > best_share[0])
                        and all(is_object(p) for p in parts)):
                    best_share = (now - after, parts)
            if best_share is not None:
                moves.append(best_share)
        if not moves:
            break
        _, parts = max(moves, key=lambda m: m[0])
        top = int(labels.max()) + 1
        for q, part in enumerate(parts):
            labels[part] = top + q
    kept = labels >= 0
    out = np.full(len(labels), -1)
    out[kept] = np.unique(labels[kept], return_inverse=True)[1]
    return out


def cluster_tactile(
    points: object,
    directions: object,
    free_segments: object | None = None,
    bandwidth: float = DEFAULT_FRAGMENT_BANDWIDTH,
    min_cluster_size: int = DEFAULT_MIN_CLUSTER_SIZE,
    merge_distance: float = DEFAULT_MERGE_DISTANCE,
    reassign: bool = True,
    recut: bool = False,
    split_penalty: float = DEFAULT_SPLIT_PENALTY,
    recut_distance: float = DEFAULT_RECUT_DISTANCE,
    **options,
) -> np.ndarray:
    """Mean-shift clustering of T_W, its fragments merged when one box explains them.

    1. Mean-shift (flat kernel of radius ``bandwidth`` in XY, as
       :func:`cluster_point_cloud`) cuts T_W into fragments; the bandwidth is small enough
       that a fragment seldom spans two objects 20 mm apart.
    2. :func:`merge_fragments` joins fragments into objects: a union is accepted when one
       box fits its contacts face by face and no free probe path crosses that box.
    3. With ``reassign``, contacts off their cluster's box move to a neighbour's box they
       lie on (:func:`reassign_points`), and the merge is repeated.
    3b. With ``recut``, the partition is scored as a whole and re-cut where
       fewer or other boxes explain the contacts better (:func:`recut_clusters`, with
       ``split_penalty`` and ``recut_distance``): objects side by side closer than the
       fingertip can enter.
    4. Clusters of fewer than ``min_cluster_size`` points are noise (-1), as in the paper.

    Args:
        points: `n x 3` T_W (m).
        directions: `n` each contact's probe direction (names or vectors).
        free_segments: `m x 2 x 3` the free probe paths (start, end), or None (no
            free-space check).
        bandwidth, min_cluster_size, merge_distance: see the module's defaults.
        reassign: move contacts that lie off their cluster's box (step 3).
        recut, split_penalty, recut_distance: step 3b (:func:`recut_clusters`).
        options: ``dome_radius``, ``fit_tolerance``, ``free_margin``,
            ``min_inlier_fraction`` (see :func:`merge_fragments`).

    Returns:
        `n` labels 0..k-1 in decreasing order of cluster size, -1 for noise.
    """
    pts = _as_points(points, "points", 3)
    bandwidth = _check_bandwidth(bandwidth)
    min_cluster_size = _check_min_cluster_size(min_cluster_size)
    if len(pts) == 0:
        return np.zeros(0, dtype=int)
    dirs = _direction_vectors(directions, len(pts))
    free = (np.zeros((0, 2, 3)) if free_segments is None
            else _as_array(free_segments, "free_segments", (3,)))
    if free.ndim != 3 or free.shape[1:] != (2, 3):
        raise InvalidInputError(f"free_segments must be m x 2 x 3, got shape {free.shape}")
    fragments = _split_fragments(pts, dirs, free, bandwidth, _options(options))
    labels = merge_fragments(pts, dirs, fragments, free, merge_distance, **options)
    if reassign:
        opts = _options(options)
        labels = reassign_points(pts, dirs, labels, opts["fit_tolerance"],
                                 opts["dome_radius"])
        labels = merge_fragments(pts, dirs, labels, free, merge_distance, **options)
    if recut:
        labels = recut_clusters(pts, dirs, labels, free, split_penalty, recut_distance,
                                **options)
    sizes = np.bincount(labels)
    kept = [k for k in np.argsort(-sizes, kind="stable") if sizes[k] >= min_cluster_size]
    relabel = np.full(len(sizes), -1)
    relabel[kept] = np.arange(len(kept))
    return relabel[labels]


def face_box(
    points: object,
    directions: object,
    table_z: float = 0.0,
    dome_radius: float = DEFAULT_DOME_RADIUS,
    fit_tolerance: float = DEFAULT_FIT_TOLERANCE,
) -> ObjectEstimate:
    """A cluster's box from its faces (:func:`fit_box_faces`), Z from the table up.

    As :func:`bounding_box`, but the rectangle in XY comes from the contacts' face lines.
    """
    pts = _as_points(points, "points", 3)
    est = bounding_box(pts, table_z)  # validates, and gives the Z extent
    fit = fit_box_faces(pts, directions, dome_radius, fit_tolerance)
    return ObjectEstimate(
        centre=np.array([fit.centre[0], fit.centre[1], est.centre[2]]),
        size=np.array([fit.length, fit.width, est.size[2]]),
        yaw=fit.yaw, points=pts.copy())
