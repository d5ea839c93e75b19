"""Maps that outlive missions (#17): a second search from the first mission's map.

Run from the project root (reads ``../shared`` for the ProcTHOR houses)::

    nice -n 10 python benchmarks/bench_lifelong.py [--houses 3] [--pairs 2] [--budget 600] [--workers 1]

On the first ``--houses`` houses of the ``paper`` suite (``PAPER_PROCTHOR_HOUSES``), target
Television, for each of ``--pairs`` start pairs (A, B): a first mission from A (seed 1)
keeps its map (``run_episode(..., keep_map=True)``); then a second search for the same
target from B (seed 2), one day later (``map_age`` = 86400 s),

- (a) from scratch;
- (b) from the saved map, nothing moved (``run_episode(..., fused_map=saved)``);
- (a') from scratch in the same house with the television moved to another plausible room
  (``World.with_objects_moved``), and
- (c) from the saved map in that moved house.

B is outside the true visibility region of the television at both places. The table gives
mean time (a failed search counts as the whole budget), success and SPL per condition, and
the paired comparisons (b) - (a) and (c) - (a'): mean difference with a 95 % bootstrap
interval over the pairs, and the ratio of the mean times. It also counts declarations
within 1 m of the television's old place in the moved house (wrong by construction).

Then the cost of starting from a saved map: ``FusedMap.load`` of a 1000 x 1000 map and
``merge_grids`` of it with a 1000 x 1000 live grid (aligned, and offset by a third of a
cell, which resamples), medians of ``--repeat`` runs, against ``np.load`` of the same
grid as a plain array (the floor).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from _timing import median_time

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
TARGET = "Television"
DAY = 86400.0


def _starts(world: Any, moved: Any, src: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    from semsearch.eval.benchmark import start_pose
    from semsearch.sim.simulator import in_visibility_region

    a = start_pose(world, src, 2 * k, TARGET)
    b = start_pose(moved, src, 2 * k + 1, TARGET)
    for j in range(1, 50):
        sees = [in_visibility_region(w, o, b[None, :2])[0] for w in (world, moved) for o in w.objects_of_class(TARGET)]
        if not any(sees):
            break
        b = start_pose(moved, src, 2 * k + 1 + 1000 * j, TARGET)
    return a, b


def pair(src: str, k: int, budget: float) -> dict[str, Any]:
    """The five episodes of one start pair (module docstring)."""
    from semsearch.agent import AgentConfig
    from semsearch.eval.benchmark import load_world
    from semsearch.eval.episodes import run_episode
    from semsearch.prior import SemanticPrior

    prior = SemanticPrior.default()
    # Plans computed in the step that asks for them: the episode is a function of its spec.
    sync = {"synchronous": True} if "synchronous" in AgentConfig.__dataclass_fields__ else {}
    config = AgentConfig(**sync)
    world = load_world(src, (TARGET,))
    moved = world.with_objects_moved(np.random.default_rng([k, 17]), classes=[TARGET])
    a, b = _starts(world, moved, src, k)
    t0 = time.perf_counter()
    first = run_episode(world, a, TARGET, seed=1, prior=prior, config=config, time_budget=budget, keep_map=True)
    saved = first.fused_map
    out: dict[str, Any] = {"house": Path(src).stem, "pair": k, "first": first.to_dict()}
    for name, w, fm in (("a", world, None), ("b", world, saved), ("a_moved", moved, None), ("c", moved, saved)):
        r = run_episode(w, b, TARGET, seed=2, prior=prior, config=config, time_budget=budget, fused_map=fm,
                        map_age=DAY)
        out[name] = r.to_dict()
    # Old places no television stands at now (a moved one may land on another's stand).
    new = np.array([o.xy for o in moved.objects_of_class(TARGET)])
    empty = [o.xy for o in world.objects_of_class(TARGET) if np.min(np.hypot(*(new - o.xy).T)) > 1.0]
    dec = out["c"]["declared"]
    out["c_old_place"] = bool(
        dec is not None and any(np.hypot(*(np.asarray(dec["mean"]) - xy)) <= 1.0 for xy in empty)
    )
    out["wall"] = time.perf_counter() - t0
    return out


def _time(row: dict[str, Any], budget: float) -> float:
    return float(row["sim_time"]) if row["success"] else budget


def _boot(diff: np.ndarray, rng: np.random.Generator, n: int = 10000) -> tuple[float, float]:
    if diff.size < 2:
        return (math.nan, math.nan)
    idx = rng.integers(diff.size, size=(n, diff.size))
    means = diff[idx].mean(axis=1)
    return float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def table(rows: list[dict[str, Any]], budget: float) -> str:
    rng = np.random.default_rng(0)
    names = {"a": "(a) from scratch", "b": "(b) saved map, nothing moved",
             "a_moved": "(a') from scratch, TV moved", "c": "(c) saved map, TV moved"}
    lines = ["| condition | searches | success | time [s] | SPL |", "|---|---|---|---|---|"]
    for key, label in names.items():
        t = [_time(r[key], budget) for r in rows]
        s = [r[key]["success"] for r in rows]
        spl = [r[key]["spl"] for r in rows]
        lines.append(f"| {label} | {len(rows)} | {100 * np.mean(s):.0f}% | {np.mean(t):.1f} | {np.mean(spl):.2f} |")
    lines += ["", "| paired | pairs | time ratio (means) | time difference [s] (95 % CI) | success difference | SPL difference (95 % CI) |",
              "|---|---|---|---|---|---|"]
    for new, ref in (("b", "a"), ("c", "a_moved")):
        t1 = np.array([_time(r[new], budget) for r in rows])
        t0 = np.array([_time(r[ref], budget) for r in rows])
        s1 = np.array([r[new]["success"] for r in rows], float)
        s0 = np.array([r[ref]["success"] for r in rows], float)
        p1 = np.array([r[new]["spl"] for r in rows])
        p0 = np.array([r[ref]["spl"] for r in rows])
        lo, hi = _boot(t1 - t0, rng)
        plo, phi = _boot(p1 - p0, rng)
        lines.append(
            f"| ({new.rstrip('_moved')}) - ({ref.replace('_moved', chr(39))}) | {len(rows)} | {t1.mean() / t0.mean():.2f} | "
            f"{(t1 - t0).mean():+.1f} ({lo:+.1f}, {hi:+.1f}) | {(s1 - s0).mean():+.2f} | "
            f"{(p1 - p0).mean():+.2f} ({plo:+.2f}, {phi:+.2f}) |"
        )
    firsts = sum(r["first"]["success"] for r in rows)
    wrong = sum(r["c_old_place"] for r in rows)
    lines += ["", f"First missions successful: {firsts} of {len(rows)}. Declarations within 1 m of the "
              f"television's old place (where no television stands now) in the moved house: {wrong} of {len(rows)}."]
    return "\n".join(lines)


def load_and_merge(repeat: int) -> str:
    from semsearch.mapping import FusedMap, MapObject, OccupancyGrid, merge_grids

    rng = np.random.default_rng(0)
    data = rng.choice(np.array([-1, 0, 1], np.int8), size=(1000, 1000), p=[0.4, 0.5, 0.1])
    saved = OccupancyGrid(data=data, resolution=0.05)
    objs = [MapObject(id=i, mean=rng.uniform(0, 50, 2), cov=np.eye(2) * 0.01, class_probs=[0.5, 0.5])
            for i in range(200)]
    fused = FusedMap(grid=saved, classes=("a", "b"), objects=tuple(objs))
    live = OccupancyGrid(data=rng.choice(np.array([-1, 0, 1], np.int8), size=(1000, 1000), p=[0.7, 0.25, 0.05]),
                         resolution=0.05, origin=(0.5, -0.25, 0.0))
    shifted = OccupancyGrid(data=live.data, resolution=0.05, origin=(0.5 + 0.05 / 3, -0.25, 0.0))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "map.npz"
        fused.save(path)
        np.save(Path(tmp) / "grid.npy", data)
        t_load = median_time(lambda: FusedMap.load(path), repeat)
        t_floor = median_time(lambda: np.load(Path(tmp) / "grid.npy"), repeat)
    t_merge = median_time(lambda: merge_grids(saved, live), repeat)
    t_resample = median_time(lambda: merge_grids(saved, shifted), repeat)
    rows = [
        ("FusedMap.load (1000 x 1000, 200 objects)", t_load),
        ("merge_grids, aligned (union 1010 x 1005)", t_merge),
        ("merge_grids, offset 1/3 cell (resampled)", t_resample),
        ("load + aligned merge", t_load + t_merge),
    ]
    out = ["| operation | median [ms] | against np.load of the grid |", "|---|---|---|"]
    for name, t in rows:
        out.append(f"| {name} | {1e3 * t:.1f} | {t / t_floor:.1f}x |")
    out.append(f"| np.load of the (1000, 1000) int8 grid (floor) | {1e3 * t_floor:.2f} | 1.0x |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", type=int, default=3)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--budget", type=float, default=600.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--skip-episodes", action="store_true")
    args = ap.parse_args(argv)

    print(load_and_merge(args.repeat), flush=True)
    if args.skip_episodes:
        return 0
    from semsearch.eval.benchmark import PAPER_PROCTHOR_HOUSES

    folder = SHARED / "procthor" / "houses"
    srcs = [str(folder / f"{n}.json") for n in PAPER_PROCTHOR_HOUSES[: args.houses]]
    if not all(Path(s).is_file() for s in srcs):
        raise SystemExit(f"no ProcTHOR houses under {folder}: clone next to ../shared")
    jobs = [(s, k) for s in srcs for k in range(args.pairs)]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as ex:
            futs = [ex.submit(pair, s, k, args.budget) for s, k in jobs]
            rows = [f.result() for f in futs]
    else:
        rows = [pair(s, k, args.budget) for s, k in jobs]
    for r in rows:
        print(r["house"], r["pair"], "first", r["first"]["success"], round(r["first"]["sim_time"], 1),
              *(f"{k}={'ok' if r[k]['success'] else 'FAIL (' + r[k]['reason'] + ')'} {r[k]['sim_time']:.1f}s"
                for k in ("a", "b", "a_moved", "c")),
              f"wall {r['wall']:.0f}s", file=sys.stderr, flush=True)
    print()
    print(table(rows, args.budget))
    print(f"\n{len(rows)} pairs, {5 * len(rows)} episodes, {time.perf_counter() - t0:.0f} s wall, "
          f"median {statistics.median(r['wall'] for r in rows):.0f} s per pair")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
