"""Building worlds and writing the demo's GIF: how long, against a floor in the same run.

Run from the project root (reads ``../shared`` for the ProcTHOR houses and R2V plans)::

    python benchmarks/bench_worlds.py [--houses 10] [--plans 100] [--repeat 3]

Each line prints the median time of one operation, the median time of its floor (work it
cannot avoid, measured in the same run), and their ratio:

- ``World.from_procthor``: against parsing the house's JSON file;
- ``World.from_r2v``: against ``json.loads`` of the plan's line;
- ``generate_house``: against ``World.from_procthor`` of a ProcTHOR house (both rasterise a
  house of a few rooms at 0.05 m);
- ``write_gif`` of 50 frames: against ``render_frame`` of the same 50 frames (the GIF's
  own cost is the palette quantisation and encoding on top).

These replace the wall-clock asserts the test suite used to hold (tests never time).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import numpy as np
from _timing import median_time

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"




def line(name: str, t: float, floor: float, floor_name: str) -> None:
    print(f"{name:<34} {1e3 * t:9.1f} ms   {floor_name:<28} {1e3 * floor:9.1f} ms   ratio {t / floor:7.1f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--houses", type=int, default=10, help="ProcTHOR houses to load")
    ap.add_argument("--plans", type=int, default=100, help="R2V plans to load")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from semsearch.eval.episodes import run_episode
    from semsearch.eval.render import Recorder, render_frame, write_gif
    from semsearch.sim import World, generate_house

    houses = sorted((SHARED / "procthor" / "houses").glob("*.json"))[: args.houses]
    if not houses:
        raise SystemExit(f"no ProcTHOR houses under {SHARED}: clone next to ../shared")
    World.from_procthor(houses[0])  # compile the kernels first
    load = [median_time(lambda p=p: World.from_procthor(p), args.repeat) for p in houses]
    parse = [median_time(lambda p=p: json.loads(p.read_text()), args.repeat) for p in houses]
    line(f"World.from_procthor ({len(houses)} houses)", statistics.median(load), statistics.median(parse),
         "json parse of the file")
    print(f"{'':<34} slowest {1e3 * max(load):.1f} ms")

    lines = (SHARED / "r2v" / "r2v_floorplans.jsonl").read_text().splitlines()[: args.plans]
    recs = [json.loads(s) for s in lines]
    r2v = [median_time(lambda r=r: World.from_r2v(r), args.repeat) for r in recs]
    r2v_parse = [median_time(lambda s=s: json.loads(s), args.repeat) for s in lines]
    line(f"World.from_r2v ({len(recs)} plans)", statistics.median(r2v), statistics.median(r2v_parse),
         "json.loads of the line")
    print(f"{'':<34} slowest {1e3 * max(r2v):.1f} ms")

    gen = [median_time(lambda s=s: generate_house(s), args.repeat) for s in range(5)]
    line("generate_house (seeds 0-4)", statistics.median(gen), statistics.median(load),
         "World.from_procthor")

    world = generate_house(0)
    rec = Recorder(every=2.0, target="Television")
    run_episode(world, world.sample_start(np.random.default_rng(0)), "Television", "full", 0, 120.0, on_step=rec)
    frames = (rec.frames * (50 // max(len(rec.frames), 1) + 1))[:50]
    with tempfile.TemporaryDirectory() as tmp:
        gif = median_time(lambda: write_gif(frames, Path(tmp) / "e.gif"), args.repeat, warm=False)
        size = (Path(tmp) / "e.gif").stat().st_size
    render = median_time(lambda: [render_frame(f) for f in frames], args.repeat, warm=False)
    line("write_gif (50 frames)", gif, render, "render_frame x 50")
    print(f"{'':<34} {size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
