"""Evaluation: episodes (agent x simulator), benchmark sweeps and their tables, semantic SLAM
metrics, the oracle, plots and recordings for display.

``semsearch.eval`` ties the layers together and may read ground truth (the simulator's
world); nothing below it does.
"""

from __future__ import annotations

from semsearch.eval.benchmark import (
    ALL_METHODS,
    SUITES,
    BenchmarkResults,
    EpisodeSpec,
    SuiteEntry,
    episode_specs,
    folder_suite,
    load_world,
    run_benchmark,
    start_key,
    start_pose,
    suite,
)
from semsearch.eval.episodes import METHODS, EpisodeResult, make_agent, run_episode
from semsearch.eval.metrics import SlamMetrics, SlamTracer, match_objects, slam_metrics
from semsearch.eval.oracle import OracleAgent, make_oracle

__all__ = [
    "ALL_METHODS",
    "METHODS",
    "SUITES",
    "BenchmarkResults",
    "EpisodeResult",
    "EpisodeSpec",
    "OracleAgent",
    "SlamMetrics",
    "SlamTracer",
    "SuiteEntry",
    "episode_specs",
    "folder_suite",
    "load_world",
    "make_agent",
    "make_oracle",
    "match_objects",
    "run_benchmark",
    "run_episode",
    "slam_metrics",
    "start_key",
    "start_pose",
    "suite",
]
