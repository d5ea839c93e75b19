"""Goal forming: mission status, the object of interest, the target states F and the reward.

Qian, Fu, Xiao, Section "Goal Forming and Reward Design" and METHOD.md section 6. At the
start of each planning cycle :func:`select_goal` finds the object of interest
``I = argmax_i p_i(c_T)`` and decides:

- ``p_I(c_T) > 1 - epsilon``: :attr:`MissionStatus.DONE`, stop;
- ``p_I(c_T) <= tau`` (or no object): :attr:`MissionStatus.EXPLORE`, F = the frontier
  cells, reward :func:`~semsearch.planning.rewards.frontier_reward`;
- otherwise: :attr:`MissionStatus.REDUCE_UNCERTAINTY` of o_I, F = its visibility region
  V, reward :func:`~semsearch.planning.rewards.visibility_reward`.

What the paper leaves open, decided here:

- **FAILED.** Exploring is called for but no frontier edge of at least ``delta`` cells is
  left: if uncertainty reduction is enabled and the object of interest is still a
  *candidate* (``p_I(c_T) > epsilon``, i.e. not ruled out, mirroring DONE's
  ``> 1 - epsilon``) with a non-empty visibility region, the goal falls back to
  REDUCE_UNCERTAINTY of it; otherwise the status is :attr:`MissionStatus.FAILED`.
  Likewise, when uncertainty reduction is called for but the object's visibility region
  is empty (no free cell sees it), the goal falls back to EXPLORE, and to FAILED when
  there is no frontier either.
- **Ablations.** ``params.use_semantic_prior = False`` (Method-S): every room gets
  :data:`UNIFORM_ROOM_PROBABILITY` (the constant of ``SemanticPrior.uniform()``) and the
  prior is not queried. ``params.use_uncertainty_reduction = False`` (Method-UR):
  REDUCE_UNCERTAINTY is never chosen; the robot explores until DONE (or FAILED).
- **Target name.** ``p_i(c_T)`` is the object's class probability at the target's index
  in ``fused_map.classes``. When the target is not one of those names and the prior can
  resolve aliases (``SemanticPrior.canonical_class``), the map classes that stand for the
  same knowledge-base class are used (their probabilities summed: ``"tv"`` and
  ``"tv_monitor"`` are one class). A target that matches no map class is a ValueError.
- **Visibility.** V = ``visibility_model(grid, o_I.mean, d_min, d_max)`` with
  ``(d_min, d_max) = visibility_range``, default :data:`DEFAULT_VISIBILITY_RANGE`
  (0.1, 5.0) m, the simulator's detector range (the paper gives no value). The default
  model makes the obstacle the object sits on see-through within 0.25 m
  (:func:`semsearch.mapping.visibility.visibility_region`).
- **Rooms.** ``P(c_T | E_j, r_j) = prior.target_probability(target, E_j)`` with ``E_j``
  the evidence of room ``r_j``: ``prior.evidence_from_objects(class probs of the objects
  whose room_id is r_j, fused_map.classes, lambda_=params.lambda_)`` (the paper's lambda
  rule, applied directly when the prior has no ``evidence_from_objects``). Class names
  are passed as they are; the prior maps them onto its vocabulary with its alias
  table. Room 0 ("no room") is treated like any room: on a map without rooms, all
  objects are the evidence of every edge. One query per distinct room.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._validation import _short, as_float_array, check_covariance, readonly
from semsearch.mapping.frontiers import FrontierEdge, detect_frontiers
from semsearch.mapping.fused import FusedMap
from semsearch.mapping.visibility import visibility_region
from semsearch.params import SearchParams
from semsearch.planning.rewards import frontier_weights, gaussian_reward
from semsearch.protocols import FrontierDetector, RewardBuilder, TargetPriorLike, VisibilityModel

__all__ = [
    "DEFAULT_VISIBILITY_RANGE",
    "UNIFORM_ROOM_PROBABILITY",
    "Goal",
    "MissionStatus",
    "object_target_probabilities",
    "room_target_probabilities",
    "select_goal",
]

#: ``P(c_T | E, r)`` of every room under Method-S (``SemanticPrior.uniform()``'s value).
UNIFORM_ROOM_PROBABILITY = 0.5

#: ``(d_min, d_max)`` of the visibility region [m]: the simulator's detector range.
DEFAULT_VISIBILITY_RANGE = (0.1, 5.0)


class MissionStatus(enum.Enum):
    """The intermediate goal of one planning cycle."""

    #: The object of interest is the target with probability > 1 - epsilon: stop.
    DONE = "done"
    #: Explore the frontier where the target is likely.
    EXPLORE = "explore"
    #: Observe the object of interest from its visibility region.
    REDUCE_UNCERTAINTY = "reduce_uncertainty"
    #: Nothing left to explore and no candidate object to observe.
    FAILED = "failed"


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Goal:
    """The outcome of goal forming: what the planner is given.

    Parameters
    ----------
    status : MissionStatus
        The intermediate goal.
    object_id : int or None
        Id of the object of interest o_I; None when the map holds no object.
    object_probability : float
        ``p_I(c_T)``, the object of interest's probability of the target class (0 when
        there is no object).
    target_mask : (H, W) ndarray of bool
        The target states F: frontier cells (EXPLORE), the visibility region
        (REDUCE_UNCERTAINTY), empty otherwise. Stored read-only.
    reward : (H, W) ndarray of float64
        ``R(s')`` per cell, >= 0; zero for DONE and FAILED. Stored read-only.
    edges : tuple of FrontierEdge
        The frontier edges used (EXPLORE), else empty.
    edge_probabilities : (m,) ndarray of float64
        ``P(c_T | E, r_j)`` of each edge (EXPLORE), else empty.
    reason : str
        Why this status was chosen, for logs.

    Examples
    --------
    >>> g = Goal(status=MissionStatus.FAILED, object_id=None, object_probability=0.0,
    ...          target_mask=np.zeros((2, 2), bool), reward=np.zeros((2, 2)))
    >>> g.status.value, g.edges, g.edge_probabilities.shape
    ('failed', (), (0,))
    """

    status: MissionStatus
    object_id: int | None
    object_probability: float
    target_mask: NDArray[np.bool_]
    reward: NDArray[np.float64]
    edges: tuple[FrontierEdge, ...] = ()
    edge_probabilities: NDArray[np.float64] = None  # type: ignore[assignment]
    reason: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.status, MissionStatus):
            raise TypeError(f"status must be a MissionStatus, got {_short(self.status)}")
        mask = np.asarray(self.target_mask)
        if mask.dtype != np.bool_ or mask.ndim != 2:
            raise ValueError(f"target_mask must be an (H, W) bool mask, got {mask.dtype} {mask.shape}")
        reward = as_float_array("reward", self.reward)
        if reward.shape != mask.shape:
            raise ValueError(f"reward must have target_mask's shape {mask.shape}, got {reward.shape}")
        edges = tuple(self.edges)
        probs = self.edge_probabilities
        probs = np.zeros(0) if probs is None else as_float_array("edge_probabilities", probs, (len(edges),))
        object.__setattr__(self, "target_mask", readonly(mask))
        object.__setattr__(self, "reward", readonly(reward))
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "edge_probabilities", readonly(probs))
        object.__setattr__(self, "object_probability", float(self.object_probability))


# --------------------------------------------------------------------------- helpers


def _target_columns(fused_map: FusedMap, target: str, prior: Any) -> list[int]:
    """Indices of ``fused_map.classes`` that stand for ``target``."""
    classes = fused_map.classes
    if target in classes:
        return [classes.index(target)]
    canonical = getattr(prior, "canonical_class", None)
    if callable(canonical):
        try:
            want = canonical(target)
        except ValueError:
            want = None
        if want is not None:
            cols = []
            for i, c in enumerate(classes):
                try:
                    if canonical(c) == want:
                        cols.append(i)
                except ValueError:
                    continue
            if cols:
                return cols
    raise ValueError(
        f"target must be one of the map's classes {list(classes)} (or an alias of one that "
        f"the prior resolves), got {target!r}"
    )


def object_target_probabilities(
    fused_map: FusedMap, target: str, prior: Any = None
) -> NDArray[np.float64]:
    """``p_i(c_T)`` of every object of the map, in ``fused_map.objects`` order: the
    probability that object i is a target, P(exists) x p_i(c_T | exists) (its
    ``existence`` times its class probability of the target).

    Parameters
    ----------
    fused_map : FusedMap
        The fused map E_t.
    target : str
        The target class: one of ``fused_map.classes``, or a name that ``prior``'s
        ``canonical_class`` maps onto some of them.
    prior : object, optional
        A prior with ``canonical_class`` (``SemanticPrior``) for alias look-up.

    Returns
    -------
    (N,) ndarray of float64

    Raises
    ------
    ValueError
        If ``target`` matches no class of the map.

    Examples
    --------
    >>> from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
    >>> grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
    >>> cup = MapObject(id=0, mean=[1.0, 1.0], cov=np.eye(2) * 0.01, class_probs=[0.7, 0.3])
    >>> fused = FusedMap(grid=grid, classes=("cup", "tv"), objects=(cup,))
    >>> object_target_probabilities(fused, "tv").tolist()
    [0.3]
    """
    cols = _target_columns(fused_map, target, prior)
    if not fused_map.objects:
        return np.zeros(0)
    probs = np.array([o.class_probs for o in fused_map.objects])
    exists = np.array([o.existence for o in fused_map.objects])
    return np.asarray(np.clip(probs[:, cols].sum(axis=1) * exists, 0.0, 1.0), dtype=np.float64)


def _threshold_evidence(class_probs: Any, classes: Sequence[str], lambda_: float = 0.5) -> set[str]:
    probs = np.asarray(class_probs, dtype=np.float64).reshape(-1, len(classes))
    hit = np.any(probs > lambda_, axis=0)
    return {classes[int(k)] for k in np.flatnonzero(hit)}


def room_target_probabilities(
    fused_map: FusedMap,
    target: str,
    prior: TargetPriorLike,
    room_ids: Sequence[int],
    params: SearchParams | None = None,
) -> dict[int, float]:
    """``P(c_T | E_r, r)`` for each room id in ``room_ids`` (one prior query per room).

    Parameters
    ----------
    fused_map : FusedMap
        Its objects (with their ``room_id``) give each room's evidence.
    target : str
        The target class, passed to the prior as given.
    prior : TargetPriorLike
        ``target_probability(target, evidence)``; its ``evidence_from_objects`` is used
        when present (module docstring).
    room_ids : sequence of int
        The rooms to look up.
    params : SearchParams, optional
        ``lambda_`` and ``use_semantic_prior``; defaults ``SearchParams()``.

    Returns
    -------
    dict int -> float
        In [0, 1]; :data:`UNIFORM_ROOM_PROBABILITY` for every room under Method-S.

    Raises
    ------
    ValueError
        If the prior answers something outside [0, 1].

    Examples
    --------
    >>> class Half:
    ...     def target_probability(self, target, evidence=()):
    ...         return 0.9 if "toilet" in evidence else 0.1
    >>> from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
    >>> grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
    >>> loo = MapObject(id=0, mean=[0.2, 0.2], cov=np.eye(2) * 0.01, class_probs=[0.8, 0.2],
    ...                 room_id=1)
    >>> fused = FusedMap(grid=grid, classes=("toilet", "towel"), objects=(loo,))
    >>> room_target_probabilities(fused, "towel", Half(), [1, 2])
    {1: 0.9, 2: 0.1}
    """
    p = SearchParams() if params is None else params
    out: dict[int, float] = {}
    if not p.use_semantic_prior:
        return {int(r): UNIFORM_ROOM_PROBABILITY for r in room_ids}
    evidence_fn = getattr(prior, "evidence_from_objects", None)
    if not callable(evidence_fn):
        evidence_fn = _threshold_evidence
    classes = fused_map.classes
    for r in room_ids:
        rid = int(r)
        if rid in out:
            continue
        objs = fused_map.objects_in_room(rid)
        # P(an object of class c exists): the class distribution times the existence.
        probs = np.array([o.class_probs * o.existence for o in objs]).reshape(len(objs), len(classes))
        evidence = evidence_fn(probs, classes, lambda_=p.lambda_)
        value = float(prior.target_probability(target, evidence))
        if not (0.0 <= value <= 1.0):
            raise ValueError(
                f"prior.target_probability({target!r}, {sorted(evidence)!r}) must lie in [0, 1], "
                f"got {value!r}"
            )
        out[rid] = value
    return out


def _grid_cov(pose_cov: Any, yaw: float) -> NDArray[np.float64]:
    arr = np.asarray(pose_cov, dtype=np.float64) if not isinstance(pose_cov, (str, bytes)) else None
    if arr is None or arr.shape not in ((2, 2), (3, 3)):
        shape = None if arr is None else arr.shape
        raise ValueError(f"pose_cov must be a (3, 3) pose or (2, 2) position covariance, got shape {shape}")
    cov = check_covariance("pose_cov", arr, arr.shape[0])[:2, :2]
    if yaw == 0.0:
        return cov
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s], [-s, c]])  # world -> grid axes
    out = rot @ cov @ rot.T
    return 0.5 * (out + out.T)


def _check_mask(name: str, value: Any, shape: tuple[int, int]) -> NDArray[np.bool_]:
    arr = np.asarray(value)
    if arr.dtype != np.bool_ or arr.shape != shape:
        raise ValueError(f"{name} must return an (H, W) = {shape} bool mask, got {arr.dtype} {arr.shape}")
    return arr


def _check_reward(value: Any, shape: tuple[int, int]) -> NDArray[np.float64]:
    arr = as_float_array("reward_builder result", value)
    if arr.shape != shape:
        raise ValueError(f"reward_builder must return an (H, W) = {shape} image, got shape {arr.shape}")
    if np.any(arr < 0.0):
        raise ValueError(f"reward_builder must return rewards >= 0, got minimum {float(arr.min())!r}")
    return arr


# --------------------------------------------------------------------------- goal forming


def select_goal(
    fused_map: FusedMap,
    target: str,
    prior: TargetPriorLike,
    params: SearchParams,
    pose_cov: ArrayLike,
    *,
    visibility_range: tuple[float, float] = DEFAULT_VISIBILITY_RANGE,
    frontier_detector: FrontierDetector = detect_frontiers,
    visibility_model: VisibilityModel = visibility_region,
    reward_builder: RewardBuilder = gaussian_reward,
) -> Goal:
    """The intermediate goal of this planning cycle, with its target states and reward.

    Parameters
    ----------
    fused_map : FusedMap
        The fused map E_t (grid, objects with their rooms, room labels).
    target : str
        The target class c_T (module docstring: how it is matched).
    prior : TargetPriorLike
        The semantic prior (``SemanticPrior``, ``UniformPrior`` or any object with
        ``target_probability(target, evidence)``).
    params : SearchParams
        epsilon, tau, lambda_, delta and the ablation switches.
    pose_cov : (3, 3) or (2, 2) array_like
        Covariance of the robot's pose (x, y, yaw) [m^2, rad^2] or position [m^2], world
        frame; its xy block is the position Gaussian of the rewards.
    visibility_range : (float, float)
        ``(d_min, d_max)`` of the visibility region [m].
    frontier_detector : FrontierDetector
        Called as ``frontier_detector(grid, rooms, params.delta)``.
    visibility_model : VisibilityModel
        Called as ``visibility_model(grid, o_I.mean, d_min, d_max)``.
    reward_builder : RewardBuilder
        Called as ``reward_builder(weights, cov_xy, resolution)`` with the covariance
        rotated into the grid's axes.

    Returns
    -------
    Goal

    Raises
    ------
    TypeError, ValueError
        On bad arguments, an unknown target, or a plug-in returning the wrong shape.

    Notes
    -----
    Qian, Fu, Xiao, Section "Goal Forming and Reward Design"; the module docstring lists
    the decisions on FAILED, the ablations, target names and rooms.

    Examples
    --------
    >>> from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
    >>> from semsearch.params import SearchParams
    >>> class Flat:
    ...     def target_probability(self, target, evidence=()):
    ...         return 0.3
    >>> data = np.zeros((30, 40), np.int8); data[:, 30:] = -1          # unknown to the east
    >>> grid = OccupancyGrid(data=data, resolution=0.1)
    >>> tv = MapObject(id=4, mean=[1.0, 1.5], cov=np.eye(2) * 0.01, class_probs=[0.6, 0.4])
    >>> fused = FusedMap(grid=grid, classes=("cup", "tv"), objects=(tv,))
    >>> goal = select_goal(fused, "tv", Flat(), SearchParams(), np.eye(3) * 0.01)
    >>> goal.status, goal.object_id, goal.edge_probabilities.tolist(), int(goal.target_mask.sum())
    (<MissionStatus.EXPLORE: 'explore'>, 4, [0.3], 30)
    >>> tv = MapObject(id=4, mean=[1.0, 1.5], cov=np.eye(2) * 0.01, class_probs=[0.3, 0.7])
    >>> fused = FusedMap(grid=grid, classes=("cup", "tv"), objects=(tv,))
    >>> select_goal(fused, "tv", Flat(), SearchParams(), np.eye(3) * 0.01).status.name
    'REDUCE_UNCERTAINTY'
    """
    if not isinstance(fused_map, FusedMap):
        raise TypeError(f"fused_map must be a FusedMap, got {_short(fused_map)} ({type(fused_map).__name__})")
    if not isinstance(target, str) or not target:
        raise TypeError(f"target must be a non-empty class name (str), got {_short(target)}")
    if not isinstance(params, SearchParams):
        raise TypeError(f"params must be a SearchParams, got {_short(params)} ({type(params).__name__})")
    try:
        d_min, d_max = (float(v) for v in visibility_range)
    except (TypeError, ValueError):
        raise ValueError(f"visibility_range must be (d_min, d_max) [m], got {visibility_range!r}") from None
    if not (0.0 <= d_min <= d_max and d_max > 0.0 and math.isfinite(d_max)):
        raise ValueError(
            f"visibility_range must be (d_min, d_max) with 0 <= d_min <= d_max, d_max > 0 [m], "
            f"got {visibility_range!r}"
        )
    grid = fused_map.grid
    shape = grid.shape
    cov = _grid_cov(pose_cov, grid.origin[2])

    p_obj = object_target_probabilities(fused_map, target, prior)
    if p_obj.size:
        i_best = int(np.argmax(p_obj))  # the first object on ties
        obj = fused_map.objects[i_best]
        object_id: int | None = obj.id
        p_best = float(p_obj[i_best])
    else:
        obj = None
        object_id = None
        p_best = 0.0
    empty_mask = np.zeros(shape, dtype=bool)
    zeros = np.zeros(shape)

    def goal(status: MissionStatus, mask: NDArray[np.bool_], reward: NDArray[np.float64], reason: str,
             edges: Sequence[FrontierEdge] = (), probs: Any = None) -> Goal:
        return Goal(status=status, object_id=object_id, object_probability=p_best, target_mask=mask,
                    reward=reward, edges=tuple(edges), edge_probabilities=probs, reason=reason)

    if obj is not None and p_best > 1.0 - params.epsilon:
        return goal(MissionStatus.DONE, empty_mask, zeros,
                    f"p_I(c_T) = {p_best:.4g} > 1 - epsilon = {1.0 - params.epsilon:.4g}")

    region: NDArray[np.bool_] | None = None

    def reduce_goal(why: str) -> Goal | None:
        nonlocal region
        assert obj is not None
        if region is None:
            region = _check_mask("visibility_model", visibility_model(grid, obj.mean, d_min, d_max), shape)
        if not region.any():
            return None
        reward = _check_reward(reward_builder(region.astype(np.float64), cov, grid.resolution), shape)
        return goal(MissionStatus.REDUCE_UNCERTAINTY, region, reward, why)

    fallback_note = ""
    if obj is not None and p_best > params.tau and params.use_uncertainty_reduction:
        out = reduce_goal(f"tau = {params.tau:.4g} < p_I(c_T) = {p_best:.4g} <= 1 - epsilon")
        if out is not None:
            return out
        fallback_note = ", but the object of interest's visibility region is empty"

    edges = list(frontier_detector(grid, fused_map.rooms, params.delta))
    if edges:
        for j, e in enumerate(edges):
            if not isinstance(e, FrontierEdge):
                raise TypeError(f"frontier_detector must return FrontierEdge objects, got {_short(e)} at {j}")
        rooms = room_target_probabilities(fused_map, target, prior, [e.room_id for e in edges], params)
        probs = np.array([rooms[e.room_id] for e in edges], dtype=np.float64)
        weights = frontier_weights(edges, probs, shape=shape)
        mask = np.zeros(shape, dtype=bool)
        for e in edges:
            mask[e.cells[:, 0], e.cells[:, 1]] = True
        reward = _check_reward(reward_builder(weights, cov, grid.resolution), shape)
        if obj is None:
            why = "no object in the map"
        elif p_best <= params.tau:
            why = f"p_I(c_T) = {p_best:.4g} <= tau = {params.tau:.4g}"
        elif not params.use_uncertainty_reduction:
            why = f"p_I(c_T) = {p_best:.4g} > tau, uncertainty reduction disabled (Method-UR)"
        else:
            why = f"p_I(c_T) = {p_best:.4g} > tau{fallback_note}"
        return goal(MissionStatus.EXPLORE, mask, reward, why, edges, probs)

    if obj is not None and params.use_uncertainty_reduction and p_best > params.epsilon:
        out = reduce_goal(
            f"no frontier edge of >= {params.delta} cells left; candidate p_I(c_T) = {p_best:.4g} > "
            f"epsilon = {params.epsilon:.4g}"
        )
        if out is not None:
            return out
    return goal(
        MissionStatus.FAILED, empty_mask, zeros,
        f"no frontier edge of >= {params.delta} cells left and no candidate object "
        f"(p_I(c_T) = {p_best:.4g}, epsilon = {params.epsilon:.4g}{fallback_note})",
    )
