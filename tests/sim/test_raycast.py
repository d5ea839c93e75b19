"""Ray casting and line of sight against brute-force supersampled checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from semsearch.mapping import OccupancyGrid, load_image_map
from semsearch.mapping import _kernels as K
from semsearch.mapping.raycast import (
    _rects_uv,
    cast_rays,
    integrate_scan,
    line_of_sight,
    lines_of_sight,
    lines_of_sight_from,
)
from tests.strategies import occupancy_grids

MAPS = ["lab_a_scan.png", "office_e.png", "Freiburg52_scan_furnitures.png"]


def blocked_at(grid: OccupancyGrid, pts: np.ndarray, block_unknown: bool) -> np.ndarray:
    """Brute force: is the cell containing each world point blocking? (off the grid = unknown)."""
    rc = grid.world_to_cell(pts)
    inside = grid.cell_inside(rc)
    out = np.full(len(pts), block_unknown)
    v = grid.data[rc[inside, 0], rc[inside, 1]]
    out[inside] = (v == 1) | ((v == -1) & block_unknown)
    return out


def brute_range(grid, origin, angle, max_range, stop_unknown, step):
    t = np.arange(0.0, max_range + step, step)
    t = t[t <= max_range]
    pts = origin + t[:, None] * np.array([math.cos(angle), math.sin(angle)])
    hit = blocked_at(grid, pts, stop_unknown)
    return float(t[np.argmax(hit)]) if hit.any() else max_range


def snapped(grid, a):
    """The ray the kernel walks: a grid-frame direction component below
    ``_TINY_DIRECTION`` is set to 0 (a ray 1e-76 rad off the x axis runs along it)."""
    yaw = grid.origin[2]
    du, dv = K._snap_direction(math.cos(a - yaw), math.sin(a - yaw))
    return yaw + math.atan2(dv, du)


def check_rays(grid, origin, angles, max_range, stop_unknown):
    """Exact properties of DDA ranges plus agreement with the supersampled walk."""
    r = cast_rays(grid, origin, angles, max_range, stop_at_unknown=stop_unknown)
    step = grid.resolution / 25
    far = 0
    for a, ri in zip((snapped(grid, a) for a in angles), r):
        d = np.array([math.cos(a), math.sin(a)])
        rb = brute_range(grid, origin, a, max_range, stop_unknown, step)
        # DDA visits every crossed cell: it never stops later than the sampled walk
        assert ri <= rb + 1e-9, (a, ri, rb)
        # ... and never stops early: the sampled walk sees no blocking cell before ri
        if ri > step:
            t = np.arange(0.0, ri - 1e-6 * grid.resolution, step)
            assert not blocked_at(grid, origin + t[:, None] * d, stop_unknown).any()
        if ri < max_range:  # the ray really enters a blocking cell at ri
            p = origin + (ri + 1e-4 * grid.resolution) * d
            assert blocked_at(grid, np.array([p, origin]), stop_unknown)[: 1 + (ri == 0)].any(), (a, ri)
        # only a corner clipped by less than one sample step (1 % slack: far from the
        # origin, world coordinates round cell boundaries by more than 1e-9 of a step)
        far += rb - ri > 1.01 * step
    assert far <= 0.01 * len(angles) + 1
    return r


@pytest.mark.parametrize("name", MAPS)
def test_cast_rays_on_real_maps(shared_data, name):
    grid = load_image_map(shared_data / "ipa_room_maps" / name, 0.05)
    rng = np.random.default_rng(0)
    free = np.argwhere(grid.free_mask())
    for rc in free[rng.choice(len(free), 4, replace=False)]:
        origin = grid.cell_to_world(rc[None])[0] + rng.uniform(-0.02, 0.02, 2)
        angles = rng.uniform(-np.pi, np.pi, 60)
        check_rays(grid, origin, angles, 8.0, False)
        check_rays(grid, origin, angles[:20], 8.0, True)


@given(grid=occupancy_grids(max_side=25), data=st.data())
def test_cast_rays_hypothesis(grid, data):
    h, w = grid.shape
    res = grid.resolution
    # origins anywhere over the grid and a little off it
    uv = np.array([
        data.draw(st.floats(-2.0, w + 2.0)) * res,
        data.draw(st.floats(-2.0, h + 2.0)) * res,
    ])
    ox, oy, yaw = grid.origin
    c, s = math.cos(yaw), math.sin(yaw)
    origin = np.array([ox + c * uv[0] - s * uv[1], oy + s * uv[0] + c * uv[1]])
    angles = np.array(data.draw(st.lists(st.floats(-np.pi, np.pi), min_size=1, max_size=6)))
    max_range = data.draw(st.floats(0.1, 1.5)) * max(h, w) * res
    check_rays(grid, origin, angles, max_range, data.draw(st.booleans()))


def test_known_answers_and_rotation():
    data = np.zeros((10, 10), np.int8)
    data[:, 8] = 1
    g = OccupancyGrid(data=data, resolution=0.1)
    assert cast_rays(g, [0.15, 0.55], [0.0], 5.0)[0] == pytest.approx(0.65)
    assert cast_rays(g, [0.15, 0.05], [math.atan2(1, 1)], 5.0)[0] == pytest.approx(0.65 * math.sqrt(2))
    assert cast_rays(g, [0.85, 0.55], [0.0], 5.0)[0] == 0.0  # starts in the wall
    assert cast_rays(g, [0.15, 0.55], [np.pi], 5.0)[0] == 5.0  # leaves the grid: no return
    assert cast_rays(g, [0.15, 0.55], [np.pi], 5.0, stop_at_unknown=True)[0] == pytest.approx(0.15)
    assert cast_rays(g, [-1.0, 0.55], [0.0], 5.0)[0] == pytest.approx(1.8)  # enters from outside
    # the same map rotated by 90 degrees about its corner: the wall is now ahead along +y
    rot = OccupancyGrid(data=data, resolution=0.1, origin=(0.0, 0.0, np.pi / 2))
    assert cast_rays(rot, [-0.55, 0.15], [np.pi / 2], 5.0)[0] == pytest.approx(0.65)


def test_jitted_and_python_kernels_agree():
    rng = np.random.default_rng(3)
    data = rng.choice(np.array([-1, 0, 1], np.int8), size=(30, 40), p=[0.1, 0.8, 0.1])
    for _ in range(200):
        u0, v0 = rng.uniform(-0.2, 2.2), rng.uniform(-0.2, 1.7)
        a = rng.uniform(-np.pi, np.pi)
        args = (data, u0, v0, math.cos(a), math.sin(a), 0.05, 3.0, bool(rng.integers(2)))
        assert K.ray_range(*args) == pytest.approx(K.ray_range.py_func(*args), abs=1e-12)
        u1, v1 = rng.uniform(0, 2), rng.uniform(0, 1.5)
        rects = np.array([[u1, v1, 0.1, 0.05, 1.0, 0.0]])
        for lo, hi in ((0, 0), (0, 1)):
            sargs = (data, u0, v0, u1, v1, 0.05, bool(rng.integers(2)), rects, lo, hi)
            assert K.segment_clear(*sargs) == K.segment_clear.py_func(*sargs)
    angles = rng.uniform(-np.pi, np.pi, 50)
    ranges = rng.uniform(0.0, 2.0, 50)
    outs = []
    for fn in (K.integrate_scan, K.integrate_scan.py_func):
        lo = np.zeros((30, 40), np.float32)
        mark = np.zeros((30, 40), np.int8)
        n = fn(lo, mark, 1.0, 0.7, angles, ranges, 0.05, 1.5, -0.4, 0.85, -2.0, 3.5)
        assert not mark.any()
        outs.append((n, lo))
    assert outs[0][0] == outs[1][0]
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
    out = np.empty(50)
    assert K.cast_rays.py_func(data, 1.0, 0.7, angles, 0.05, 3.0, False, out) == 50
    np.testing.assert_allclose(out, cast_rays(OccupancyGrid(data=data, resolution=0.05), [1.0, 0.7], angles, 3.0))


def brute_los(grid, a, b, block_unknown, step):
    n = max(2, int(np.linalg.norm(b - a) / step) + 2)
    t = np.linspace(0.0, 1.0, n)
    return not blocked_at(grid, a + t[:, None] * (b - a), block_unknown).any()


@pytest.mark.parametrize("name", MAPS[:2])
def test_line_of_sight_on_real_maps(shared_data, name):
    grid = load_image_map(shared_data / "ipa_room_maps" / name, 0.05)
    rng = np.random.default_rng(1)
    free = np.argwhere(grid.free_mask())
    a = grid.cell_to_world(free[rng.choice(len(free), 400)]) + rng.uniform(-0.02, 0.02, (400, 2))
    b = a + rng.uniform(-4.0, 4.0, (400, 2))
    for block_unknown in (False, True):
        fast = lines_of_sight(grid, a, b, block_unknown=block_unknown)
        slow = np.array([brute_los(grid, p, q, block_unknown, grid.resolution / 25) for p, q in zip(a, b)])
        assert not np.any(fast & ~slow)  # never sees through a cell the sampled segment hits
        assert np.mean(fast == slow) >= 0.99  # disagreements only at clipped corners
        assert 0.05 < fast.mean() < 0.95  # both outcomes occur


@given(grid=occupancy_grids(max_side=25), data=st.data())
def test_line_of_sight_hypothesis(grid, data):
    h, w = grid.shape
    res = grid.resolution
    ox, oy, yaw = grid.origin
    c, s = math.cos(yaw), math.sin(yaw)

    def point():
        u = data.draw(st.floats(-1.0, w + 1.0)) * res
        v = data.draw(st.floats(-1.0, h + 1.0)) * res
        return (u, v), np.array([ox + c * u - s * v, oy + s * u + c * v])

    (ua, va), a = point()
    (ub, vb), b = point()
    # A segment that runs along the grid's edge (to within rounding) is in or out of the
    # grid by the last bit of the rotation (the sampled oracle rotates its points back).
    tol = 1e-9 * res

    def along(p, q, edge):
        return abs(p - edge) <= tol and abs(q - edge) <= tol

    assume(not any(along(ua, ub, e) for e in (0.0, w * res)))
    assume(not any(along(va, vb, e) for e in (0.0, h * res)))
    for block_unknown in (False, True):
        fast = line_of_sight(grid, a, b, block_unknown=block_unknown)
        if fast:  # a clear segment has no blocking sample anywhere along it
            assert brute_los(grid, a, b, block_unknown, res / 50)
    # the segment to itself: clear exactly when its own cell does not block
    assert line_of_sight(grid, a, a, block_unknown=True) == (not blocked_at(grid, a[None], True)[0])


def test_line_of_sight_walls_and_see_through():
    data = np.zeros((20, 20), np.int8)
    data[:, 10] = 1  # a wall
    data[4:7, 14:17] = 1  # a table behind it
    g = OccupancyGrid(data=data, resolution=0.1)
    assert not line_of_sight(g, [0.5, 0.5], [1.55, 0.55])
    # the table's own footprint does not hide its centre, from its side of the wall
    table = [1.55, 0.55, 0.15, 0.15, 0.0]
    assert line_of_sight(g, [1.95, 1.5], [1.55, 0.55], see_through=table)
    assert not line_of_sight(g, [1.95, 1.5], [1.55, 0.55])
    # ... but the wall still does, from the other side
    assert not line_of_sight(g, [0.5, 0.55], [1.55, 0.55], see_through=table)
    # unknown cells block only on request
    data2 = data.copy()
    data2[15, :10] = -1
    g2 = g.with_data(data2)
    assert line_of_sight(g2, [0.5, 1.0], [0.5, 1.9])
    assert not line_of_sight(g2, [0.5, 1.0], [0.5, 1.9], block_unknown=True)
    per = lines_of_sight(g, [1.95, 1.5], [[1.55, 0.55], [1.55, 0.55]], see_through=[np.array([table]), np.zeros((0, 5))])
    assert per.tolist() == [True, False]


@given(grid=occupancy_grids(max_side=25), data=st.data())
def test_lines_of_sight_from_equals_lines_of_sight(grid, data):
    # The simulator's path (see-through rectangles converted to the grid frame once) gives
    # what the public function gives, bit for bit.
    h, w = grid.shape
    res = grid.resolution
    ox, oy = grid.origin[0], grid.origin[1]
    xy = st.tuples(st.floats(ox - res, ox + (w + 1) * res), st.floats(oy - res, oy + (h + 1) * res))
    a = np.array(data.draw(xy))
    b = np.array(data.draw(st.lists(xy, min_size=1, max_size=6))).reshape(-1, 2)
    rect = st.tuples(st.floats(ox, ox + w * res), st.floats(oy, oy + h * res),
                     st.floats(0.0, 0.5), st.floats(0.0, 0.5), st.floats(-3.2, 3.2))
    see = [np.array(data.draw(st.lists(rect, max_size=2)), dtype=np.float64).reshape(-1, 5) for _ in b]
    for block_unknown in (False, True):
        want = lines_of_sight(grid, a, b, block_unknown=block_unknown, see_through=see)
        got = lines_of_sight_from(grid, a, b, [_rects_uv(grid, r) for r in see], block_unknown=block_unknown)
        assert got.tolist() == want.tolist()
    with pytest.raises(ValueError, match="rects_uv must hold one array per segment"):
        lines_of_sight_from(grid, a, np.zeros((2, 2)) + a, [])
    with pytest.raises(ValueError, match="a_xy must be one point"):
        lines_of_sight_from(grid, np.stack([a, a]), b, [_rects_uv(grid, r) for r in see])


def test_integrate_scan_marks_free_and_hit_cells():
    data = np.zeros((10, 10), np.int8)
    g = OccupancyGrid(data=data, resolution=0.1)
    lo = np.zeros((10, 10), np.float32)
    # two beams crossing the same cells: each cell is updated once, the hit cell occupied
    n = integrate_scan(lo, g, [0.05, 0.05], [0.0, 1e-4], [0.73, 0.73], 2.0)
    assert n == 8
    assert lo[0, 7] == pytest.approx(0.85) and np.allclose(lo[0, :7], -0.4)
    for _ in range(20):
        integrate_scan(lo, g, [0.05, 0.05], [0.0], [0.73], 2.0)
    assert lo.max() == pytest.approx(3.5) and lo.min() == pytest.approx(-2.0)  # clamped
    with pytest.raises(ValueError, match="ranges must have shape"):
        integrate_scan(lo, g, [0.05, 0.05], [0.0, 1.0], [0.73], 2.0)
    with pytest.raises(TypeError, match="float32"):
        integrate_scan(lo.astype(np.float64), g, [0.05, 0.05], [0.0], [0.73], 2.0)


def test_errors_name_the_argument():
    g = OccupancyGrid(data=np.zeros((3, 3), np.int8), resolution=0.1)
    with pytest.raises(ValueError, match="max_range must be > 0"):
        cast_rays(g, [0.1, 0.1], [0.0], -1.0)
    with pytest.raises(ValueError, match="origin_xy must have shape"):
        cast_rays(g, [0.1, 0.1, 0.0], [0.0], 1.0)
    with pytest.raises(TypeError, match="grid must be an OccupancyGrid"):
        cast_rays(np.zeros((3, 3)), [0.1, 0.1], [0.0], 1.0)
    with pytest.raises(ValueError, match="see_through"):
        lines_of_sight(g, [0.1, 0.1], [0.2, 0.2], see_through=[1.0, 2.0])


def test_boundary_cases_found_by_hypothesis():
    """Measure-zero cases pinned: a segment touching the grid only at its end or at a
    corner it grazes is blocked by that cell (the closed segment); a ray at a denormal
    angle along a cell row behaves as the axis-parallel ray its points round to."""
    wall = OccupancyGrid(data=np.ones((1, 1), np.int8), resolution=0.1)
    assert not line_of_sight(wall, [0.0, -0.01], [0.0, 0.0])  # ends on the cell's corner
    assert not line_of_sight(wall, [-0.1, 0.1], [0.1, -0.1])  # grazes the lower-left corner
    assert line_of_sight(wall, [-0.1, 0.1], [0.1, -0.1 - 1e-6]) == line_of_sight(
        wall, [-0.1, 0.1 - 1e-3], [0.1, -0.1 - 1e-3]
    )  # a miss stays a miss
    assert line_of_sight(wall, [0.0, -0.05], [0.0, -0.01])  # off the grid, never touching it
    strip = OccupancyGrid(data=np.array([[-1, 1]], np.int8), resolution=0.01, origin=(0.0, 1.0, 0.0))
    r_tiny = cast_rays(strip, [0.0, 1.0], [-3.831584973109584e-155], 0.02)[0]
    assert r_tiny == cast_rays(strip, [0.0, 1.0], [0.0], 0.02)[0] == pytest.approx(0.01)
    far = OccupancyGrid(data=np.array([[-1, 1]], np.int8), resolution=0.01, origin=(128.0, 0.0, 0.0))
    assert cast_rays(far, [128.0, 0.0], [0.0], 0.02)[0] == pytest.approx(0.01)


def test_a_segment_grazing_the_grid_edge_sees_its_end_cell():
    """Found by the property above: a segment that starts a hair below the grid and ends on
    its edge, inside an occupied cell. Its direction snaps to the axis, which used to move
    the end off the grid and report the segment clear."""
    grid = OccupancyGrid(data=np.array([[1, 1]], np.int8), resolution=0.01)
    a, b = np.array([0.0, -3.878271707406045e-18]), np.array([0.01, 0.0])
    assert blocked_at(grid, b[None], False)[0]
    for block_unknown in (False, True):
        assert not line_of_sight(grid, a, b, block_unknown=block_unknown)
        assert not brute_los(grid, a, b, block_unknown, grid.resolution / 50)
    free = OccupancyGrid(data=np.zeros((1, 2), np.int8), resolution=0.01)
    assert line_of_sight(free, a, b)  # and clear when that cell is free


def test_a_ray_a_hair_off_an_axis_runs_along_it():
    """Found by the property above: directions within 1e-12 of an axis are the axis, so a
    ray from the grid's corner 1e-76 rad below +x walks row 0 and hits its wall."""
    grid = OccupancyGrid(data=np.array([[-1, 1]], np.int8), resolution=0.01)
    assert cast_rays(grid, [0.0, 0.0], [-2.6925070931470527e-76], 1.0)[0] == pytest.approx(0.01)
    assert cast_rays(grid, [0.0, 0.0], [0.0], 1.0)[0] == pytest.approx(0.01)
