"""Visibility regions against brute-force line of sight, and their geometric properties.

Two independent truths: an exact per-cell segment test (``raycast.lines_of_sight``, a
different code path from the ray fan of ``visibility_region``) on every cell of the real
ipa maps, and a pure-numpy dense sampling of each segment (no grid traversal at all).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import ndimage as ndi

from semsearch.mapping import OccupancyGrid, load_image_map
from semsearch.mapping.raycast import lines_of_sight
from semsearch.mapping.visibility import default_n_rays, visibility_region
from tests.strategies import occupancy_grids

IPA_NAMES = (
    "Freiburg52_scan", "NLB", "lab_a_scan", "lab_c_scan", "lab_f_scan",
    "lab_intel", "office_a", "office_c", "office_e", "office_g",
)
RES = 0.05


def centres_and_distances(grid: OccupancyGrid, p: np.ndarray):
    rc = np.argwhere(np.ones(grid.shape, bool))
    d = np.hypot(*(grid.cell_to_world(rc) - p).T).reshape(grid.shape)
    return rc, d


def annulus(grid: OccupancyGrid, p: np.ndarray, d_min: float, d_max: float) -> np.ndarray:
    _, d = centres_and_distances(grid, p)
    return (d >= d_min) & (d <= d_max) & (np.asarray(grid.data) == 0)


def exact_truth(grid: OccupancyGrid, p: np.ndarray, d_min: float, d_max: float) -> np.ndarray:
    """Per-cell exact segment test from each candidate cell to p; p's own cell never blocks."""
    cand = annulus(grid, p, d_min, d_max)
    cells = np.argwhere(cand)
    out = np.zeros(grid.shape, bool)
    if cells.size == 0:
        return out
    pc = grid.cell_to_world(grid.world_to_cell(p))[0]
    own = [pc[0], pc[1], 0.4 * grid.resolution, 0.4 * grid.resolution, grid.origin[2]]
    ok = lines_of_sight(grid, grid.cell_to_world(cells), p, block_unknown=True, see_through=own)
    out[cells[ok, 0], cells[ok, 1]] = True
    return out


def sampled_truth(grid: OccupancyGrid, p: np.ndarray, d_min: float, d_max: float) -> np.ndarray:
    """Dense sampling (res / 20) of each segment; off-grid and unknown block; p's cell never."""
    data = np.asarray(grid.data)
    h, w = data.shape
    prc = grid.world_to_cell(p)[0]
    cells = np.argwhere(annulus(grid, p, d_min, d_max))
    q = grid.cell_to_world(cells)
    n = math.ceil(d_max / grid.resolution * 20) + 2
    t = np.linspace(0.0, 1.0, n)
    out = np.zeros((h, w), bool)
    for i in range(0, len(cells), 1000):
        qq = q[i : i + 1000]
        pts = p + t[None, :, None] * (qq[:, None, :] - p)
        rc = grid.world_to_cell(pts.reshape(-1, 2)).reshape(len(qq), n, 2)
        inside = (rc[..., 0] >= 0) & (rc[..., 0] < h) & (rc[..., 1] >= 0) & (rc[..., 1] < w)
        val = np.full(rc.shape[:2], -1, np.int8)
        val[inside] = data[rc[..., 0][inside], rc[..., 1][inside]]
        own = (rc[..., 0] == prc[0]) & (rc[..., 1] == prc[1])
        clear = ~(((val != 0) & ~own).any(axis=1))
        sel = cells[i : i + 1000][clear]
        out[sel[:, 0], sel[:, 1]] = True
    return out


