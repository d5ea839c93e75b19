"""Resumable episode runs shared by the benchmark scripts (run from the project root: the
script's folder is on ``sys.path``): rows are JSON lines keyed by ``row["key"]``, appended as
episodes finish, so the same command run again after an interruption does only what is left."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def read_rows(path: str) -> dict[str, dict[str, Any]]:
    """The rows already in the JSON-lines file ``path`` (none if it does not exist), by key."""
    if not os.path.exists(path):
        return {}
    with open(path, encoding="utf-8") as fh:
        return {r["key"]: r for r in (json.loads(line) for line in fh if line.strip())}


def run_rows(
    path: str, jobs: Iterable[Any], fn: Callable[[Any], dict[str, Any]], done: dict[str, dict[str, Any]],
    *, workers: int = 1, on_row: Callable[[dict[str, Any]], None] | None = None,
) -> None:
    """Run ``fn(job)`` for every job (in ``workers`` processes when > 1), append each row to
    ``path`` as it comes and add it to ``done``; ``on_row(row)`` after each (progress)."""
    jobs = list(jobs)
    with open(path, "a", encoding="utf-8") as fh:
        def finish(row: dict[str, Any]) -> None:
            done[row["key"]] = row
            fh.write(json.dumps(row, default=str) + "\n")
            fh.flush()
            if on_row is not None:
                on_row(row)

        if workers <= 1:
            for job in jobs:
                finish(fn(job))
        else:
            with ProcessPoolExecutor(workers) as ex:
                for row in ex.map(fn, jobs):
                    finish(row)


def by_family(rows: Iterable[dict[str, Any]]) -> list[tuple[str, list[dict[str, Any]]]]:
    """The rows grouped by the world family of their ``source``, families sorted by name."""
    from semsearch.eval.benchmark import world_family

    fam: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        fam.setdefault(world_family(r["source"]), []).append(r)
    return sorted(fam.items())
