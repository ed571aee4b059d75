"""Object localisation from the tactile point cloud (Kaboli et al., Autonomous Robots 2018, §4.2).

docs/method.md section 1, "Localisation and mapping": the four directions' tactile point
clouds (TPCs) are merged into T_W, clustered by mean-shift without being told how many
objects there are, and each cluster gives one object's box (centre, size l >= d >= 0 and
h, yaw in [0, pi) about Z). :func:`localise` is the entry; it runs one of two methods:

- :mod:`.paper`: the paper's as written: :func:`merge_point_clouds`,
  :func:`cluster_point_cloud` (mean-shift, clusters of fewer than 5 points are noise),
  :func:`bounding_box` (:func:`min_area_rectangle`, :func:`box_vertices`);
- :mod:`.tactile` (the default when the probe directions are given): mean-shift fragments
  checked and joined by what the robot measured (the free probe paths, the probe
  direction of every contact), boxes fitted to their faces (:func:`cluster_tactile`,
  :func:`fit_box_faces`, :func:`face_box`).

:mod:`.scoring` says how well a localisation did against the truth (docs/experiments.md,
E1): :func:`clustering_nmi`, :func:`match_objects` / :func:`localisation_errors` (Hungarian
matching on centres) and :func:`is_localised` (docs/method.md item 6: as many clusters as
objects, every centre within 30 mm and yaw within 15 degrees). How each method scores on
the stored E1 explorations is in docs/results/e1/README.md.

Units: SI throughout (metres, radians). Point clouds are `n x 3` arrays in the world frame
(X, Y on the table, Z up); the table top is at ``table_z``.

Example:
    >>> estimates = localise(merge_point_clouds({"X+": t1, "Y-": t2, "X-": t3, "Y+": t4}))
    >>> [(e.centre, e.size, e.yaw) for e in estimates]
"""

from __future__ import annotations

import numpy as np

from tactgp.errors import InvalidInputError
from tactgp.perception.localisation._inputs import _as_points
from tactgp.perception.localisation.paper import (
    DEFAULT_BANDWIDTH,
    DEFAULT_MIN_CLUSTER_SIZE,
    bounding_box,
    box_vertices,
    cluster_point_cloud,
    merge_point_clouds,
    min_area_rectangle,
)
from tactgp.perception.localisation.scoring import (
    CENTRE_TOLERANCE,
    SQUARE_TOLERANCE,
    YAW_TOLERANCE,
    LocalisationErrors,
    ObjectMatch,
    clustering_nmi,
    is_localised,
    localisation_errors,
    match_objects,
)
from tactgp.perception.localisation.tactile import (
    DEFAULT_DOME_RADIUS,
    DEFAULT_FIT_TOLERANCE,
    DEFAULT_FRAGMENT_BANDWIDTH,
    DEFAULT_FREE_MARGIN,
    DEFAULT_MERGE_DISTANCE,
    DEFAULT_MIN_INLIER_FRACTION,
    DEFAULT_RECUT_DISTANCE,
    DEFAULT_SPLIT_PENALTY,
    DIRECTION_VECTORS,
    FaceFit,
    _direction_vectors,
    _options,
    best_line_cut,
    box_cost,
    cluster_tactile,
    face_box,
    fit_box_faces,
    free_space_violations,
    merge_fragments,
    reassign_points,
    recut_clusters,
    subset_costs,
)
from tactgp.robot.signals import ObjectEstimate


