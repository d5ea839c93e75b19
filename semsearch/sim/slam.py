"""A SLAM stand-in: what a geometric SLAM would hand the agent, without solving SLAM.

It produces the two things the paper takes from geometric SLAM (Qian, Fu, Xiao, Section
"Semantic SLAM": "the robot pose estimated by geometric SLAM is bel(x_t) ~ N(mu_p,
Sigma_p)"), an occupancy grid and a Gaussian pose belief:

Pose belief (:class:`PoseDrift`), a drift-and-correction model of the *error*
e = estimate - truth (x, y, yaw):

- drift: every step adds an independent w ~ N(0, Q) to e, with Q built from the true
  motion of the step (distance d [m], turn |dyaw| [rad], time dt [s]) in the robot frame:
  along-track variance ``var_along * d``, across-track ``var_across * d``, yaw variance
  ``var_yaw_per_rad * |dyaw| + var_yaw_per_m * d``, plus ``var_time * dt`` on every axis,
  rotated into the world frame by the true heading. The reported covariance grows by
  the same Q: P <- P + Q.
- correction: every ``correction_period`` seconds a loop-closure-like absolute fix
  y = e + v, v ~ N(0, R), R = ``correction_cov``, is fused by a Kalman update
  (K = P (P + R)^-1, e <- (I - K) e + K v, P <- (I - K) P).

Since e starts at N(0, P0) and both steps are linear-Gaussian, e ~ N(0, P) holds
exactly at every step (with the yaw error small, wrapping never matters): the reported
covariance is consistent by construction, and ``tests/sim/test_slam.py`` checks it by
NEES. ``perfect=True`` gives zero error with a tiny reported covariance
(:data:`PERFECT_COV`).

Occupancy grid (:class:`LogOddsMapper`): the range scans, measured from the *true* pose,
are integrated at the *estimated* pose into float32 log-odds (inverse sensor model:
crossed cells ``l_free``, the cell half a cell beyond each return ``l_occ`` (a return
lies on the surface of the cell behind it; the offset keeps range noise from marking the
free cell in front), clamped to [l_min, l_max]),
and thresholded into the tri-state grid (occupied above ``occupied_threshold``, free
below ``free_threshold``, unknown between). A real SLAM would also correct the map at a
loop closure; this stand-in keeps what was integrated, so pose errors blur the map as
they would between closures. The grid has the geometry of the true map (a SLAM map of
fixed extent).

Localization in a known map (``known_map=``): a robot that keeps its map relocalizes in
it (AMCL, or slam_toolbox's localization mode), and its SLAM publishes the saved grid
from the first frame. The stand-in starts its log-odds from the saved grid, resampled
onto its own geometry in the same world frame (:func:`~semsearch.mapping.merge_grids`):
saved occupied cells at ``l_max``, saved free cells at ``l_min`` (as certain as cells seen
many times; unknown cells at 0), and integrates the scans on top, so what has changed
since (an object moved onto the floor, a door closed) is remapped as scans see it. The
pose belief is the same drift-and-correction model, started at the true pose.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._geometry import wrap_angle
from semsearch._validation import (
    _short,
    as_float_array,
    check_covariance,
    check_finite_scalar,
    check_positive,
)
from semsearch.mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, merge_grids
from semsearch.mapping.raycast import integrate_scan

__all__ = ["PERFECT_COV", "LogOddsMapper", "PoseDrift", "SlamConfig", "SlamStandIn"]

PERFECT_COV = np.diag([1e-6, 1e-6, 1e-6])
"""Pose covariance reported by the perfect SLAM [m^2, m^2, rad^2] (1 mm, 1 mrad std)."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SlamConfig:
    """Parameters of the SLAM stand-in (module docstring).

    Parameters
    ----------
    perfect : bool
        Zero pose error, covariance :data:`PERFECT_COV` (default False).
    var_along, var_across : float
        Position variance added per metre driven, along and across the heading
        [m^2/m] (defaults 4e-4 each: 2 cm standard deviation after 1 m).
    var_yaw_per_rad : float
        Yaw variance added per radian turned [rad^2/rad] (default 4e-4).
    var_yaw_per_m : float
        Yaw variance added per metre driven [rad^2/m] (default 1e-4).
    var_time : float
        Variance added on every axis per second, moving or not [m^2/s, rad^2/s]
        (default 1e-7).
    initial_cov : (3, 3) array_like
        Covariance of the error at the start (default diag(1e-6, 1e-6, 1e-6)).
    correction_period : float
        Seconds between loop-closure-like corrections (default 5; inf: never).
    correction_cov : (3, 3) array_like
        Covariance R of a correction's fix (default diag(4e-4, 4e-4, 1e-4): 2 cm, 0.01 rad).
    l_free, l_occ, l_min, l_max : float
        Log-odds inverse sensor model and clamp (defaults -0.4, 0.85, -2, 3.5).
    occupied_threshold, free_threshold : float
        Log-odds above which a cell is occupied (default 0.6, one return) and below
        which it is free (default -0.6, two crossing beams).
    jump_times : tuple of float
        Faults (issue #16): simulated times [s] at which the pose estimate jumps by
        ``jump_size`` in a uniformly drawn direction, as at a loop closure that corrects
        drift the belief did not report (the error steps, the reported covariance does
        not; scans after it are mapped at the jumped pose). Default none.
    jump_size : float
        [m] >= 0, the length of each jump (default 0.5).
    reset_times : tuple of float
        Faults: simulated times [s] at which the SLAM restarts its map: every cell unknown
        again (a saved map it started from too), then the scans map it anew; the pose
        belief goes on. Default none.

    Examples
    --------
    >>> SlamConfig().correction_period, SlamConfig(perfect=True).perfect
    (5.0, True)
    """

    perfect: bool = False
    var_along: float = 4e-4
    var_across: float = 4e-4
    var_yaw_per_rad: float = 4e-4
    var_yaw_per_m: float = 1e-4
    var_time: float = 1e-7
    initial_cov: Any = (1e-6, 1e-6, 1e-6)
    correction_period: float = 5.0
    correction_cov: Any = (4e-4, 4e-4, 1e-4)
    l_free: float = -0.4
    l_occ: float = 0.85
    l_min: float = -2.0
    l_max: float = 3.5
    occupied_threshold: float = 0.6
    free_threshold: float = -0.6
    jump_times: tuple[float, ...] = ()
    jump_size: float = 0.5
    reset_times: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for name in ("jump_times", "reset_times"):
            object.__setattr__(self, name, _as_times(name, getattr(self, name)))
        if check_finite_scalar("jump_size", self.jump_size) < 0.0:
            raise ValueError(f"jump_size must be >= 0 [m], got {self.jump_size!r}")
        for name in ("var_along", "var_across", "var_yaw_per_rad", "var_yaw_per_m", "var_time"):
            if check_finite_scalar(name, getattr(self, name)) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        object.__setattr__(self, "initial_cov", _as_cov("initial_cov", self.initial_cov))
        object.__setattr__(self, "correction_cov", _as_cov("correction_cov", self.correction_cov, pd=True))
        period = float(self.correction_period)
        if not period > 0.0:
            raise ValueError(
                f"correction_period must be > 0 [s] (inf: never), got {self.correction_period!r}"
            )
        if not self.l_min <= 0.0 <= self.l_max or not self.free_threshold < self.occupied_threshold:
            raise ValueError(
                "need l_min <= 0 <= l_max and free_threshold < occupied_threshold, got "
                f"l_min={self.l_min!r}, l_max={self.l_max!r}, free_threshold={self.free_threshold!r}, "
                f"occupied_threshold={self.occupied_threshold!r}"
            )


