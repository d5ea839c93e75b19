"""The dev suite's ProcTHOR families on a sample: all 24 shared houses (zg_* and mq_*), target
Television, clean starts, 1 start x 1 seed, 600 s, methods full and frontier, one worker.

Run from the project root (reads ``../shared``)::

    python benchmarks/dev_procthor_sample.py OUT_DIR

Writes a resumable sweep folder (table.md, table.csv, episodes.jsonl) and prints the tables.
"""

from __future__ import annotations

import sys
import time

from semsearch.eval.benchmark import SuiteEntry, run_benchmark, suite, world_family


def main(out: str) -> None:
    pick = [SuiteEntry(e.source, ("Television",), e.start_rule) for e in suite("dev")
            if world_family(e.source).startswith("procthor") and "Television" in e.targets]
    t0 = time.time()

    def progress(done: int, total: int, row: dict) -> None:
        print(f"{done}/{total} {time.time() - t0:.0f}s {row['world']} {row['method']} {row.get('failure')}",
              flush=True)

    res = run_benchmark(pick, ["full", "frontier"], starts=1, seeds=1, time_budget=600.0, out=out, workers=1,
                        record_trace=False, progress=progress)
    print(res.to_markdown())


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python benchmarks/dev_procthor_sample.py OUT_DIR")
    main(sys.argv[1])
