"""Small hand-made occupancy data for the agent's tests."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def gap_map(width: int = 120) -> NDArray[np.int8]:
    """(80, ``width``) cells of 0.05 m: walls on three sides, a wall at x = 3.0 .. 3.1 m with a
    0.2 m gap at y = 1.9 .. 2.1 m (the robot needs 0.46 m), and unknown beyond x = 3.6 m, so
    the only frontier runs along column 71, behind the gap."""
    data = np.zeros((80, width), np.int8)
    data[[0, -1], :] = 1
    data[:, 0] = 1
    data[:, 60:62] = 1
    data[38:42, 60:62] = 0  # the gap, 4 cells
    data[1:-1, 72:] = -1
    return data
