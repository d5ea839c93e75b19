"""Numba kernels of the simulator (STYLE.md section 5): pure functions over arrays.

The wrappers in :mod:`semsearch.sim.robot` validate and convert. Geometry is in the grid
frame ``(u, v)`` [m] from the lower-left corner of cell (0, 0).
"""

from __future__ import annotations

import math

from semsearch._jit import njit


@njit
def disc_collides(blocked, u, v, radius, res):
    """True when the disc of ``radius`` [m] at (u, v) overlaps a blocked cell or leaves the grid.

    ``blocked`` is (H, W) bool (True: not free). A cell is overlapped when the distance
    from (u, v) to its square is below ``radius``.
    """
    h, w = blocked.shape
    c0 = math.floor((u - radius) / res)
    c1 = math.floor((u + radius) / res)
    r0 = math.floor((v - radius) / res)
    r1 = math.floor((v + radius) / res)
    for row in range(r0, r1 + 1):
        dy = max(abs(v - (row + 0.5) * res) - 0.5 * res, 0.0)
        for col in range(c0, c1 + 1):
            dx = max(abs(u - (col + 0.5) * res) - 0.5 * res, 0.0)
            if dx * dx + dy * dy >= radius * radius:
                continue
            if row < 0 or row >= h or col < 0 or col >= w:
                return True
            if blocked[row, col]:
                return True
    return False