def localise(
    point_cloud: object,
    bandwidth: float | None = None,
    min_cluster_size: int = DEFAULT_MIN_CLUSTER_SIZE,
    table_z: float = 0.0,
    *,
    method: str = "tactile",
    directions: object | None = None,
    free_segments: object | None = None,
    merge_distance: float = DEFAULT_MERGE_DISTANCE,
    recut: bool = False,
    split_penalty: float = DEFAULT_SPLIT_PENALTY,
    recut_distance: float = DEFAULT_RECUT_DISTANCE,
    return_labels: bool = False,
    **options,
) -> list[ObjectEstimate] | tuple[list[ObjectEstimate], np.ndarray]:
    """Objects in the workspace from its tactile point cloud T_W (docs/method.md items 2-3).

    Two methods, both mean-shift then one box per cluster:

    - ``"paper"``: the paper's as written: mean-shift (``bandwidth`` default
      :data:`DEFAULT_BANDWIDTH`), clusters of fewer than ``min_cluster_size`` points
      dropped, the minimum-area rectangle of each (:func:`cluster_point_cloud`,
      :func:`bounding_box`).
    - ``"tactile"`` (needs ``directions``; without them it is ``"paper"``): mean-shift
      into fragments (``bandwidth`` default :data:`DEFAULT_FRAGMENT_BANDWIDTH`), merged
      where one box explains them and no free probe path crosses it
      (:func:`cluster_tactile`), each cluster's box fitted to its faces using the probe
      direction of every contact (:func:`face_box`).

    Args:
        point_cloud: `n x 3` T_W, e.g. from :func:`merge_point_clouds` (m).
        bandwidth: mean-shift kernel radius in XY (m); None: the method's default.
        min_cluster_size: clusters with fewer points are dropped as noise.
        table_z: height of the table top (m).
        method: "tactile" or "paper".
        directions: `n` each contact's probe direction ("X+", "Y-", "X-", "Y+" or vectors).
        free_segments: `m x 2 x 3` (start, end) of every probe's free path: from its start
            to its contact, or to its target when nothing was met (m).
        merge_distance: see :func:`merge_fragments`.
        recut: re-cut the tactile method's clusters where other boxes explain the
            contacts better (:func:`recut_clusters`; objects side by side closer
            than the fingertip can enter).
        split_penalty: its price of one more box (:data:`DEFAULT_SPLIT_PENALTY`).
        recut_distance: its neighbour distance (:data:`DEFAULT_RECUT_DISTANCE`).
        return_labels: also return the cluster label of every point (-1 for noise).
        options: ``dome_radius``, ``fit_tolerance``, ``free_margin``,
            ``min_inlier_fraction``.

    Returns:
        One estimate per cluster kept, in the order of the cluster labels, each holding
        its cluster's points; with ``return_labels``, also `n` the labels.
    """
    pts = _as_points(point_cloud, "point_cloud", 3)
    if method not in ("tactile", "paper"):
        raise InvalidInputError(f"method must be 'tactile' or 'paper', got {method!r}")
    if method == "paper" or directions is None:
        bw = DEFAULT_BANDWIDTH if bandwidth is None else bandwidth
        labels = cluster_point_cloud(pts, bw, min_cluster_size)
        estimates = [bounding_box(pts[labels == k], table_z)
                     for k in range(labels.max(initial=-1) + 1)]
        return (estimates, labels) if return_labels else estimates
    bw = DEFAULT_FRAGMENT_BANDWIDTH if bandwidth is None else bandwidth
    dirs = _direction_vectors(directions, len(pts))
    labels = cluster_tactile(pts, dirs, free_segments, bw, min_cluster_size, merge_distance,
                             recut=bool(recut),
                             split_penalty=split_penalty, recut_distance=recut_distance,
                             **options)
    opts = _options(options)
    estimates = [face_box(pts[labels == k], dirs[labels == k], table_z, opts["dome_radius"],
                          opts["fit_tolerance"])
                 for k in range(labels.max(initial=-1) + 1)]
    return (estimates, labels) if return_labels else estimates


__all__ = [
    "CENTRE_TOLERANCE",
    "DEFAULT_BANDWIDTH",
    "DEFAULT_DOME_RADIUS",
    "DEFAULT_FIT_TOLERANCE",
    "DEFAULT_FRAGMENT_BANDWIDTH",
    "DEFAULT_FREE_MARGIN",
    "DEFAULT_MERGE_DISTANCE",
    "DEFAULT_MIN_CLUSTER_SIZE",
    "DEFAULT_MIN_INLIER_FRACTION",
    "DEFAULT_RECUT_DISTANCE",
    "DEFAULT_SPLIT_PENALTY",
    "DIRECTION_VECTORS",
    "SQUARE_TOLERANCE",
    "YAW_TOLERANCE",
    "FaceFit",
    "LocalisationErrors",
    "ObjectMatch",
    "best_line_cut",
    "bounding_box",
    "box_cost",
    "box_vertices",
    "cluster_point_cloud",
    "cluster_tactile",
    "clustering_nmi",
    "face_box",
    "fit_box_faces",
    "free_space_violations",
    "is_localised",
    "localisation_errors",
    "localise",
    "match_objects",
    "merge_fragments",
    "merge_point_clouds",
    "min_area_rectangle",
    "reassign_points",
    "recut_clusters",
    "subset_costs",
]
