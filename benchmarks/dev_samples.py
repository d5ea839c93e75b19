"""Samples of the dev suite for before/after comparisons, one worker, full method by default.

Run from the project root (reads ``../shared``)::

    python benchmarks/dev_samples.py GROUP OUT_DIR [METHODS]

GROUP: ``r2v`` (the first 30 R2V plans, target Toilet, 300 s), ``procthor`` (all 24 shared
ProcTHOR houses, target Television, 600 s), ``paper`` (the `paper` suite's five ProcTHOR
houses x {Television, Toilet} x 2 paper starts, 600 s), or a dev-suite family name
(``generated``, ``ipa``: its worlds, 300 s). One start and one seed per world; METHODS a
comma-separated list (default ``full``). Writes a resumable sweep folder (table.md,
table.csv, episodes.jsonl); compare two with ``benchmarks/paired_sweeps.py``.
"""

from __future__ import annotations

import sys
import time

from semsearch.eval.benchmark import SuiteEntry, run_benchmark, suite, world_family


def main(group: str, out: str, methods: list[str]) -> None:
    if group == "r2v":
        pick = [SuiteEntry(e.source, ("Toilet",), e.start_rule) for e in suite("dev")
                if world_family(e.source) == "r2v"][:30]
        kw = {"starts": 1, "seeds": 1, "time_budget": 300.0}
    elif group == "paper":
        pick = [e for e in suite("paper") if world_family(e.source).startswith("procthor")]
        kw = {"starts": 2, "seeds": 1, "time_budget": 600.0}
    elif group == "procthor":
        pick = [SuiteEntry(e.source, ("Television",), e.start_rule) for e in suite("dev")
                if world_family(e.source).startswith("procthor") and "Television" in e.targets]
        kw = {"starts": 1, "seeds": 1, "time_budget": 600.0}
    else:
        pick = [e for e in suite("dev") if world_family(e.source) == group]
        if not pick:
            raise SystemExit(f"no dev-suite world of family {group!r}")
        kw = {"starts": 1, "seeds": 1, "time_budget": 300.0}
    t0 = time.time()

    def progress(done: int, total: int, row: dict) -> None:
        print(f"{done}/{total} {time.time() - t0:.0f}s {row['world']} {row['method']} {row.get('failure')}",
              flush=True)

    res = run_benchmark(pick, methods, out=out, workers=1, record_trace=False, progress=progress, **kw)
    print(res.to_markdown())


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        raise SystemExit("usage: python benchmarks/dev_samples.py GROUP OUT_DIR [METHODS]")
    main(sys.argv[1], sys.argv[2], sys.argv[3].split(",") if len(sys.argv) == 4 else ["full"])
