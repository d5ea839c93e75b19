"""Frontier detection against the paper's definition, on hand-built, random and real maps.

The truth here is written independently of the implementation: the definition is
evaluated by shifting a padded copy of the grid (no morphology), and components come from
``scipy.ndimage.label`` (the implementation uses scikit-image).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import ndimage as ndi

from semsearch.mapping import OccupancyGrid, load_image_map
from semsearch.mapping.frontiers import (
    FrontierEdge,
    detect_frontiers,
    detect_frontiers_canny,
    frontier_mask,
    unknown_pockets,
)
from semsearch.params import SearchParams
from tests.strategies import occupancy_grids

IPA_NAMES = (
    "Freiburg52_scan", "NLB", "lab_a_scan", "lab_c_scan", "lab_f_scan",
    "lab_intel", "office_a", "office_c", "office_e", "office_g",
)


def reference_frontier(data: np.ndarray) -> np.ndarray:
    """Free cells with an unknown 8-neighbour, by explicit shifts; off-grid is not unknown."""
    h, w = data.shape
    pad = np.full((h + 2, w + 2), 0, np.int8)  # off-grid padding: free, i.e. not unknown
    pad[1:-1, 1:-1] = data
    touch = np.zeros((h, w), bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            touch |= pad[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] == -1
    return (data == 0) & touch


def reference_components(mask: np.ndarray, min_size: int) -> set[frozenset[tuple[int, int]]]:
    lab, n = ndi.label(mask, structure=np.ones((3, 3), int))
    out = set()
    for k in range(1, n + 1):
        rr, cc = np.nonzero(lab == k)
        if rr.size >= min_size:
            out.add(frozenset(zip(rr.tolist(), cc.tolist())))
    return out


def as_sets(edges: list[FrontierEdge]) -> set[frozenset[tuple[int, int]]]:
    return {frozenset(map(tuple, e.cells.tolist())) for e in edges}


# --------------------------------------------------------------------------- known answers


def test_known_answer_and_room_of_centroid():
    data = np.zeros((6, 8), np.int8)
    data[:, 5:] = -1
    data[3, :5] = 1
    rooms = np.zeros((6, 8), np.int32)
    rooms[:3, :5] = 1
    rooms[4:, :5] = 2
    grid = OccupancyGrid(data=data, resolution=0.1, origin=(1.0, 2.0, 0.0))
    edges = detect_frontiers(grid, rooms, min_size=2)
    assert [e.cells.tolist() for e in edges] == [[[0, 4], [1, 4], [2, 4]], [[4, 4], [5, 4]]]
    assert [e.room_id for e in edges] == [1, 2]
    assert [e.size for e in edges] == [3, 2]
    np.testing.assert_allclose(edges[0].centroid, [1.0, 4.0])
    np.testing.assert_allclose(edges[0].centroid_xy, [1.45, 2.15])
    assert edges[0].cells.dtype == np.intp and not edges[0].cells.flags.writeable
    # Occupied cell (3, 4) touches unknown but is not free: no frontier there.
    assert not frontier_mask(grid)[3, 4]
    # min_size drops the 2-cell edge; without rooms every edge has room 0.
    assert [e.size for e in detect_frontiers(grid, rooms, min_size=3)] == [3]
    assert {e.room_id for e in detect_frontiers(grid, None, min_size=1)} == {0}


def test_off_grid_is_not_unknown_and_known_maps_have_no_frontier():
    grid = OccupancyGrid(data=np.zeros((5, 7), np.int8), resolution=0.05)
    assert not frontier_mask(grid).any()
    assert detect_frontiers(grid, min_size=1) == []
    data = np.zeros((5, 7), np.int8)
    data[0, 0] = -1
    edges = detect_frontiers(grid.with_data(data), min_size=1)
    assert as_sets(edges) == {frozenset({(0, 1), (1, 0), (1, 1)})}


def test_diagonal_cells_join_one_edge():
    data = np.full((5, 5), -1, np.int8)
    for i in range(5):
        data[i, i] = 0  # a diagonal line of free cells in unknown space
    edges = detect_frontiers(OccupancyGrid(data=data, resolution=1.0), min_size=5)
    assert len(edges) == 1 and edges[0].size == 5


def test_room_of_an_unlabelled_centroid_is_the_nearest_room_cell():
    # An L-shaped edge whose centroid cell is not in any room.
    data = np.full((12, 12), -1, np.int8)
    data[2:11, 2] = 0
    data[10, 2:11] = 0
    rooms = np.zeros((12, 12), np.int32)
    rooms[10, 8:11] = 4  # labelled cells near the end of the bottom arm
    rooms[2, 2] = 9  # a labelled cell at the top of the vertical arm
    edges = detect_frontiers(OccupancyGrid(data=data, resolution=0.1), rooms, min_size=1)
    assert len(edges) == 1
    e = edges[0]
    cell = np.floor(e.centroid + 0.5).astype(int)
    assert rooms[cell[0], cell[1]] == 0
    labelled = np.argwhere(rooms > 0)
    nearest = labelled[np.argmin(np.hypot(*(labelled - cell).T))]
    assert e.room_id == rooms[nearest[0], nearest[1]]


def test_default_min_size_is_the_papers_delta():
    import inspect

    assert inspect.signature(detect_frontiers).parameters["min_size"].default == SearchParams().delta == 15


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"min_size": 0}, ValueError, "min_size must be an int >= 1"),
        ({"min_size": 2.5}, ValueError, "min_size must be an int >= 1"),
        ({"rooms": np.zeros((3, 3), np.int32)}, ValueError, "rooms must have the grid's shape"),
        ({"rooms": np.zeros((4, 4), float)}, TypeError, "rooms must have an integer dtype"),
        ({"rooms": [[0]]}, TypeError, "rooms must be an"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.1)
    with pytest.raises(exc, match=match):
        detect_frontiers(grid, **kwargs)
    with pytest.raises(exc, match=match):
        detect_frontiers_canny(grid, **kwargs)


def test_not_a_grid():
    with pytest.raises(TypeError, match="grid must be an OccupancyGrid"):
        detect_frontiers(np.zeros((4, 4), np.int8))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="sigma must be >= 0"):
        detect_frontiers_canny(OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.1), sigma=-1.0)


def make_edge(**kwargs: Any) -> FrontierEdge:
    return FrontierEdge(**kwargs)


def test_frontier_edge_validates():
    with pytest.raises(ValueError, match="cells must have shape"):
        make_edge(cells=np.zeros((0, 2), int), centroid=[0, 0], centroid_xy=[0, 0])
    with pytest.raises(TypeError, match="integer cell indices"):
        make_edge(cells=[[0.5, 1.0]], centroid=[0, 0], centroid_xy=[0, 0])
    with pytest.raises(ValueError, match="room_id must be an int >= 0"):
        make_edge(cells=[[0, 1]], centroid=[0, 1], centroid_xy=[0, 0], room_id=-1)
    a = make_edge(cells=[[0, 1]], centroid=[0, 1], centroid_xy=[0, 0], room_id=2)
    assert a == make_edge(cells=[[0, 1]], centroid=[0, 1], centroid_xy=[0, 0], room_id=2)
    assert a != make_edge(cells=[[0, 1]], centroid=[0, 1], centroid_xy=[0, 0], room_id=3)


# --------------------------------------------------------------------------- random grids


@given(grid=occupancy_grids(max_side=30), min_size=st.integers(1, 8))
def test_random_grids_match_the_definition(grid, min_size):
    data = np.asarray(grid.data)
    edges = detect_frontiers(grid, min_size=min_size)
    truth = reference_frontier(data)
    for e in edges:  # every returned cell is a frontier cell
        assert truth[e.cells[:, 0], e.cells[:, 1]].all()
        assert e.size >= min_size
        np.testing.assert_allclose(e.centroid, e.cells.mean(axis=0))
        np.testing.assert_allclose(e.centroid_xy, grid.cell_to_world(e.cells).mean(axis=0))
    # every component of at least min_size cells is returned whole, and nothing else
    assert as_sets(edges) == reference_components(truth, min_size)


@given(grid=occupancy_grids(max_side=30), min_size=st.integers(1, 8))
def test_canny_variant_returns_free_cells_and_whole_components(grid, min_size):
    edges = detect_frontiers_canny(grid, min_size=min_size)
    data = np.asarray(grid.data)
    seen = np.zeros(data.shape, bool)
    for e in edges:
        assert (data[e.cells[:, 0], e.cells[:, 1]] == 0).all()
        assert e.size >= min_size
        assert not seen[e.cells[:, 0], e.cells[:, 1]].any()
        seen[e.cells[:, 0], e.cells[:, 1]] = True
    # The edges are the 8-connected components of their union.
    assert as_sets(edges) == reference_components(seen, min_size)


# --------------------------------------------------------------------------- unknown pockets


def reference_pockets(data: np.ndarray, max_cells: int) -> np.ndarray:
    """Unknown pockets by breadth-first flood fill over the whole grid (no scipy)."""
    h, w = data.shape
    seen = np.zeros((h, w), bool)
    out = np.zeros((h, w), bool)
    for r in range(h):
        for c in range(w):
            if data[r, c] != -1 or seen[r, c]:
                continue
            comp, queue, seen[r, c] = [], [(r, c)], True
            while queue:
                i, j = queue.pop()
                comp.append((i, j))
                for di in (-1, 0, 1):
                    for dj in (-1, 0, 1):
                        a, b = i + di, j + dj
                        if 0 <= a < h and 0 <= b < w and not seen[a, b] and data[a, b] == -1:
                            seen[a, b] = True
                            queue.append((a, b))
            on_edge = any(i in (0, h - 1) or j in (0, w - 1) for i, j in comp)
            next_to_free = any(
                data[a, b] == 0
                for i, j in comp
                for a in range(max(i - 1, 0), min(i + 2, h))
                for b in range(max(j - 1, 0), min(j + 2, w))
            )
            if len(comp) <= max_cells and not on_edge and next_to_free:
                for i, j in comp:
                    out[i, j] = True
    return out


@st.composite
def sparse_unknown_grids(draw):
    """Mostly known grids with unknown blobs of a few cells: many pockets, some not."""
    h, w = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    data = np.zeros((h, w), np.int8)
    data[np.asarray(draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))).reshape(h, w)] = 1
    for _ in range(draw(st.integers(0, 12))):
        r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        data[r : r + draw(st.integers(1, 4)), c : c + draw(st.integers(1, 4))] = -1
    return data


@given(data=st.one_of(sparse_unknown_grids(), occupancy_grids(max_side=20).map(lambda g: np.asarray(g.data))),
       max_cells=st.integers(0, 20))
def test_unknown_pockets_match_a_flood_fill(data, max_cells):
    np.testing.assert_array_equal(unknown_pockets(data, max_cells), reference_pockets(data, max_cells))


def test_pockets_of_a_room_seen_through_a_door():
    """Salt holes in a mapped room are pockets; the unseen room behind a closed door, the
    space past the map's edge and holes in a wall's thickness are not."""
    data = np.zeros((30, 40), np.int8)
    data[:, 39] = -1  # unexplored beyond the map's east edge
    data[15, :38] = 1  # a wall
    data[14:17, 9:12] = 1  # (the wall's thickness)
    data[15, 10] = -1  # an unseen cell inside the wall: touches no free cell
    data[20:28, 20:30] = -1  # an unseen room, 80 cells
    data[[3, 5, 5, 8], [4, 12, 13, 30]] = -1  # salt holes
    pockets = unknown_pockets(data, 20)
    assert np.argwhere(pockets).tolist() == [[3, 4], [5, 12], [5, 13], [8, 30]]
    filled = np.where(pockets, np.int8(0), data)
    edges = detect_frontiers(OccupancyGrid(data=filled, resolution=0.05), min_size=1)
    assert {tuple(c) for e in edges for c in e.cells} == set(
        map(tuple, np.argwhere(reference_frontier(data) & ~ndi.binary_dilation(pockets, np.ones((3, 3), bool))))
    )
    assert unknown_pockets(data, 80)[20:28, 20:30].all()  # a larger limit takes the room too


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_unknown_pockets_refuses_a_bad_limit(bad):
    with pytest.raises(ValueError, match="max_cells must be an int >= 0"):
        unknown_pockets(np.zeros((3, 3), np.int8), bad)


@pytest.mark.parametrize("bad", [[[0, -1]], np.zeros(3, np.int8), None])
def test_unknown_pockets_refuses_data_that_is_no_grid(bad):
    with pytest.raises(TypeError, match="data must be a 2-D ndarray"):
        unknown_pockets(bad, 3)


# --------------------------------------------------------------------------- real maps


@pytest.fixture(scope="module")
def partial_ipa(shared_data: Path) -> dict[str, OccupancyGrid]:
    """The ipa maps with an eastern strip and three random boxes made unknown."""
    folder = shared_data / "ipa_room_maps"
    if not folder.is_dir():
        pytest.skip(f"ipa_room_maps not found in {shared_data}")
    rng = np.random.default_rng(20261213)
    out = {}
    for name in IPA_NAMES:
        grid = load_image_map(folder / f"{name}.png", 0.05, use_alpha=False)
        data = np.array(grid.data)
        h, w = data.shape
        data[:, int(w * rng.uniform(0.55, 0.8)) :] = -1
        for _ in range(3):
            r0, c0 = rng.integers(0, h - 40), rng.integers(0, w - 40)
            data[r0 : r0 + rng.integers(20, 120), c0 : c0 + rng.integers(20, 120)] = -1
        out[name] = grid.with_data(data)
    return out


def test_real_maps_match_the_definition(partial_ipa):
    total_edges = 0
    for name, grid in partial_ipa.items():
        truth = reference_frontier(np.asarray(grid.data))
        edges = detect_frontiers(grid)
        assert as_sets(edges) == reference_components(truth, 15), name
        total_edges += len(edges)
    assert total_edges > 50  # the maps do have frontiers to find


def test_real_map_rooms_are_labels_of_the_centroid_or_nearest(partial_ipa):
    from semsearch.mapping import segment_rooms

    grid = partial_ipa["lab_a_scan"]
    rooms = segment_rooms(grid)
    edges = detect_frontiers(grid, rooms)
    assert edges
    labelled = np.argwhere(rooms > 0)
    for e in edges:
        cell = np.floor(e.centroid + 0.5).astype(int)
        own = rooms[cell[0], cell[1]]
        if own:
            assert e.room_id == own
        else:
            d = np.hypot(*(labelled - cell).T)
            # nearest labelled cell (ties: any of the nearest)
            assert e.room_id in set(rooms[tuple(labelled[d <= d.min() + 1e-9].T)].tolist())


def test_canny_variant_agrees_with_the_exact_detector_on_real_maps(partial_ipa):
    """Agreement of the paper's Canny detector with the definition (cells of edges >= 15).

    Measured (seeded maps above): >= 99.8 % of Canny's cells are on or next to an exact
    frontier cell (>= 94 % are one); Jaccard overlap of the cell sets 0.54 (office_e,
    ragged frontiers that smoothing breaks into pieces below 15 cells) to 0.996, mean 0.89.
    """
    jaccard = []
    for name, grid in partial_ipa.items():
        exact = np.zeros(grid.shape, bool)
        for e in detect_frontiers(grid):
            exact[e.cells[:, 0], e.cells[:, 1]] = True
        canny = np.zeros(grid.shape, bool)
        for e in detect_frontiers_canny(grid):
            canny[e.cells[:, 0], e.cells[:, 1]] = True
        near_exact = ndi.binary_dilation(exact, np.ones((3, 3), bool))
        assert (canny & near_exact).sum() >= 0.99 * canny.sum(), name
        jaccard.append((exact & canny).sum() / (exact | canny).sum())
    assert min(jaccard) > 0.4, jaccard
    assert np.mean(jaccard) > 0.8, jaccard
