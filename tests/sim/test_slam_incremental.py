"""The stand-in SLAM's tri-state map, kept up to date inside the scans' boxes, equals the map
thresholded from scratch after every scan (random poses, grids with yaw, beams of any range)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.mapping import OccupancyGrid
from semsearch.sim.slam import LogOddsMapper, SlamConfig


def from_scratch(m: LogOddsMapper) -> np.ndarray:
    cfg = m.config
    out = np.full(m.logodds.shape, -1, np.int8)
    out[m.logodds > cfg.occupied_threshold] = 1
    out[m.logodds < cfg.free_threshold] = 0
    return out


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.4, -2.0]), st.integers(1, 6))
def test_incremental_grid_equals_the_grid_from_scratch(seed, yaw, n_scans):
    rng = np.random.default_rng(seed)
    geom = OccupancyGrid(data=np.zeros((60, 80), np.int8), resolution=0.05, origin=(-1.0, 0.5, yaw))
    m = LogOddsMapper(geom, SlamConfig())
    m.grid()  # built once, then updated in boxes
    centre = geom.cell_to_world(np.array([[30, 40]]))[0]
    for _ in range(n_scans):
        pose = np.array([*(centre + rng.uniform(-2.0, 2.0, 2)), rng.uniform(-np.pi, np.pi)])
        angles = np.linspace(-np.pi, np.pi, 90, endpoint=False)
        ranges = np.where(rng.random(90) < 0.2, np.nan, rng.uniform(0.05, 2.5, 90))
        m.integrate(pose, angles, ranges, max_range=2.0)
        if rng.random() < 0.5:
            assert np.array_equal(m.grid().data, from_scratch(m))
    assert np.array_equal(m.grid().data, from_scratch(m))
