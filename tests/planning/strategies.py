"""Hypothesis strategies for the planning tests: small random grids with targets."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


@st.composite
def grid_problems(draw, max_side: int = 8, nonterminal_rewards: bool = True):
    """(free, reward, terminal, slip, gamma, start cell) on a random grid."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    free = draw(hnp.arrays(np.bool_, (h, w), elements=st.sampled_from([True, True, True, False])))
    if not free.any():
        free[draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))] = True
    terminal = draw(hnp.arrays(np.bool_, (h, w), elements=st.sampled_from([False] * 5 + [True])))
    reward = np.where(terminal, draw(hnp.arrays(np.float64, (h, w), elements=st.floats(
        0.0, 1.0, allow_nan=False))), 0.0)
    if nonterminal_rewards and draw(st.booleans()):
        extra = draw(hnp.arrays(np.float64, (h, w), elements=st.sampled_from(
            [0.0, 0.0, 0.0, 0.05, 0.2])))
        reward = reward + np.where(terminal, 0.0, extra)
    slip = draw(st.sampled_from([0.0, 0.1, 0.2, 0.5]))
    gamma = draw(st.sampled_from([0.5, 0.9, 0.95]))
    rr, cc = np.nonzero(free)
    k = draw(st.integers(0, rr.size - 1))
    return free, reward, terminal, slip, gamma, (int(rr[k]), int(cc[k]))
