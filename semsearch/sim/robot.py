"""The simulated robot: a noisy unicycle with a disc footprint that stops at obstacles.

Qian, Fu, Xiao, Section "Virtual-World Study": "Random Gaussian noise is also injected
into the linear and angular velocity of the mobile robot to simulate the motion
uncertainty." The paper gives no values; the defaults here are documented on
:class:`RobotConfig`. Speed limits are those of the authors' robot (0.2 m/s, 0.4 rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._geometry import wrap_angle
from semsearch._validation import _short, as_float_array, check_finite_scalar, check_positive
from semsearch.mapping.grid import FREE, OccupancyGrid
from semsearch.sim import _kernels

__all__ = ["Robot", "RobotConfig", "disc_collides", "unicycle_step", "wrap_angle"]


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotConfig:
    """Parameters of the simulated robot.

    Parameters
    ----------
    radius : float
        Radius of the disc footprint [m] (0.18 default; the issue asks 0.15-0.2).
    max_v : float
        Largest |linear velocity| [m/s]; commands are clipped to it (0.2, the authors' robot).
    max_omega : float
        Largest |angular velocity| [rad/s]; commands are clipped (0.4, the authors' robot).
    v_noise_std : float
        Standard deviation of the Gaussian noise added to a non-zero linear velocity
        command [m/s] (default 0.02, 10 % of the top speed).
    omega_noise_std : float
        Standard deviation of the noise added to a non-zero angular velocity command
        [rad/s] (default 0.04, 10 % of the top turn rate).

    Notes
    -----
    The noise is drawn once per time step and held over it; a zero command component
    gets no noise (a robot told to stand still stands still). The noisy velocity may
    exceed the limit by the noise.

    Examples
    --------
    >>> RobotConfig().radius, RobotConfig().max_v
    (0.18, 0.2)
    """

    radius: float = 0.18
    max_v: float = 0.2
    max_omega: float = 0.4
    v_noise_std: float = 0.02
    omega_noise_std: float = 0.04

    def __post_init__(self) -> None:
        check_positive("radius", self.radius, "m")
        check_positive("max_v", self.max_v, "m/s")
        check_positive("max_omega", self.max_omega, "rad/s")
        for name in ("v_noise_std", "omega_noise_std"):
            if check_finite_scalar(name, getattr(self, name)) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


def unicycle_step(pose: ArrayLike, v: float, omega: float, dt: float) -> NDArray[np.float64]:
    """Exact unicycle motion: the pose after driving (v, omega) for ``dt``.

    Parameters
    ----------
    pose : (3,) array_like
        (x [m], y [m], yaw [rad]).
    v : float
        Linear velocity [m/s].
    omega : float
        Angular velocity [rad/s].
    dt : float
        Duration [s].

    Returns
    -------
    (3,) ndarray of float64
        The new pose, yaw wrapped to (-pi, pi]; along a circular arc (a straight line
        when omega is 0).

    Examples
    --------
    >>> unicycle_step([0.0, 0.0, 0.0], 0.2, 0.0, 0.5).tolist()
    [0.1, 0.0, 0.0]
    >>> np.round(unicycle_step([0.0, 0.0, 0.0], 1.0, np.pi, 1.0), 6).tolist()
    [0.0, 0.63662, 3.141593]
    """
    p = np.asarray(pose, dtype=np.float64)
    x, y, th = float(p[0]), float(p[1]), float(p[2])
    if abs(omega) < 1e-9:
        x += v * dt * math.cos(th + 0.5 * omega * dt)
        y += v * dt * math.sin(th + 0.5 * omega * dt)
    else:
        r = v / omega
        x += r * (math.sin(th + omega * dt) - math.sin(th))
        y -= r * (math.cos(th + omega * dt) - math.cos(th))
    return np.array([x, y, wrap_angle(th + omega * dt)])


def disc_collides(grid: OccupancyGrid, xy: ArrayLike, radius: float) -> bool:
    """True when a disc of ``radius`` [m] at world point ``xy`` overlaps a non-free cell.

    Cells that are occupied or unknown, and everything off the grid, count as obstacles.

    Examples
    --------
    >>> g = OccupancyGrid(data=np.array([[0, 0, 0, 1]], np.int8), resolution=0.5)
    >>> disc_collides(g, [0.75, 0.25], 0.2), disc_collides(g, [1.4, 0.25], 0.2)
    (False, True)
    >>> g2 = OccupancyGrid(data=np.zeros((3, 3), np.int8), resolution=0.5)
    >>> disc_collides(g2, [0.75, 0.75], 0.2)
    False
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)}")
    p = as_float_array("xy", xy, (2,))
    r = check_positive("radius", radius, "m")
    uv = grid._to_grid_frame(p)[0]
    blocked = np.ascontiguousarray(grid.data != FREE)
    return bool(_kernels.disc_collides(blocked, float(uv[0]), float(uv[1]), r, grid.resolution))


