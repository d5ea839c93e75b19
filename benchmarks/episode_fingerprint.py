"""Twelve fixed episodes, their results without clocks, one JSON line each: run it under two
checkouts and compare the files to show that a change leaves default episodes bit-identical.

Run from the project root (reads ``../shared`` for the ProcTHOR houses)::

    python benchmarks/episode_fingerprint.py after.jsonl
    PYTHONPATH=/path/to/old/checkout python benchmarks/episode_fingerprint.py before.jsonl
    python benchmarks/episode_fingerprint.py --compare before.jsonl after.jsonl

The episodes: generated houses 0, 1, 3 and the ProcTHOR houses zg_houses20_2, zg_houses20_3
and mq_hallway_1, methods full and frontier, 300 s each (lock-step, as sweeps run).
"""

from __future__ import annotations

import json
import sys

SPECS = [
    ("procedural:0", "Television", 0, 0),
    ("procedural:1", "Towel", 1, 1),
    ("procedural:3", "Television", 2, 0),
    ("../shared/data/procthor/houses/zg_houses20_2.json", "Television", 0, 0),
    ("../shared/data/procthor/houses/zg_houses20_3.json", "Toilet", 1, 2),
    ("../shared/data/procthor/houses/mq_hallway_1.json", "Television", 0, 0),
]
CLOCKS = ("wall_time", "planning_time")


def run(out: str) -> None:
    from semsearch.eval import run_episode
    from semsearch.eval.benchmark import load_world, start_pose

    with open(out, "w", encoding="utf-8") as fh:
        for src, tgt, k, seed in SPECS:
            world = load_world(src, (tgt,))
            start = start_pose(world, src, k, tgt)
            for method in ("full", "frontier"):
                row = run_episode(world, start, tgt, method, seed=seed, time_budget=300).to_dict()
                for f in CLOCKS:
                    row.pop(f, None)
                fh.write(json.dumps(row, sort_keys=True, default=str) + "\n")
                print(src, tgt, method, row["status"], row["sim_time"], row["spl"], flush=True)


def compare(a_path: str, b_path: str) -> int:
    with open(a_path, encoding="utf-8") as fa, open(b_path, encoding="utf-8") as fb:
        a, b = [json.loads(x) for x in fa], [json.loads(x) for x in fb]
    bad = 0
    for x, y in zip(a, b):
        diff = [k for k in sorted(set(x) & set(y)) if x[k] != y[k]]
        bad += bool(diff)
        print(x["world"], x["target"], x["method"], "identical" if not diff else f"differs in {diff}")
    return 1 if bad or len(a) != len(b) else 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    run(sys.argv[1])
