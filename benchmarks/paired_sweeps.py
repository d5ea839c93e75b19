"""Paired SPL of two sweeps over the same episodes (reachable searches, matched by key).

    python benchmarks/paired_sweeps.py BEFORE_DIR AFTER_DIR

Prints the number of pairs, both means, the mean difference with a 95 % bootstrap
interval (5000 resamples, numpy.random.default_rng(0)), how many got better and worse, and
the Wilcoxon signed-rank p-value (two-sided).
"""

from __future__ import annotations

import json
import sys

import numpy as np
from scipy import stats


def rows(folder: str) -> dict[str, dict]:
    with open(f"{folder}/episodes.jsonl", encoding="utf-8") as fh:
        return {r["key"]: r for r in map(json.loads, fh) if r}


def main(before: str, after: str) -> None:
    b, a = rows(before), rows(after)
    keys = [k for k in a if k in b and a[k].get("category") == "reachable"]
    if not keys:
        raise SystemExit("no reachable episode in both sweeps")
    x = np.array([b[k].get("spl") or 0.0 for k in keys])
    y = np.array([a[k].get("spl") or 0.0 for k in keys])
    d = y - x
    rng = np.random.default_rng(0)
    boot = [float(rng.choice(d, d.size).mean()) for _ in range(5000)]
    p = float(stats.wilcoxon(d).pvalue) if np.any(d != 0) else 1.0
    print(f"pairs {d.size} before {x.mean():.3f} after {y.mean():.3f} diff {d.mean():+.3f} "
          f"95% CI [{np.percentile(boot, 2.5):+.3f}, {np.percentile(boot, 97.5):+.3f}] "
          f"better {int((d > 0).sum())} worse {int((d < 0).sum())} Wilcoxon p {p:.3g}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: python benchmarks/paired_sweeps.py BEFORE_DIR AFTER_DIR")
    main(sys.argv[1], sys.argv[2])
