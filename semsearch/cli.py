"""The ``semsearch`` command.

``semsearch demo [--target NAME] [--seed N] [--world procedural|PATH] [--out DIR]`` runs one
search on a world: a procedurally generated house by default (no data files needed), or a
ProcTHOR house JSON or a scenario file. It prints progress and a summary, and writes
``DIR/summary.json`` and, with the ``viz`` extra, ``DIR/episode.gif``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["main"]


def _load_world(spec: str, seed: int) -> tuple[Any, Any]:
    """(world, start or None) of ``--world``."""
    from semsearch.sim import World, generate_house

    if spec == "procedural":
        return generate_house(seed), None
    path = Path(spec)
    if not path.is_file():
        raise SystemExit(f"semsearch demo: --world {spec!r}: no such file (or use 'procedural')")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise SystemExit(f"semsearch demo: --world {spec!r} is not a JSON file: {exc}") from exc
    if isinstance(doc, dict) and "rooms" in doc and "walls" in doc:
        return World.from_procthor(doc), None
    world = World.from_scenario(path)
    return world, (world.episodes[0] if world.episodes else None)


def _demo(args: argparse.Namespace) -> int:
    from semsearch._validation import check_rng
    from semsearch.eval import run_episode
    from semsearch.eval.render import Recorder, write_gif

    world, episode = _load_world(args.world, args.seed)
    target = args.target or (episode.target if episode is not None else "Television")
    if not world.objects_of_class(target):
        print(f"note: the world has no {target!r}: the search will end FAILED", file=sys.stderr)
    start = episode.start if episode is not None else world.sample_start(check_rng(args.seed))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    recorder = Recorder(every=args.frame_every, target=target)
    t_start = time.perf_counter()
    last = [0.0]

    def progress(obs: Any, cmd: Any, agent: Any, info: dict[str, Any]) -> None:
        recorder(obs, cmd, agent, info)
        now = time.perf_counter()
        if now - last[0] > 0.2 or info["terminated"] or info["truncated"]:
            last[0] = now
            frac = min(1.0, obs.time / args.time_budget)
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            print(
                f"\r[{bar}] t = {obs.time:6.1f} s  {cmd.status:<19} "
                f"objects {len(agent.fused_map.objects):3d}",
                end="",
                file=sys.stderr,
                flush=True,
            )

    print(
        f"semsearch demo: world {world.name!r}, target {target!r}, seed {args.seed}, "
        f"start {np.round(start, 2).tolist()}",
        file=sys.stderr,
    )
    result = run_episode(world, start, target, args.method, args.seed, args.time_budget, on_step=progress)
    print(file=sys.stderr)
    summary = result.to_dict()
    summary["wall_time"] = time.perf_counter() - t_start
    summary["planning_share"] = result.planning_time / summary["wall_time"] if summary["wall_time"] else 0.0
    summary["real_time_factor"] = result.sim_time / summary["wall_time"] if summary["wall_time"] else 0.0
    lp = summary["shortest_path_length"]
    print(f"success {result.success}  ({result.reason or 'declared the target in view'})")
    print(
        f"path {result.path_length:.1f} m, shortest {'unreachable' if lp is None else f'{lp:.1f} m'}, "
        f"SPL {result.spl:.2f}, sim time {result.sim_time:.0f} s, wall {summary['wall_time']:.1f} s "
        f"({summary['real_time_factor']:.1f}x real time), planning {result.planning_time:.1f} s, "
        f"objects {result.n_objects}, collisions {result.collisions}"
    )
    from semsearch._io import atomic_write

    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(summary, fh, indent=1)
    print(f"wrote {out / 'summary.json'}")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("no matplotlib: install the viz extra (pip install 'semsearch[viz]') for episode.gif")
        return 0
    write_gif(recorder.frames, out / "episode.gif", title=f"{target} in {world.name}")
    print(f"wrote {out / 'episode.gif'} ({len(recorder.frames)} frames)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``semsearch`` command."""
    from semsearch import __version__

    parser = argparse.ArgumentParser(prog="semsearch", description="Autonomous search of semantic objects.")
    parser.add_argument("--version", action="version", version=f"semsearch {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="run one search and write summary.json and episode.gif")
    demo.add_argument("--target", default=None, help="class to find (default Television)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the world, start and noise")
    demo.add_argument(
        "--world", default="procedural", help="'procedural', a ProcTHOR house JSON or a scenario file"
    )
    demo.add_argument("--out", default="out", help="output folder")
    demo.add_argument("--method", default="full", choices=("full", "no_prior", "no_ur", "frontier"))
    demo.add_argument("--time-budget", type=float, default=1000.0, help="[s] of simulated time")
    demo.add_argument("--frame-every", type=float, default=2.0, help="[s] between GIF frames")
    args = parser.parse_args(argv)
    if args.command == "demo":
        return _demo(args)
    return 2  # pragma: no cover


if __name__ == "__main__":
    raise SystemExit(main())