def away_from_edges(grid: OccupancyGrid, truth: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """Candidates not next to a non-free cell and not next to the truth's shadow boundary."""
    eight = np.ones((3, 3), bool)
    near_block = ndi.binary_dilation(np.asarray(grid.data) != 0, eight)
    boundary = truth & ~ndi.binary_erosion(truth, eight, border_value=1)
    boundary |= cand & ~truth & ndi.binary_dilation(truth, eight)
    return cand & ~near_block & ~ndi.binary_dilation(boundary, eight)


# --------------------------------------------------------------------------- real maps


@pytest.fixture(scope="module")
def ipa(shared_data: Path) -> dict[str, OccupancyGrid]:
    folder = shared_data / "ipa_room_maps"
    if not folder.is_dir():
        pytest.skip(f"ipa_room_maps not found in {shared_data}")
    return {n: load_image_map(folder / f"{n}.png", RES, use_alpha=False) for n in IPA_NAMES}


def _points(grid: OccupancyGrid, rng: np.random.Generator, k: int) -> list[np.ndarray]:
    free = np.argwhere(np.asarray(grid.data) == 0)
    cells = free[rng.choice(len(free), k, replace=False)]
    return [grid.cell_to_world(c[None])[0] + rng.uniform(-0.4, 0.4, 2) * RES for c in cells]


def test_real_maps_agree_with_exact_line_of_sight(ipa):
    """Every free cell of the annulus, 2 points per map, 5 m range (the detector's)."""
    rng = np.random.default_rng(7)
    worst_all, worst_away, n_visible = 1.0, 1.0, 0
    for name, grid in ipa.items():
        for p in _points(grid, rng, 2):
            region = visibility_region(grid, p, 0.1, 5.0)
            truth = exact_truth(grid, p, 0.1, 5.0)
            cand = annulus(grid, p, 0.1, 5.0)
            assert not (region & ~cand).any(), name
            agree = float((region == truth)[cand].mean())
            away = away_from_edges(grid, truth, cand)
            agree_away = float((region == truth)[away].mean())
            worst_all, worst_away = min(worst_all, agree), min(worst_away, agree_away)
            n_visible += int(truth.sum())
    assert n_visible > 100_000  # the points see something
    assert worst_all >= 0.99, worst_all  # measured 0.9995
    assert worst_away >= 0.99, worst_away  # measured 1.0


def test_real_maps_agree_with_dense_sampling(ipa):
    rng = np.random.default_rng(11)
    for name in ("lab_intel", "office_e", "NLB"):
        grid = ipa[name]
        for p in _points(grid, rng, 2):
            region = visibility_region(grid, p, 0.0, 2.0)
            truth = sampled_truth(grid, p, 0.0, 2.0)
            cand = annulus(grid, p, 0.0, 2.0)
            assert (region == truth)[cand].mean() >= 0.99, name
            away = away_from_edges(grid, truth, cand)
            assert (region == truth)[away].mean() >= 0.99, name


# --------------------------------------------------------------------------- properties


def _margin_truths(grid: OccupancyGrid, p: np.ndarray, cells: np.ndarray, margin: float):
    """(blocked deep inside a blocking cell, clear by at least margin) per candidate cell.

    A sample point's square of half side ``margin`` is tested through its 4 corners (it
    spans at most 2 x 2 cells); p's own cell never blocks (when p is on the grid; off the
    grid is unknown). Zero-yaw grids only.
    """
    data = np.asarray(grid.data)
    h, w = data.shape
    res = grid.resolution
    ox, oy, _ = grid.origin
    prc = grid.world_to_cell(p)[0]
    p_on_grid = bool(grid.cell_inside(prc)[0])  # p's own cell is exempt only if it is a cell
    q = grid.cell_to_world(cells)
    n = math.ceil(np.hypot(*(q - p).T).max(initial=0.0) / res * 50) + 2
    t = np.linspace(0.0, 1.0, n)
    pts = p + t[None, :, None] * (q[:, None, :] - p)
    clear_wide = np.ones(len(cells), bool)
    corner_cells = []
    for du in (-margin, margin):
        for dv in (-margin, margin):
            col = np.floor((pts[..., 0] + du - ox) / res).astype(int)
            row = np.floor((pts[..., 1] + dv - oy) / res).astype(int)
            inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
            val = np.full(row.shape, -1, np.int8)
            val[inside] = data[row[inside], col[inside]]
            own = (row == prc[0]) & (col == prc[1]) & p_on_grid
            corner_cells.append((row, col, (val != 0) & ~own))
    for _row, _col, block in corner_cells:
        clear_wide &= ~block.any(axis=1)
    r0, c0, b0 = corner_cells[0]
    same = np.ones(r0.shape, bool)
    for row, col, _ in corner_cells[1:]:
        same &= (row == r0) & (col == c0)
    blocked_deep = (same & b0).any(axis=1)
    return blocked_deep, clear_wide


@given(
    grid=occupancy_grids(max_side=24, yaw=False),
    fx=st.floats(0.0, 1.0),
    fy=st.floats(0.0, 1.0),
    d_min_frac=st.floats(0.0, 0.5),
    d_max_cells=st.floats(1.0, 15.0),
)
def test_nothing_behind_a_blocking_cell_is_visible(grid, fx, fy, d_min_frac, d_max_cells):
    """Strict both ways: the ray fan deviates from any segment by at most res / 8."""
    res = grid.resolution
    ox, oy, _ = grid.origin
    p = np.array([ox + fx * grid.width * res, oy + fy * grid.height * res])
    d_max = d_max_cells * res
    d_min = d_min_frac * d_max
    region = visibility_region(grid, p, d_min, d_max, see_through_radius=0.0)
    cand = annulus(grid, p, d_min, d_max)
    assert region.dtype == np.bool_ and region.shape == grid.shape
    assert not (region & ~cand).any()  # only free cells, inside the annulus
    cells = np.argwhere(cand)
    if cells.size == 0:
        return
    deep, wide = _margin_truths(grid, p, cells, 0.25 * res)
    vis = region[cells[:, 0], cells[:, 1]]
    assert not (vis & deep).any(), cells[vis & deep][:5]
    assert vis[wide].all(), cells[wide & ~vis][:5]


def test_a_wall_hides_everything_behind_it():
    data = np.zeros((40, 60), np.int8)
    data[:, 30] = 1
    data[18:22, 30] = 0  # a door
    grid = OccupancyGrid(data=data, resolution=0.1)
    p = np.array([2.05, 2.05])
    region = visibility_region(grid, p, 0.0, 10.0)
    behind = region[:, 31:]
    assert behind.any()  # seen through the door
    # A cell behind the wall is visible only through the door's cone.
    rr, cc = np.nonzero(behind)
    slope = ((rr + 0.5) * 0.1 - 2.05) / ((cc + 31 + 0.5) * 0.1 - 2.05)
    y_at_wall = 2.05 + slope * (3.0 - 2.05)
    y_at_wall2 = 2.05 + slope * (3.1 - 2.05)
    assert np.all((y_at_wall >= 1.8 - 1e-9) & (y_at_wall2 <= 2.2 + 1e-9))
    data[18:22, 30] = 1  # close the door
    assert not visibility_region(grid.with_data(data), p, 0.0, 10.0)[:, 31:].any()


@pytest.mark.parametrize("k", [1, 2, 3])
def test_rotating_the_map_by_90_degrees_rotates_the_region(k):
    rng = np.random.default_rng(k)
    n = 45
    data = rng.choice(np.array([-1, 0, 0, 0, 0, 0, 0, 1], np.int8), size=(n, n))
    data[20:25, 20:25] = 0
    res = 0.1
    grid = OccupancyGrid(data=data, resolution=res)
    pc = np.array([22, 21])  # (row, col) of p's cell, p at its centre
    region = visibility_region(grid, grid.cell_to_world(pc[None])[0], 0.15, 1.9)
    rotated = np.rot90(data, k)
    # np.rot90 maps cell (r, c) of the n x n array to: k=1 (n-1-c, r), k=2 (n-1-r, n-1-c),
    # k=3 (c, n-1-r).
    r, c = pc
    new = {1: (n - 1 - c, r), 2: (n - 1 - r, n - 1 - c), 3: (c, n - 1 - r)}[k]
    rot_grid = grid.with_data(np.ascontiguousarray(rotated))
    region_rot = visibility_region(rot_grid, rot_grid.cell_to_world(np.array([new]))[0], 0.15, 1.9)
    assert region.sum() > 50
    np.testing.assert_array_equal(region_rot, np.rot90(region, k))


def test_mirroring_the_map_mirrors_the_region():
    rng = np.random.default_rng(5)
    data = rng.choice(np.array([-1, 0, 0, 0, 0, 0, 1], np.int8), size=(31, 31))
    grid = OccupancyGrid(data=data, resolution=0.05)
    p = grid.cell_to_world(np.array([[15, 15]]))[0]
    region = visibility_region(grid, p, 0.0, 0.7)
    flipped = grid.with_data(np.ascontiguousarray(data[:, ::-1]))
    np.testing.assert_array_equal(visibility_region(flipped, p, 0.0, 0.7), region[:, ::-1])


def test_unknown_cells_block_only_by_default():
    data = np.zeros((21, 21), np.int8)
    data[:, 14] = -1
    grid = OccupancyGrid(data=data, resolution=0.1)
    p = grid.cell_to_world(np.array([[10, 10]]))[0]
    strict = visibility_region(grid, p, 0.0, 0.95)
    loose = visibility_region(grid, p, 0.0, 0.95, block_unknown=False)
    assert not strict[:, 15:].any() and loose[:, 15:].any()
    assert not loose[:, 14].any()  # unknown cells are never visible themselves
    assert (strict <= loose).all()


def test_the_obstacle_the_object_sits_in_does_not_hide_it():
    data = np.zeros((41, 41), np.int8)
    data[19:22, 19:22] = 1  # a table; the object stands at its centre
    data[18:23, 23] = 1  # a chair beside it, 0.15 m from the object, not touching the table
    grid = OccupancyGrid(data=data, resolution=0.05)
    p = grid.cell_to_world(np.array([[20, 20]]))[0]
    assert not visibility_region(grid, p, 0.0, 1.0, see_through_radius=0.0).any()  # the table hides it
    region = visibility_region(grid, p, 0.0, 1.0)  # default: the table is see-through
    cand = annulus(grid, p, 0.0, 1.0)
    assert not region[20, 24:].any()  # the chair still blocks
    np.testing.assert_array_equal(region[:, :19], cand[:, :19])  # west of the table: all of it
    # Only the object's own cell occupied: everything in range is visible even at radius 0.
    single = np.zeros((41, 41), np.int8)
    single[20, 20] = 1
    g1 = grid.with_data(single)
    np.testing.assert_array_equal(visibility_region(g1, p, 0.0, 1.0, see_through_radius=0.0), annulus(g1, p, 0.0, 1.0))
    # The cleared cells are never part of the region themselves.
    assert not region[19:22, 19:22].any()


def test_point_off_the_grid_and_degenerate_annulus():
    grid = OccupancyGrid(data=np.zeros((10, 10), np.int8), resolution=0.1)
    assert not visibility_region(grid, [5.0, 5.0], 0.0, 1.0).any()  # far away
    # Off the grid counts as unknown: blocked by default, not with block_unknown=False.
    assert not visibility_region(grid, [-0.05, 0.55], 0.0, 1.0).any()
    assert visibility_region(grid, [-0.05, 0.55], 0.0, 1.0, block_unknown=False).any()
    p = grid.cell_to_world(np.array([[5, 5]]))[0]
    ring = visibility_region(grid, p, 0.19, 0.21)
    np.testing.assert_array_equal(np.argwhere(ring), [[3, 5], [5, 3], [5, 7], [7, 5]])


def test_a_grid_with_yaw_gives_the_same_region_up_to_grazing_cells():
    data = np.zeros((60, 60), np.int8)
    data[10:14, 35:50] = 1  # a cupboard
    data[40:42, 5:40] = 1  # a wall
    data[25:30, 8:12] = -1  # an unexplored pocket
    data[:, 55:] = -1
    flat = OccupancyGrid(data=data, resolution=0.05)
    yaw = 0.6
    turned = OccupancyGrid(data=data, resolution=0.05, origin=(3.0, -1.0, yaw))
    p_flat = np.array([1.51, 1.43])
    c, s = math.cos(yaw), math.sin(yaw)
    p_turned = np.array([3.0 + c * p_flat[0] - s * p_flat[1], -1.0 + s * p_flat[0] + c * p_flat[1]])
    a = visibility_region(flat, p_flat, 0.1, 1.4)
    b = visibility_region(turned, p_turned, 0.1, 1.4)
    cand = annulus(flat, p_flat, 0.1, 1.4)
    assert 100 < a.sum() < cand.sum()
    assert (a == b)[cand].mean() >= 0.99
    assert (b == exact_truth(turned, p_turned, 0.1, 1.4))[cand].mean() >= 0.99


def test_ray_count():
    for d_max, res in ((5.0, 0.05), (1.0, 0.1), (0.3, 0.01), (12.0, 0.025)):
        n = default_n_rays(d_max, res)
        assert n % 8 == 0 and n >= 4 * 2 * math.pi * d_max / res
        assert n < 4 * 2 * math.pi * d_max / res + 8
    # A too-coarse fan misses cells at d_max in open space; the default reaches all.
    grid = OccupancyGrid(data=np.zeros((201, 201), np.int8), resolution=0.05)
    p = grid.cell_to_world(np.array([[100, 100]]))[0]
    full = visibility_region(grid, p, 4.0, 5.0)
    assert full.sum() == annulus(grid, p, 4.0, 5.0).sum()


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "match"),
    [
        ((np.zeros((3, 3)), [0, 0], 0, 1), {}, TypeError, "grid must be an OccupancyGrid"),
        ((None, [0, 0, 0], 0, 1), {}, ValueError, "point_xy must have shape"),
        ((None, [0, 0], 2.0, 1.0), {}, ValueError, "d_min must lie in"),
        ((None, [0, 0], -0.1, 1.0), {}, ValueError, "d_min must lie in"),
        ((None, [0, 0], 0.0, 0.0), {}, ValueError, "d_max must be > 0"),
        ((None, [0, 0], 0.0, 1.0), {"n_rays": 4}, ValueError, "n_rays must be an int >= 8"),
        ((None, [0, 0], 0.0, 1.0), {"see_through_radius": -1.0}, ValueError, "see_through_radius"),
    ],
)
def test_bad_arguments(args, kwargs, exc, match):
    grid = OccupancyGrid(data=np.zeros((5, 5), np.int8), resolution=0.1)
    args = (grid if args[0] is None else args[0], *args[1:])
    with pytest.raises(exc, match=match):
        visibility_region(*args, **kwargs)


