"""Reward images: the position kernel, the correlation, and the two rewards of the paper.

Truths: exact Gaussian cell masses from erf differences (axis-aligned covariances) and a
Monte Carlo estimate (correlated ones) for the kernel; a Python loop over cells for the
correlation; sum_j P_j |e_j|^2 for the frontier reward's mass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.special import erf

from semsearch.mapping.frontiers import FrontierEdge
from semsearch.planning.rewards import (
    DEFAULT_N_SIGMA,
    expected_reward,
    frontier_reward,
    frontier_weights,
    gaussian_reward,
    position_kernel,
    uniform_frontier_reward,
    visibility_reward,
)
from tests.strategies import covariances


def edge(cells, room_id=0) -> FrontierEdge:
    c = np.asarray(cells)
    return FrontierEdge(cells=c, centroid=c.mean(axis=0), centroid_xy=np.zeros(2), room_id=room_id)


def direct_reward(weights: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """R(s') = sum over cells c of P(x = c | s') w(c), P(x = c | s') = K[c - s' + centre]."""
    h, w = weights.shape
    kh, kw = kernel.shape[0] // 2, kernel.shape[1] // 2
    out = np.zeros((h, w))
    for r in range(h):
        for c in range(w):
            total = 0.0
            for dr in range(-kh, kh + 1):
                for dc in range(-kw, kw + 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < h and 0 <= cc < w:
                        total += kernel[kh + dr, kw + dc] * weights[rr, cc]
            out[r, c] = total
    return out


def exact_axis_masses(sigma: float, res: float, half: int) -> np.ndarray:
    edges = (np.arange(-half, half + 2) - 0.5) * res
    cdf = 0.5 * (1.0 + erf(edges / (sigma * math.sqrt(2.0))))
    return np.diff(cdf)


# --------------------------------------------------------------------------- position kernel


@pytest.mark.parametrize(("sx", "sy", "res"), [(0.05, 0.05, 0.05), (0.1, 0.03, 0.05), (0.02, 0.3, 0.1)])
def test_kernel_matches_exact_cell_masses_for_axis_aligned_covariance(sx, sy, res):
    k = position_kernel(np.diag([sx**2, sy**2]), res)
    hr, hc = k.shape[0] // 2, k.shape[1] // 2
    assert hr == max(0, math.ceil(DEFAULT_N_SIGMA * sy / res - 0.5))
    assert hc == max(0, math.ceil(DEFAULT_N_SIGMA * sx / res - 0.5))
    exact = np.outer(exact_axis_masses(sy, res, hr), exact_axis_masses(sx, res, hc))
    assert exact.sum() >= math.erf(3 / math.sqrt(2)) ** 2 - 1e-12  # truncation keeps >= 99.46 %
    np.testing.assert_allclose(k, exact / exact.sum(), atol=2e-3 * k.max())


def test_kernel_matches_monte_carlo_for_a_correlated_covariance():
    cov = np.array([[0.012, 0.007], [0.007, 0.009]])
    res = 0.05
    k = position_kernel(cov, res)
    hr, hc = k.shape[0] // 2, k.shape[1] // 2
    rng = np.random.default_rng(0)
    xy = rng.multivariate_normal([0.0, 0.0], cov, size=400_000)
    col = np.floor(xy[:, 0] / res + 0.5).astype(int) + hc
    row = np.floor(xy[:, 1] / res + 0.5).astype(int) + hr
    inside = (row >= 0) & (row < k.shape[0]) & (col >= 0) & (col < k.shape[1])
    assert inside.mean() > 0.994
    mc = np.zeros(k.shape)
    np.add.at(mc, (row[inside], col[inside]), 1.0)
    mc /= mc.sum()
    sd = np.sqrt(k * (1 - k) / inside.sum())
    assert (np.abs(k - mc) <= 5 * sd + 1e-4 * k.max()).all()
    # x and y are positively correlated: the upper-right quadrant holds more than the upper-left.
    assert k[hr + 2, hc + 2] > k[hr + 2, hc - 2]


@given(cov=covariances(2, min_std=1e-4, max_std=0.3), res=st.sampled_from([0.02, 0.05, 0.1]))
def test_kernel_properties(cov, res):
    k = position_kernel(cov, res)
    assert k.dtype == np.float64 and k.ndim == 2
    assert k.shape[0] % 2 == 1 and k.shape[1] % 2 == 1
    assert (k >= 0).all() and math.isclose(k.sum(), 1.0, rel_tol=1e-12)
    np.testing.assert_allclose(k, k[::-1, ::-1], rtol=0, atol=1e-15)  # centrally symmetric
    # Marginal variances of the discretised Gaussian: at most the true ones plus the
    # discretisation's res^2 / 12 (Sheppard), and close to them when sigma >> res.
    hr, hc = k.shape[0] // 2, k.shape[1] // 2
    rows = (np.arange(-hr, hr + 1) * res) ** 2 @ k.sum(axis=1)
    cols = (np.arange(-hc, hc + 1) * res) ** 2 @ k.sum(axis=0)
    for var_k, var in ((rows, cov[1, 1]), (cols, cov[0, 0])):
        assert var_k <= 1.01 * (var + res**2 / 12 + (res / 9) ** 2) + 1e-12
        if var >= (2 * res) ** 2:  # a truncated normal at 3 sigma keeps 97 % of the variance
            assert var_k >= 0.95 * var


def test_singular_and_zero_covariances():
    np.testing.assert_array_equal(position_kernel(np.zeros((2, 2)), 0.05), [[1.0]])
    np.testing.assert_array_equal(position_kernel(np.eye(2) * 1e-8, 0.05), [[1.0]])
    line = position_kernel([[0.01, 0.0], [0.0, 0.0]], 0.05)  # all the uncertainty along x
    assert line.shape == (1, 13)
    assert math.isclose(line.sum(), 1.0)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        (([[1.0, 0.5], [0.0, 1.0]], 0.05), {}, "cov_xy must be symmetric"),
        (([[-1.0, 0.0], [0.0, 1.0]], 0.05), {}, "cov_xy must be positive semi-definite"),
        ((np.eye(3), 0.05), {}, "cov_xy must have shape"),
        ((np.eye(2), 0.0), {}, "resolution must be > 0"),
        ((np.eye(2), 0.05), {"n_sigma": 0.0}, "n_sigma must be > 0"),
    ],
)
def test_kernel_bad_arguments(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        position_kernel(*args, **kwargs)


# --------------------------------------------------------------------------- correlation


@pytest.mark.parametrize("separable", [True, False])
def test_expected_reward_matches_a_direct_per_cell_sum(separable):
    rng = np.random.default_rng(1 + separable)
    w = rng.random((9, 11)) * (rng.random((9, 11)) < 0.4)
    if separable:
        kernel = np.outer(rng.random(3), rng.random(5))
    else:
        kernel = rng.random((5, 3))  # asymmetric, rank 3: checks the orientation
    kernel /= kernel.sum()
    np.testing.assert_allclose(expected_reward(w, kernel), direct_reward(w, kernel), rtol=1e-10, atol=1e-14)


def test_reward_orientation_with_a_shifted_kernel():
    w = np.zeros((5, 5))
    w[2, 3] = 1.0  # the target cell
    north = np.zeros((3, 3))
    north[2, 1] = 1.0  # the robot is certainly one row (+y) above its mean's cell
    r = expected_reward(w, north)
    assert r[1, 3] == 1.0 and r.sum() == 1.0  # a mean one row below the target hits it


def test_fft_path_is_non_negative_and_exactly_zero_far_away():
    rng = np.random.default_rng(4)
    w = np.zeros((120, 150))
    w[40:60, 50:70] = rng.random((20, 20))
    kernel = position_kernel([[0.02, 0.012], [0.012, 0.015]], 0.05)  # correlated: FFT path
    r = expected_reward(w, kernel)
    assert (r >= 0).all()
    kh, kw = kernel.shape[0] // 2, kernel.shape[1] // 2
    far = np.ones(w.shape, bool)
    far[40 - kh : 60 + kh, 50 - kw : 70 + kw] = False
    assert (r[far] == 0.0).all()
    np.testing.assert_allclose(r, direct_reward_fast(w, kernel), rtol=1e-9, atol=1e-12)


def direct_reward_fast(w: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """The same per-cell sum, vectorised over cells (loop over kernel offsets)."""
    h, ww = w.shape
    kh, kw = kernel.shape[0] // 2, kernel.shape[1] // 2
    pad = np.zeros((h + 2 * kh, ww + 2 * kw))
    pad[kh : kh + h, kw : kw + ww] = w
    out = np.zeros((h, ww))
    for dr in range(-kh, kh + 1):
        for dc in range(-kw, kw + 1):
            out += kernel[kh + dr, kw + dc] * pad[kh + dr : kh + dr + h, kw + dc : kw + dc + ww]
    return out


def test_expected_reward_bad_arguments():
    with pytest.raises(ValueError, match="kernel must be a 2-D array with odd sides"):
        expected_reward(np.zeros((3, 3)), np.ones((2, 2)) / 4)
    with pytest.raises(ValueError, match="kernel must be >= 0"):
        expected_reward(np.zeros((3, 3)), [[-1.0]])
    with pytest.raises(ValueError, match="weights must be >= 0"):
        expected_reward(-np.ones((3, 3)), [[1.0]])
    with pytest.raises(ValueError, match="weights must be an"):
        expected_reward(np.ones(3), [[1.0]])


# --------------------------------------------------------------------------- the two rewards


def test_frontier_reward_conserves_mass_and_matches_the_definition():
    shape = (60, 70)
    edges = [edge([[20, c] for c in range(20, 38)], room_id=1),
             edge([[r, 45] for r in range(25, 40)], room_id=2),
             edge([[40, 20], [41, 21], [42, 22]], room_id=1)]
    probs = {1: 0.8, 2: 0.25}
    cov = np.array([[0.01, 0.004], [0.004, 0.006]])
    kernel = position_kernel(cov, 0.05)
    r = frontier_reward(edges, probs, kernel, shape=shape)
    expected_mass = sum(probs[e.room_id] * e.size**2 for e in edges)
    assert (r >= 0).all()
    assert math.isclose(r.sum(), expected_mass, rel_tol=1e-9)
    # The definition, cell by cell: R(s') = sum_j P(x in e_j | s') P_j |e_j|.
    kh, kw = kernel.shape[0] // 2, kernel.shape[1] // 2
    for s in [(20, 25), (22, 30), (30, 45), (41, 21), (5, 5)]:
        total = 0.0
        for e in edges:
            p_in = sum(
                kernel[kh + rr - s[0], kw + cc - s[1]]
                for rr, cc in e.cells
                if abs(rr - s[0]) <= kh and abs(cc - s[1]) <= kw
            )
            total += p_in * probs[e.room_id] * e.size
        assert math.isclose(r[s], total, rel_tol=1e-9, abs_tol=1e-12)


def test_frontier_reward_loses_mass_only_off_the_grid():
    edges = [edge([[0, c] for c in range(5, 20)])]  # along the grid's bottom row
    kernel = position_kernel(np.eye(2) * 0.1**2, 0.05)
    r = frontier_reward(edges, [1.0], kernel, shape=(30, 30))
    assert r.sum() < 15**2
    # Exactly the kernel's mass that stays on the grid, for each cell of the edge.
    kh = kernel.shape[0] // 2
    on_grid = kernel[kh:, :].sum()  # rows of s' >= 0 for a target in row 0
    assert math.isclose(r.sum(), 15 * on_grid * 15, rel_tol=0.05)


def test_frontier_weights_and_uniform_variant():
    edges = [edge([[0, 0], [0, 1]], room_id=3), edge([[2, 2]], room_id=5)]
    w = frontier_weights(edges, [0.5, 0.1], shape=(3, 3))
    np.testing.assert_allclose(w, [[1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.1]])
    np.testing.assert_array_equal(w, frontier_weights(edges, {3: 0.5, 5: 0.1}, shape=(3, 3)))
    kernel = position_kernel(np.eye(2) * 1e-3, 0.05)
    np.testing.assert_array_equal(
        uniform_frontier_reward(edges, kernel, shape=(3, 3), probability=0.3),
        frontier_reward(edges, [0.3, 0.3], kernel, shape=(3, 3)),
    )
    assert frontier_weights([], [], shape=(2, 2)).sum() == 0.0


@pytest.mark.parametrize(
    ("probs", "match"),
    [
        ([0.5], "one entry per edge"),
        ([0.5, 1.5], "must lie in"),
        ({3: 0.5}, "no entry for room 5"),
    ],
)
def test_frontier_weights_bad_probabilities(probs, match):
    edges = [edge([[0, 0]], room_id=3), edge([[1, 1]], room_id=5)]
    with pytest.raises(ValueError, match=match):
        frontier_weights(edges, probs, shape=(3, 3))


def test_frontier_weights_reject_cells_off_the_grid():
    with pytest.raises(ValueError, match="outside the grid"):
        frontier_weights([edge([[0, 5]])], [1.0], shape=(3, 3))


def test_visibility_reward_is_the_probability_of_being_in_the_region():
    region = np.zeros((40, 40), bool)
    region[10:30, 5:35] = True
    cov = np.array([[0.004, 0.001], [0.001, 0.003]])
    kernel = position_kernel(cov, 0.05)
    r = visibility_reward(region, kernel)
    assert (r >= 0).all() and (r <= 1).all()
    assert math.isclose(r[20, 20], 1.0, rel_tol=1e-12)  # deep inside
    assert r[0, 0] == 0.0  # far outside
    np.testing.assert_allclose(r, direct_reward_fast(region.astype(float), kernel), atol=1e-12)
    np.testing.assert_allclose(r, gaussian_reward(region.astype(float), cov, 0.05), atol=1e-15)
    with pytest.raises(TypeError, match="region must be a bool mask"):
        visibility_reward(region.astype(int), kernel)


@pytest.mark.parametrize("side", [9, 65, 151])
def test_rank_one_factors_rebuild_a_separable_kernel_and_refuse_a_correlated_one(side):
    """Both paths of the separability test (an SVD up to 64 cells a side, the peak's row and
    column above): an axis-aligned Gaussian factors into its outer product, a correlated one
    does not factor."""
    from semsearch.planning.rewards import _rank_one_factors

    res = 0.05
    sigma = (side // 2) * res / 3.0
    k = position_kernel(np.diag([sigma**2, (0.5 * sigma) ** 2]), res)
    factors = _rank_one_factors(k)
    assert factors is not None
    col, row = factors
    assert np.allclose(np.outer(col, row), k, rtol=0.0, atol=1e-12 * k.max())
    corr = position_kernel(np.array([[sigma**2, 0.8 * sigma**2], [0.8 * sigma**2, sigma**2]]), res)
    assert _rank_one_factors(corr) is None
