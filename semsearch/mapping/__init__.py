"""Mapping: occupancy grids and map files, object-level semantic SLAM, rooms, the fused map."""

from __future__ import annotations

from semsearch.mapping.fused import FusedMap
from semsearch.mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from semsearch.mapping.io import load_image_map, load_map, save_map
from semsearch.mapping.objects import MapObject

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "FusedMap",
    "MapObject",
    "OccupancyGrid",
    "load_image_map",
    "load_map",
    "save_map",
]
