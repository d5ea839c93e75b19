"""Reward images of goal forming: frontier (explore) and visibility (reduce uncertainty).

Qian, Fu, Xiao, Section "Goal Forming and Reward Design" and METHOD.md section 6. With
``P(x in A | s')`` the mass of the robot's position Gaussian (mean at the centre of cell
s', covariance the xy block of the pose covariance) that falls on the cells of A,

- explore: ``R(s') = sum_j P(x in e_j | s') P(c_T | E, r_j) |e_j|``;
- reduce uncertainty: ``R(s') = P(x in V | s')``.

Both are linear in indicator images: with the weight image
``w = sum_j P(c_T | E, r_j) |e_j| 1[e_j]`` (or ``w = 1[V]``) and the discretised Gaussian
K (:func:`position_kernel`, ``K[h + dr, w + dc] = P(x in cell s' + (dr, dc) | s')``),
``R(s') = sum_(dr, dc) K[h + dr, w + dc] w[s' + (dr, dc)]``: one *correlation* of w with
K (:func:`expected_reward`). The Gaussian kernel is centrally symmetric
(``K[h + dr, w + dc] = K[h - dr, w - dc]``, also with a correlated covariance), so for it
correlation and convolution agree; :func:`expected_reward` correlates, so that a
user's asymmetric kernel is oriented right too. It is computed as two 1-D passes when K
is separable (a covariance diagonal in the grid's axes) and as one FFT convolution
(overlap-add) otherwise, never as a loop over cells, and only over the bounding box of
the non-zero weights grown by the kernel's half-size (outside it the reward is 0). Mass
that falls off the grid earns nothing (zero padding): off-grid cells are neither
frontier nor visible. Cells out of reach of every weighted cell get exactly 0 on both
paths (the FFT path masks its round-off with the support, found by a second FFT of the
indicator images).

:func:`gaussian_reward` is the default :class:`semsearch.protocols.RewardBuilder`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import _short, as_float_array, check_covariance, check_positive, check_probability

if TYPE_CHECKING:
    from scipy import ndimage as ndi
    from scipy import signal, special

    from semsearch.mapping.frontiers import FrontierEdge
else:  # scipy.signal alone took seconds to import
    ndi = lazy_module("scipy.ndimage")
    signal = lazy_module("scipy.signal")
    special = lazy_module("scipy.special")

__all__ = [
    "DEFAULT_N_SIGMA",
    "expected_reward",
    "frontier_reward",
    "frontier_weights",
    "gaussian_reward",
    "position_kernel",
    "uniform_frontier_reward",
    "visibility_reward",
]

#: Truncation of the position kernel: +- this many marginal standard deviations per axis.
DEFAULT_N_SIGMA = 3.0

_SUBSAMPLES = 9  # sub-intervals per cell along the split axis of the position kernel


def position_kernel(
    cov_xy: ArrayLike, resolution: float, *, n_sigma: float = DEFAULT_N_SIGMA,
    max_half: tuple[int, int] | None = None,
) -> NDArray[np.float64]:
    """The robot's position Gaussian discretised on the grid.

    Parameters
    ----------
    cov_xy : (2, 2) array_like
        Covariance of the position [m^2] in the grid's axes (x along the columns, y along
        the rows; the world frame when the grid's yaw is 0); symmetric positive
        semi-definite (zero gives the single-cell kernel).
    resolution : float
        Cell side [m], > 0.
    n_sigma : float
        Truncation [standard deviations], > 0: the kernel spans the cells that reach
        within ``n_sigma`` marginal standard deviations of the mean along each axis.
    max_half : (int, int), optional
        Largest half-sizes ``(hr, hc)`` [cells]: a grid of H x W cells needs no offset
        beyond ``(H - 1, W - 1)``, so :func:`gaussian_reward` clips the kernel to its grid
        (a lost robot's Gaussian of 30 m would otherwise span millions of cells). The
        clipped kernel is renormalised, which scales the reward by a constant.

    Returns
    -------
    (2 hr + 1, 2 hc + 1) ndarray of float64
        ``K[hr + dr, hc + dc]``: probability that the robot is in the cell ``(dr, dc)``
        rows and columns away from the mean's cell; >= 0, sums to 1 (renormalised after
        truncation), centrally symmetric. ``hr = ceil(n_sigma sigma_y / res - 1/2)``,
        ``hc`` likewise with sigma_x.

    Notes
    -----
    Cell masses are integrated exactly along one axis and by sub-intervals along the
    other: split each column into 9 sub-intervals, take the exact marginal mass of x in
    each (``Phi`` differences), times the exact mass of the row under the conditional
    ``y | x`` (normal, mean ``x cov_xy / cov_xx``, variance ``det / cov_xx``) at the
    sub-interval's midpoint. For an axis-aligned covariance this is exact (products of
    ``erf`` differences); with correlation the error comes only from the conditional mean
    moving within a sub-interval. The axis with the larger variance is the one split, so
    singular covariances (a line, or zero) work too. Before renormalisation the box holds
    ``erf(n_sigma / sqrt 2)^2`` of the mass for an axis-aligned covariance (99.46 % at 3
    sigma) and at least ``1 - 2 (1 - erf(n_sigma / sqrt 2))`` (99.46 %) for any. Qian, Fu,
    Xiao, Section "Frontier Detection and Exploration": "discretizing the robot's Gaussian
    position distribution".

    Examples
    --------
    >>> k = position_kernel([[0.01, 0.0], [0.0, 0.0025]], 0.05)
    >>> k.shape, round(float(k.sum()), 12), bool(np.allclose(k, k[::-1, ::-1]))
    ((7, 13), 1.0, True)
    >>> position_kernel(np.zeros((2, 2)), 0.05)
    array([[1.]])
    """
    cov = check_covariance("cov_xy", cov_xy, 2)
    res = check_positive("resolution", resolution, "m")
    ns = check_positive("n_sigma", n_sigma)
    sx, sy = math.sqrt(max(cov[0, 0], 0.0)), math.sqrt(max(cov[1, 1], 0.0))
    hc = max(0, math.ceil(ns * sx / res - 0.5))
    hr = max(0, math.ceil(ns * sy / res - 0.5))
    if max_half is not None:
        hr, hc = min(hr, max(0, int(max_half[0]))), min(hc, max(0, int(max_half[1])))
    if hc == 0 and hr == 0:
        return np.ones((1, 1))
    if cov[1, 1] > cov[0, 0]:  # split the axis with the larger variance
        swapped = np.array([[cov[1, 1], cov[0, 1]], [cov[0, 1], cov[0, 0]]])
        k = _cell_masses(swapped, res, hr, hc).T
    else:
        k = _cell_masses(cov, res, hc, hr)
    k = np.clip(0.5 * (k + k[::-1, ::-1]), 0.0, None)  # exact central symmetry despite round-off
    total = float(k.sum())
    if not total > 0.0:
        # A Gaussian so wide that every cell's mass underflows (clipped by max_half): on
        # so small a box it is flat.
        k, total = np.ones_like(k), float(k.size)
    return np.asarray(k / total, dtype=np.float64)


def _cell_masses(cov: NDArray[np.float64], res: float, ha: int, hb: int) -> NDArray[np.float64]:
    """(2 hb + 1, 2 ha + 1) masses of N(0, cov) on cells, axis a (cov[0, 0]) split in sub-intervals."""
    s = _SUBSAMPLES
    var_a = cov[0, 0]
    bounds_a = (np.arange(-ha * s, (ha + 1) * s + 1) / s - 0.5) * res  # sub-interval edges on axis a
    if var_a > 0.0:
        mass_a = np.diff(special.ndtr(bounds_a / math.sqrt(var_a)))
        beta = cov[0, 1] / var_a
        var_b = max(cov[1, 1] - cov[0, 1] * beta, 0.0)
    else:
        mass_a = np.zeros(bounds_a.size - 1)
        mass_a[mass_a.size // 2] = 1.0  # all of it at 0, the middle of the central sub-interval
        beta = 0.0
        var_b = cov[1, 1]
    mid_a = 0.5 * (bounds_a[1:] + bounds_a[:-1])
    bounds_b = (np.arange(-hb, hb + 2) - 0.5) * res  # cell edges on axis b
    z = bounds_b[:, None] - beta * mid_a[None, :]
    if var_b > 0.0:
        cdf = special.ndtr(z / math.sqrt(var_b))
    else:
        cdf = (z > 0.0).astype(np.float64) + 0.5 * (z == 0.0)
    mass_b = np.diff(cdf, axis=0)  # (2 hb + 1, n_sub)
    joint = mass_b * mass_a[None, :]
    return np.asarray(joint.reshape(2 * hb + 1, 2 * ha + 1, s).sum(axis=2), dtype=np.float64)


#: Kernels with both sides above this [cells] are tested for separability at their peak
#: instead of by an SVD, whose cost (cubic in the side) would dominate a lost robot's step.
_SVD_MAX_SIDE = 64


def _rank_one_factors(k: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """``(col, row)`` with ``k == outer(col, row)`` when ``k`` is separable (rank one), else None.

    Small kernels, all that a localised robot's Gaussian gives, are factored by an SVD (the
    factors the benchmark tables were run with); a large one by its peak's row and column,
    checked against the whole kernel to 1e-12 of its peak.
    """
    if min(k.shape) <= _SVD_MAX_SIDE:
        u, sv, vt = np.linalg.svd(k)
        if not (sv.size < 2 or sv[1] <= 1e-12 * sv[0]):
            return None
        col = u[:, 0] * math.sqrt(sv[0])
        row = vt[0] * math.sqrt(sv[0])
        if col.sum() < 0.0:
            col, row = -col, -row
        return col, row
    i, j = np.unravel_index(int(np.argmax(k)), k.shape)
    peak = float(k[i, j])
    if not peak > 0.0:
        return None
    col, row = k[:, j] / math.sqrt(peak), k[i, :] / math.sqrt(peak)
    if np.max(np.abs(np.outer(col, row) - k)) > 1e-12 * peak:
        return None
    return col, row


def _check_kernel(kernel: Any) -> NDArray[np.float64]:
    k = as_float_array("kernel", kernel)
    if k.ndim != 2 or k.shape[0] % 2 == 0 or k.shape[1] % 2 == 0:
        raise ValueError(f"kernel must be a 2-D array with odd sides (centred), got shape {k.shape}")
    if np.any(k < 0.0):
        raise ValueError(f"kernel must be >= 0, got minimum {float(k.min())!r}")
    return k


def _check_weights(weights: Any) -> NDArray[np.float64]:
    w = as_float_array("weights", weights)
    if w.ndim != 2:
        raise ValueError(f"weights must be an (H, W) image, got shape {w.shape}")
    if np.any(w < 0.0):
        raise ValueError(f"weights must be >= 0, got minimum {float(w.min())!r}")
    return w


def expected_reward(weights: ArrayLike, kernel: ArrayLike) -> NDArray[np.float64]:
    """``R(s') = sum_(dr, dc) kernel[h + dr, w + dc] weights[s' + (dr, dc)]``: a correlation.

    Parameters
    ----------
    weights : (H, W) array_like
        Weight image, >= 0 (cells off the grid weigh 0).
    kernel : (2h + 1, 2w + 1) array_like
        Probability of each offset, >= 0, centred (odd sides), usually
        :func:`position_kernel`.

    Returns
    -------
    (H, W) ndarray of float64
        >= 0. Sums to ``weights.sum() * kernel.sum()`` when no weight lies within the
        kernel's half-size of the grid's edge.

    Examples
    --------
    >>> w = np.zeros((3, 5)); w[1, 2] = 4.0
    >>> expected_reward(w, [[0.25, 0.5, 0.25]])
    array([[0., 0., 0., 0., 0.],
           [0., 1., 2., 1., 0.],
           [0., 0., 0., 0., 0.]])
    >>> expected_reward(w, [[0.0, 0.0, 1.0]])[1]     # the robot always lands one cell east
    array([0., 4., 0., 0., 0.])
    """
    w = _check_weights(weights)
    k = _check_kernel(kernel)
    if k.size == 1:
        return w * float(k[0, 0])
    # Only the bounding box of the weights, grown by the kernel's half-size, can be > 0.
    out = np.zeros(w.shape, dtype=np.float64)
    rows = np.flatnonzero(w.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(w.any(axis=0))
    kh, kw = k.shape[0] // 2, k.shape[1] // 2
    r0, r1 = max(int(rows[0]) - kh, 0), min(int(rows[-1]) + kh + 1, w.shape[0])
    c0, c1 = max(int(cols[0]) - kw, 0), min(int(cols[-1]) + kw + 1, w.shape[1])
    out[r0:r1, c0:c1] = _correlate(w[r0:r1, c0:c1], k)
    return out


def _correlate(w: NDArray[np.float64], k: NDArray[np.float64]) -> NDArray[np.float64]:
    """Zero-padded correlation of ``w`` with the centred kernel ``k``, >= 0."""
    factors = _rank_one_factors(k)
    if factors is not None:
        # Separable: two exact 1-D passes (zeros stay zero).
        col, row = factors
        out = ndi.correlate1d(w, np.clip(col, 0.0, None), axis=0, mode="constant", cval=0.0)
        out = ndi.correlate1d(out, np.clip(row, 0.0, None), axis=1, mode="constant", cval=0.0)
    else:
        flipped = k[::-1, ::-1]
        out = signal.oaconvolve(w, flipped, mode="same")
        # The exact support (integer counts, robust to round-off): zero stays zero.
        hits = signal.oaconvolve(
            (w > 0.0).astype(np.float64), (flipped > 0.0).astype(np.float64), mode="same"
        )
        out[hits < 0.5] = 0.0
    np.maximum(out, 0.0, out=out)
    return np.asarray(out, dtype=np.float64)


def gaussian_reward(
    weights: NDArray[np.float64], cov_xy: NDArray[np.float64], resolution: float
) -> NDArray[np.float64]:
    """The default :class:`~semsearch.protocols.RewardBuilder`: weights under the position Gaussian.

    ``expected_reward(weights, position_kernel(cov_xy, resolution))``, the kernel clipped
    to the grid (``max_half``): the cost is bounded by the map, whatever the pose belief.

    Examples
    --------
    >>> w = np.zeros((5, 5)); w[2, 2] = 1.0
    >>> r = gaussian_reward(w, np.eye(2) * 0.05**2, 0.05)
    >>> round(float(r.sum()), 12), bool(r[2, 2] == r.max())
    (1.0, True)
    """
    shape = np.shape(weights)
    max_half = (shape[0] - 1, shape[1] - 1) if len(shape) == 2 else None
    return expected_reward(weights, position_kernel(cov_xy, resolution, max_half=max_half))


def _edge_probabilities(edges: Sequence[FrontierEdge], room_probability: Any) -> NDArray[np.float64]:
    if isinstance(room_probability, Mapping):
        probs = []
        for j, e in enumerate(edges):
            if e.room_id not in room_probability:
                raise ValueError(
                    f"room_probability has no entry for room {e.room_id} of edge {j}, "
                    f"got rooms {sorted(room_probability)}"
                )
            probs.append(room_probability[e.room_id])
        p = as_float_array("room_probability", probs, (len(edges),))
    else:
        p = as_float_array("room_probability", room_probability)
        if p.shape != (len(edges),):
            raise ValueError(
                f"room_probability must have one entry per edge ({len(edges)}) or be a mapping "
                f"room id -> probability, got shape {p.shape}"
            )
    if np.any(p < 0.0) or np.any(p > 1.0):
        raise ValueError(f"room_probability must lie in [0, 1], got {_short(p.tolist())}")
    return p


def frontier_weights(
    edges: Sequence[FrontierEdge],
    room_probability: ArrayLike | Mapping[int, float],
    *,
    shape: tuple[int, int],
) -> NDArray[np.float64]:
    """The weight image ``sum_j P(c_T | E, r_j) |e_j| 1[e_j]`` of the explore reward.

    Parameters
    ----------
    edges : sequence of FrontierEdge
        The frontier edges (cells inside ``shape``).
    room_probability : (m,) array_like or mapping int -> float
        ``P(c_T | E, r_j)`` per edge, or per room id (looked up with each edge's
        ``room_id``); in [0, 1].
    shape : (H, W)
        The grid's shape.

    Returns
    -------
    (H, W) ndarray of float64

    Examples
    --------
    >>> from semsearch.mapping.frontiers import FrontierEdge
    >>> e = FrontierEdge(cells=[[0, 0], [0, 1]], centroid=[0, 0.5], centroid_xy=[0, 0], room_id=3)
    >>> frontier_weights([e], {3: 0.25}, shape=(2, 3))
    array([[0.5, 0.5, 0. ],
           [0. , 0. , 0. ]])
    """
    h, w = (int(shape[0]), int(shape[1]))
    if h < 1 or w < 1:
        raise ValueError(f"shape must be (H, W) with H, W >= 1, got {shape!r}")
    edges = list(edges)
    p = _edge_probabilities(edges, room_probability)
    out = np.zeros((h, w), dtype=np.float64)
    for j, e in enumerate(edges):
        cells = e.cells
        if np.any(cells < 0) or np.any(cells[:, 0] >= h) or np.any(cells[:, 1] >= w):
            raise ValueError(f"edges[{j}] has cells outside the grid of shape {(h, w)}")
        np.add.at(out, (cells[:, 0], cells[:, 1]), p[j] * e.size)
    return out


def frontier_reward(
    edges: Sequence[FrontierEdge],
    room_probability: ArrayLike | Mapping[int, float],
    kernel: ArrayLike,
    *,
    shape: tuple[int, int],
) -> NDArray[np.float64]:
    """Explore reward ``R(s') = sum_j P(x in e_j | s') P(c_T | E, r_j) |e_j|``.

    Parameters
    ----------
    edges, room_probability, shape
        As in :func:`frontier_weights`.
    kernel : array_like
        The position kernel (:func:`position_kernel`).

    Returns
    -------
    (H, W) ndarray of float64
        >= 0; sums to ``sum_j P_j |e_j|^2`` when no edge lies within the kernel's
        half-size of the grid's edge.

    Examples
    --------
    >>> from semsearch.mapping.frontiers import FrontierEdge
    >>> e = FrontierEdge(cells=[[1, 1], [1, 2]], centroid=[1, 1.5], centroid_xy=[0, 0])
    >>> r = frontier_reward([e], [0.5], [[0.5, 0.5, 0.0]], shape=(3, 4))
    >>> r[1].tolist(), float(r.sum())
    ([0.0, 0.5, 1.0, 0.5], 2.0)
    """
    return expected_reward(frontier_weights(edges, room_probability, shape=shape), kernel)


def uniform_frontier_reward(
    edges: Sequence[FrontierEdge],
    kernel: ArrayLike,
    *,
    shape: tuple[int, int],
    probability: float = 0.5,
) -> NDArray[np.float64]:
    """The Method-S explore reward: every room gets the same ``P(c_T | E, r_j)``.

    :func:`frontier_reward` with ``probability`` (in [0, 1]; default 0.5, the value of
    ``SemanticPrior.uniform()``) for every edge. The reward is linear in the constant,
    so any positive value gives the same policy.

    Examples
    --------
    >>> from semsearch.mapping.frontiers import FrontierEdge
    >>> e = FrontierEdge(cells=[[0, 0]], centroid=[0, 0], centroid_xy=[0, 0])
    >>> uniform_frontier_reward([e], [[1.0]], shape=(1, 2)).tolist()
    [[0.5, 0.0]]
    """
    p = check_probability("probability", probability)
    edges = list(edges)
    return frontier_reward(edges, np.full(len(edges), p), kernel, shape=shape)


def visibility_reward(region: ArrayLike, kernel: ArrayLike) -> NDArray[np.float64]:
    """Reduce-uncertainty reward ``R(s') = P(x in V | s')``.

    Parameters
    ----------
    region : (H, W) array_like of bool
        The visibility region V.
    kernel : array_like
        The position kernel (:func:`position_kernel`).

    Returns
    -------
    (H, W) ndarray of float64
        In [0, 1].

    Examples
    --------
    >>> v = np.array([[False, True, True, False]])
    >>> visibility_reward(v, [[0.5, 0.5, 0.0]]).tolist()   # P(x = s' - 1) = P(x = s') = 1/2
    [[0.0, 0.5, 1.0, 0.5]]
    """
    v = np.asarray(region)
    if v.dtype != np.bool_:
        raise TypeError(f"region must be a bool mask, got dtype {v.dtype}")
    if v.ndim != 2:
        raise ValueError(f"region must be an (H, W) mask, got shape {v.shape}")
    out = expected_reward(v.astype(np.float64), kernel)
    np.minimum(out, 1.0, out=out)
    return out