def _stand_against_wall(door: bool = False):
    """6 m x 6 m: a wall along y = 2.0 .. 2.1 m across the map (with ``door``, a 1 m gap at
    x in [0, 1]); a 1.2 m x 0.3 m stand against its north face, x in [2.4, 3.6]."""
    data = np.zeros((120, 120), np.int8)
    data[40:42, :] = 1
    if door:
        data[40:42, 0:20] = 0
    data[42:48, 48:72] = 1
    return OccupancyGrid(data=data, resolution=0.05)


def test_an_object_on_a_stand_against_a_wall_is_not_visible_through_the_wall():
    """An object in the middle of the stand, 0.25 m from the wall's far face: the wall's
    cells are part of the stand's obstacle within see_through_radius, but the object is
    exposed to the free space nearest it, the north. No cell south of the wall sees it; cells north of it do, in front of
    the stand, as without the wall."""
    g = _stand_against_wall()
    p = (3.0, 2.25)
    vis = visibility_region(g, p, 0.1, 3.0)
    ys = g.cell_to_world(np.argwhere(vis))[:, 1]
    assert ys.size and ys.min() > 2.1  # nothing south of the wall
    assert vis[g.world_to_cell(np.array([[3.0, 3.0]]))[0][0], 60]  # in front of the stand
    # The same stand in the open (no wall): seen from the south too.
    open_ = g.data.copy()
    open_[40:42, :] = 0
    vis_open = visibility_region(g.with_data(open_), p, 0.1, 3.0)
    assert vis_open[g.world_to_cell(np.array([[3.0, 1.5]]))[0][0], 60]


