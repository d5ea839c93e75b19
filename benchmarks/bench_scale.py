"""Speed at building scale: a ladder of maps, step latency and the agent's share of mission time.

Run from the project root (reads ``../shared`` for the house and the ipa maps)::

    python benchmarks/bench_scale.py [--budget 120] [--maps house,lab_a_scan,office_g,floor200]
                                     [--mode sync|async] [--pace 1.0] [--json OUT]

For each map, one search for a Television (the robot starts in a free cell far from walls, the
TV stands in another room, so the mission explores for the whole budget on the large maps):

- **step latency** p50 / p99 / max [ms] of ``SearchAgent.step`` (the agent's call only, not
  the simulator's);
- **agent share**: the agent's compute over the mission's simulated time;
- **real-time factor**: simulated time over the episode's wall time (simulator included);
- the **growth exponent**: the slope of log(mean step cost) against log(map area) over the
  ladder (0: the step does not grow with the map; 1: linear in the map's cells).

``--mode sync`` (default) runs lock-step (``AgentConfig.synchronous=True``, as sweeps do:
every replan inside the step that asks for it); ``--mode async`` plans in the background with
the simulator paced at ``--pace`` x real time (``run_episode(pace=...)``), as on a robot.

The maps: a ProcTHOR house (``zg_houses20_2``, 0.05 m), the ipa ``lab_a_scan`` (708 x 824)
and ``office_g`` (2314 x 2050, about 116 m x 103 m) with their ground-truth rooms and a few
objects per room, and ``floor200``: a generated 200 m x 200 m office floor (4000 x 4000 =
16 M cells; 10 m rooms off 3 m corridors). The worlds are built here with the library's
public types only, so the same script measures an older checkout too
(``PYTHONPATH=/path/to/old/checkout python benchmarks/bench_scale.py``): the before/after
table of docs/benchmarks.md comes from two such runs on one machine.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

SHARED = Path("../shared/data")
OBJECTS = ("Sofa", "Chair", "DiningTable", "HousePlant", "Laptop")


def _world_from_images(name: str):
    from semsearch.mapping import gt_labels_from_image, load_image_map
    from semsearch.sim.world import World

    base = SHARED / "ipa_room_maps"
    g = load_image_map(base / f"{name}.png", resolution=0.05)
    occ = g.with_data(np.where(g.data == 0, 0, 1).astype(np.int8))
    rooms = np.asarray(gt_labels_from_image(base / f"{name}_gt_segmentation.png"), np.int32)
    if rooms.shape != occ.shape:
        raise SystemExit(f"{name}: room image shape {rooms.shape} != map {occ.shape}")
    rooms[occ.data != 0] = 0
    return occ, rooms, World


def _floor200():
    """200 m x 200 m at 0.05 m: 10 m x 10 m rooms in rows off 3 m corridors, 1 m doors."""
    from semsearch.mapping import OccupancyGrid
    from semsearch.sim.world import World

    res, side = 0.05, 4000
    occ = np.zeros((side, side), np.int8)
    rooms = np.zeros((side, side), np.int32)
    occ[[0, -1], :] = 1
    occ[:, [0, -1]] = 1
    room, corridor, door, wall = 200, 60, 20, 3  # cells
    label = 0
    r = 0
    while r + room + corridor <= side:
        occ[r + room : r + room + wall, :] = 1  # the wall between the rooms and the corridor
        c = 0
        while c + room <= side:
            occ[r : r + room, c : c + wall] = 1
            label += 1
            rooms[r + wall : r + room, c + wall : c + room] = label
            d0 = c + room // 2 - door // 2
            occ[r + room : r + room + wall, d0 : d0 + door] = 0  # the door onto the corridor
            c += room
        r += room + corridor
    rooms[occ != 0] = 0
    grid = OccupancyGrid(data=occ, resolution=res)
    return grid, rooms, World


def build(name: str, rng: np.random.Generator):
    """(world, start pose) of a ladder map."""
    from semsearch.sim.world import WorldObject

    if name == "house":
        from semsearch.eval.benchmark import load_world, start_pose

        src = str(SHARED / "procthor/houses/zg_houses20_2.json")
        world = load_world(src, ("Television",))
        return world, np.asarray(start_pose(world, src, 0, "Television"))
    occ, rooms, World = _floor200() if name == "floor200" else _world_from_images(name)
    from scipy import ndimage

    free = occ.data == 0
    clear = ndimage.distance_transform_edt(free)
    ids = [int(i) for i in np.unique(rooms) if i > 0]
    objs = []
    oid = 0
    for rid in ids:
        cells = np.argwhere((rooms == rid) & (clear > 6))
        if len(cells) == 0:
            continue
        for cls in rng.choice(OBJECTS, size=2, replace=False):
            rc = cells[rng.integers(len(cells))]
            oid += 1
            objs.append(WorldObject(id=oid, cls=str(cls), xy=tuple(occ.cell_to_world(rc[None])[0]),
                                    size=(0.3, 0.3), yaw=0.0, room_id=rid))
    wide = np.argwhere(clear > 8)
    start_rc = wide[rng.integers(len(wide))]
    start_xy = occ.cell_to_world(start_rc[None])[0]
    far = wide[np.hypot(*(occ.cell_to_world(wide) - start_xy).T) > 0.4 * math.hypot(*occ.data.shape) * occ.resolution]
    tv_rc = far[rng.integers(len(far))] if len(far) else wide[-1]
    oid += 1
    rid = int(rooms[tv_rc[0], tv_rc[1]]) or ids[0]
    objs.append(WorldObject(id=oid, cls="Television", xy=tuple(occ.cell_to_world(tv_rc[None])[0]),
                            size=(0.5, 0.1), yaw=0.0, room_id=rid))
    world = World(occupancy=occ, rooms=rooms, room_types={i: "LivingRoom" for i in ids},
                  objects=tuple(objs), doors=np.zeros((0, 2, 2)), name=name)
    return world, np.array([start_xy[0], start_xy[1], 0.0])


def measure(name: str, budget: float, mode: str, pace: float) -> dict:
    import semsearch.agent as agent_mod
    from semsearch.eval import run_episode

    world, start = build(name, np.random.default_rng(0))
    lat: list[float] = []
    original = agent_mod.SearchAgent.step

    def timed(self, obs):
        t0 = time.perf_counter()
        cmd = original(self, obs)
        lat.append(time.perf_counter() - t0)
        return cmd

    kwargs = {}
    if mode == "async":
        if "pace" not in inspect.signature(run_episode).parameters:
            raise SystemExit("this checkout's run_episode has no pace (no background planning)")
        kwargs["pace"] = pace
    agent_mod.SearchAgent.step = timed  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        res = run_episode(world, start, "Television", "full", seed=0, time_budget=budget, **kwargs)
        wall = time.perf_counter() - t0
    finally:
        agent_mod.SearchAgent.step = original  # type: ignore[method-assign]
    a = np.asarray(lat)
    h, w = world.occupancy.shape
    return {
        "map": name, "cells": h * w, "area_m2": h * w * world.occupancy.resolution ** 2,
        "steps": int(a.size), "p50_ms": 1e3 * float(np.median(a)), "p99_ms": 1e3 * float(np.quantile(a, 0.99)),
        "max_ms": 1e3 * float(a.max()), "mean_ms": 1e3 * float(a.mean()),
        "agent_share": float(a.sum() / max(res.sim_time, 1e-9)), "rt_factor": float(res.sim_time / wall),
        "sim_time": float(res.sim_time), "status": res.status,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", type=float, default=120.0, help="simulated seconds per map")
    ap.add_argument("--maps", default="house,lab_a_scan,office_g,floor200")
    ap.add_argument("--mode", choices=("sync", "async"), default="sync")
    ap.add_argument("--pace", type=float, default=1.0, help="x real time, --mode async")
    ap.add_argument("--json", default=None, help="also write the rows here")
    args = ap.parse_args(argv)
    if not SHARED.is_dir():
        raise SystemExit("run from the project root with ../shared beside it")
    import semsearch

    print(f"semsearch from {Path(semsearch.__file__).parent}, mode {args.mode}", flush=True)
    rows = []
    for name in [m for m in args.maps.split(",") if m]:
        row = measure(name, args.budget, args.mode, args.pace)
        rows.append(row)
        print(json.dumps(row), flush=True)
    print("\n| map | cells | step p50 [ms] | p99 [ms] | max [ms] | agent share | real-time factor |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['map']} | {r['cells'] / 1e6:.2f} M | {r['p50_ms']:.1f} | {r['p99_ms']:.0f} | "
              f"{r['max_ms']:.0f} | {r['agent_share']:.0%} | {r['rt_factor']:.1f}x |")
    if len(rows) >= 2:
        x = np.log([r["cells"] for r in rows])
        y = np.log([r["mean_ms"] for r in rows])
        slope = float(np.polyfit(x, y, 1)[0])
        print(f"\ngrowth exponent of the mean step cost against map area: {slope:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
