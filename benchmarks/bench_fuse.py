"""Per-frame bookkeeping of the agent: map fusion, class updates, covariance checks.

Run on demand (not a test)::

    python benchmarks/bench_fuse.py [--objects 60] [--repeat 200]

The agent fuses its object map with the room labels on every frame (10 Hz), so these
small costs add up to most of an episode's wall time. Each line prints the median time of
the current code and of a baseline in the same run (the implementation before session 3,
copied here), and their ratio:

- ``FusedMap.fuse`` of N objects whose room changes (the agent's objects come from the
  ObjectMap with room 0): before, every object was rebuilt with ``dataclasses.replace``
  (re-validating mean, covariance and class probabilities) and the nearest-room lookup
  ran a distance transform of the whole grid on every call;
- ``DirichletDetectorModel.update`` for C classes: before, ``scipy.special.logsumexp``;
- ``check_covariance`` of a 2 x 2 covariance: before, ``np.allclose`` and ``eigvalsh``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

import numpy as np
from _timing import median_time
from scipy import ndimage as ndi
from scipy.special import logsumexp

from semsearch._validation import as_float_array, check_covariance
from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.rooms import room_at


def row(name: str, new: float, old: float) -> None:
    print(f"{name:<52} {1e6 * new:9.1f} us  baseline {1e6 * old:9.1f} us  ratio {old / new:6.1f}x")


# -- the baselines: the implementations before session 3 --------------------------------------
def fuse_baseline(grid: OccupancyGrid, objects: list[MapObject], rooms: np.ndarray, classes: tuple[str, ...]) -> FusedMap:
    rc = grid.world_to_cell(np.array([o.mean for o in objects]))
    own = rooms[rc[:, 0], rc[:, 1]]
    ids = own.copy()
    if np.any(own == 0):
        _, (ir, ic) = ndi.distance_transform_edt(rooms == 0, return_indices=True)
        miss = own == 0
        ids[miss] = rooms[ir[rc[miss, 0], rc[miss, 1]], ic[rc[miss, 0], rc[miss, 1]]]
    objs = tuple(replace(o, room_id=int(r)) for o, r in zip(objects, ids))
    return FusedMap(grid=grid, classes=classes, objects=objs, rooms=rooms, stamp=0.0)


def update_baseline(model: DirichletDetectorModel, prior: np.ndarray, conf: np.ndarray) -> np.ndarray:
    log_post = np.log(prior / prior.sum()) + model.log_likelihood(conf)
    post = np.exp(log_post - logsumexp(log_post))
    return post / post.sum()


def covariance_baseline(value: Any) -> np.ndarray:
    arr = as_float_array("cov", value, (2, 2))
    scale = max(float(np.max(np.abs(arr))), 1e-300)
    if not np.allclose(arr, arr.T, rtol=1e-6, atol=1e-9 * scale):
        raise ValueError("cov must be symmetric")
    sym = 0.5 * (arr + arr.T)
    if np.linalg.eigvalsh(sym)[0] <= 1e-12 * scale:
        raise ValueError("cov must be positive definite")
    return sym


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", type=int, default=60, help="objects in the map (a ProcTHOR house has 50-100)")
    ap.add_argument("--classes", type=int, default=45)
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)

    # A 12 m x 12 m house at 0.05 m: four rooms, objects on furniture (cells without a room).
    data = np.zeros((240, 240), np.int8)
    data[120, :] = 1
    data[:, 120] = 1
    grid = OccupancyGrid(data=data, resolution=0.05)
    rooms = np.zeros(data.shape, np.int32)
    rooms[:120, :120], rooms[:120, 121:], rooms[121:, :120], rooms[121:, 121:] = 1, 2, 3, 4
    rooms[rng.random(rooms.shape) < 0.2] = 0  # furniture and walls
    classes = tuple(f"c{i}" for i in range(args.classes))
    objects = []
    for i in range(args.objects):
        a = rng.normal(size=(2, 2)) * 0.1
        probs = rng.dirichlet(np.ones(args.classes))
        objects.append(MapObject(id=i + 1, mean=rng.uniform(0.5, 11.5, 2), cov=a @ a.T + 1e-3 * np.eye(2),
                                 class_probs=probs))

    print(f"{args.objects} objects, {args.classes} classes, {data.shape[0]}x{data.shape[1]} grid; "
          f"median of {args.repeat} runs")
    new = FusedMap.fuse(grid, objects, rooms, classes=classes)
    old = fuse_baseline(grid, objects, rooms, classes)
    assert [o.room_id for o in new.objects] == [o.room_id for o in old.objects]
    assert np.array_equal(room_at(rooms, grid.world_to_cell(np.array([o.mean for o in objects]))),
                          [o.room_id for o in old.objects])
    row("FusedMap.fuse (every object re-roomed)",
        median_time(lambda: FusedMap.fuse(grid, objects, rooms, classes=classes), args.repeat),
        median_time(lambda: fuse_baseline(grid, objects, rooms, classes), args.repeat))

    model = DirichletDetectorModel.symmetric(args.classes, 5.0)
    prior = rng.dirichlet(np.ones(args.classes))
    conf = rng.dirichlet(np.ones(args.classes))
    np.testing.assert_allclose(model.update(prior, conf), update_baseline(model, prior, conf), rtol=1e-12)
    row(f"DirichletDetectorModel.update ({args.classes} classes)",
        median_time(lambda: model.update(prior, conf), args.repeat * 10),
        median_time(lambda: update_baseline(model, prior, conf), args.repeat * 10))

    cov = objects[0].cov
    row("check_covariance (2 x 2, positive definite)",
        median_time(lambda: check_covariance("cov", cov, 2, allow_singular=False), args.repeat * 10),
        median_time(lambda: covariance_baseline(cov), args.repeat * 10))


if __name__ == "__main__":
    main()
