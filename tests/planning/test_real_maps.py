"""LRTDP / RTDP / VI on real maps (ipa_room_maps) at a coarse planning resolution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from semsearch.planning import GridMDP, planning_grid, solve

from .reference import exact_values_sparse, sparse_model


def _largest_component(free):
    lab, _ = ndimage.label(free, structure=np.ones((3, 3)))
    counts = np.bincount(lab.ravel())
    counts[0] = 0
    return lab == np.argmax(counts)


def _load(shared_data, name, robot_radius, factor):
    from semsearch.mapping import load_image_map

    path = shared_data / "ipa_room_maps" / name
    if not path.exists():
        pytest.skip(f"{path} not found")
    occ = load_image_map(path, 0.05)
    coarse, free = planning_grid(occ, robot_radius, factor)
    return coarse, _largest_component(free)


@pytest.mark.parametrize("name", ["Freiburg52_scan.png", "lab_a_scan.png"])
def test_real_map_against_exact_vi(shared_data, name):
    coarse, free = _load(shared_data, name, 0.2, 8)  # 0.4 m planning cells
    rr, cc = np.nonzero(free)
    start = (int(rr[0]), int(cc[0]))
    # the farthest cell is a far target, a cell about 6 cells away a near one
    far = int(np.argmax((rr - rr[0]) ** 2 + (cc - cc[0]) ** 2))
    reward = np.zeros(free.shape)
    terminal = np.zeros(free.shape, bool)
    reward[rr[far], cc[far]] = 1.0
    terminal[rr[far], cc[far]] = True
    near = int(np.argmin(np.abs((rr - rr[0]) ** 2 + (cc - cc[0]) ** 2 - 36)))
    reward[rr[near], cc[near]] = 0.2
    terminal[rr[near], cc[near]] = True
    mdp = GridMDP.from_grid(free, reward, terminal, 0.2, grid=coarse)
    mats = sparse_model(free, 0.2)
    vstar = exact_values_sparse(mats, mdp.reward, np.asarray(mdp.terminal), 0.9)
    s0 = mdp.state_of(start)
    for method in ("lrtdp", "vi", "auto"):
        sol = solve(mdp, start, gamma=0.9, method=method, tol=1e-5, rng=0)
        assert sol.converged
        assert abs(sol.values[s0] - vstar[s0]) <= 1e-5 * vstar[s0]
        path = sol.path(start, 500)
        assert free[path[:, 0], path[:, 1]].all()
        assert terminal[path[-1, 0], path[-1, 1]]
