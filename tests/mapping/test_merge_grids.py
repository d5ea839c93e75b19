"""merge_grids: live cells win, saved cells fill the rest, on the live lattice (#17).

The oracle is the definition, cell by cell: the value of a result cell is the live grid's
at the cell's centre when the live grid knows it, else the saved grid's at that centre,
else unknown."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.mapping import OccupancyGrid, merge_grids


def brute_force(saved: OccupancyGrid, live: OccupancyGrid, out: OccupancyGrid) -> np.ndarray:
    """The definition; -2 where a result cell's centre lies on a saved cell boundary (within
    1e-6 cells: which side is a matter of rounding, either is right)."""
    h, w = out.shape
    rc = np.array([(r, c) for r in range(h) for c in range(w)], dtype=np.intp)
    xy = out.cell_to_world(rc)
    want = np.full(len(rc), -1, np.int8)
    for grid in (saved, live):  # live last: it wins where it knows the cell
        src = grid.world_to_cell(xy)
        ok = grid.cell_inside(src)
        vals = np.full(len(rc), -1, np.int8)
        vals[ok] = grid.data[src[ok, 0], src[ok, 1]]
        known = vals != -1
        want[known] = vals[known]
    uv = saved._to_grid_frame(xy) / saved.resolution
    live_known = np.zeros(len(rc), bool)
    src = live.world_to_cell(xy)
    ok = live.cell_inside(src)
    live_known[ok] = live.data[src[ok, 0], src[ok, 1]] != -1
    tie = np.any(np.abs(uv - np.round(uv)) < 1e-6, axis=1) & ~live_known
    want[tie] = -2
    return want.reshape(h, w)


def assert_merged(out: OccupancyGrid, want: np.ndarray) -> None:
    sure = want != -2
    np.testing.assert_array_equal(out.data[sure], want[sure])


def tri(draw, h: int, w: int) -> np.ndarray:
    flat = draw(st.lists(st.sampled_from([-1, 0, 1]), min_size=h * w, max_size=h * w))
    return np.array(flat, np.int8).reshape(h, w)


@st.composite
def aligned_pairs(draw):
    hs, ws, hl, wl = (draw(st.integers(1, 7)) for _ in range(4))
    res = draw(st.sampled_from([0.05, 0.1, 1.0]))
    dr, dc = draw(st.integers(-9, 9)), draw(st.integers(-9, 9))
    ox, oy = draw(st.floats(-5, 5, allow_nan=False)), draw(st.floats(-5, 5, allow_nan=False))
    live = OccupancyGrid(data=tri(draw, hl, wl), resolution=res, origin=(ox, oy, 0.0))
    saved = OccupancyGrid(data=tri(draw, hs, ws), resolution=res, origin=(ox + dc * res, oy + dr * res, 0.0))
    return saved, live


@st.composite
def any_pairs(draw):
    hs, ws, hl, wl = (draw(st.integers(1, 6)) for _ in range(4))
    live = OccupancyGrid(data=tri(draw, hl, wl), resolution=draw(st.sampled_from([0.1, 0.25])),
                         origin=(draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.sampled_from([0.0, 0.3]))))
    # The saved origin is off the live lattice by an odd amount, so that cell centres rarely
    # fall on saved cell boundaries (ties, which either side answers rightly).
    odd = math.pi * 1e-3
    saved = OccupancyGrid(data=tri(draw, hs, ws), resolution=draw(st.sampled_from([0.1, 0.15, 0.25])),
                          origin=(draw(st.floats(-1, 1)) + odd, draw(st.floats(-1, 1)) - odd,
                                  draw(st.sampled_from([0.0, 0.3, -1.0]))))
    return saved, live


@settings(max_examples=150, deadline=None)
@given(aligned_pairs())
def test_aligned_grids_merge_cell_by_cell(pair):
    saved, live = pair
    out = merge_grids(saved, live)
    assert out.resolution == live.resolution and out.origin[2] == live.origin[2]
    want = brute_force(saved, live, out)
    assert (want != -2).all()  # aligned: centres never lie on boundaries
    np.testing.assert_array_equal(out.data, want)
    # The union holds every cell of both grids: every saved cell centre is on it.
    ss = np.argwhere(np.ones(saved.shape, bool))
    assert out.contains(saved.cell_to_world(ss)).all()
    assert out.contains(live.cell_to_world(np.argwhere(np.ones(live.shape, bool)))).all()


@settings(max_examples=150, deadline=None)
@given(any_pairs())
def test_any_grids_merge_by_the_definition(pair):
    saved, live = pair
    for extent in ("union", "live"):
        out = merge_grids(saved, live, extent=extent)
        assert_merged(out, brute_force(saved, live, out))


@settings(max_examples=100, deadline=None)
@given(any_pairs())
def test_live_extent_keeps_the_live_geometry_and_its_known_cells(pair):
    saved, live = pair
    out = merge_grids(saved, live, extent="live")
    assert out.shape == live.shape and out.origin == live.origin and out.resolution == live.resolution
    known = live.data != -1
    np.testing.assert_array_equal(out.data[known], live.data[known])


def test_a_saved_wall_fills_unknown_but_never_overrides_what_is_seen_now():
    saved = OccupancyGrid(data=np.array([[1, 1, 1, 1]], np.int8), resolution=0.5)
    live = OccupancyGrid(data=np.array([[0, -1, -1, 0]], np.int8), resolution=0.5)
    assert merge_grids(saved, live).data.tolist() == [[0, 1, 1, 0]]


def test_origin_of_the_union_moves_by_whole_live_cells():
    live = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=0.5, origin=(1.0, 1.0, math.pi / 2))
    saved = OccupancyGrid(data=np.ones((2, 2), np.int8), resolution=0.5, origin=(1.0, 0.0, math.pi / 2))
    out = merge_grids(saved, live)
    # Live frame: +u along world +y, +v along world -x; the saved grid lies 2 cells at -u.
    assert out.shape == (2, 4)
    assert np.allclose(out.origin, (1.0, 0.0, math.pi / 2))
    assert out.data.tolist() == [[1, 1, 0, 0], [1, 1, 0, 0]]


def test_bad_arguments_name_the_field():
    g = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=0.5)
    with pytest.raises(TypeError, match="saved must be an OccupancyGrid"):
        merge_grids(np.zeros((2, 2)), g)
    with pytest.raises(TypeError, match="live must be an OccupancyGrid"):
        merge_grids(g, None)
    with pytest.raises(ValueError, match="extent must be 'union' or 'live', got 'all'"):
        merge_grids(g, g, extent="all")
    far = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=0.001, origin=(1e4, 1e4, 0.0))
    with pytest.raises(ValueError, match="expected at most 4e8"):
        merge_grids(g, far)
