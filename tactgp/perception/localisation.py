"""Object localisation from the tactile point cloud (Kaboli et al., Autonomous Robots 2018, §4.2).

method.md section 1, "Localisation and mapping": the four directions' tactile point clouds
(TPCs) are merged into T_W (:func:`merge_point_clouds`); mean-shift clusters T_W without
being told how many objects there are, clusters of fewer than 5 points being noise
(:func:`cluster_point_cloud`); each cluster's minimum bounding box, rotated about Z only,
gives one object's centre, size (l >= d, h) and yaw in [0, pi) (:func:`bounding_box`,
:func:`min_area_rectangle`, :func:`box_vertices`). :func:`localise` chains the three.
Evaluation (experiments.md E1): :func:`clustering_nmi` (geometric-mean NMI over the points
kept), :func:`match_objects` / :func:`localisation_errors` (Hungarian matching on centres)
and :func:`is_localised` (method.md item 6: as many clusters as objects, every centre
within 30 mm and yaw within 15 degrees).

The mean-shift is written here rather than called from :class:`sklearn.cluster.MeanShift`.
It finds the same modes (flat kernel, every point a seed, modes suppressed within one
bandwidth in order of decreasing window count; a test checks they agree), vectorised over
the seeds, which is many times faster on clouds of a few hundred points. It differs in how
points are labelled: scikit-learn gives each point the mode nearest to the point, here each
point gets the mode nearest to where its own seed converged (its basin of attraction, the
textbook mean-shift clustering). With basin labels, objects whose footprints are more
than one bandwidth apart are never mixed: a seed's window starts on its own object and its
mean never leaves that object's hull, so no seed sees another object's points; nearest-mode
labels can still hand the end of a long bar to a smaller neighbour whose mode lies nearer.
Closer than one bandwidth, either labelling can go wrong; on synthetic scenes (5 random
catalogue-sized boxes, gaps of 20-80 mm) basin labels scored slightly higher NMI.

Units: SI throughout (metres, radians). Point clouds are `n x 3` arrays in the world frame
(X, Y on the table, Z up); the table top is at ``table_z``.

Example:
    >>> estimates = localise(merge_point_clouds({"X+": t1, "Y-": t2, "X-": t3, "Y+": t4}))
    >>> [(e.centre, e.size, e.yaw) for e in estimates]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import ConvexHull, QhullError
from sklearn.metrics import normalized_mutual_info_score

from tactgp._validation import as_tensor, check_finite, check_in_range, check_ndim
from tactgp.errors import InvalidInputError
from tactgp.robot.signals import ObjectEstimate

#: Mean-shift bandwidth: the radius of the flat kernel, in the XY plane (m).
#:
#: Chosen from the catalogue's object sizes (lengths 0.12-0.26 m, widths 0.04-0.09 m) and
#: the probe grid (40 mm in X/Y), not from evaluation scenes. A probe touches an object only
#: on its faces, so one object's points form the outline of its footprint, sampled every
#: ~40 mm. With a flat kernel of radius r, a seed on a straight run of points stops about r
#: inside its end, so along a bar of length L the converged modes spread over L - 2r;
#: they collapse into one mode (modes closer than r are merged) only if L - 2r <= r, i.e.
#: r >= L / 3 = 0.087 m for the longest bar (0.26 m). The other bound: two objects must keep
#: separate modes, i.e. centres more than r apart; two of the shortest objects end to end at
#: the minimum 20 mm gap have centres (0.12 + 0.14) / 2 + 0.02 = 0.15 m apart. 0.12 m lies
#: between the two bounds with margin to both (about one grid step above L_max / 3, a grid
#: step's 40 mm being the granularity of the window counts). Objects placed side by side
#: with centres closer than r (parallel bars 20 mm apart) merge into one cluster: that is the
#: failure the paper reports for touching objects, and no bandwidth avoids it without
#: splitting the long bars. Checks on synthetic probe clouds (as in the tests): 0.12 m is
#: the smallest bandwidth, in 10 mm steps, at which every catalogue object alone, at
#: random poses, gives one cluster (0.11 m splits some 0.25-0.26 m bars); on scenes of 5
#: random catalogue-sized boxes with 20-80 mm gaps, 0.12-0.13 m gave the right number of
#: clusters most often. Long bars whose faces another object hides in part (fewer points
#: along their middle) can still split in two.
DEFAULT_BANDWIDTH: float = 0.12

#: Clusters with fewer points are noise (method.md section 1, item 2).
DEFAULT_MIN_CLUSTER_SIZE: int = 5

#: method.md item 6: a matched object is localised within these tolerances.
CENTRE_TOLERANCE: float = 0.030
YAW_TOLERANCE: float = math.radians(15.0)

#: Objects whose true length and width differ by less than this (m) have no well-defined
#: long edge: their yaw error is taken modulo pi / 2 (half the 40 mm grid step, the size
#: resolution the probe grid gives).
SQUARE_TOLERANCE: float = 0.020

# Mean-shift stops a seed when its shift falls below this fraction of the bandwidth
# (scikit-learn's criterion), or after _MAX_ITER iterations.
_STOP_FRACTION = 1e-3
_MAX_ITER = 300


def _as_array(value: object, name: str, ndims: Sequence[int] = (2,)) -> np.ndarray:
    """``value`` as a finite float64 numpy array with one of ``ndims`` dimensions."""
    t = check_finite(check_ndim(as_tensor(value, name), name, ndims), name)
    return t.numpy()


def _as_points(value: object, name: str, columns: int) -> np.ndarray:
    """A finite `n x columns` float64 array, or InvalidInputError naming ``name``."""
    arr = _as_array(value, name)
    if arr.shape[1] != columns:
        raise InvalidInputError(
            f"{name} must have shape n x {columns}, got shape {tuple(arr.shape)}"
        )
    return arr


def _as_float(value: object, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from None


def _check_bandwidth(bandwidth: float) -> float:
    return check_in_range(_as_float(bandwidth, "bandwidth"), "bandwidth", 0.0, math.inf,
                          lo_open=True)


def _check_min_cluster_size(min_cluster_size: int) -> int:
    if isinstance(min_cluster_size, bool) or not isinstance(
        min_cluster_size, (int, np.integer)
    ) or min_cluster_size < 1:
        raise InvalidInputError(
            f"min_cluster_size must be an integer >= 1, got {min_cluster_size!r}"
        )
    return int(min_cluster_size)


def merge_point_clouds(
    clouds: Mapping[str, object] | Sequence[object], return_sources: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """T_W: the union of the directions' tactile point clouds T_d (method.md item 1).

    Args:
        clouds: the TPCs, each `n_d x 3` (an empty one may be `0 x 3` or empty), either by
            direction name (``{"X+": ..., "Y-": ..., "X-": ..., "Y+": ...}``) or in a
            sequence.
        return_sources: also return where each point came from.

    Returns:
        `n x 3` the merged points, in the order given; with ``return_sources``, also
        `n` the source of each point: the mapping's key (a string array) or the sequence
        index (an int array).
    """
    if isinstance(clouds, Mapping):
        items = list(clouds.items())
    elif isinstance(clouds, Sequence) and not isinstance(clouds, (str, bytes)):
        items = list(enumerate(clouds))
    else:
        raise InvalidInputError(
            "clouds must be a mapping of direction -> n x 3 points or a sequence of them, "
            f"got {type(clouds).__name__}"
        )
    parts, sources = [], []
    for key, cloud in items:
        name = f"clouds[{key!r}]"
        if as_tensor(cloud, name).numel() == 0:
            pts = np.zeros((0, 3))
        else:
            pts = _as_points(cloud, name, 3)
        parts.append(pts)
        sources.extend([key] * len(pts))
    points = np.concatenate(parts, axis=0) if parts else np.zeros((0, 3))
    if not return_sources:
        return points
    if not sources:
        return points, np.zeros(0, dtype=str if isinstance(clouds, Mapping) else int)
    return points, np.asarray(sources)


def _mean_shift(xy: np.ndarray, bandwidth: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat-kernel mean-shift with every point a seed.

    Returns:
        ``(modes, labels)``: `k x 2` the modes in decreasing order of their window count,
        `n` for each point the mode nearest to where its seed converged.
    """
    r2 = bandwidth**2
    stop = _STOP_FRACTION * bandwidth
    means = xy.copy()
    counts = np.zeros(len(xy), dtype=int)
    active = np.ones(len(xy), dtype=bool)
    for _ in range(_MAX_ITER + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        window = ((means[idx, None, :] - xy[None, :, :]) ** 2).sum(-1) <= r2
        counts[idx] = window.sum(1)
        # Every seed's window holds at least the seed's own start point until it moves, and
        # a mean of points cannot leave their hull, so counts never reach zero.
        new = window @ xy / counts[idx, None]
        active[idx] = np.linalg.norm(new - means[idx], axis=1) > stop
        means[idx] = new
    # Strongest modes first; ties broken by the coordinates, so the order is reproducible.
    order = np.lexsort((-means[:, 1], -means[:, 0], -counts))
    candidates = means[order]
    keep = np.ones(len(candidates), dtype=bool)
    for i in range(len(candidates)):
        if keep[i]:
            near = ((candidates - candidates[i]) ** 2).sum(1) <= r2
            keep[near] = False
            keep[i] = True
    modes = candidates[keep]
    labels = np.argmin(((means[:, None, :] - modes[None, :, :]) ** 2).sum(-1), axis=1)
    return modes, labels


def cluster_point_cloud(
    points: object,
    bandwidth: float = DEFAULT_BANDWIDTH,
    min_cluster_size: int = DEFAULT_MIN_CLUSTER_SIZE,
) -> np.ndarray:
    """Mean-shift clustering of the tactile point cloud T_W (method.md items 2 and 5).

    Non-parametric: the number of objects is not given. The clustering uses X and Y only.
    Every object stands on the same table and is probed at the same Z levels (15-60 mm),
    so Z says nothing about which object a point belongs to; it would only add up to 45 mm
    of spread within an object, comparable to the 20 mm gaps between objects. A scaled Z
    could part a tall object from a low neighbour, but with heights of 40-100 mm and 15 mm
    levels that cue is weak next to the footprint's. The kernel is flat (radius
    ``bandwidth``), see :data:`DEFAULT_BANDWIDTH` for the choice of its radius; each point
    is labelled by the mode its own seed climbs to (module docstring). Cost: `n x n`
    distances per iteration, nothing for T_W's at most 328 points.

    Args:
        points: `n x 3` (or `n x 2`, XY) tactile points (m).
        bandwidth: kernel radius in the XY plane (m), > 0.
        min_cluster_size: clusters with fewer points are noise, labelled -1.

    Returns:
        `n` integer labels: 0 .. k-1 for the k clusters kept, in decreasing order of their
        mode's window count, -1 for noise.
    """
    pts = _as_array(points, "points")
    if pts.shape[1] not in (2, 3):
        raise InvalidInputError(
            f"points must have shape n x 3 or n x 2, got shape {tuple(pts.shape)}"
        )
    bandwidth = _check_bandwidth(bandwidth)
    min_cluster_size = _check_min_cluster_size(min_cluster_size)
    if len(pts) == 0:
        return np.zeros(0, dtype=int)
    _, labels = _mean_shift(pts[:, :2], bandwidth)
    sizes = np.bincount(labels)
    kept = np.flatnonzero(sizes >= min_cluster_size)
    relabel = np.full(len(sizes), -1)
    relabel[kept] = np.arange(len(kept))
    return relabel[labels]


def min_area_rectangle(xy: object) -> tuple[np.ndarray, tuple[float, float], float]:
    """The minimum-area rectangle enclosing points in the plane (rotating calipers).

    One side of the minimum-area enclosing rectangle lies along an edge of the convex
    hull, so trying each hull edge as a side finds it exactly.

    Degenerate inputs: one point (or all points equal) gives a rectangle of size (0, 0) and
    yaw 0; collinear points give width 0 along their line. When length and width are equal
    (a square), the long edge is either side: the yaw returned is then in [0, pi / 2).

    Args:
        xy: `n x 2` points (m), n >= 1.

    Returns:
        ``(centre, (l, d), yaw)``: `2` the rectangle's centre, its length l >= width d (m),
        the angle of the long edge from +X in [0, pi) (rad).
    """
    pts = _as_points(xy, "xy", 2)
    if len(pts) == 0:
        raise InvalidInputError("xy is empty: at least one point is needed")
    scale = float(np.abs(pts).max()) + 1.0
    centred = pts - pts.mean(0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if sv[0] <= 1e-12 * scale:
        return pts.mean(0), (0.0, 0.0), 0.0
    try:
        hull = pts[ConvexHull(pts).vertices] if sv[-1] > 1e-12 * scale else None
    except QhullError:  # nearly collinear: Qhull cannot build a 2-d hull
        hull = None
    if hull is None:
        # A line's rectangle lies along its principal direction.
        axes = vt
    else:
        edges = np.roll(hull, -1, axis=0) - hull
        u = edges / np.linalg.norm(edges, axis=1, keepdims=True)
        v = np.stack([-u[:, 1], u[:, 0]], axis=1)
        pu, pv = u @ hull.T, v @ hull.T  # each `h x h`: hull points on each edge's axes
        areas = np.ptp(pu, axis=1) * np.ptp(pv, axis=1)
        best = int(np.argmin(areas))
        axes = np.stack([u[best], v[best]])
    proj = pts @ axes.T
    lo, hi = proj.min(0), proj.max(0)
    centre = ((lo + hi) / 2) @ axes
    extent = hi - lo
    long_axis = axes[0] if extent[0] >= extent[1] else axes[1]
    l, d = float(extent.max()), float(extent.min())
    yaw = math.atan2(long_axis[1], long_axis[0])
    period = math.pi / 2 if l - d <= 1e-12 * scale else math.pi
    yaw %= period
    if yaw >= period:  # a tiny negative angle rounds up to the period itself
        yaw -= period
    return centre, (l, d), float(yaw)


def bounding_box(points: object, table_z: float = 0.0) -> ObjectEstimate:
    """The minimum bounding box B_k of one cluster, rotated about Z only (method.md item 3).

    In XY, the minimum-area rectangle of the points; in Z, from the table up to the highest
    point. The points are contacts on the object's faces, so the box tends to be smaller
    than the object: its height is that of the highest probe level that met the object
    (15 mm steps), and corners that no probe met are cut off. (A probe whose dome grazes
    an edge reports its leading point, up to the dome's radius outside the face.)

    Args:
        points: `n x 3` the cluster's tactile points (m).
        table_z: height of the table top (m).

    Returns:
        The estimate: centre = mean of the 8 vertices (at half the height), size (l, d, h),
        yaw of the long edge in [0, pi), and the points.
    """
    pts = _as_points(points, "points", 3)
    if len(pts) == 0:
        raise InvalidInputError("points is empty: a bounding box needs at least one point")
    table_z = _as_float(table_z, "table_z")
    if not math.isfinite(table_z):
        raise InvalidInputError(f"table_z must be finite, got {table_z!r}")
    top = float(pts[:, 2].max())
    if top < table_z:
        raise InvalidInputError(
            f"points lie below the table: highest z = {top!r} < table_z = {table_z!r}"
        )
    centre_xy, (l, d), yaw = min_area_rectangle(pts[:, :2])
    return ObjectEstimate(
        centre=np.array([centre_xy[0], centre_xy[1], (table_z + top) / 2]),
        size=np.array([l, d, top - table_z]),
        yaw=yaw,
        points=pts.copy(),
    )


def box_vertices(estimate: ObjectEstimate) -> np.ndarray:
    """The 8 vertices of an estimate's box.

    Returns:
        `8 x 3`: the bottom face's corners counter-clockwise seen from above, starting at
        (+l/2, +d/2) in the object frame, then the top face's in the same order.
    """
    l, d, h = np.asarray(estimate.size, dtype=float)
    c, s = math.cos(estimate.yaw), math.sin(estimate.yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * np.array([l, d]) / 2
    xy = local @ np.array([[c, s], [-s, c]]) + np.asarray(estimate.centre[:2], dtype=float)
    z = float(estimate.centre[2])
    bottom = np.column_stack([xy, np.full(4, z - h / 2)])
    top = np.column_stack([xy, np.full(4, z + h / 2)])
    return np.vstack([bottom, top])


def localise(
    point_cloud: object,
    bandwidth: float = DEFAULT_BANDWIDTH,
    min_cluster_size: int = DEFAULT_MIN_CLUSTER_SIZE,
    table_z: float = 0.0,
) -> list[ObjectEstimate]:
    """Objects in the workspace from its tactile point cloud T_W (method.md items 2-3).

    Args:
        point_cloud: `n x 3` T_W, e.g. from :func:`merge_point_clouds` (m).
        bandwidth: mean-shift kernel radius in XY (m).
        min_cluster_size: clusters with fewer points are dropped as noise.
        table_z: height of the table top (m).

    Returns:
        One estimate per cluster kept, in the order of the cluster labels, each holding
        its cluster's points.
    """
    pts = _as_points(point_cloud, "point_cloud", 3)
    labels = cluster_point_cloud(pts, bandwidth, min_cluster_size)
    return [bounding_box(pts[labels == k], table_z) for k in range(labels.max(initial=-1) + 1)]


def clustering_nmi(true_labels: object, cluster_labels: object) -> float:
    """Normalised mutual information of a clustering (method.md item 4).

    NMI = I(X; Y) / sqrt(H(X) H(Y)) (the geometric mean), over the points the clustering
    kept: those labelled -1 (noise) are dropped first. As in scikit-learn, two constant
    labellings score 1 and a constant one against a varied one 0. All points noise: 0.

    Args:
        true_labels: `n` the object each point belongs to (any hashable labels).
        cluster_labels: `n` integer cluster labels, -1 for noise.

    Returns:
        NMI in [0, 1].
    """
    truth = np.asarray(true_labels)
    clusters = np.asarray(cluster_labels)
    if truth.ndim != 1 or clusters.ndim != 1 or len(truth) != len(clusters):
        raise InvalidInputError(
            "true_labels and cluster_labels must be 1-d of the same length, got shapes "
            f"{truth.shape} and {clusters.shape}"
        )
    if not np.issubdtype(clusters.dtype, np.integer):
        raise InvalidInputError(
            f"cluster_labels must be integers (-1 for noise), got dtype {clusters.dtype}"
        )
    kept = clusters != -1
    if not kept.any():
        return 0.0
    return float(
        normalized_mutual_info_score(truth[kept], clusters[kept], average_method="geometric")
    )


def _yaw_difference(a: float | np.ndarray, b: float | np.ndarray, period: float | np.ndarray
                    ) -> np.ndarray:
    """|a - b| modulo ``period``, in [0, period / 2]."""
    diff = np.mod(np.asarray(a) - np.asarray(b), period)
    return np.minimum(diff, period - diff)


@dataclass
class ObjectMatch:
    """One estimate matched to one true object.

    Attributes:
        estimate: index into the estimates.
        target: index into the true objects.
        centre_error: XY distance between the centres (m).
        yaw_error: yaw difference modulo pi (modulo pi / 2 for a near-square object), in
            [0, pi / 2] (rad).
        size_error: `3` estimated minus true (l, d, h) (m), or None without true sizes.
    """

    estimate: int
    target: int
    centre_error: float
    yaw_error: float
    size_error: np.ndarray | None = None


@dataclass
class LocalisationErrors:
    """Errors of the matched objects, as arrays, and what was not matched.

    Attributes:
        centre: `m` centre errors in XY (m), one per match, in target order.
        yaw: `m` yaw errors (rad).
        size: `m x 3` estimated minus true (l, d, h) (m), or None without true sizes.
        targets: `m` the matched true objects' indices.
        estimates: `m` the matched estimates' indices.
        missed: true objects with no estimate.
        spurious: estimates with no true object.
    """

    centre: np.ndarray
    yaw: np.ndarray
    size: np.ndarray | None
    targets: np.ndarray
    estimates: np.ndarray
    missed: list[int]
    spurious: list[int]


def _check_truth(
    true_centres_xy: object, true_yaws: object, true_sizes: object | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    centres = _as_points(true_centres_xy, "true_centres_xy", 2)
    yaws = _as_array(true_yaws, "true_yaws", (1,))
    if len(yaws) != len(centres):
        raise InvalidInputError(
            f"true_yaws must have one entry per object ({len(centres)}), got {len(yaws)}"
        )
    sizes = None
    if true_sizes is not None:
        sizes = _as_points(true_sizes, "true_sizes", 3)
        if len(sizes) != len(centres):
            raise InvalidInputError(
                f"true_sizes must have one row per object ({len(centres)}), got {len(sizes)}"
            )
    return centres, yaws, sizes


def match_objects(
    estimates: Sequence[ObjectEstimate],
    true_centres_xy: object,
    true_yaws: object,
    true_sizes: object | None = None,
    square_tolerance: float = SQUARE_TOLERANCE,
) -> list[ObjectMatch]:
    """Match estimates to true objects one to one (Hungarian on XY centre distances).

    With unequal numbers, min(#estimates, #objects) pairs are matched and the rest left
    out. A box's yaw is defined only modulo pi, so yaw errors are taken modulo pi; for an
    object whose true l and d differ by less than ``square_tolerance`` (needs
    ``true_sizes``) either edge may come out as the long one, and the error is taken
    modulo pi / 2.

    Args:
        estimates: the localisation's estimates.
        true_centres_xy: `k x 2` true object centres on the table (m).
        true_yaws: `k` true yaws of the long edges (rad).
        true_sizes: `k x 3` true (l, d, h) (m), optional.
        square_tolerance: see above (m).

    Returns:
        The matches, in the order of the true objects.
    """
    centres, yaws, sizes = _check_truth(true_centres_xy, true_yaws, true_sizes)
    if not estimates or not len(centres):
        return []
    est_xy = np.array([np.asarray(e.centre, dtype=float)[:2] for e in estimates])
    dist = np.linalg.norm(est_xy[:, None, :] - centres[None, :, :], axis=-1)
    rows, cols = linear_sum_assignment(dist)
    matches = []
    for i, j in sorted(zip(rows, cols), key=lambda p: p[1]):
        period = math.pi
        size_error = None
        if sizes is not None:
            if abs(sizes[j, 0] - sizes[j, 1]) < square_tolerance:
                period = math.pi / 2
            size_error = np.asarray(estimates[i].size, dtype=float) - sizes[j]
        matches.append(ObjectMatch(
            estimate=int(i), target=int(j), centre_error=float(dist[i, j]),
            yaw_error=float(_yaw_difference(estimates[i].yaw, yaws[j], period)),
            size_error=size_error,
        ))
    return matches


def localisation_errors(
    estimates: Sequence[ObjectEstimate],
    true_centres_xy: object,
    true_yaws: object,
    true_sizes: object | None = None,
    square_tolerance: float = SQUARE_TOLERANCE,
) -> LocalisationErrors:
    """Per matched object the centre, yaw and size errors (see :func:`match_objects`).

    Returns:
        The errors as arrays in the order of the true objects, with the missed objects
        and the spurious estimates.
    """
    matches = match_objects(estimates, true_centres_xy, true_yaws, true_sizes,
                            square_tolerance)
    n_true = len(np.asarray(true_yaws, dtype=float).reshape(-1))
    matched_t = {m.target for m in matches}
    matched_e = {m.estimate for m in matches}
    return LocalisationErrors(
        centre=np.array([m.centre_error for m in matches]),
        yaw=np.array([m.yaw_error for m in matches]),
        size=None if true_sizes is None else np.array(
            [m.size_error for m in matches]).reshape(-1, 3),
        targets=np.array([m.target for m in matches], dtype=int),
        estimates=np.array([m.estimate for m in matches], dtype=int),
        missed=[j for j in range(n_true) if j not in matched_t],
        spurious=[i for i in range(len(estimates)) if i not in matched_e],
    )


def is_localised(
    estimates: Sequence[ObjectEstimate],
    true_centres_xy: object,
    true_yaws: object,
    true_sizes: object | None = None,
    centre_tolerance: float = CENTRE_TOLERANCE,
    yaw_tolerance: float = YAW_TOLERANCE,
) -> bool:
    """Whether a scenario counts as localised (method.md section 1, item 6).

    As many clusters as objects and, matched one to one, every centre within
    ``centre_tolerance`` (30 mm) and every yaw within ``yaw_tolerance`` (15 degrees).

    Args:
        estimates: the localisation's estimates.
        true_centres_xy: `k x 2` true centres (m).
        true_yaws: `k` true yaws (rad).
        true_sizes: `k x 3` true sizes (m), optional: lets near-square objects' yaw be
            compared modulo pi / 2.
        centre_tolerance: metres.
        yaw_tolerance: radians.
    """
    check_in_range(_as_float(centre_tolerance, "centre_tolerance"), "centre_tolerance", 0.0,
                   math.inf)
    check_in_range(_as_float(yaw_tolerance, "yaw_tolerance"), "yaw_tolerance", 0.0, math.pi)
    err = localisation_errors(estimates, true_centres_xy, true_yaws, true_sizes)
    if err.missed or err.spurious:
        return False
    return bool(np.all(err.centre <= centre_tolerance) and np.all(err.yaw <= yaw_tolerance))


__all__ = [
    "CENTRE_TOLERANCE",
    "DEFAULT_BANDWIDTH",
    "DEFAULT_MIN_CLUSTER_SIZE",
    "SQUARE_TOLERANCE",
    "YAW_TOLERANCE",
    "LocalisationErrors",
    "ObjectMatch",
    "bounding_box",
    "box_vertices",
    "cluster_point_cloud",
    "clustering_nmi",
    "is_localised",
    "localisation_errors",
    "localise",
    "match_objects",
    "merge_point_clouds",
    "min_area_rectangle",
]
