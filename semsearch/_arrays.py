"""Array helpers shared by the layers (core: numpy only)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["support_box"]


def support_box(mask: NDArray[np.bool_], pad: int) -> tuple[slice, slice]:
    """The bounding box of the True cells of ``mask`` grown by ``pad`` cells on each side
    and clipped to the array: ``(rows, cols)`` slices (empty when nothing is True).

    Local operators (a dilation, a maximum filter, a distance transform to the nearest
    False cell) whose reach is at most ``pad`` give the same values inside this box as over
    the whole array, and their values outside it are known: this is how per-replan work is
    kept proportional to the explored part of a building-size map.

    Examples
    --------
    >>> import numpy as np
    >>> m = np.zeros((6, 8), bool); m[2, 3] = m[3, 5] = True
    >>> support_box(m, 1)
    (slice(1, 5, None), slice(2, 7, None))
    >>> support_box(np.zeros((3, 3), bool), 2)
    (slice(0, 0, None), slice(0, 0, None))
    """
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return slice(0, 0), slice(0, 0)
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    p = int(pad)
    return (slice(max(int(rows[0]) - p, 0), min(int(rows[-1]) + p + 1, h)),
            slice(max(int(cols[0]) - p, 0), min(int(cols[-1]) + p + 1, w)))
