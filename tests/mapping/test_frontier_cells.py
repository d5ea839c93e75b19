"""frontier_cells_at and wall_leak_cells against brute-force definitions on random grids."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.mapping import OccupancyGrid, frontier_cells_at, frontier_mask, wall_leak_cells


def _grid(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.choice(np.array([-1, 0, 1], np.int8), size=(rng.integers(3, 15), rng.integers(3, 15)),
                      p=[0.3, 0.55, 0.15])


def _neighbours(data, r, c):
    h, w = data.shape
    return [(rr, cc) for rr in range(r - 1, r + 2) for cc in range(c - 1, c + 2)
            if (rr, cc) != (r, c) and 0 <= rr < h and 0 <= cc < w]


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 100_000))
def test_frontier_cells_at_is_the_frontier_mask_at_those_cells(seed):
    data = _grid(seed)
    cells = np.argwhere(np.ones(data.shape, bool))
    mask = frontier_mask(OccupancyGrid(data=data, resolution=0.1))
    assert frontier_cells_at(data, cells).tolist() == mask[cells[:, 0], cells[:, 1]].tolist()


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 100_000))
def test_wall_leak_cells_matches_the_definition(seed):
    """A cell leaks iff none of its 8-neighbours is an unknown cell with no occupied
    8-neighbour (the unknown it touches all lies against an obstacle); asked for a random
    subset of cells, so that the bounding-box crop is exercised."""
    data = _grid(seed)
    cells = np.argwhere(np.random.default_rng(seed + 1).random(data.shape) < 0.3)
    got = wall_leak_cells(data, cells)

    def open_unknown(r, c):
        return data[r, c] == -1 and not any(data[q] == 1 for q in _neighbours(data, r, c))

    want = [not any(open_unknown(*q) for q in _neighbours(data, r, c)) and not open_unknown(r, c)
            for r, c in cells]
    assert got.tolist() == want
