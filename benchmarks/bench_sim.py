"""Simulator speed: steps per second with the range sensor, the detector and the SLAM stand-in on.

Drives a :class:`semsearch.sim.simulator.Simulator` on a ProcTHOR house at 0.05 m with a
small reactive wanderer (full speed with a random turn rate, turning in place while the
scan shows an obstacle within 0.45 m ahead) and prints steps per second and the ratio to
real time (each step is ``dt`` = 0.1 s of simulated time). The time includes building the
commands from the observations, not the agent's planning. The first steps compile the
numba kernels; they are run before timing.

Run from the project root::

    python benchmarks/bench_sim.py [--house ../shared/data/procthor/houses/zg_houses20_0.json]
                                   [--steps 2000] [--seed 0] [--perfect-slam]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from semsearch.sim import World
from semsearch.sim.simulator import Simulator
from semsearch.sim.slam import SlamConfig
from semsearch.types import Command, Observation

DEFAULT_HOUSE = Path(__file__).resolve().parents[1].parent / "shared/data/procthor/houses/zg_houses20_0.json"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--house", type=Path, default=DEFAULT_HOUSE)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--perfect-slam", action="store_true")
    args = ap.parse_args(argv)

    world = World.from_procthor(args.house, 0.05)
    classes = sorted({o.cls for o in world.objects})
    target = "Television" if "Television" in classes else classes[0]
    slam = SlamConfig(perfect=args.perfect_slam)
    sim = Simulator(world, None, args.seed, target=target, classes=classes, slam=slam)
    def wander(obs: Observation, rng: np.random.Generator) -> Command:
        assert obs.scan_angles is not None and obs.scan_ranges is not None
        ahead = np.abs(obs.scan_angles) < 0.6
        near = np.nanmin(obs.scan_ranges[ahead], initial=np.inf)
        if near < 0.45:
            return Command(v=0.0, omega=0.4)
        return Command(v=0.2, omega=float(rng.uniform(-0.4, 0.4)))

    rng = np.random.default_rng(args.seed)
    obs = sim.reset(seed=args.seed)
    for _ in range(20):  # compile
        obs, _ = sim.step(wander(obs, rng))
    obs = sim.reset(seed=args.seed)
    n_det = 0
    t0 = time.perf_counter()
    for _ in range(args.steps):
        obs, info = sim.step(wander(obs, rng))
        n_det += len(obs.detections)
        if info["truncated"]:
            break
    wall = time.perf_counter() - t0
    steps = sim.steps
    rate = steps / wall
    h, w = world.occupancy.shape
    print(f"world {world.name}: {h}x{w} cells at {world.occupancy.resolution} m, "
          f"{len(world.objects)} objects, {len(classes)} classes")
    print(f"range sensor {sim.range_config.n_beams} beams to {sim.range_config.max_range} m; "
          f"detector on; SLAM {'perfect' if args.perfect_slam else 'drift+correction'}")
    print(f"{steps} steps in {wall:.2f} s: {rate:.0f} steps/s, {rate * sim.dt:.1f} x real time "
          f"(dt = {sim.dt} s); {n_det} detections, {sim.robot.collisions} collisions")
    t1 = time.perf_counter()
    out = sim.result()
    print(f"ground truth (visibility regions + l_i) once per episode: {time.perf_counter() - t1:.2f} s, "
          f"l_i = {out.shortest_path_length:.2f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