_MAX_FAULT_TIMES = 10_000


def _as_times(name: str, value: Any) -> tuple[float, ...]:
    """A sorted tuple of finite times >= 0 [s] (at most :data:`_MAX_FAULT_TIMES`)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise TypeError(f"{name} must be a sequence of times [s], got {_short(value)}")
    if len(value) > _MAX_FAULT_TIMES:
        raise ValueError(f"{name} holds {len(value)} times, more than {_MAX_FAULT_TIMES}")
    out = []
    for k, v in enumerate(value):
        t = check_finite_scalar(f"{name}[{k}]", v)
        if t < 0.0:
            raise ValueError(f"{name}[{k}] must be >= 0 [s], got {v!r}")
        out.append(t)
    return tuple(sorted(out))


def _due(times: tuple[float, ...], now: float) -> int:
    """How many of the sorted ``times`` [s] have come by ``now`` (within 1e-9 s)."""
    return bisect.bisect_right(times, now + 1e-9)


def _as_cov(name: str, value: Any, pd: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (3,):
        arr = np.diag(arr)
    cov = check_covariance(name, arr, 3, allow_singular=not pd)
    cov.flags.writeable = False
    return cov


class PoseDrift:
    """The pose belief of the SLAM stand-in: estimate = truth + e, e ~ N(0, cov).

    Parameters
    ----------
    config : SlamConfig
    true_pose : (3,) array_like
        The true start pose.
    rng : numpy.random.Generator
        Source of the drift and correction noise.

    Examples
    --------
    >>> drift = PoseDrift(SlamConfig(), [0.0, 0.0, 0.0], rng=np.random.default_rng(0))
    >>> drift.step([0.02, 0.0, 0.0], 0.1)
    >>> bool(drift.cov[0, 0] > SlamConfig().initial_cov[0, 0])
    True
    """

    def __init__(self, config: SlamConfig, true_pose: ArrayLike, *, rng: np.random.Generator):
        if not isinstance(config, SlamConfig):
            raise TypeError(f"config must be a SlamConfig, got {_short(config)}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {_short(rng)}")
        self.config = config
        self.rng = rng
        self.true_pose = as_float_array("true_pose", true_pose, (3,)).copy()
        self.time_since_correction = 0.0
        self.time = 0.0
        self._jumps_done = 0  # of config.jump_times
        if config.perfect:
            self.cov = PERFECT_COV.copy()
            self.error = np.zeros(3)
        else:
            self.cov = np.array(config.initial_cov, dtype=np.float64)
            self.error = _draw(self.cov, rng)

    @property
    def mean(self) -> NDArray[np.float64]:
        """The estimated pose (x, y, yaw), yaw wrapped to (-pi, pi]."""
        m = self.true_pose + self.error
        m[2] = wrap_angle(float(m[2]))
        return m

    def step(self, true_pose: ArrayLike, dt: float) -> None:
        """Advance to the robot's new true pose after ``dt`` [s]: drift, then maybe correct."""
        new = as_float_array("true_pose", true_pose, (3,)).copy()
        dt = check_positive("dt", dt, "s")
        old = self.true_pose
        self.true_pose = new
        self.time += dt
        due = _due(self.config.jump_times, self.time)
        for _ in range(due - self._jumps_done):
            phi = float(self.rng.uniform(0.0, 2.0 * math.pi))
            self.error = self.error + self.config.jump_size * np.array([math.cos(phi), math.sin(phi), 0.0])
        self._jumps_done = due
        if self.config.perfect:
            return
        cfg = self.config
        dist = math.hypot(new[0] - old[0], new[1] - old[1])
        turn = abs(wrap_angle(float(new[2] - old[2])))
        heading = float(old[2]) + 0.5 * wrap_angle(float(new[2] - old[2]))
        c, s = math.cos(heading), math.sin(heading)
        rot = np.array([[c, -s], [s, c]])
        q = np.zeros((3, 3))
        q[:2, :2] = rot @ np.diag([cfg.var_along * dist, cfg.var_across * dist]) @ rot.T
        q[2, 2] = cfg.var_yaw_per_rad * turn + cfg.var_yaw_per_m * dist
        q += cfg.var_time * dt * np.eye(3)
        self.error = self.error + _draw(q, self.rng)
        self.cov = self.cov + q
        self.time_since_correction += dt
        if self.time_since_correction >= cfg.correction_period - 1e-9:
            self.time_since_correction = 0.0
            self._correct()

    def _correct(self) -> None:
        r = np.asarray(self.config.correction_cov)
        v = _draw(r, self.rng)
        gain = np.linalg.solve((self.cov + r).T, self.cov.T).T  # P (P + R)^-1
        eye = np.eye(3)
        self.error = (eye - gain) @ self.error + gain @ v
        new = (eye - gain) @ self.cov
        self.cov = 0.5 * (new + new.T)


