"""The full method with a detector that errs (issue #16): false positives and misses.

The simulated detector reports ``--fp`` false detections per frame (Poisson, uniform over
the field of view, a uniformly drawn class) and misses each visible object with
probability ``--miss``; the agent is told both (``run_episode`` passes them into its
``AgentConfig``). Searches on the `paper` suite's ProcTHOR houses and a sample of the dev
suite's R2V plans and ProcTHOR houses; the figures: success over reachable searches, and
wrong declarations (an object declared that is no target) over all of them.

Run from the project root (reads ``../shared``)::

    python benchmarks/bench_detector_faults.py OUT.jsonl [--fp 0.05] [--miss 0.2] [--workers 2]

Resumable: rows already in OUT.jsonl are kept.
"""

from __future__ import annotations

import argparse
import time

from _resumable import by_family, read_rows, run_rows

from semsearch.eval.benchmark import EpisodeSpec, run_spec, suite, world_family
from semsearch.sim import DetectorConfig


def specs(r2v: int, dev_procthor: int) -> list[EpisodeSpec]:
    out = []
    for e in suite("paper"):
        if world_family(e.source).startswith("procthor"):
            for t in e.targets:
                for k in range(2):
                    out.append(EpisodeSpec(e.source, t, "full", k, 0, 600.0, e.start_rule))
    dev = suite("dev")
    for e in [e for e in dev if world_family(e.source) == "r2v"][:r2v]:
        out.append(EpisodeSpec(e.source, "Toilet", "full", 0, 0, 300.0, e.start_rule))
    for e in [e for e in dev if world_family(e.source).startswith("procthor")][:dev_procthor]:
        out.append(EpisodeSpec(e.source, "Television", "full", 0, 0, 600.0, e.start_rule))
    return out


def _run(args: tuple[EpisodeSpec, float, float]) -> dict:
    spec, fp, miss = args
    row = run_spec(spec, False, detector=DetectorConfig(false_positive_rate=fp, miss_probability=miss))
    return {k: row.get(k) for k in ("key", "source", "target", "success", "spl", "failure", "category",
                                    "declared", "reason")}


def summarise(rows: list[dict]) -> str:
    lines = ["| family | episodes | reachable | success (reachable) | correct FAILED (absent) | "
             "wrong declarations | failures |", "|---|---|---|---|---|---|---|"]
    for name, rs in by_family(rows):
        reach = [r for r in rs if r.get("category") == "reachable"]
        absent = [r for r in rs if r.get("category") != "reachable"]
        ok = sum(1 for r in reach if r["success"])
        right = sum(1 for r in absent if r.get("failure") == "correct_failed")
        wrong = sum(1 for r in rs if r.get("failure") == "wrong_declaration")
        kinds: dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                kinds[r.get("failure") or "?"] = kinds.get(r.get("failure") or "?", 0) + 1
        absent_cell = f"{right}/{len(absent)}" if absent else "-"
        lines.append(f"| {name} | {len(rs)} | {len(reach)} | {100.0 * ok / max(1, len(reach)):.0f}% | "
                     f"{absent_cell} | {wrong} | {', '.join(f'{k} {v}' for k, v in sorted(kinds.items())) or '-'} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--fp", type=float, default=0.05)
    ap.add_argument("--miss", type=float, default=0.2)
    ap.add_argument("--r2v", type=int, default=30)
    ap.add_argument("--dev-procthor", type=int, default=24)
    ap.add_argument("--workers", type=int, default=1)
    a = ap.parse_args()
    done = read_rows(a.out)
    todo = [(s, a.fp, a.miss) for s in specs(a.r2v, a.dev_procthor) if s.key not in done]
    t0 = time.time()
    run_rows(a.out, todo, _run, done, workers=a.workers, on_row=lambda row: print(
        f"{len(done)} {time.time() - t0:.0f}s {row['key']} {row['failure']}", flush=True))
    print(summarise(list(done.values())))


if __name__ == "__main__":
    main()
