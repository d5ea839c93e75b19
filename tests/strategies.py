"""Hypothesis strategies shared by the test suite (STYLE.md section 9)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
yaws = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)


@st.composite
def grid_specs(draw, max_side: int = 40):
    """(shape, resolution [m], origin (x, y, yaw))."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    res = draw(st.sampled_from([0.01, 0.05, 0.1, 0.25, 1.0]))
    origin = (draw(finite), draw(finite), draw(st.one_of(st.just(0.0), yaws)))
    return (h, w), res, origin


@st.composite
def occupancy_grids(draw, max_side: int = 40, yaw: bool = True):
    """An :class:`OccupancyGrid` with random tri-state cells."""
    from semsearch.mapping import OccupancyGrid

    (h, w), res, origin = draw(grid_specs(max_side))
    if not yaw:
        origin = (origin[0], origin[1], 0.0)
    data = draw(hnp.arrays(np.int8, (h, w), elements=st.sampled_from([-1, 0, 1])))
    return OccupancyGrid(data=data, resolution=res, origin=origin)


@st.composite
def poses(draw, extent: float = 50.0):
    """A robot pose (x, y, yaw) [m, m, rad]."""
    xy = st.floats(-extent, extent, allow_nan=False)
    return np.array([draw(xy), draw(xy), draw(yaws)])


@st.composite
def covariances(draw, dim: int = 2, min_std: float = 1e-3, max_std: float = 1.0):
    """An SPD (dim, dim) covariance, principal standard deviations in [min_std, max_std]."""
    entries = st.floats(-1.0, 1.0, allow_nan=False)
    a = np.array([[draw(entries) for _ in range(dim)] for _ in range(dim)]) + 3.0 * np.eye(dim)
    q, _ = np.linalg.qr(a)
    log_std = st.floats(np.log(min_std), np.log(max_std), allow_nan=False)
    std = np.exp([draw(log_std) for _ in range(dim)])
    cov = (q * std**2) @ q.T
    return 0.5 * (cov + cov.T)


@st.composite
def pose_covariances(draw, min_std: float = 1e-3, max_std: float = 0.3):
    """A (3, 3) pose covariance [m^2, rad^2]; sometimes singular (zero yaw variance or all zero)."""
    kind = draw(st.sampled_from(["full", "zero_yaw", "zero"]))
    if kind == "zero":
        return np.zeros((3, 3))
    cov = draw(covariances(3, min_std, max_std))
    if kind == "zero_yaw":
        cov[2, :] = 0.0
        cov[:, 2] = 0.0
    return cov
