"""A soak run (issue #16): many episodes with every fault on, counting crashes.

Each episode runs the full method on a world of the dev suite (R2V plans, generated
houses, ProcTHOR houses of both generators, and now and then an ipa building), from start
``k`` with seed ``k``, with

- a detector that sees phantoms and misses (``DetectorConfig(false_positive_rate=--fp,
  miss_probability=--miss)``; the agent is told both, as ``run_episode`` does),
- a pose jump of ``--jump`` m at a time drawn in [5 s, 0.7 budget] (``SlamConfig.jump_times``),
- a SLAM map restart at another such time (``SlamConfig.reset_times``),

the times drawn from ``numpy.random.default_rng([k, 16])``. An exception in an episode is
a crash: its traceback goes into the row, and the run goes on. The table gives, per world
family, the episodes, the crashes, success over reachable searches, FAILED while the target
was reachable, and wrong declarations.

Run from the project root (reads ``../shared``)::

    python benchmarks/bench_soak.py OUT.jsonl [--episodes 2000] [--budget 60] [--workers 2]

Resumable: rows already in OUT.jsonl are kept.
"""

from __future__ import annotations

import argparse
import time
import traceback

import numpy as np
from _resumable import by_family, read_rows, run_rows

from semsearch.eval.benchmark import EpisodeSpec, run_spec, suite, world_family
from semsearch.sim import DetectorConfig, SlamConfig


def specs(n: int, budget: float) -> list[EpisodeSpec]:
    """``n`` episodes over the dev suite's worlds, round robin (an ipa building in every 25)."""
    dev = suite("dev")
    small = [e for e in dev if world_family(e.source) != "ipa"]
    ipa = [e for e in dev if world_family(e.source) == "ipa"]
    out = []
    for k in range(n):
        if ipa and k % 25 == 24:
            e = ipa[(k // 25) % len(ipa)]
        else:
            e = small[k % len(small)]
        target = e.targets[(k // len(small)) % len(e.targets)]
        out.append(EpisodeSpec(e.source, target, "full", k // len(small), k, budget, e.start_rule))
    return out


def faults(k: int, budget: float, jump: float) -> SlamConfig:
    rng = np.random.default_rng([k, 16])
    hi = max(5.0, 0.7 * budget)
    return SlamConfig(jump_times=(float(rng.uniform(5.0, hi)),), jump_size=jump,
                      reset_times=(float(rng.uniform(5.0, hi)),))


def _run(args: tuple[int, EpisodeSpec, float, float, float]) -> dict:
    k, spec, fp, miss, jump = args
    slam = faults(k, spec.time_budget, jump)
    t0 = time.perf_counter()
    row: dict = {"index": k, "key": spec.key, "source": spec.source, "target": spec.target,
                 "jump_time": slam.jump_times[0], "reset_time": slam.reset_times[0]}
    try:
        res = run_spec(spec, False, detector=DetectorConfig(false_positive_rate=fp, miss_probability=miss),
                       slam=slam)
        row.update({k2: res.get(k2) for k2 in ("success", "failure", "category", "reason", "sim_time")})
        row["crash"] = None
    except Exception:  # a soak run records every crash and goes on
        row.update({"success": False, "failure": "crash", "category": None, "reason": "",
                    "crash": traceback.format_exc()})
    row["wall"] = time.perf_counter() - t0
    return row


def summarise(rows: list[dict]) -> str:
    lines = ["| family | episodes | crashes | success (reachable) | FAILED while reachable | "
             "wrong declarations | wall [s] |", "|---|---|---|---|---|---|---|"]
    for name, rs in by_family(rows):
        crash = sum(1 for r in rs if r.get("crash"))
        reach = [r for r in rs if r.get("category") == "reachable"]
        ok = sum(1 for r in reach if r["success"])
        false_failed = sum(1 for r in reach if r.get("failure") == "false_failed")
        wrong = sum(1 for r in rs if r.get("failure") == "wrong_declaration")
        wall = sum(float(r.get("wall", 0.0)) for r in rs)
        lines.append(f"| {name} | {len(rs)} | {crash} | {ok}/{len(reach)} | {false_failed} | {wrong} | {wall:.0f} |")
    lines.append(f"| all | {len(rows)} | {sum(1 for r in rows if r.get('crash'))} | | | | |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--fp", type=float, default=0.05)
    ap.add_argument("--miss", type=float, default=0.2)
    ap.add_argument("--jump", type=float, default=0.5)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    done = read_rows(args.out)
    todo = [(k, s, args.fp, args.miss, args.jump) for k, s in enumerate(specs(args.episodes, args.budget))
            if s.key not in done]
    t0 = time.perf_counter()
    run_rows(args.out, todo, _run, done, workers=args.workers)
    rows = list(done.values())
    print(summarise(rows))
    print(f"\n{len(todo)} episodes run in {time.perf_counter() - t0:.0f} s wall "
          f"(--budget {args.budget:g} s, --fp {args.fp:g}, --miss {args.miss:g}, --jump {args.jump:g} m)")
    for r in rows:
        if r.get("crash"):
            print("\nCRASH", r["key"], "\n", r["crash"])


if __name__ == "__main__":
    main()