def _draw(cov: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """One draw of N(0, cov) (cov PSD) from three standard normals."""
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    out: NDArray[np.float64] = v @ (np.sqrt(np.maximum(w, 0.0)) * rng.standard_normal(3))
    return out


class LogOddsMapper:
    """Occupancy mapping of range scans in log-odds (module docstring).

    Parameters
    ----------
    geometry : OccupancyGrid
        Shape, resolution and origin of the map (its values are ignored).
    config : SlamConfig
    known_map : OccupancyGrid or None
        A saved map in the same world frame to start from (module docstring); None:
        start with every cell unknown.

    Examples
    --------
    >>> geom = OccupancyGrid(data=np.zeros((1, 10), np.int8), resolution=0.1)
    >>> known = geom.with_data(np.array([[0, 0, 0, 0, 0, 0, 0, 1, -1, -1]], np.int8))
    >>> LogOddsMapper(geom, SlamConfig(), known_map=known).grid().data.tolist()
    [[0, 0, 0, 0, 0, 0, 0, 1, -1, -1]]
    >>> m = LogOddsMapper(geom, SlamConfig())
    >>> m.integrate([0.05, 0.05, 0.0], [0.0], [0.45], 2.0)
    >>> m.integrate([0.05, 0.05, 0.0], [0.0], [0.45], 2.0)
    >>> m.grid().data.tolist()
    [[0, 0, 0, 0, 0, 1, -1, -1, -1, -1]]
    """

    def __init__(self, geometry: OccupancyGrid, config: SlamConfig, known_map: OccupancyGrid | None = None):
        if not isinstance(geometry, OccupancyGrid):
            raise TypeError(f"geometry must be an OccupancyGrid, got {_short(geometry)}")
        self.geometry = geometry
        self.config = config
        self.logodds = np.zeros(geometry.shape, dtype=np.float32)
        self._mark = np.zeros(geometry.shape, dtype=np.int8)
        # The tri-state map (built at the first grid()) and the boxes scans touched since.
        self._tri: NDArray[np.int8] | None = None
        self._dirty: list[tuple[int, int, int, int]] = []
        if known_map is not None:
            if not isinstance(known_map, OccupancyGrid):
                raise TypeError(f"known_map must be an OccupancyGrid or None, got {_short(known_map)}")
            empty = geometry.with_data(np.full(geometry.shape, UNKNOWN, np.int8))
            saved = merge_grids(known_map, empty, extent="live").data
            self.logodds[saved == OCCUPIED] = config.l_max
            self.logodds[saved == FREE] = config.l_min

    def reset(self) -> None:
        """Forget the map: every cell unknown (a SLAM restart)."""
        self.logodds[:] = 0.0
        self._mark[:] = 0
        self._tri = None
        self._dirty.clear()

    def integrate(self, pose: ArrayLike, angles: ArrayLike, ranges: ArrayLike, max_range: float) -> None:
        """Add a scan taken at ``pose`` (the *estimated* pose): beam ``angles`` in the
        sensor frame [rad], ``ranges`` [m] with NaN for no return."""
        p = as_float_array("pose", pose, (3,))
        r = np.asarray(ranges, dtype=np.float64)
        # A return lies on the surface, the boundary of the cell behind it; half a cell
        # further in, range noise below half a cell cannot mark the free cell before it.
        offset = 0.5 * self.geometry.resolution
        reach = max_range + offset
        r = np.where(np.isnan(r), reach, r + offset)
        cfg = self.config
        integrate_scan(
            self.logodds, self.geometry, p[:2], np.asarray(angles, dtype=np.float64) + p[2], r, reach,
            l_free=cfg.l_free, l_occ=cfg.l_occ, l_min=cfg.l_min, l_max=cfg.l_max, mark=self._mark,
        )
        # The scan touched cells within ``reach`` of the pose only: the tri-state map needs
        # updating inside that square's cells (grown by one), not over the whole grid.
        corners = p[:2] + reach * np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]])
        rc = self.geometry.world_to_cell(corners)
        h, w = self.logodds.shape
        box = (max(int(rc[:, 0].min()) - 1, 0), min(int(rc[:, 0].max()) + 2, h),
               max(int(rc[:, 1].min()) - 1, 0), min(int(rc[:, 1].max()) + 2, w))
        self._dirty.append(box)

    def grid(self) -> OccupancyGrid:
        """The tri-state map: occupied above, free below the thresholds, unknown between.

        Kept up to date inside the boxes the scans touched since the last call, so a frame
        costs what its scan covers plus one copy of the grid."""
        if self._tri is None:
            self._tri = self._threshold(self.logodds)
        else:
            for r0, r1, c0, c1 in self._dirty:
                if r0 < r1 and c0 < c1:
                    self._tri[r0:r1, c0:c1] = self._threshold(self.logodds[r0:r1, c0:c1])
        self._dirty.clear()
        return self.geometry.with_data(self._tri.copy())

    def _threshold(self, logodds: NDArray[np.float32]) -> NDArray[np.int8]:
        cfg = self.config
        data = np.full(logodds.shape, UNKNOWN, dtype=np.int8)
        data[logodds > cfg.occupied_threshold] = OCCUPIED
        data[logodds < cfg.free_threshold] = FREE
        return data


