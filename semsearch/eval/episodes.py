"""One search episode: a :class:`~semsearch.agent.SearchAgent` (or a baseline) driving the
simulator until it declares, gives up or runs out of time."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from semsearch._validation import check_positive
from semsearch.agent import AgentConfig, FrontierBaseline, SearchAgent
from semsearch.mapping import DirichletDetectorModel
from semsearch.params import SearchParams
from semsearch.sim import DetectorConfig, Simulator, World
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

    def to_dict(self) -> dict[str, Any]:
        out = {f: getattr(self, f) for f in self.__dataclass_fields__}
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
    on_step: Callable[[Observation, Command, SearchAgent, dict[str, Any]], None] | None = None,
    record_trace: bool = False,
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
        detector.true_class_alpha)``, and ``AgentConfig.detection_probability = 1 -
        detector.miss_probability`` (replacing ``config``'s; left as given for a detector
        that never detects): a detector calibrated as the paper assumes. A lower
        ``true_class_alpha`` is a weaker detector (the authors' is 1.1).
    on_step : callable, optional
        Called after every step as ``on_step(observation, command, agent, info)``
        (progress bars, recordings).
    record_trace : bool
        Record the semantic SLAM metrics once per second of simulated time (against the
        world's true objects) into ``EpisodeResult.trace`` and ``.snapshots``.
    """
    check_positive("time_budget", time_budget, "s")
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
            if detector.miss_probability < 1.0:  # the agent knows its detector's recall
                recall = 1.0 - detector.miss_probability
                config = replace(config or AgentConfig(), detection_probability=recall)
        agent = make_agent(
            method, target, names, prior=prior, params=params, config=config, rng=seed,
            detector_model=model,
        )
    sim = Simulator(
        world, start, rng=seed, target=target, classes=names, time_budget=time_budget, detector=detector
    )
    tracer = None
    if record_trace:
        from semsearch.eval.metrics import SlamTracer

        tracer = SlamTracer(world)
    t0 = time.perf_counter()
    obs = sim.reset(seed=seed)
    while True:
        cmd = agent.step(obs)
        nxt, info = sim.step(cmd)
        if tracer is not None:
            tracer(obs, cmd, agent, info)
        if on_step is not None:
            on_step(obs, cmd, agent, info)
        obs = nxt
        if info["terminated"] or info["truncated"]:
            break
    wall = time.perf_counter() - t0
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
    )
