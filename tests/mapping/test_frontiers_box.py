"""Frontier detection inside the known part's bounding box equals the whole-grid definition.

The reference below is the whole-grid form (a 3x3 dilation of the unknown cells over the
whole array, one labelling of the whole mask), written out independently of the library's
box-restricted code; hypothesis draws maps whose known part sits anywhere in the grid.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy import ndimage
from skimage import measure

from semsearch.mapping import OccupancyGrid
from semsearch.mapping.frontiers import detect_frontiers, frontier_mask


def reference_edges(data, rooms, min_size):
    mask = ndimage.binary_dilation(data == -1, structure=np.ones((3, 3), bool)) & (data == 0)
    labels = measure.label(mask, connectivity=2, background=0)
    out = []
    for k in range(1, int(labels.max()) + 1):
        cells = np.argwhere(labels == k)  # raster order
        if len(cells) >= min_size:
            out.append(cells)
    return mask, out


@st.composite
def partial_maps(draw):
    h, w = draw(st.integers(2, 40)), draw(st.integers(2, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    data = np.full((h, w), -1, np.int8)
    r0, c0 = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
    r1, c1 = draw(st.integers(r0 + 1, h)), draw(st.integers(c0 + 1, w))
    p_occ = draw(st.floats(0.0, 0.5))
    known = rng.random((r1 - r0, c1 - c0))
    data[r0:r1, c0:c1] = np.where(known < p_occ, 1, np.where(known < 0.9, 0, -1))
    return data


@given(partial_maps(), st.integers(1, 6))
def test_frontiers_equal_the_whole_grid_definition(data, min_size):
    grid = OccupancyGrid(data=data, resolution=0.1, origin=(1.0, -2.0, 0.0))
    mask, ref = reference_edges(data, None, min_size)
    assert np.array_equal(frontier_mask(grid), mask)
    edges = detect_frontiers(grid, None, min_size=min_size)
    assert len(edges) == len(ref)
    for e, cells in zip(edges, ref):
        assert np.array_equal(e.cells, cells)
        assert np.array_equal(e.centroid, cells.mean(axis=0))