class SlamStandIn:
    """Pose belief plus log-odds map: one object per episode.

    Parameters
    ----------
    geometry : OccupancyGrid
        Geometry of the map (the true map's).
    true_pose : (3,) array_like
        The robot's true start pose.
    config : SlamConfig, optional
    rng : numpy.random.Generator
        Source of the pose-error noise.
    known_map : OccupancyGrid or None
        Localization in a known map: the saved grid the map starts from (module
        docstring); None (default): mapping from scratch.

    Examples
    --------
    >>> geom = OccupancyGrid(data=np.zeros((20, 20), np.int8), resolution=0.05)
    >>> slam = SlamStandIn(geom, [0.5, 0.5, 0.0], SlamConfig(perfect=True), rng=np.random.default_rng(0))
    >>> slam.pose_mean.tolist()
    [0.5, 0.5, 0.0]
    """

    def __init__(
        self, geometry: OccupancyGrid, true_pose: ArrayLike, config: SlamConfig | None = None,
        *, rng: np.random.Generator, known_map: OccupancyGrid | None = None,
    ):
        self.config = SlamConfig() if config is None else config
        self.pose = PoseDrift(self.config, true_pose, rng=rng)
        self.mapper = LogOddsMapper(geometry, self.config, known_map)
        self._resets_done = 0  # of config.reset_times

    @property
    def pose_mean(self) -> NDArray[np.float64]:
        """Estimated pose (x [m], y [m], yaw [rad])."""
        return self.pose.mean

    @property
    def pose_cov(self) -> NDArray[np.float64]:
        """Reported pose covariance (3, 3)."""
        return self.pose.cov.copy()

    def update(
        self, true_pose: ArrayLike, dt: float | None, angles: ArrayLike, ranges: ArrayLike, max_range: float
    ) -> None:
        """Move the pose belief to ``true_pose`` (``dt`` None: no motion step, e.g. at reset)
        and integrate the scan at the estimated pose."""
        if dt is not None:
            self.pose.step(true_pose, dt)
        due = _due(self.config.reset_times, self.pose.time)
        if due > self._resets_done:  # one restart however many fell in this step
            self._resets_done = due
            self.mapper.reset()
        self.mapper.integrate(self.pose.mean, angles, ranges, max_range)

    def grid(self) -> OccupancyGrid:
        """The SLAM occupancy grid."""
        return self.mapper.grid()
