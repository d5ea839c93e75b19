"""Core message types shared by the robot side (agent) and the world side (simulator, a real robot).

They depend on numpy only, so that the simulator and the agent import them without
importing each other, and the same agent code runs on a real robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._validation import as_float_array, check_covariance, check_finite_scalar, readonly

__all__ = ["Detection"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Detection:
    """One object detection of one frame, in the robot frame.

    Parameters
    ----------
    range : float
        Distance from the robot to the object [m], >= 0.
    bearing : float
        Angle of the object from the robot's heading, counter-clockwise [rad].
    meas_cov : (2, 2) array_like
        Covariance of (range, bearing) [m^2, rad^2], symmetric positive definite
        (the paper's time-dependent Sigma_delta).
    confidences : (C,) array_like
        The detector's confidence per class of the map's vocabulary, >= 0. It need not
        sum to one: :class:`~semsearch.mapping.DirichletDetectorModel` floors and
        renormalises it.

    Examples
    --------
    >>> d = Detection(range=2.0, bearing=0.1, meas_cov=[[8e-4, 0], [0, 0.01]],
    ...               confidences=[0.9, 0.1])
    >>> d.confidences.shape
    (2,)
    >>> Detection(range=-1.0, bearing=0.0, meas_cov=[[1, 0], [0, 1]], confidences=[1.0])
    Traceback (most recent call last):
    ...
    ValueError: range must be >= 0 [m], got -1.0
    """

    range: float
    bearing: float
    meas_cov: NDArray[np.float64] = field(repr=False)
    confidences: NDArray[np.float64]

    def __post_init__(self) -> None:
        rng = check_finite_scalar("range", self.range)
        if rng < 0.0:
            raise ValueError(f"range must be >= 0 [m], got {rng!r}")
        bearing = check_finite_scalar("bearing", self.bearing)
        cov = check_covariance("meas_cov", self.meas_cov, 2, allow_singular=False)
        conf = as_float_array("confidences", self.confidences, (None,))
        if conf.size == 0:
            raise ValueError("confidences must not be empty, got shape (0,)")
        if np.any(conf < 0.0):
            raise ValueError(f"confidences must be >= 0, got {conf.tolist()}")
        object.__setattr__(self, "range", rng)
        object.__setattr__(self, "bearing", bearing)
        object.__setattr__(self, "meas_cov", readonly(cov))
        object.__setattr__(self, "confidences", readonly(conf.copy()))

    @property
    def z(self) -> NDArray[np.float64]:
        """The measurement (range, bearing) as a (2,) array."""
        return np.array([self.range, self.bearing])

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python fields (JSON-serialisable)."""
        return {
            "range": self.range,
            "bearing": self.bearing,
            "meas_cov": self.meas_cov.tolist(),
            "confidences": self.confidences.tolist(),
        }
