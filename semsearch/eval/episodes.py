"""One search episode: a :class:`~semsearch.agent.SearchAgent` (or a baseline) driving the
simulator until it declares, gives up or runs out of time."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from semsearch._validation import check_positive
from semsearch.agent import AgentConfig, FrontierBaseline, SearchAgent
from semsearch.mapping import DirichletDetectorModel, FusedMap
from semsearch.params import SearchParams
from semsearch.sim import DetectorConfig, Simulator, SlamConfig, World
from semsearch.types import Command, Observation

__all__ = ["METHODS", "EpisodeResult", "make_agent", "run_episode"]

#: The methods of the paper's comparison: the full method, its two ablations (Method-S:
#: uniform prior; Method-UR: no uncertainty reduction) and nearest-frontier exploration.
METHODS = ("full", "no_prior", "no_ur", "frontier")


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeResult:
    """What one episode gave (JSON-friendly fields; ``to_dict`` for files)."""

    world: str
    target: str
    method: str
    seed: int
    success: bool
    reason: str
    status: str
    path_length: float  #: [m] driven
    shortest_path_length: float  #: l_i [m]
    spl: float  #: S_i l_i / max(p_i, l_i)
    sim_time: float  #: [s]
    wall_time: float  #: [s]
    planning_time: float  #: [s] wall time spent planning
    n_cycles: int
    collisions: int
    n_objects: int
    declared: dict[str, Any] | None
    #: Per-second semantic SLAM metrics (:class:`~semsearch.eval.metrics.SlamTracer`'s
    #: ``trace``) when run with ``record_trace=True``, else None.
    trace: dict[str, list[Any]] | None = None
    #: The tracer's snapshots (object Gaussians and room-type posteriors), or None.
    snapshots: list[dict[str, Any]] | None = None
    #: Intervals ``[t0, t1]`` [s] in which the robot was stuck
    #: (:func:`~semsearch.eval.triage.stuck_intervals`); None in rows from before they were.
    stuck_intervals: list[list[float]] | None = None
    #: Fraction of the driven path that re-drives earlier ground
    #: (:func:`~semsearch.eval.triage.path_overlap`); None in rows from before it was.
    path_overlap: float | None = None
    #: The agent's final :class:`~semsearch.mapping.FusedMap` when run with
    #: ``keep_map=True`` (the next mission's ``fused_map``), else None; not in ``to_dict``.
    fused_map: FusedMap | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        out = {f: getattr(self, f) for f in self.__dataclass_fields__ if f != "fused_map"}
        if not math.isfinite(out["shortest_path_length"]):
            out["shortest_path_length"] = None  # JSON has no infinity: unreachable
        return out


def make_agent(
    method: str,
    target: str,
    classes: Sequence[str],
    *,
    prior: Any = None,
    params: SearchParams | None = None,
    config: AgentConfig | None = None,
    rng: Any = None,
    fused_map: Any = None,
    detector_model: Any = None,
) -> SearchAgent:
    """The agent of one of :data:`METHODS` (``detector_model``: the agent's model of its
    detector, :class:`~semsearch.mapping.DirichletDetectorModel`; None: the agent's default)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    params = SearchParams() if params is None else params
    if method == "frontier":
        return FrontierBaseline(
            target, classes, params=params, config=config, rng=rng, fused_map=fused_map,
            detector_model=detector_model,
        )
    if method == "no_prior":
        params = replace(params, use_semantic_prior=False)
    elif method == "no_ur":
        params = replace(params, use_uncertainty_reduction=False)
    return SearchAgent(
        target, classes, prior=prior, params=params, config=config, rng=rng, fused_map=fused_map,
        detector_model=detector_model,
    )


def run_episode(
    world: World,
    start: ArrayLike,
    target: str,
    method: str = "full",
    seed: int = 0,
    time_budget: float = 1000.0,
    *,
    classes: Sequence[str] | None = None,
    prior: Any = None,
    params: SearchParams | None = None,
    config: AgentConfig | None = None,
    detector: DetectorConfig | None = None,
    slam: SlamConfig | None = None,
    on_step: Callable[[Observation, Command, SearchAgent, dict[str, Any]], None] | None = None,
    record_trace: bool = False,
    fused_map: FusedMap | None = None,
    map_age: float = 0.0,
    keep_map: bool = False,
    pace: float | None = None,
) -> EpisodeResult:
    """Run one episode and return its result.

    Parameters
    ----------
    world : World
        The true world (the agent never sees it).
    start : (3,) array_like
        Start pose (x [m], y [m], yaw [rad]).
    target : str
        Target class.
    method : str
        One of :data:`METHODS`, or ``"oracle"``: :class:`~semsearch.eval.oracle.OracleAgent`,
        which reads the true map and drives the shortest path (an upper bound).
    seed : int
        Seeds the simulator's noise and the agent's solver: the same seed gives the same
        episode.
    time_budget : float
        [s] of simulated time (the paper: 1000 s).
    classes : sequence of str, optional
        The detector's classes; default the world's classes plus the target.
    prior : SemanticPrior, optional
        Default ``SemanticPrior.default()``.
    detector : DetectorConfig, optional
        The simulated detector (default ``DetectorConfig()``). The agent is given the
        matching model, ``DirichletDetectorModel.symmetric(n_classes,
        detector.true_class_alpha)``, ``AgentConfig.detection_probability`` times ``1 -
        detector.miss_probability`` and the larger of the two false-positive rates (left as
        given for a detector that never detects), and its field of view and range: a
        detector calibrated as the paper assumes. A lower
        ``true_class_alpha`` is a weaker detector (the authors' is 1.1).
    slam : SlamConfig, optional
        The simulated SLAM (default ``SlamConfig()``), with its faults: pose jumps and map
        restarts (``jump_times``, ``reset_times``).
    on_step : callable, optional
        Called after every step as ``on_step(observation, command, agent, info)``
        (progress bars, recordings).
    record_trace : bool
        Record the semantic SLAM metrics once per second of simulated time (against the
        world's true objects) into ``EpisodeResult.trace`` and ``.snapshots``.
    pace : float, optional
        None (default): lock-step, ``AgentConfig.synchronous=True`` whatever ``config``
        says, so the same seed gives the same episode. A number: the simulator runs at
        ``pace`` x real time (waiting for the wall clock) and the agent plans in the
        background (``synchronous=False``), as on a robot; outcomes then depend on the
        machine's speed.
    fused_map : FusedMap, optional
        A map saved by an earlier mission in this world (``keep_map=True``'s
        ``EpisodeResult.fused_map``, or :meth:`FusedMap.load`): the agent starts from its
        objects, rooms and grid, and the simulator's SLAM localizes in its grid
        (``Simulator(known_map=...)``). The world may have changed since
        (:meth:`World.with_objects_moved`).
    map_age : float
        Time from the map's ``stamp`` to the start of this mission [s], >= 0 (default 0).
        The simulator's clock starts at 0 in every episode, so the agent is given the map
        with every time shifted by ``-(stamp + map_age)``: a remembered object last seen at
        the end of the earlier mission was seen ``map_age`` seconds before this one began,
        which sets its existence prior (:mod:`semsearch.mapping.mobility`).
    keep_map : bool
        Return the agent's final fused map as ``EpisodeResult.fused_map``.
    """
    check_positive("time_budget", time_budget, "s")
    if fused_map is not None and not isinstance(fused_map, FusedMap):
        raise TypeError(f"fused_map must be a FusedMap or None, got {type(fused_map).__name__}")
    if isinstance(map_age, bool) or not isinstance(map_age, (int, float)) or not (
        math.isfinite(map_age) and map_age >= 0.0
    ):
        raise ValueError(f"map_age must be a finite time >= 0 [s], got {map_age!r}")
    agent_map = None if fused_map is None else _rebased(fused_map, float(fused_map.stamp) + float(map_age))
    if method not in (*METHODS, "oracle"):
        raise ValueError(f"method must be one of {(*METHODS, 'oracle')}, got {method!r}")
    names = tuple(sorted({o.cls for o in world.objects} | {target})) if classes is None else tuple(classes)
    if method == "oracle":
        from semsearch.eval.oracle import make_oracle

        agent: Any = make_oracle(world, target)
    else:
        if method != "frontier" and prior is None:
            from semsearch.prior import SemanticPrior

            prior = SemanticPrior.default()
        model = None
        if detector is not None:
            model = DirichletDetectorModel.symmetric(len(names), detector.true_class_alpha)
            # The agent knows its detector: the misses multiply its recall, the false
            # positives replace its assumed rate when there are more.
            base = config or AgentConfig()
            recall = base.detection_probability * (1.0 - detector.miss_probability)
            fpr = max(base.false_positive_rate, detector.false_positive_rate)
            if recall > 0.0:
                config = replace(
                    base, detection_probability=recall, false_positive_rate=fpr, detector_fov=detector.fov,
                    detector_range=(detector.min_range, detector.max_range))
        if pace is not None and not (isinstance(pace, (int, float)) and math.isfinite(pace) and pace > 0):
            raise ValueError(f"pace must be None or a finite number > 0 [x real time], got {pace!r}")
        config = replace(config or AgentConfig(), synchronous=pace is None)
        agent = make_agent(
            method, target, names, prior=prior, params=params, config=config, rng=seed,
            detector_model=model, fused_map=agent_map,
        )
    sim = Simulator(
        world, start, rng=seed, target=target, classes=names, time_budget=time_budget, detector=detector,
        slam=slam, known_map=None if fused_map is None else fused_map.grid,
    )
    tracer = None
    if record_trace:
        from semsearch.eval.metrics import SlamTracer

        tracer = SlamTracer(world)
    t0 = time.perf_counter()
    obs = sim.reset(seed=seed)
    x0, y0 = sim.robot.pose[:2]
    track: list[tuple[float, float, float, bool]] = [(0.0, float(x0), float(y0), False)]  # triage
    while True:
        if pace is not None:
            ahead = obs.time / pace - (time.perf_counter() - t0)
            if ahead > 0.0:
                time.sleep(ahead)
        cmd = agent.step(obs)
        nxt, info = sim.step(cmd)
        tx, ty = info["true_pose"][:2]
        track.append((float(info["time"]), float(tx), float(ty), len(cmd.path) > 0))
        if tracer is not None:
            tracer(obs, cmd, agent, info)
        if on_step is not None:
            on_step(obs, cmd, agent, info)
        obs = nxt
        if info["terminated"] or info["truncated"]:
            break
    wall = time.perf_counter() - t0
    if hasattr(agent, "close"):
        agent.close()
    res = sim.result()
    declared = None
    if res.declared is not None:
        d = res.declared
        declared = {
            "object_id": d.object_id,
            "class_name": d.class_name,
            "class_probability": d.class_probability,
            "mean": np.asarray(d.mean).tolist(),
            "cov": np.asarray(d.cov).tolist(),
        }
    fused = agent.fused_map
    return EpisodeResult(
        world=world.name,
        target=target,
        method=method,
        seed=int(seed),
        success=bool(res.success),
        reason=res.reason,
        status=agent.status,
        path_length=float(res.path_length),
        shortest_path_length=float(res.shortest_path_length),
        spl=float(res.spl),
        sim_time=float(res.sim_time),
        wall_time=wall,
        planning_time=agent.planning_time,
        n_cycles=len(agent.cycles),
        collisions=int(res.collisions),
        n_objects=0 if fused is None else len(fused.objects),
        declared=declared,
        trace=None if tracer is None else tracer.trace,
        snapshots=None if tracer is None else tracer.snapshots,
        **_triage(track),
        fused_map=fused if keep_map else None,
    )


def _rebased(fused: FusedMap, shift: float) -> FusedMap:
    """``fused`` with every time (the stamp, the objects' ``last_seen``) minus ``shift`` [s]."""
    objs = tuple(replace(o, last_seen=o.last_seen - shift) for o in fused.objects)
    return FusedMap(grid=fused.grid, classes=fused.classes, objects=objs, rooms=fused.rooms,
                    stamp=fused.stamp - shift)


def _triage(track: list[tuple[float, float, float, bool]]) -> dict[str, Any]:
    """Stuck intervals and path overlap of a track of (time [s], x [m], y [m], has plan)."""
    from semsearch.eval.triage import path_overlap, stuck_intervals

    arr = np.array([row[:3] for row in track], dtype=np.float64)
    plan = np.array([row[3] for row in track], dtype=bool)
    # Sample i's flag is that of the command that drove the robot to it; the start sample
    # takes the first command's.
    if plan.size > 1:
        plan[0] = plan[1]
    stuck = stuck_intervals(arr[:, 0], arr[:, 1:], plan)
    return {
        "stuck_intervals": [[a, b] for a, b in stuck],
        "path_overlap": path_overlap(arr[:, 1:]),
    }
