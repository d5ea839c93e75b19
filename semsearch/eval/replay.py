"""Replay one episode of a sweep by its key: ``semsearch bench --replay KEY --out DIR``.

An episode is a pure function of its :class:`~semsearch.eval.benchmark.EpisodeSpec` and the
sweep's configuration (``combine``, ``detector_alpha``), both logged in the sweep folder
(``episodes.jsonl``, ``config.json``): :func:`replay_episode` rebuilds the spec from the
logged row, runs it again with a :class:`~semsearch.eval.render.Recorder`, checks that the
outcome is the logged one (every field but the wall clock, the SLAM trace and snapshots)
and writes ``episode.gif`` and ``summary.json`` (the new row, ``"logged_matches"`` and the
fields that differ, if any). A mismatch means other code (compare the sweep's code
fingerprint with :func:`~semsearch.eval.benchmark.code_fingerprint`), not chance.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from semsearch._io import atomic_write

__all__ = ["find_row", "replay_episode", "replay_slug"]

# Fields a replay may change: the machine's clock; the per-second trace is not rerun.
_NOT_COMPARED = frozenset({"wall_time", "planning_time", "trace", "snapshots"})


def replay_slug(key: str) -> str:
    """A file-name-safe name of an episode key (world stem, target, method, start, seed)."""
    parts = key.split("|")
    if len(parts) >= 5:
        src = parts[0]
        if src.startswith("r2v:"):
            stem = "r2v" + src.rsplit(":", 1)[-1]
        elif src.startswith("procedural:"):
            stem = "procedural" + src.split(":", 1)[1]
        elif src.startswith("procthor:"):
            stem = src.split(":", 1)[1]
        else:
            stem = Path(src).stem
        parts = [stem, *parts[1:]]
    return re.sub(r"[^A-Za-z0-9._-]+", "_", "_".join(parts)).strip("_") or "episode"


def find_row(sweep: str | os.PathLike[str], key: str) -> dict[str, Any]:
    """The logged row of ``key`` in ``sweep/episodes.jsonl`` (the last one if repeated)."""
    from semsearch.eval.benchmark import _read_done

    path = Path(sweep) / "episodes.jsonl"
    if not path.is_file():
        raise ValueError(f"sweep {str(sweep)!r} holds no episodes.jsonl")
    done = _read_done(path)
    if key not in done:
        raise ValueError(
            f"key {key!r} is not an episode of sweep {str(sweep)!r} ({len(done)} episodes; keys look "
            f"like {next(iter(done), 'SOURCE|TARGET|METHOD|START|SEED')!r})"
        )
    return done[key]


def _comparable(row: dict[str, Any]) -> dict[str, Any]:
    from semsearch.eval.benchmark import _clean, _json_default

    clean = json.loads(json.dumps(_clean(row), default=_json_default))
    return {k: v for k, v in clean.items() if k not in _NOT_COMPARED}


def replay_episode(
    sweep: str | os.PathLike[str],
    key: str,
    out: str | os.PathLike[str],
    *,
    frame_every: float = 2.0,
    gif: bool = True,
) -> dict[str, Any]:
    """Run episode ``key`` of the sweep in folder ``sweep`` again; write ``out/episode.gif``
    (if ``gif``) and ``out/summary.json``; return the summary (module docstring).

    Raises
    ------
    ValueError
        If the sweep has no such episode.
    """
    from semsearch.eval.benchmark import EpisodeSpec, run_spec
    from semsearch.eval.render import Recorder, write_gif

    row = find_row(sweep, key)
    cfg_path = Path(sweep) / "config.json"
    cfg = json.loads(cfg_path.read_text(encoding="utf-8")) if cfg_path.is_file() else {}
    spec = EpisodeSpec(
        source=row["source"], target=row["target"], method=row["method"],
        start_index=int(row["start_index"]), seed=int(row["seed"]), time_budget=float(row["time_budget"]),
        start_rule=str(row.get("start_rule", "paper")),
    )
    if spec.key != key:
        raise ValueError(f"key {key!r}: the logged row rebuilds as {spec.key!r}")
    recorder = Recorder(every=frame_every, target=spec.target)
    new = run_spec(spec, False, cfg.get("combine"), cfg.get("detector_alpha"), on_step=recorder)
    a, b = _comparable(row), _comparable(new)
    differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    summary = {**new, "logged_matches": not differ, "differing_fields": differ, "sweep": str(sweep),
               "sweep_code": cfg.get("code")}
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    from semsearch.eval.benchmark import _clean, _json_default

    with atomic_write(folder / "summary.json", "w") as fh:
        json.dump(_clean(summary), fh, indent=1, default=_json_default, allow_nan=False)
    if gif and recorder.frames:
        world = new.get("world", spec.source)
        write_gif(recorder.frames, folder / "episode.gif", title=f"{spec.target} in {world} ({spec.method})")
    summary["frames"] = len(recorder.frames)
    return summary
