"""Semantic SLAM metrics of an object map against the true world (the paper's Table and plots).

Qian, Fu, Xiao, Section "Semantic SLAM results". The estimated objects of a map are matched
one-to-one to the true objects by position (:func:`match_objects`); over the matched pairs
we report the median, mean and RMSE of the position error [m] and the cross entropy of the
class belief against the true class; over all map objects the class entropy and the A-, D-
and E-optimality of the position covariances (:func:`slam_metrics`, :class:`SlamMetrics`).
:class:`SlamTracer` samples these along an episode (as ``run_episode``'s ``on_step``) and
keeps snapshots of the object beliefs for the covariance "bells" figure.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment
from scipy.special import entr

from semsearch._validation import _short, as_float_array, check_nonnegative, check_positive
from semsearch.mapping.objects import MapObject
from semsearch.sim.world import WorldObject

__all__ = [
    "PROBABILITY_FLOOR",
    "SLAM_FIELDS",
    "SlamMetrics",
    "SlamTracer",
    "match_objects",
    "slam_metrics",
]

PROBABILITY_FLOOR: float = 1e-12
"""Smallest class probability used in the cross entropy: ``-log(max(p, floor))``."""


# --------------------------------------------------------------------------- matching


def _check_max_distance(value: Any) -> float:
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        if float(value) == math.inf:
            return math.inf
    return check_positive("max_distance", value, "m")


def match_objects(est_xy: ArrayLike, true_xy: ArrayLike, max_distance: float = 1.0) -> list[tuple[int, int]]:
    """One-to-one matching of estimated to true object positions (Hungarian, position only).

    Parameters
    ----------
    est_xy : (N, 2) array_like
        Estimated object positions [m], world frame (N may be 0).
    true_xy : (M, 2) array_like
        True object positions [m], world frame (M may be 0).
    max_distance : float
        Gate [m], > 0 (``inf`` allowed): pairs farther apart are never matched.

    Returns
    -------
    list of (int, int)
        Pairs ``(i, j)`` of an estimated index and a true index, sorted by ``i``.

    Raises
    ------
    TypeError, ValueError
        On malformed arrays or a non-positive ``max_distance``; the message names it.

    Notes
    -----
    The matching has the most pairs within the gate and, among those, the least total
    Euclidean distance: the Hungarian algorithm (``scipy.optimize.linear_sum_assignment``)
    runs on the distance matrix with every out-of-gate entry replaced by a cost larger
    than any sum of in-gate distances, and the out-of-gate pairs it still has to assign
    are dropped. Only positions are used, not classes: a class-aware matching would pair
    each estimate with a true object of its believed class and so bias the cross entropy
    of :func:`slam_metrics` towards zero. Qian, Fu, Xiao, Section "Semantic SLAM results".

    Examples
    --------
    >>> match_objects([[0.0, 0.0], [5.0, 5.0]], [[5.1, 5.0], [0.2, 0.0], [9.0, 9.0]])
    [(0, 1), (1, 0)]
    >>> match_objects([[0.0, 0.0]], [[3.0, 0.0]], max_distance=1.0)
    []
    """
    gate = _check_max_distance(max_distance)
    est = as_float_array("est_xy", est_xy, (None, 2))
    true = as_float_array("true_xy", true_xy, (None, 2))
    if est.shape[0] == 0 or true.shape[0] == 0:
        return []
    dist = np.hypot(est[:, None, 0] - true[None, :, 0], est[:, None, 1] - true[None, :, 1])
    inside = dist <= gate
    if not inside.any():
        return []
    big = 1.0 + 2.0 * float(min(est.shape[0], true.shape[0])) * float(dist[inside].max())
    cost = np.where(inside, dist, big)
    rows, cols = linear_sum_assignment(cost)
    return sorted((int(i), int(j)) for i, j in zip(rows, cols) if inside[i, j])


# --------------------------------------------------------------------------- metrics


def _json_float(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


@dataclass(frozen=True, slots=True, kw_only=True)
class SlamMetrics:
    """Semantic SLAM metrics of one object map at one instant.

    Parameters
    ----------
    n_objects : int
        Number of map objects.
    n_matched : int
        Number of them matched to a true object (:func:`match_objects`).
    pos_err_median, pos_err_mean, pos_err_rmse : float
        Median, mean and root mean square of the position error ``|mu_i - p_i|`` [m] over
        the matched objects; NaN when none is matched.
    cross_entropy : float
        Mean over the matched objects of ``-log p_i(true class)`` [nats]; NaN when none.
    entropy : float
        Mean over all objects of the class entropy ``-sum_c p_i(c) log p_i(c)`` [nats];
        NaN when there are no objects.
    a_opt, d_opt, e_opt : float
        Mean over all objects of the trace [m^2], determinant [m^4] and largest
        eigenvalue [m^2] of the position covariance; NaN when there are no objects.

    Examples
    --------
    >>> m = SlamMetrics(n_objects=0, n_matched=0, pos_err_median=math.nan, pos_err_mean=math.nan,
    ...                 pos_err_rmse=math.nan, cross_entropy=math.nan, entropy=math.nan,
    ...                 a_opt=math.nan, d_opt=math.nan, e_opt=math.nan)
    >>> m.to_dict()["pos_err_mean"] is None
    True
    """

    n_objects: int
    n_matched: int
    pos_err_median: float
    pos_err_mean: float
    pos_err_rmse: float
    cross_entropy: float
    entropy: float
    a_opt: float
    d_opt: float
    e_opt: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain JSON types: ints, floats, and ``None`` for NaN."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = int(v) if f.name.startswith("n_") else _json_float(float(v))
        return out


SLAM_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(SlamMetrics))
"""The field names of :class:`SlamMetrics`, in order."""


def _check_sequence(name: str, value: Any, kind: type) -> tuple[Any, ...]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise TypeError(f"{name} must be a sequence of {kind.__name__}, got {_short(value)}")
    items = tuple(value)
    for k, item in enumerate(items):
        if not isinstance(item, kind):
            raise TypeError(
                f"{name}[{k}] must be a {kind.__name__}, got {_short(item)} ({type(item).__name__})"
            )
    return items


def slam_metrics(
    objects: Sequence[MapObject],
    classes: Sequence[str],
    truth: Sequence[WorldObject],
    *,
    max_distance: float = 1.0,
) -> SlamMetrics:
    """Semantic SLAM metrics of an object map against the true objects.

    Parameters
    ----------
    objects : sequence of MapObject
        The map's objects (``FusedMap.objects``).
    classes : sequence of str
        The vocabulary of their ``class_probs`` (``FusedMap.classes``); may be empty only
        when ``objects`` is.
    truth : sequence of WorldObject
        The true objects (``World.objects``).
    max_distance : float
        Matching gate [m] of :func:`match_objects`.

    Returns
    -------
    SlamMetrics

    Raises
    ------
    TypeError, ValueError
        On a malformed argument (wrong element type, ``class_probs`` of another length
        than ``classes``, duplicate class names); the message names it and the value.

    Notes
    -----
    Qian, Fu, Xiao, Section "Semantic SLAM results". The position errors and the cross
    entropy ``-(1/n) sum_i sum_c p_i^gt(c) log p_i(c)`` are over the n matched objects
    (an unmatched estimate has no true position or class); the class entropy and the
    covariance optimality criteria (A: sum of eigenvalues, D: product, E: largest) are
    averaged over all map objects, since they need no truth. The probability in the cross
    entropy is floored at :data:`PROBABILITY_FLOOR` (so one zero does not make it
    infinite), and a true class missing from ``classes`` counts as that floor, ``-log
    1e-12 = 27.6`` nats. Entropies use the natural log, with ``0 log 0 = 0``.

    Examples
    --------
    >>> obj = MapObject(id=0, mean=[1.3, 0.0], cov=np.diag([0.01, 0.04]), class_probs=[1.0, 0.0])
    >>> true = WorldObject(id=1, cls="Sofa", xy=(1.0, 0.0))
    >>> m = slam_metrics([obj], ["Sofa", "Bed"], [true])
    >>> round(m.pos_err_mean, 6), m.cross_entropy, m.entropy, round(m.a_opt, 6), round(m.e_opt, 6)
    (0.3, 0.0, 0.0, 0.05, 0.04)
    """
    gate = _check_max_distance(max_distance)
    objs = _check_sequence("objects", objects, MapObject)
    names = _check_sequence("classes", classes, str)
    if len(set(names)) != len(names):
        raise ValueError(f"classes must be unique, got {list(names)!r}")
    if objs and not names:
        raise ValueError(f"classes must not be empty when there are objects, got {list(names)!r}")
    true = _check_sequence("truth", truth, WorldObject)
    for k, o in enumerate(objs):
        if o.class_probs.shape[0] != len(names):
            raise ValueError(
                f"objects[{k}].class_probs must have len(classes) = {len(names)} entries, "
                f"got {o.class_probs.shape[0]}"
            )
    nan = math.nan
    if not objs:
        return SlamMetrics(
            n_objects=0, n_matched=0, pos_err_median=nan, pos_err_mean=nan, pos_err_rmse=nan,
            cross_entropy=nan, entropy=nan, a_opt=nan, d_opt=nan, e_opt=nan,
        )
    est_xy = np.array([o.mean for o in objs], dtype=np.float64)
    true_xy = np.array([o.xy for o in true], dtype=np.float64).reshape(-1, 2)
    pairs = match_objects(est_xy, true_xy, gate)

    index = {c: k for k, c in enumerate(names)}
    if pairs:
        err = np.array([math.hypot(*(est_xy[i] - true_xy[j])) for i, j in pairs])
        probs = np.array(
            [objs[i].class_probs[index[true[j].cls]] if true[j].cls in index else 0.0 for i, j in pairs]
        )
        med, mean = float(np.median(err)), float(np.mean(err))
        rmse = float(np.sqrt(np.mean(err * err)))
        ce = float(np.mean(-np.log(np.maximum(probs, PROBABILITY_FLOOR))))
    else:
        med = mean = rmse = ce = nan

    ent = float(np.mean([entr(o.class_probs).sum() for o in objs]))
    eig = np.array([np.linalg.eigvalsh(o.cov) for o in objs])  # (n, 2), ascending
    eig = np.maximum(eig, 0.0)
    return SlamMetrics(
        n_objects=len(objs),
        n_matched=len(pairs),
        pos_err_median=med,
        pos_err_mean=mean,
        pos_err_rmse=rmse,
        cross_entropy=ce,
        entropy=ent,
        a_opt=float(np.mean(eig.sum(axis=1))),
        d_opt=float(np.mean(eig.prod(axis=1))),
        e_opt=float(np.mean(eig[:, -1])),
    )


# --------------------------------------------------------------------------- tracer


def _object_record(o: MapObject) -> dict[str, Any]:
    return {
        "id": int(o.id),
        "mean": [float(v) for v in o.mean],
        "cov": [[float(v) for v in row] for row in o.cov],
        "class_probs": [float(v) for v in o.class_probs],
        "room_id": int(o.room_id),
    }


def _room_posteriors(objs: Sequence[MapObject], classes: Sequence[str], prior: Any) -> dict[str, Any]:
    post_fn = getattr(prior, "room_type_posterior", None)
    if post_fn is None or not callable(post_fn):
        return {}
    evidence: dict[int, set[str]] = {}
    for o in objs:
        if o.room_id != 0:
            evidence.setdefault(int(o.room_id), set()).add(classes[int(np.argmax(o.class_probs))])
    out: dict[str, Any] = {}
    for room in sorted(evidence):
        with warnings.catch_warnings():
            # The detector's vocabulary may hold classes the prior has never seen; the
            # prior ignores them (with a warning, which would repeat at every snapshot).
            warnings.simplefilter("ignore")
            post = post_fn(frozenset(evidence[room]))
        out[str(room)] = {str(k): float(v) for k, v in dict(post).items()}
    return out


class SlamTracer:
    """Samples :func:`slam_metrics` along an episode; ``on_step`` of ``run_episode``.

    Parameters
    ----------
    world : World
        The true world (its ``objects`` are the truth).
    period : float
        Sampling period [s] of observation time, > 0.
    snapshot_times : sequence of float
        Times [s], >= 0, at (the first step at or after) which to keep a snapshot of the
        object beliefs; a snapshot is also kept at the end of the episode.
    max_distance : float
        Matching gate [m] of :func:`match_objects`.

    Attributes
    ----------
    trace : dict str -> list
        ``"time"`` [s] and every :class:`SlamMetrics` field, one entry per sample (NaN
        where undefined; :meth:`to_dict` turns NaN into ``None``). Samples are at the
        first observation time t0 and then at the first step at or after each
        ``t0 + k * period``, plus one at the last call.
    snapshots : list of dict
        ``{"time", "objects": [{"id", "mean", "cov", "class_probs", "room_id"}],
        "room_posteriors": {str(room_id): {room_type: p}}}``, plain JSON types. The room
        posteriors are ``agent.prior.room_type_posterior(E)`` with E the set of the most
        likely classes of the room's objects (room 0 skipped; empty when the agent's prior
        has no ``room_type_posterior``, as the frontier baseline's).

    Notes
    -----
    Read only: it looks at ``agent.fused_map`` and ``agent.prior`` and never changes the
    episode. Qian, Fu, Xiao, Section "Semantic SLAM results" (figures over time and the
    covariance map at t = 8 s and 70 s).

    Examples
    --------
    >>> from semsearch.sim import generate_house
    >>> tracer = SlamTracer(generate_house(0, n_rooms=2), period=2.0)
    >>> tracer.trace["time"], tracer.snapshots
    ([], [])
    """

    def __init__(
        self,
        world: Any,
        period: float = 1.0,
        snapshot_times: Sequence[float] = (8.0, 70.0),
        *,
        max_distance: float = 1.0,
    ) -> None:
        from semsearch.sim import World

        if not isinstance(world, World):
            raise TypeError(f"world must be a World, got {_short(world)} ({type(world).__name__})")
        self.world = world
        self.period = check_positive("period", period, "s")
        if isinstance(snapshot_times, (str, bytes)) or not isinstance(snapshot_times, Iterable):
            raise TypeError(f"snapshot_times must be a sequence of times [s], got {_short(snapshot_times)}")
        self.snapshot_times = tuple(
            sorted(check_nonnegative(f"snapshot_times[{k}]", t, "s") for k, t in enumerate(snapshot_times))
        )
        self.max_distance = _check_max_distance(max_distance)
        self.trace: dict[str, list[Any]] = {"time": [], **{f: [] for f in SLAM_FIELDS}}
        self.snapshots: list[dict[str, Any]] = []
        self._next_sample: float | None = None
        self._pending = list(self.snapshot_times)
        self._ended = False

    def __call__(self, observation: Any, command: Any, agent: Any, info: Mapping[str, Any]) -> None:
        t = float(observation.time)
        end = bool(info.get("terminated", False) or info.get("truncated", False))
        if self._ended:
            return
        eps = 1e-9 * max(1.0, self.period)
        fused = getattr(agent, "fused_map", None)
        objs: tuple[MapObject, ...] = () if fused is None else tuple(fused.objects)
        classes: tuple[str, ...] = () if fused is None else tuple(fused.classes)

        if self._next_sample is None or t >= self._next_sample - eps or end:
            if not (self.trace["time"] and self.trace["time"][-1] == t):
                m = slam_metrics(objs, classes, self.world.objects, max_distance=self.max_distance)
                self.trace["time"].append(t)
                for f in SLAM_FIELDS:
                    self.trace[f].append(getattr(m, f))
            if self._next_sample is None:
                self._next_sample = t
            while self._next_sample <= t + eps:
                self._next_sample += self.period

        due = [s for s in self._pending if t >= s - eps]
        if due or end:
            self._pending = [s for s in self._pending if s not in due]
            if not (self.snapshots and self.snapshots[-1]["time"] == t):
                prior = getattr(agent, "prior", None)
                self.snapshots.append(
                    {
                        "time": t,
                        "objects": [_object_record(o) for o in objs],
                        "room_posteriors": _room_posteriors(objs, classes, prior),
                    }
                )
        if end:
            self._ended = True

    def to_dict(self) -> dict[str, Any]:
        """``{"trace": ..., "snapshots": ...}`` in plain JSON types (NaN as ``None``)."""
        trace = {
            k: [int(v) if k.startswith("n_") else _json_float(float(v)) for v in vals]
            for k, vals in self.trace.items()
        }
        return {"trace": trace, "snapshots": [dict(s) for s in self.snapshots]}

