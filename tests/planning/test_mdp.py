"""The grid MDP: transition tensor against a plain-Python builder, and its properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from semsearch.planning import (
    ACTION_NAMES,
    ACTIONS,
    GridMDP,
    _kernels,
    coarsen_mask,
    coarsen_values,
    inflate,
    planning_grid,
)

from .reference import MOVES, dense_model, move

free_grids = hnp.arrays(np.bool_, st.tuples(st.integers(1, 9), st.integers(1, 9)),
                        elements=st.sampled_from([True, True, False]))


def _mdp(free, slip=0.2):
    free = np.asarray(free, bool)
    return GridMDP.from_grid(free, np.zeros(free.shape), np.zeros(free.shape, bool), slip)


def test_actions_order():
    assert ACTION_NAMES == ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
    assert ACTIONS.tolist() == [list(m) for m in MOVES]
    assert not ACTIONS.flags.writeable


@given(free_grids, st.sampled_from([0.0, 0.2, 0.5, 1.0]))
def test_tensor_matches_python_builder(free, slip):
    if not free.any():
        free[0, 0] = True
    mdp = _mdp(free, slip)
    P, cells = dense_model(free, slip)
    assert mdp.cells.tolist() == [list(c) for c in cells]
    n = mdp.n_states
    mine = np.zeros((8, n, n))
    for k in range(3):
        np.add.at(mine, (np.arange(8)[None, :].repeat(n, 0), np.arange(n)[:, None].repeat(8, 1),
                         mdp.next_state[:, :, k]), mdp.prob[:, :, k])
    np.testing.assert_allclose(mine, P, atol=1e-15)
    # properties: probabilities sum to one, every successor is a free cell
    np.testing.assert_allclose(mdp.prob.sum(-1), 1.0)
    succ = mdp.cells[mdp.next_state.reshape(-1)]
    assert free[succ[:, 0], succ[:, 1]].all()
    assert mdp.structured


@given(free_grids)
def test_no_corner_cutting_and_moves_are_neighbours(free):
    if not free.any():
        free[0, 0] = True
    mdp = _mdp(free)
    for s in range(mdp.n_states):
        r, c = mdp.cells[s]
        for a in range(8):
            r2, c2 = mdp.cells[mdp.next_state[s, a, 0]]
            dr, dc = ACTIONS[a]
            if (r2, c2) != (r, c):
                assert (r2 - r, c2 - c) == (dr, dc)
                if dr and dc:
                    assert free[r + dr, c] and free[r, c + dc]
            else:
                assert move(free, r, c, a) == (r, c)


def test_corner_cut_blocked_example():
    free = np.array([[1, 0], [1, 1]], bool)  # (0, 1) occupied
    mdp = _mdp(free)
    s = mdp.state_of((0, 0))
    assert mdp.next_state[s, 1, 0] == s  # NE to (1, 1) passes the occupied (0, 1): stays
    assert mdp.cells[mdp.next_state[s, 0, 0]].tolist() == [1, 0]  # N is fine


def test_boxed_in_robot_only_stays():
    free = np.zeros((5, 5), bool)
    free[2, 2] = True
    free[0, 0] = True
    mdp = _mdp(free)
    s = mdp.state_of((2, 2))
    assert (mdp.next_state[s] == s).all()


def test_one_by_one_grid():
    mdp = GridMDP.from_grid(np.ones((1, 1), bool), np.ones((1, 1)), np.zeros((1, 1), bool))
    assert mdp.n_states == 1 and (mdp.next_state == 0).all()


def test_unstructured_detection():
    mdp = _mdp(np.ones((3, 4), bool))
    ns = np.array(mdp.next_state)[:, :, [0, 2, 1]]  # same model, outcomes swapped
    other = GridMDP(next_state=ns, prob=mdp.prob, reward=mdp.reward, terminal=mdp.terminal,
                    cells=mdp.cells, shape=mdp.shape)
    assert mdp.structured and not other.structured
    pr = np.array(mdp.prob)
    pr[0, 0] = [0.5, 0.25, 0.25]
    assert not GridMDP(next_state=mdp.next_state, prob=pr, reward=mdp.reward,
                       terminal=mdp.terminal, cells=mdp.cells, shape=mdp.shape).structured


def test_arrays_are_read_only_views_and_caller_untouched():
    free = np.ones((2, 2), bool)
    reward = np.zeros((2, 2))
    mdp = GridMDP.from_grid(free, reward, np.zeros((2, 2), bool))
    for arr in (mdp.next_state, mdp.prob, mdp.reward, mdp.terminal, mdp.cells, mdp.index):
        assert not arr.flags.writeable
    assert reward.flags.writeable


def test_validation_errors():
    z = np.zeros((2, 2))
    f = np.zeros((2, 2), bool)
    with pytest.raises(ValueError, match="at least one free cell"):
        GridMDP.from_grid(f, z, f)
    with pytest.raises(TypeError, match="free must be a bool array"):
        GridMDP.from_grid(z, z, f)
    with pytest.raises(ValueError, match="reward must have shape"):
        GridMDP.from_grid(~f, np.zeros(3), f)
    with pytest.raises(ValueError, match="slip must lie in"):
        GridMDP.from_grid(~f, z, f, slip=1.5)
    mdp = _mdp(~f)
    bad = np.array(mdp.prob)
    bad[1, 2, 0] += 0.1
    with pytest.raises(ValueError, match="state 1, action 2"):
        GridMDP(next_state=mdp.next_state, prob=bad, reward=mdp.reward, terminal=mdp.terminal,
                cells=mdp.cells, shape=mdp.shape)
    ns = np.array(mdp.next_state)
    ns[0, 0, 0] = 7
    with pytest.raises(ValueError, match=r"next_state must lie in \[0, 4\)"):
        GridMDP(next_state=ns, prob=mdp.prob, reward=mdp.reward, terminal=mdp.terminal,
                cells=mdp.cells, shape=mdp.shape)


def test_memory_limit_is_a_clear_error():
    free = np.ones((100, 100), bool)
    with pytest.raises(MemoryError, match="10000 states"):
        GridMDP.from_grid(free, np.zeros(free.shape), np.zeros(free.shape, bool),
                          max_bytes=1_000_000)


def test_state_of_and_snap():
    free = np.zeros((3, 3), bool)
    free[0, 0] = free[2, 2] = True
    mdp = _mdp(free)
    with pytest.raises(ValueError, match=r"free cell.*\(1, 2\)"):
        mdp.state_of((1, 2))
    with pytest.raises(ValueError, match="inside the grid"):
        mdp.state_of((5, 0))
    assert mdp.cells[mdp.state_of((1, 2), snap=True)].tolist() == [2, 2]
    assert mdp.cells[mdp.state_of((-4, 0), snap=True)].tolist() == [0, 0]


@given(hnp.arrays(np.int8, st.tuples(st.integers(1, 12), st.integers(1, 12)),
                  elements=st.sampled_from([-1, 0, 0, 0, 1])),
       st.sampled_from([0.0, 1.0, 1.5, 2.3]))
def test_inflate_against_brute_force(grid, radius):
    out = inflate(grid, radius)
    obst = np.argwhere(grid != 0)
    for (r, c), v in np.ndenumerate(out):
        if grid[r, c] != 0:
            assert not v
            continue
        d = np.sqrt(((obst - [r, c]) ** 2).sum(1)).min() if obst.size else np.inf
        assert v == (d > radius)
    assert (inflate(grid, radius, unknown_is_free=True) >= out).all()


def test_inflate_errors():
    with pytest.raises(ValueError, match="radius_cells"):
        inflate(np.ones((2, 2), bool), -1.0)


def test_coarsen():
    m = np.ones((5, 4), bool)
    m[4, 0] = False
    assert coarsen_mask(m, 2).tolist() == [[True, True], [True, True], [False, False]]
    assert coarsen_mask(~m, 2, rule="any").tolist() == [[False, False], [False, False],
                                                        [True, False]]
    v = np.arange(16.0).reshape(4, 4)
    assert coarsen_values(v, 2).tolist() == [[5.0, 7.0], [13.0, 15.0]]
    assert coarsen_values(v, 2, how="sum")[0, 0] == 0 + 1 + 4 + 5
    with pytest.raises(ValueError, match="factor must be an int >= 1"):
        coarsen_mask(m, 0)


def test_planning_grid_transforms():
    from semsearch.mapping import OccupancyGrid

    data = np.zeros((40, 60), np.int8)
    data[:, 30] = 1
    occ = OccupancyGrid(data=data, resolution=0.05, origin=(1.0, -2.0, 0.0))
    coarse, free = planning_grid(occ, robot_radius=0.2)
    assert coarse.resolution == pytest.approx(0.2) and free.shape == (10, 15)
    # a planning cell's centre lies in the fine cells it covers
    for rc in ([0, 0], [3, 4], [9, 14]):
        xy = coarse.cell_to_world([rc])
        fine = occ.world_to_cell(xy)[0]
        assert (fine // 4).tolist() == rc
    # the wall at fine column 30 (coarse 7) and the inflated band are not free
    assert not free[:, 7].any() and free[:, 0].all()
    mdp = GridMDP.from_grid(free, np.zeros(free.shape), np.zeros(free.shape, bool), grid=coarse)
    s = mdp.state_of_world([1.05, -1.95])
    assert mdp.cells[s].tolist() == [0, 0]


def test_build_kernel_py_func_matches_jit():
    free = np.array([[1, 1, 0], [1, 1, 1], [0, 1, 1]], bool)
    rr, cc = np.nonzero(free)
    index = np.full(free.shape, -1, np.int32)
    index[rr, cc] = np.arange(rr.size)
    outs = []
    for fn in (_kernels.build_transitions, getattr(_kernels.build_transitions, "py_func", None)):
        if fn is None:
            continue
        ns = np.empty((rr.size, 8, 3), np.int32)
        pr = np.empty((rr.size, 8, 3))
        nb = fn(free, index, rr.astype(np.intp), cc.astype(np.intp), np.array(ACTIONS[:, 0]),
                np.array(ACTIONS[:, 1]), 0.2, ns, pr)
        outs.append((nb, ns, pr))
    for nb, ns, pr in outs[1:]:
        assert nb == outs[0][0]
        np.testing.assert_array_equal(ns, outs[0][1])
        np.testing.assert_array_equal(pr, outs[0][2])


def _corridor_connected(offset):
    """A 0.7 m corridor between two rooms, robot radius + clearance 0.23 m: 4-5 free fine
    cells of configuration space across it. Whether each rule keeps the rooms connected;
    every free "center" planning cell's centre keeps the robot clear of every obstacle
    (brute-force distance to all occupied cells)."""
    from scipy import ndimage
    from scipy.spatial import cKDTree

    from semsearch.mapping import OccupancyGrid

    data = np.ones((60, 80), np.int8)
    data[5:55, 5:30] = 0  # room A
    data[5:55, 50:75] = 0  # room B
    r0 = 20 + offset
    data[r0 : r0 + 14, 30:50] = 0  # the corridor, 14 cells = 0.7 m wide
    occ = OccupancyGrid(data=data, resolution=0.05)
    connected = {}
    for rule in ("all", "center"):
        coarse, free = planning_grid(occ, robot_radius=0.23, factor=4, rule=rule)
        lab, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
        a, b = coarse.world_to_cell([[0.9, 1.5], [3.1, 1.5]])
        connected[rule] = bool(lab[a[0], a[1]] > 0 and lab[a[0], a[1]] == lab[b[0], b[1]])
        if rule == "center":
            # A planning cell's centre is a corner of its centre fine cell: half a fine
            # cell's diagonal from where the configuration space guarantees the clearance.
            obstacles = occ.cell_to_world(np.argwhere(data != 0))
            dist, _ = cKDTree(obstacles).query(coarse.cell_to_world(np.argwhere(free)))
            assert dist.min() >= 0.23 - 0.5 * np.hypot(0.05, 0.05) - 1e-9
    return connected


@pytest.mark.parametrize("offset", range(4))
def test_center_rule_keeps_a_narrow_corridor_at_every_alignment(offset):
    """With "center" the rooms stay connected at every alignment of the corridor to the
    planning blocks (4 consecutive fine cells hold every index modulo 4)."""
    assert _corridor_connected(offset)["center"]


def test_the_all_rule_loses_the_corridor_at_some_alignment():
    """What the "center" rule is for: with "all" a 4 x 4 block fits only at some alignments."""
    assert not all(_corridor_connected(k)["all"] for k in range(4))