def test_a_door_far_from_the_stand_does_not_expose_the_far_side():
    """A door 2 m along the wall from the object: the two sides meet outside the window
    in which the object's exposed free space is found, so the far side stays hidden."""
    g = _stand_against_wall(door=True)
    vis = visibility_region(g, (3.0, 2.25), 0.1, 3.0)
    south = g.cell_to_world(np.argwhere(vis))
    assert south.size and not np.any(south[:, 1] < 2.0)


@pytest.mark.parametrize("opening", [None, (76, 96), (72, 120)], ids=["no door", "door 0.8 m away", "wall ends 0.6 m away"])
@pytest.mark.parametrize("stand", [False, True], ids=["on the wall", "on a stand against it"])
def test_an_object_against_a_wall_is_not_visible_through_the_wall(stand, opening):
    """A wall at x = 2.0 .. 2.1 m, the object against its east face at y = 3 m (in the wall
    cell's neighbour, or on a 0.35 m stand). Behind the wall, west of it and level with the
    object, no cell sees it, even when the wall's end or a door joins the free space of the
    two sides within 1.5 m of it (the far side of the wall was then taken for free space
    the object faces); in front of it, every cell in range within 27 degrees of the
    wall's normal does."""
    data = np.zeros((120, 120), np.int8)
    data[:, 40:42] = 1
    if opening is not None:
        data[opening[0]:opening[1], 40:42] = 0
    xy = [2.075, 3.0]
    if stand:
        data[50:70, 42:49] = 1  # x = 2.1 .. 2.45 m, y = 2.5 .. 3.5 m
        xy = [2.3, 3.0]
    grid = OccupancyGrid(data=data, resolution=0.05)
    region = visibility_region(grid, xy, 0.0, 2.0, see_through_radius=0.35)
    assert not region[40:72, :40].any()  # behind the wall, y in [2.0, 3.6]
    rr, cc = np.mgrid[0:120, 0:120]
    x, y = grid.cell_to_world(np.column_stack((rr.ravel(), cc.ravel()))).T.reshape(2, 120, 120)
    front = annulus(grid, xy, 0.0, 2.0) & (x > 2.5) & (np.abs(y - 3.0) <= 0.5 * (x - xy[0]))  # within 27 degrees
    assert front.sum() > 500 and region[front].all()
