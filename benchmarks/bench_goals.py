"""Goal-forming timings on the largest shared map (office_g.png, 2314 x 2050 cells at 0.05 m).

Run on demand (not a test)::

    python benchmarks/bench_goals.py [--repeat 7] [--map office_g]

Times (median of ``--repeat`` runs, after one warm-up run that compiles the numba
kernels; the first-call time is printed too):

- frontier detection, exact (:func:`detect_frontiers`) and Canny-based, on the map with
  its eastern 40 % made unknown;
- one visibility region at 5 m range (d_min 0.1 m), at random free points;
- the explore and the reduce-uncertainty reward images for a position covariance that is
  diagonal (separable path) and one that is correlated (FFT path), both of about 0.1 m;
- one whole :func:`select_goal` call per regime.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from semsearch.mapping import FusedMap, MapObject, load_image_map
from semsearch.mapping.frontiers import detect_frontiers, detect_frontiers_canny
from semsearch.mapping.visibility import default_n_rays, visibility_region
from semsearch.params import SearchParams
from semsearch.planning.goals import select_goal
from semsearch.planning.rewards import frontier_reward, position_kernel, visibility_reward

ROOT = Path(__file__).resolve().parents[1]
IPA = ROOT.parent / "shared" / "data" / "ipa_room_maps"
RES = 0.05


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, float, Any]:
    """(first call [s], median of the next ``repeat`` [s], last result)."""
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return first, statistics.median(times), out


def row(name: str, first: float, median: float, extra: str = "") -> None:
    print(f"{name:<46} {1e3 * median:9.1f} ms   (first call {1e3 * first:8.1f} ms) {extra}")


class Flat:
    def target_probability(self, target: str, evidence: Any = ()) -> float:
        return 0.4 if "couch" in set(evidence) else 0.2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--map", default="office_g")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)

    grid = load_image_map(IPA / f"{args.map}.png", RES, use_alpha=False)
    data = np.array(grid.data)
    h, w = data.shape
    data[:, int(0.6 * w) :] = -1
    grid = grid.with_data(data)
    print(f"{args.map}: {h} x {w} cells at {RES} m, {int((data == 0).sum())} free")

    first, med, edges = timed(lambda: detect_frontiers(grid), args.repeat)
    row("detect_frontiers (exact)", first, med, f"{len(edges)} edges, {sum(e.size for e in edges)} cells")
    first, med, canny = timed(lambda: detect_frontiers_canny(grid), args.repeat)
    row("detect_frontiers_canny", first, med, f"{len(canny)} edges, {sum(e.size for e in canny)} cells")

    free = np.argwhere(data == 0)
    points = grid.cell_to_world(free[rng.choice(len(free), args.repeat + 1, replace=False)])
    it = iter(points)
    first, med, region = timed(lambda: visibility_region(grid, next(it), 0.1, 5.0), args.repeat)
    row("visibility_region, 5 m", first, med, f"{default_n_rays(5.0, RES)} rays, last {int(region.sum())} cells")

    covs = {"diagonal": np.diag([0.1**2, 0.08**2]), "correlated": np.array([[0.01, 0.004], [0.004, 0.0064]])}
    probs = rng.uniform(0.1, 0.9, len(edges))
    for label, cov in covs.items():
        first, med, kernel = timed(partial(position_kernel, cov, RES), args.repeat)
        row(f"position_kernel ({label})", first, med, f"shape {kernel.shape}")
        first, med, _ = timed(partial(frontier_reward, edges, probs, kernel, shape=(h, w)), args.repeat)
        row(f"frontier_reward ({label})", first, med)
        first, med, _ = timed(partial(visibility_reward, region, kernel), args.repeat)
        row(f"visibility_reward ({label})", first, med)

    # Whole goal-forming calls.
    centre = points[0]
    rooms = np.zeros((h, w), np.int32)
    for p_tv, label in ((0.2, "EXPLORE"), (0.8, "REDUCE_UNCERTAINTY"), (0.999, "DONE")):
        obj = MapObject(id=1, mean=centre, cov=np.eye(2) * 0.01, class_probs=np.array([p_tv, 1 - p_tv]))
        fused = FusedMap(grid=grid, classes=("tv", "couch"), objects=(obj,), rooms=rooms)
        call = partial(select_goal, fused, "tv", Flat(), SearchParams(), covs["diagonal"])
        first, med, goal = timed(call, args.repeat)
        assert goal.status.name == label, goal.status
        row(f"select_goal ({label})", first, med)


if __name__ == "__main__":
    main()
