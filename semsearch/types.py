"""Core message types shared by the robot side (agent) and the world side (simulator, a real robot).

They depend on numpy only, so that the simulator and the agent import them without
importing each other, and the same agent code runs on a real robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._validation import (
    _short,
    as_float_array,
    check_covariance,
    check_finite_scalar,
    check_probability,
    readonly,
)

if TYPE_CHECKING:
    from semsearch.mapping.grid import OccupancyGrid

__all__ = ["Command", "Declaration", "Detection", "Observation"]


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


def _check_grid_like(value: Any) -> None:
    """Duck check of an occupancy grid (core must not import the mapping layer)."""
    data = getattr(value, "data", None)
    if (
        not isinstance(data, np.ndarray)
        or data.ndim != 2
        or data.dtype != np.int8
        or not hasattr(value, "resolution")
        or not hasattr(value, "origin")
    ):
        raise TypeError(
            "grid must be an OccupancyGrid (data (H, W) int8, resolution, origin), got "
            f"{_short(value)} ({type(value).__name__})"
        )


def _optional_vector(name: str, value: Any) -> NDArray[np.float64] | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must have shape (N,), got shape {arr.shape}")
    if np.any(np.isinf(arr)):  # NaN marks a beam without a return; infinity is not allowed
        raise ValueError(f"{name} must not be infinite, got {_short(arr.tolist())}")
    return readonly(arr.copy())


@dataclass(frozen=True, slots=True, kw_only=True)
class Observation:
    """What the robot's software sees at one instant: SLAM output and object detections.

    Parameters
    ----------
    time : float
        Time stamp [s], >= 0.
    grid : OccupancyGrid
        The SLAM occupancy map (-1 unknown, 0 free, 1 occupied), world frame.
    pose_mean : (3,) array_like
        SLAM pose estimate (x [m], y [m], yaw [rad]).
    pose_cov : (3, 3) array_like
        Its covariance [m^2, m^2, rad^2], symmetric positive semi-definite.
    detections : tuple of Detection
        Object detections of this frame, in the robot frame (may be empty).
    scan_ranges : (N,) array_like, optional
        The range scan [m] (NaN: no return), for users who want it.
    scan_angles : (N,) array_like, optional
        Beam angles in the robot frame [rad]; required with ``scan_ranges``.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.mapping import OccupancyGrid
    >>> g = OccupancyGrid(data=np.zeros((3, 3), np.int8), resolution=0.05)
    >>> obs = Observation(time=0.1, grid=g, pose_mean=[0.0, 0.0, 0.0], pose_cov=np.eye(3) * 1e-4)
    >>> obs.detections, obs.pose_mean.tolist()
    ((), [0.0, 0.0, 0.0])
    """

    time: float
    grid: OccupancyGrid
    pose_mean: NDArray[np.float64]
    pose_cov: NDArray[np.float64] = field(repr=False)
    detections: tuple[Detection, ...] = ()
    scan_ranges: NDArray[np.float64] | None = field(default=None, repr=False)
    scan_angles: NDArray[np.float64] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        t = check_finite_scalar("time", self.time)
        if t < 0.0:
            raise ValueError(f"time must be >= 0 [s], got {t!r}")
        _check_grid_like(self.grid)
        mean = as_float_array("pose_mean", self.pose_mean, (3,))
        cov = check_covariance("pose_cov", self.pose_cov, 3, allow_singular=True)
        dets = tuple(self.detections)
        for i, d in enumerate(dets):
            if not isinstance(d, Detection):
                raise TypeError(f"detections[{i}] must be a Detection, got {_short(d)}")
        ranges = _optional_vector("scan_ranges", self.scan_ranges)
        angles = _optional_vector("scan_angles", self.scan_angles)
        if (ranges is None) != (angles is None) or (
            ranges is not None and angles is not None and ranges.shape != angles.shape
        ):
            raise ValueError(
                "scan_ranges and scan_angles must be given together with equal shapes, got "
                f"{None if ranges is None else ranges.shape} and "
                f"{None if angles is None else angles.shape}"
            )
        if angles is not None and np.any(np.isnan(angles)):
            raise ValueError("scan_angles must be finite, got NaN")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "pose_mean", readonly(mean.copy()))
        object.__setattr__(self, "pose_cov", readonly(cov))
        object.__setattr__(self, "detections", dets)
        object.__setattr__(self, "scan_ranges", ranges)
        object.__setattr__(self, "scan_angles", angles)


@dataclass(frozen=True, slots=True, kw_only=True)
class Declaration:
    """An object the agent declares to be the target (sent with the final command).

    Parameters
    ----------
    object_id : int
        The agent's id of the object (its map's id, not the world's).
    class_name : str
        The class the agent declares it to be (the target).
    class_probability : float
        The agent's probability of that class, in [0, 1].
    mean : (2,) array_like
        Estimated position, world frame [m].
    cov : (2, 2) array_like
        Its covariance [m^2], symmetric positive semi-definite.

    Examples
    --------
    >>> d = Declaration(object_id=3, class_name="Television", class_probability=0.995,
    ...                 mean=[1.0, 2.0], cov=np.eye(2) * 0.01)
    >>> d.mean.tolist()
    [1.0, 2.0]
    """

    object_id: int
    class_name: str
    class_probability: float
    mean: NDArray[np.float64]
    cov: NDArray[np.float64] = field(repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.object_id, bool) or not isinstance(self.object_id, (int, np.integer)):
            raise TypeError(f"object_id must be an int, got {_short(self.object_id)}")
        if not isinstance(self.class_name, str) or not self.class_name:
            raise TypeError(f"class_name must be a non-empty str, got {_short(self.class_name)}")
        object.__setattr__(self, "object_id", int(self.object_id))
        object.__setattr__(
            self, "class_probability", check_probability("class_probability", self.class_probability)
        )
        object.__setattr__(self, "mean", readonly(as_float_array("mean", self.mean, (2,)).copy()))
        object.__setattr__(self, "cov", readonly(check_covariance("cov", self.cov, 2)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python fields (JSON-serialisable)."""
        return {
            "object_id": self.object_id,
            "class_name": self.class_name,
            "class_probability": self.class_probability,
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    """What the agent sends back: a velocity, the planned path, the mission status.

    Parameters
    ----------
    v : float
        Linear velocity [m/s].
    omega : float
        Angular velocity, counter-clockwise [rad/s].
    path : (N, 2) array_like
        The planned path in the world frame [m], for display or for users who drive
        their own controller (e.g. Nav2); empty by default.
    status : str
        The mission status, e.g. ``"EXPLORE"``, ``"REDUCE_UNCERTAINTY"``, ``"DONE"``,
        ``"FAILED"`` (a plain string, so the core does not depend on planning).
    declared : Declaration, optional
        The object declared to be the target; set with the final command.

    Examples
    --------
    >>> Command(v=0.2, omega=0.0).path.shape
    (0, 2)
    >>> Command(v=0.0, omega=0.0, status="DONE").declared is None
    True
    """

    v: float
    omega: float
    path: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    status: str = ""
    declared: Declaration | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "v", check_finite_scalar("v", self.v))
        object.__setattr__(self, "omega", check_finite_scalar("omega", self.omega))
        path = as_float_array("path", self.path)
        if path.size == 0:
            path = np.zeros((0, 2))
        if path.ndim != 2 or path.shape[1] != 2:
            raise ValueError(f"path must have shape (N, 2) [m], got shape {path.shape}")
        object.__setattr__(self, "path", readonly(path.copy()))
        if not isinstance(self.status, str):
            raise TypeError(f"status must be a str, got {_short(self.status)}")
        if self.declared is not None and not isinstance(self.declared, Declaration):
            raise TypeError(f"declared must be a Declaration or None, got {_short(self.declared)}")
