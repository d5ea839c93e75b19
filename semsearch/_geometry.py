"""Angle wrapping shared by the layers (mapping, the agent, the simulator and the oracle).

Two forms, kept bit-for-bit as the modules had them, because an episode is a chaotic
system: a last-bit change in a bearing can change a whole trajectory and with it a
benchmark table.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["wrap_angle", "wrap_angles"]


def wrap_angle(a: float) -> float:
    """``a`` [rad] wrapped to (-pi, pi], exactly (IEEE remainder: no rounding).

    >>> wrap_angle(3 * math.pi) == math.pi, wrap_angle(-math.pi) == math.pi, wrap_angle(0.5)
    (True, True, 0.5)
    """
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def wrap_angles(a: Any) -> Any:
    """Angles ``a`` [rad] (scalar or array) wrapped to (-pi, pi], vectorised.

    >>> wrap_angles(np.array([-np.pi, 0.0, 1.5 * np.pi])).round(4).tolist()
    [3.1416, 0.0, -1.5708]
    """
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)
