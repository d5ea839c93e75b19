"""The simulated world: ground-truth worlds from ProcTHOR houses, scenario files, R2V floor
plans and a procedural generator.

``sim`` sees only the core and :mod:`semsearch.mapping` (it plays the world, not the robot).
The world's conventions (outside occupied, wall bands, door cuts, furniture as obstacles)
are written once in :mod:`semsearch.sim.world`.
"""

from semsearch.sim.generate import DEFAULT_ROOM_TYPES, generate_house
from semsearch.sim.procthor import asset_table, load_procthor
from semsearch.sim.r2v import (
    R2V_FIXTURE_CLASSES,
    R2V_JOINED_PRIORITY,
    R2V_OBSTACLES,
    R2V_ROOM_TYPES,
    load_r2v,
    read_r2v,
)
from semsearch.sim.robot import RobotConfig
from semsearch.sim.scenario import load_scenario, save_scenario
from semsearch.sim.sensors import DEFAULT_TRUE_CLASS_ALPHA, DetectorConfig, RangeSensorConfig
from semsearch.sim.simulator import (
    EpisodeOutcome,
    Simulator,
    geodesic_distance,
    traversable_mask,
    visibility_region,
)
from semsearch.sim.slam import SlamConfig
from semsearch.sim.world import (
    DEFAULT_OBJECT_SIZE,
    Episode,
    World,
    WorldObject,
    footprint_cells,
    footprint_corners,
)

__all__ = [
    "DEFAULT_OBJECT_SIZE",
    "DEFAULT_ROOM_TYPES",
    "DEFAULT_TRUE_CLASS_ALPHA",
    "R2V_FIXTURE_CLASSES",
    "R2V_JOINED_PRIORITY",
    "R2V_OBSTACLES",
    "R2V_ROOM_TYPES",
    "DetectorConfig",
    "Episode",
    "EpisodeOutcome",
    "RangeSensorConfig",
    "RobotConfig",
    "Simulator",
    "SlamConfig",
    "World",
    "WorldObject",
    "asset_table",
    "footprint_cells",
    "footprint_corners",
    "generate_house",
    "geodesic_distance",
    "load_procthor",
    "load_r2v",
    "load_scenario",
    "read_r2v",
    "save_scenario",
    "traversable_mask",
    "visibility_region",
]