class Robot:
    """The true robot: pose, odometer and collision counter on the true map.

    Parameters
    ----------
    occupancy : OccupancyGrid
        The true map; only free cells (0) can be entered.
    pose : (3,) array_like
        Start pose (x [m], y [m], yaw [rad]); the disc must be collision free there.
    config : RobotConfig
        Size, limits and noise.

    Notes
    -----
    :meth:`step` moves in sub-steps of at most half a cell; at the first sub-step whose
    disc would overlap a non-free cell, the robot stays at its last collision-free pose
    for the rest of the step and one collision is counted.

    Examples
    --------
    >>> g = OccupancyGrid(data=np.zeros((20, 20), np.int8), resolution=0.05)
    >>> robot = Robot(g, [0.5, 0.5, 0.0])
    >>> robot.step(0.2, 0.0, 0.1, rng=np.random.default_rng(0))
    False
    >>> round(robot.path_length, 2), robot.collisions
    (0.02, 0)
    """

    def __init__(self, occupancy: OccupancyGrid, pose: ArrayLike, config: RobotConfig | None = None):
        if not isinstance(occupancy, OccupancyGrid):
            raise TypeError(f"occupancy must be an OccupancyGrid, got {_short(occupancy)}")
        self.config = RobotConfig() if config is None else config
        if not isinstance(self.config, RobotConfig):
            raise TypeError(f"config must be a RobotConfig, got {_short(config)}")
        self.occupancy = occupancy
        self._blocked = np.ascontiguousarray(occupancy.data != FREE)
        start = as_float_array("pose", pose, (3,)).copy()
        start[2] = wrap_angle(float(start[2]))
        if self._collides(start):
            raise ValueError(
                f"pose must leave the robot disc (radius {self.config.radius} m) collision free "
                f"on the true map, got pose {start.tolist()}"
            )
        self.pose = start
        self.collisions = 0
        self.path_length = 0.0

    def _collides(self, pose: NDArray[np.float64]) -> bool:
        uv = self.occupancy._to_grid_frame(pose[:2])[0]
        return bool(
            _kernels.disc_collides(
                self._blocked, float(uv[0]), float(uv[1]), self.config.radius, self.occupancy.resolution
            )
        )

    def noisy_velocity(self, v: float, omega: float, *, rng: np.random.Generator) -> tuple[float, float]:
        """The velocity actually driven for a command: clipped to the limits, plus noise."""
        cfg = self.config
        v_c = min(max(check_finite_scalar("v", v), -cfg.max_v), cfg.max_v)
        w_c = min(max(check_finite_scalar("omega", omega), -cfg.max_omega), cfg.max_omega)
        nv, nw = rng.standard_normal(2)
        v_a = v_c + cfg.v_noise_std * nv if v_c != 0.0 else 0.0
        w_a = w_c + cfg.omega_noise_std * nw if w_c != 0.0 else 0.0
        return float(v_a), float(w_a)

    def step(self, v: float, omega: float, dt: float, *, rng: np.random.Generator) -> bool:
        """Drive the command (v [m/s], omega [rad/s]) for ``dt`` [s]; True if it collided."""
        check_positive("dt", dt, "s")
        v_a, w_a = self.noisy_velocity(v, omega, rng=rng)
        n_sub = max(1, math.ceil(abs(v_a) * dt / (0.5 * self.occupancy.resolution)))
        h = dt / n_sub
        pose = self.pose
        for _ in range(n_sub):
            new = unicycle_step(pose, v_a, w_a, h)
            if v_a != 0.0 and self._collides(new):
                self.collisions += 1
                self.pose = pose
                return True
            self.path_length += math.hypot(new[0] - pose[0], new[1] - pose[1])
            pose = new
        self.pose = pose
        return False
