"""The ``semsearch`` command.

``semsearch demo [--target NAME] [--seed N] [--world procedural|PATH] [--out DIR]`` runs one
search on a world: a procedurally generated house by default (no data files needed), or a
ProcTHOR house JSON or a scenario file. It prints progress and a summary, and writes
``DIR/summary.json`` and, with the ``viz`` extra, ``DIR/episode.gif``.

``semsearch bench --suite NAME --out DIR`` (or ``--worlds FOLDER --targets A,B``) runs a
sweep of episodes (:func:`semsearch.eval.benchmark.run_benchmark`), resumable by running the
same command again, and writes ``DIR/table.md``, ``DIR/table.csv`` (the paper's comparison
table), ``DIR/slam.md`` (its semantic SLAM table) and, with the ``viz`` extra, the paper's
figures as ``DIR/*.png``.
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


def _progress_bar(done: int, total: int, label: str, t0: float) -> None:
    frac = done / total if total else 1.0
    bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
    el = time.perf_counter() - t0
    print(f"\r[{bar}] {done}/{total} episodes  {el:6.0f} s  {label[:50]:<50}", end="", file=sys.stderr,
          flush=True)


def _bench(args: argparse.Namespace) -> int:
    from semsearch.eval.benchmark import (
        ALL_METHODS,
        SUITE_DEFAULTS,
        folder_suite,
        run_benchmark,
        slam_runs,
        suite,
    )

    if (args.suite is None) == (args.worlds is None):
        raise SystemExit("semsearch bench: give exactly one of --suite NAME and --worlds FOLDER")
    defaults = SUITE_DEFAULTS.get(args.suite or "", {"starts": 5, "seeds": 5, "time_budget": 1000.0})
    try:
        if args.suite is not None:
            entries = suite(args.suite, args.procthor)
            if args.targets:
                raise SystemExit("semsearch bench: --targets goes with --worlds (a suite names its own)")
        else:
            if not args.targets:
                raise SystemExit("semsearch bench: --worlds needs --targets A,B")
            entries = folder_suite(args.worlds, [t for t in args.targets.split(",") if t])
    except ValueError as exc:
        raise SystemExit(f"semsearch bench: {exc}") from None
    methods = [m for m in args.methods.split(",") if m]
    bad = [m for m in methods if m not in ALL_METHODS]
    if bad:
        raise SystemExit(f"semsearch bench: --methods {','.join(bad)}: not among {','.join(ALL_METHODS)}")
    starts = args.starts if args.starts is not None else defaults["starts"]
    seeds = args.seeds if args.seeds is not None else defaults["seeds"]
    budget = args.time_budget if args.time_budget is not None else defaults["time_budget"]
    out = Path(args.out)
    t0 = time.perf_counter()
    n_total = sum(len(e.targets) for e in entries) * len(methods) * starts * seeds
    print(
        f"semsearch bench: {len(entries)} worlds, methods {','.join(methods)}, "
        f"{starts} starts x {seeds} seeds, {n_total} episodes, budget {budget:g} s"
        + ("" if args.detector_alpha is None else f", detector alpha {args.detector_alpha:g}")
        + f", into {out}",
        file=sys.stderr,
    )

    def progress(done: int, total: int, row: dict[str, Any]) -> None:
        _progress_bar(done, total, f"{row['world']} {row['target']} {row['method']} ok={row['success']}", t0)

    try:
        res = run_benchmark(
            entries, methods, starts, seeds, time_budget=budget, out=out, workers=args.workers,
            detector_alpha=args.detector_alpha, progress=progress,
        )
    except ValueError as exc:
        raise SystemExit(f"\nsemsearch bench: {exc}") from None
    print(file=sys.stderr)
    print(res.to_markdown())
    from semsearch._io import atomic_write
    from semsearch.eval.metrics import SlamMetrics
    from semsearch.eval.plots import slam_table

    runs = slam_runs(res)
    finals = [_final_metrics(r, SlamMetrics) for r in runs]
    if finals:
        with atomic_write(out / "slam.md", "w") as fh:
            fh.write(
                f"Semantic SLAM results: {runs[0]['world']}, {runs[0]['target']}, full method, "
                f"start {runs[0]['start_index']}, seeds {[r['seed'] for r in runs]}\n\n"
            )
            fh.write(slam_table(finals))
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("no matplotlib: install the viz extra (pip install 'semsearch[viz]') for the figures")
    else:
        written = _bench_figures(runs, out)
        print(f"wrote {', '.join(written)}")
    print(f"wrote {out / 'table.md'}, {out / 'table.csv'} in {time.perf_counter() - t0:.0f} s")
    return 0


def _final_metrics(row: dict[str, Any], cls: Any) -> dict[str, Any]:
    trace = row.get("trace") or {}
    return {f: (trace.get(f) or [None])[-1] for f in cls.__dataclass_fields__}


def _bench_figures(runs: list[dict[str, Any]], out: Path) -> list[str]:
    from semsearch.eval import plots

    traces = [r["trace"] for r in runs if r.get("trace")]
    written: list[str] = []
    if not traces:
        return written
    for name, fn in (
        ("position_error", plots.plot_position_error),
        ("object_count", plots.plot_object_count),
        ("cross_entropy", plots.plot_cross_entropy),
        ("entropy", plots.plot_entropy),
        ("covariance_optimality", plots.plot_covariance_optimality),
    ):
        fn(traces, out / f"{name}.png")
        written.append(f"{name}.png")
    snaps = runs[0].get("snapshots") or []
    if snaps:
        plots.plot_bells(snaps[:2], out / "bells.png")
        written.append("bells.png")
        plots.plot_room_posteriors(snaps[0], snaps[-1], out / "room_posteriors.png")
        written.append("room_posteriors.png")
    return written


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
    bench = sub.add_parser("bench", help="run a benchmark sweep and write the paper's tables")
    bench.add_argument("--suite", default=None, help="a shipped suite: paper or smoke")
    bench.add_argument(
        "--worlds", default=None, help="a folder of worlds (ProcTHOR JSON, scenarios, R2V jsonl)"
    )
    bench.add_argument("--targets", default=None, help="target classes for --worlds, comma separated")
    bench.add_argument("--procthor", default=None, help="folder of ProcTHOR houses for the paper suite")
    bench.add_argument(
        "--methods", default="full,no_prior,no_ur,frontier", help="comma separated, among full, no_prior, "
        "no_ur, frontier, oracle"
    )
    bench.add_argument("--starts", type=int, default=None, help="start poses per world (suite default)")
    bench.add_argument("--seeds", type=int, default=None, help="seeds per start (suite default)")
    bench.add_argument("--time-budget", type=float, default=None, help="[s] of simulated time per episode")
    bench.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    bench.add_argument(
        "--detector-alpha", type=float, default=None,
        help="the simulated detector's concentration on the true class (default 5; the paper's "
        "authors' 1.1); the agents get the matching detector model",
    )
    bench.add_argument("--out", default="bench", help="output folder (rerun to resume)")
    args = parser.parse_args(argv)
    if args.command == "demo":
        return _demo(args)
    if args.command == "bench":
        return _bench(args)
    return 2  # pragma: no cover


if __name__ == "__main__":
    raise SystemExit(main())
