"""The plug-in points of goal forming: frontier detectors, visibility models, reward builders.

Each Protocol has one method, ``__call__``, so a plain function with the same parameters
conforms (STYLE.md section 4). The defaults are
:func:`semsearch.mapping.frontiers.detect_frontiers`,
:func:`semsearch.mapping.visibility.visibility_region` and
:func:`semsearch.planning.rewards.gaussian_reward`;
:func:`semsearch.planning.goals.select_goal` takes them as keyword arguments.
:mod:`semsearch.testing` has a conformance checker for each (``check_frontier_detector``,
``check_visibility_model``, ``check_reward_builder``).

:class:`TargetPriorLike` is the part of a semantic prior that goal forming queries
(``semsearch.prior.SemanticPrior`` and ``UniformPrior`` conform); planning receives the
prior through it and never imports :mod:`semsearch.prior`.

Conventions (METHOD.md section 1): grids are ``(H, W)``, indexed ``[row, col]``, row
growing with +y; masks are bool, rewards and probabilities float64.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from semsearch.mapping.frontiers import FrontierEdge
    from semsearch.mapping.grid import OccupancyGrid

__all__ = ["FrontierDetector", "RewardBuilder", "TargetPriorLike", "VisibilityModel"]


class FrontierDetector(Protocol):
    """Frontier edges of an occupancy grid (the paper's frontier region F_t).

    Called as ``detector(grid, rooms, min_size)``; returns the edges, each a
    :class:`~semsearch.mapping.frontiers.FrontierEdge` whose ``cells`` are free cells of
    ``grid``, edges pairwise disjoint, none smaller than ``min_size`` cells, and whose
    ``room_id`` is a label of ``rooms`` (0 when ``rooms`` is None).
    """

    def __call__(
        self,
        grid: OccupancyGrid,
        rooms: NDArray[np.integer] | None = None,
        min_size: int = 15,
    ) -> Sequence[FrontierEdge]: ...


class VisibilityModel(Protocol):
    """Visibility region of a point: where the robot can see it from.

    Called as ``model(grid, point_xy, d_min, d_max)`` with the point in the world frame
    [m] and the sensing range [m]; returns an ``(H, W)`` bool mask of free cells whose
    centre lies within ``[d_min, d_max]`` of the point.
    """

    def __call__(
        self, grid: OccupancyGrid, point_xy: ArrayLike, d_min: float, d_max: float
    ) -> NDArray[np.bool_]: ...


class RewardBuilder(Protocol):
    """Reward image of a weighted target image under the robot's position uncertainty.

    Called as ``builder(weights, cov_xy, resolution)``: ``weights`` is ``(H, W)``
    float64 >= 0 (the weighted indicator image of the goal: ``P(c_T | E, r_j) |e_j|`` on
    the cells of frontier edge j, or 1 on the visibility region), ``cov_xy`` the
    ``(2, 2)`` covariance of the robot's position [m^2] in the grid's axes (x along the
    columns, y along the rows), ``resolution`` the cell side [m]. Returns the ``(H, W)``
    float64 >= 0 image ``R(s') = sum_c P(x = c | s') weights[c]``.
    """

    def __call__(
        self, weights: NDArray[np.float64], cov_xy: NDArray[np.float64], resolution: float
    ) -> NDArray[np.float64]: ...


class TargetPriorLike(Protocol):
    """What goal forming asks a semantic prior: ``P(c_T | E_i, r_i)`` of a room.

    ``target_probability(target, evidence)`` with ``evidence`` the set of class names
    present in the room; returns a probability in [0, 1]. A prior may also offer
    ``evidence_from_objects(class_probs, classes, lambda_=...)`` (the paper's lambda
    rule); goal forming uses it when present.
    """

    def target_probability(self, target: str, evidence: Iterable[str] = ()) -> float: ...
