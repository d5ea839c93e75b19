"""Mapping: occupancy grids and map files, object-level semantic SLAM, rooms, the fused map."""

from __future__ import annotations

from semsearch.mapping.detector import CONFIDENCE_FLOOR, DirichletDetectorModel, normalise_confidences
from semsearch.mapping.existence import (
    ExistenceFilter,
    ExistenceModel,
    confusion_probability,
    existence_update,
)
from semsearch.mapping.frontiers import (
    FrontierEdge,
    detect_frontiers,
    detect_frontiers_canny,
    frontier_cells_at,
    frontier_mask,
    unknown_pockets,
    wall_leak_cells,
)
from semsearch.mapping.fused import FusedMap
from semsearch.mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, merge_grids
from semsearch.mapping.io import load_image_map, load_map, save_map
from semsearch.mapping.lifelong import MissionCoverage, remembered_visibility_region
from semsearch.mapping.mobility import DEFAULT_MOBILITY_RATES, MobilityModel, existence_prior
from semsearch.mapping.objects import (
    DEFAULT_GATE_PROBABILITY,
    DEFAULT_NEW_OBJECT_GATE_PROBABILITY,
    MIN_RANGE,
    MapObject,
    ObjectMap,
    ObjectMapUpdate,
    associate,
    init_object_position,
    update_object_position,
)
from semsearch.mapping.raycast import cast_rays, integrate_scan, line_of_sight, lines_of_sight
from semsearch.mapping.rooms import (
    ROOM_METHODS,
    RoomTrack,
    gt_labels_from_image,
    room_at,
    room_segmentation_scores,
    segment_rooms,
    track_rooms,
)
from semsearch.mapping.visibility import default_n_rays, visibility_region

__all__ = [
    "CONFIDENCE_FLOOR",
    "DEFAULT_GATE_PROBABILITY",
    "DEFAULT_MOBILITY_RATES",
    "DEFAULT_NEW_OBJECT_GATE_PROBABILITY",
    "FREE",
    "MIN_RANGE",
    "OCCUPIED",
    "ROOM_METHODS",
    "UNKNOWN",
    "DirichletDetectorModel",
    "ExistenceFilter",
    "ExistenceModel",
    "FrontierEdge",
    "FusedMap",
    "MapObject",
    "MissionCoverage",
    "MobilityModel",
    "ObjectMap",
    "ObjectMapUpdate",
    "OccupancyGrid",
    "RoomTrack",
    "associate",
    "cast_rays",
    "confusion_probability",
    "default_n_rays",
    "detect_frontiers",
    "detect_frontiers_canny",
    "existence_prior",
    "existence_update",
    "frontier_cells_at",
    "frontier_mask",
    "gt_labels_from_image",
    "init_object_position",
    "integrate_scan",
    "line_of_sight",
    "lines_of_sight",
    "load_image_map",
    "load_map",
    "merge_grids",
    "normalise_confidences",
    "remembered_visibility_region",
    "room_at",
    "room_segmentation_scores",
    "save_map",
    "segment_rooms",
    "track_rooms",
    "unknown_pockets",
    "update_object_position",
    "visibility_region",
    "wall_leak_cells",
]
