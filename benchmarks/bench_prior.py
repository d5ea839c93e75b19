"""Query timings of the default semantic prior, and the held-back room-type accuracy.

Run on demand (not a test)::

    python benchmarks/bench_prior.py            # timings: pgmpy (uncached) vs the cache
    python benchmarks/bench_prior.py --held-back [--alpha 0.5]   # room-type accuracy

Timings: the evidence sets are drawn from the real ProcTHOR rooms' classes (subsets of 1 to
4 classes of one room type) when ../shared/data/procthor is present, else from the prior's
vocabulary; targets are drawn from the prior's classes. "uncached" clears the result cache
before every query (the pgmpy models stay built: they are built once per prior); "cached"
repeats queries already answered. Medians of many queries.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from semsearch.prior import SemanticPrior

ROOT = Path(__file__).resolve().parents[1]
PROCTHOR = ROOT.parent / "shared" / "data" / "procthor"


def _houses():
    from semsearch.prior.procthor import read_asset_types, read_houses

    if not PROCTHOR.is_dir():
        return None
    return read_houses(PROCTHOR / "houses", read_asset_types(PROCTHOR / "asset-database.json"))


def timings(n_queries: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    prior = SemanticPrior.default()
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    prior.target_probability("Towel", {"Toilet"})  # the first exact query (no pgmpy needed)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    from pgmpy.inference import VariableElimination

    engines = {rt: VariableElimination(prior.network(rt)) for rt in prior.room_types}
    t_pgmpy = time.perf_counter() - t0
    houses = _houses()
    if houses is not None:
        pools = [sorted(c for c in classes if c in prior.classes)
                 for rooms in houses.values() for _, classes in rooms]
    else:
        pools = [list(prior.room_network(rt).classes) for rt in prior.room_types]
    pools = [p for p in pools if p]
    classes = prior.classes
    queries = []
    for _ in range(n_queries):
        pool = pools[int(rng.integers(len(pools)))]
        k = int(rng.integers(1, min(4, len(pool)) + 1))
        evidence = frozenset(rng.choice(pool, size=k, replace=False).tolist())
        queries.append((classes[int(rng.integers(len(classes)))], evidence))

    uncached = []
    for target, evidence in queries:
        prior.clear_cache()
        t0 = time.perf_counter()
        prior.target_probability(target, evidence)
        uncached.append(time.perf_counter() - t0)
    for target, evidence in queries:
        prior.target_probability(target, evidence)
    # The same exact queries through pgmpy's VariableElimination, per network that holds
    # the target and some evidence (what target_probability maxes over).
    via_pgmpy = []
    for target, evidence in queries[: max(1, n_queries // 4)]:
        t0 = time.perf_counter()
        for rt in prior.room_types:
            net = prior.room_network(rt)
            inside = sorted(c for c in evidence if c in net)
            if target in net and inside and target not in inside:
                engines[rt].query([target], evidence={c: 1 for c in inside}, show_progress=False)
        via_pgmpy.append(time.perf_counter() - t0)
    cached = []
    for target, evidence in queries:
        t0 = time.perf_counter()
        prior.target_probability(target, evidence)
        cached.append(time.perf_counter() - t0)
    cached_set = []  # the planner's usual call: a fresh set each time
    for target, evidence in queries:
        ev = set(evidence)
        t0 = time.perf_counter()
        prior.target_probability(target, ev)
        cached_set.append(time.perf_counter() - t0)
    posterior = []
    for _, evidence in queries[: max(1, n_queries // 10)]:
        prior.clear_cache()
        t0 = time.perf_counter()
        prior.room_type_posterior(evidence)
        posterior.append(time.perf_counter() - t0)

    med_u = statistics.median(uncached)
    med_c = statistics.median(cached)
    print(f"default prior: {prior!r}")
    print(f"load from JSON (no pgmpy)          : {t_load * 1e3:9.2f} ms")
    print(f"first query                        : {t_first * 1e3:9.2f} ms")
    print(f"pgmpy import + build 4 networks    : {t_pgmpy * 1e3:9.2f} ms")
    print(f"uncached target_probability, median: {med_u * 1e3:9.3f} ms "
          f"(p90 {np.percentile(uncached, 90) * 1e3:.3f} ms, max {max(uncached) * 1e3:.3f} ms, "
          f"{len(uncached)} queries)")
    print(f"same queries by pgmpy VE, median   : {statistics.median(via_pgmpy) * 1e3:9.3f} ms "
          f"({len(via_pgmpy)} queries)")
    print(f"cached, frozenset evidence, median : {med_c * 1e6:9.3f} us")
    print(f"cached, fresh set evidence, median : {statistics.median(cached_set) * 1e6:9.3f} us")
    print(f"uncached / cached                  : {med_u / med_c:9.0f} x")
    print(f"uncached room_type_posterior, med. : {statistics.median(posterior) * 1e3:9.3f} ms "
          f"({len(posterior)} queries)")


def held_back(alpha: float, folds: int) -> None:
    houses = _houses()
    if houses is None:
        print(f"ProcTHOR data not found at {PROCTHOR}", file=sys.stderr)
        raise SystemExit(2)
    names = sorted(houses)
    hits = total = 0
    confusion: dict[tuple[str, str], int] = {}
    for fold in range(folds):
        test = names[fold::folds]
        train = [room for n in names if n not in test for room in houses[n]]
        prior = SemanticPrior.from_rooms(train, alpha=alpha)
        f_hits = f_total = 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for n in test:
                for room_type, classes in houses[n]:
                    top = next(iter(prior.room_type_posterior(classes)))
                    f_hits += top == room_type
                    f_total += 1
                    confusion[(room_type, top)] = confusion.get((room_type, top), 0) + 1
        print(f"fold {fold}: trained on {len(names) - len(test)} houses, "
              f"{f_hits} / {f_total} held-back rooms ranked first")
        hits += f_hits
        total += f_total
    print(f"held-back room-type accuracy (alpha={alpha}): {hits} / {total} = {hits / total:.3f}")
    for (true, top), n in sorted(confusion.items()):
        if true != top:
            print(f"  {true} taken for {top}: {n}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--held-back", action="store_true", help="room-type accuracy")
    parser.add_argument("--alpha", type=float, default=0.5)
    parser.add_argument("--folds", type=int, default=6)
    parser.add_argument("-n", "--queries", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.held_back:
        held_back(args.alpha, args.folds)
    else:
        timings(args.queries, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
