"""Evaluation: episodes (agent x simulator), their results, and recordings for display."""

from __future__ import annotations

from semsearch.eval.episodes import METHODS, EpisodeResult, make_agent, run_episode

__all__ = ["METHODS", "EpisodeResult", "make_agent", "run_episode"]
