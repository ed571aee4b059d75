"""Perception: pure functions from tactile point clouds and raw action signals to object
boxes and features (Kaboli et al., Autonomous Robots 2018, §4.2 and §5). SI units."""

from __future__ import annotations

from tactgp.perception.localisation import (
    DEFAULT_BANDWIDTH,
    DEFAULT_MIN_CLUSTER_SIZE,
    LocalisationErrors,
    ObjectMatch,
    bounding_box,
    box_vertices,
    cluster_point_cloud,
    clustering_nmi,
    is_localised,
    localisation_errors,
    localise,
    match_objects,
    merge_point_clouds,
    min_area_rectangle,
)

__all__ = [
    "DEFAULT_BANDWIDTH",
    "DEFAULT_MIN_CLUSTER_SIZE",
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
