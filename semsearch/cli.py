"""The ``semsearch`` command.

``semsearch demo [--target NAME] [--seed N] [--world procedural|PATH] [--out DIR]`` runs one
search on a world: a procedurally generated house by default (no data files needed), or a
ProcTHOR house JSON or a scenario file. It prints progress and a summary, and writes
``DIR/summary.json`` and, with the ``viz`` extra, ``DIR/episode.gif``.

``semsearch worlds`` lists the world sources and the ProcTHOR houses shipped with the
package (``--world procthor:NAME``). ``semsearch record --world SOURCE --target CLASS --seed N
--out BAG`` writes one simulated search as a ROS 2 bag; ``semsearch replay BAG --target CLASS
--out DIR`` runs the agent over a bag, open loop (both need the ``ros`` extra;
:mod:`semsearch.eval.rosbag`).

``semsearch bench --replay KEY --out DIR`` reruns one episode of the sweep in ``DIR`` and
writes ``DIR/replays/<name>/episode.gif`` and ``summary.json`` (``--sweep S``: of sweep ``S``,
into ``DIR``).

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
    if spec.startswith("procthor:"):
        from semsearch.sim.houses import load_packaged_house

        try:
            return load_packaged_house(spec.split(":", 1)[1]), None
        except ValueError as exc:
            raise SystemExit(f"semsearch: --world {spec!r}: {exc}") from None
    path = Path(spec)
    if not path.is_file():
        raise SystemExit(
            f"semsearch: --world {spec!r}: no such file (or use 'procedural' or 'procthor:NAME', "
            "see semsearch worlds)"
        )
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

    if args.replay is not None:
        return _bench_replay(args)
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


def _bench_replay(args: argparse.Namespace) -> int:
    """``bench --replay KEY --out DIR [--sweep SWEEP]``: rerun one logged episode."""
    from semsearch.eval.replay import replay_episode, replay_slug

    sweep = Path(args.sweep) if args.sweep is not None else Path(args.out)
    out = Path(args.out) if args.sweep is not None else sweep / "replays" / replay_slug(args.replay)
    print(f"semsearch bench: replaying {args.replay!r} of {sweep} into {out}", file=sys.stderr)
    try:
        summary = replay_episode(sweep, args.replay, out)
    except ValueError as exc:
        raise SystemExit(f"semsearch bench: {exc}") from None
    print(
        f"success {summary['success']}  ({summary['reason'] or 'declared the target in view'}), "
        f"class {summary['failure']}, path {summary['path_length']:.1f} m, "
        f"sim time {summary['sim_time']:.0f} s"
    )
    if summary["logged_matches"]:
        print("the replay matches the logged episode")
    else:
        print(f"the replay differs from the logged episode in {', '.join(summary['differing_fields'])}")
    print(f"wrote {out / 'summary.json'}" + (f", {out / 'episode.gif'}" if summary["frames"] else ""))
    return 0 if summary["logged_matches"] else 1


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


def _worlds(args: argparse.Namespace) -> int:
    from semsearch.sim.houses import packaged_house_doc, packaged_houses

    print("World sources for --world (demo, record) and suites:")
    print("  procedural                a generated house (the seed picks it)")
    print("  PATH                      a ProcTHOR house JSON or a scenario file (docs/scenario.md)")
    print(f"  procthor:NAME             one of the {len(packaged_houses())} ProcTHOR houses shipped "
          "with semsearch (Apache-2.0):")
    for name in packaged_houses():
        doc = packaged_house_doc(name)
        types: dict[str, int] = {}
        for room in doc.get("rooms", []):
            rt = str(room.get("roomType", "?"))
            types[rt] = types.get(rt, 0) + 1
        rooms = ", ".join(f"{n} {t}" for t, n in sorted(types.items()))
        n = len(doc.get("rooms", []))
        print(f"    procthor:{name:<20} {n:2d} room{'s' if n != 1 else ' '} ({rooms}), "
              f"{len(doc.get('objects', []))} objects")
    return 0


def _record(args: argparse.Namespace) -> int:
    from semsearch._validation import check_rng
    from semsearch.eval.rosbag import record_episode

    world, episode = _load_world(args.world, args.seed)
    target = args.target or (episode.target if episode is not None else "Television")
    start = episode.start if episode is not None else world.sample_start(check_rng(args.seed))
    print(f"semsearch record: world {world.name!r}, target {target!r}, seed {args.seed} into {args.out}",
          file=sys.stderr)
    t0 = time.perf_counter()
    try:
        result = record_episode(
            world, start, target, args.out, method=args.method, seed=args.seed,
            time_budget=args.time_budget, map_every=args.map_every, storage=args.storage,
        )
    except ImportError as exc:
        raise SystemExit(f"semsearch record: {exc}") from None
    except (OSError, ValueError) as exc:
        raise SystemExit(f"semsearch record: {exc}") from None
    print(f"success {result.success} ({result.reason or 'declared the target in view'}), sim time "
          f"{result.sim_time:.1f} s, wall {time.perf_counter() - t0:.1f} s")
    print(f"wrote {args.out}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from semsearch.eval.rosbag import replay_bag, write_replay

    topics = {"map": args.map_topic, "pose": args.pose_topic, "detections": args.detections_topic}
    classes = [c for c in args.classes.split(",") if c] if args.classes else None
    t0 = time.perf_counter()
    try:
        result = replay_bag(args.bag, args.target, method=args.method, seed=args.seed, classes=classes,
                            topics=topics, frame_every=args.frame_every)
    except ImportError as exc:
        raise SystemExit(f"semsearch replay: {exc}") from None
    except (OSError, ValueError) as exc:
        raise SystemExit(f"semsearch replay: {exc}") from None
    s = result.summary
    d = s["declared"]
    print(f"{s['steps']} agent steps over {s['duration']:.1f} s of the bag, final status {s['final_status']}"
          + (f", declared {d['class_name']} at ({d['mean'][0]:.2f}, {d['mean'][1]:.2f}) m" if d else ""))
    written = write_replay(result, args.out, title=f"replay: {args.target} in {Path(args.bag).name}")
    print(f"wrote {', '.join(str(p) for p in written)} in {time.perf_counter() - t0:.1f} s")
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
        "--world", default="procedural",
        help="'procedural', 'procthor:NAME' (semsearch worlds), a ProcTHOR house JSON or a scenario file"
    )
    demo.add_argument("--out", default="out", help="output folder")
    demo.add_argument("--method", default="full", choices=("full", "no_prior", "no_ur", "frontier"))
    demo.add_argument("--time-budget", type=float, default=1000.0, help="[s] of simulated time")
    demo.add_argument("--frame-every", type=float, default=2.0, help="[s] between GIF frames")
    bench = sub.add_parser("bench", help="run a benchmark sweep and write the paper's tables")
    bench.add_argument("--suite", default=None, help="a shipped suite: paper, dev or smoke")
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
    bench.add_argument(
        "--replay", default=None, metavar="KEY",
        help="rerun the episode KEY of the sweep in --out (or --sweep) and write its GIF and summary",
    )
    bench.add_argument(
        "--sweep", default=None, help="with --replay: the sweep folder (then the files go to --out itself)"
    )
    sub.add_parser("worlds", help="list the world sources, and the ProcTHOR houses shipped with semsearch")
    rec = sub.add_parser("record", help="record one simulated search as a ROS 2 bag (needs the ros extra)")
    rec.add_argument("--world", default="procedural", help="'procedural', 'procthor:NAME' or a file")
    rec.add_argument("--target", default=None, help="class to find (default Television)")
    rec.add_argument("--seed", type=int, default=0, help="seed of the world, start and noise")
    rec.add_argument("--out", required=True, help="the bag folder to create (must not exist)")
    rec.add_argument("--method", default="full", choices=("full", "no_prior", "no_ur", "frontier"))
    rec.add_argument("--time-budget", type=float, default=1000.0, help="[s] of simulated time")
    rec.add_argument("--map-every", type=float, default=1.0, help="[s] between /map messages (0: every step)")
    rec.add_argument("--storage", default="mcap", choices=("mcap", "sqlite3"), help="rosbag2 storage plugin")
    rep = sub.add_parser("replay", help="run the agent over a recorded ROS 2 bag, open loop (ros extra)")
    rep.add_argument("bag", help="a rosbag2 folder (or its .mcap / .db3 file)")
    rep.add_argument("--target", required=True, help="class to find")
    rep.add_argument("--out", default="replay", help="output folder: summary.json, commands.csv, replay.gif")
    rep.add_argument("--seed", type=int, default=0, help="seed of the agent's solver")
    rep.add_argument("--method", default="full", choices=("full", "no_prior", "no_ur", "frontier"))
    rep.add_argument("--classes", default=None, help="the agent's classes, comma separated (default: the "
                     "class ids of the bag's detections)")
    rep.add_argument("--map-topic", default="/map", help="nav_msgs/msg/OccupancyGrid topic")
    rep.add_argument("--pose-topic", default="/pose", help="PoseWithCovarianceStamped topic")
    rep.add_argument("--detections-topic", default="/detections", help="Detection3DArray topic")
    rep.add_argument("--frame-every", type=float, default=2.0, help="[s] between GIF frames")
    args = parser.parse_args(argv)
    if args.command == "worlds":
        return _worlds(args)
    if args.command == "record":
        return _record(args)
    if args.command == "replay":
        return _replay(args)
    if args.command == "demo":
        return _demo(args)
    if args.command == "bench":
        return _bench(args)
    return 2  # pragma: no cover


if __name__ == "__main__":
    raise SystemExit(main())
