"""Record a simulated search as a ROS 2 bag, and replay a bag through the agent.

:func:`record_episode` runs one episode (:func:`~semsearch.eval.run_episode`) and writes
what a robot running semsearch would have on its topics as a rosbag2 (MCAP or sqlite3,
through the pure-Python `rosbags` package: the ``ros`` extra), with the real ROS 2 Humble
message definitions (:func:`semsearch.ros.humble_typestore`):

- ``/map``, ``nav_msgs/msg/OccupancyGrid``: every ``map_every`` s of simulated time (and
  the last step);
- ``/pose``, ``geometry_msgs/msg/PoseWithCovarianceStamped``: every step, the SLAM estimate;
- ``/tf``, ``tf2_msgs/msg/TFMessage``: every step, ``map -> base_link`` at that estimate;
- ``/detections``, ``vision_msgs/msg/Detection3DArray``: every step, frame ``base_link``;
- ``/cmd_vel``, ``geometry_msgs/msg/Twist``: every step, the agent's command;
- ``/plan``, ``nav_msgs/msg/Path``: when the plan changes;
- ``/search_status``, ``std_msgs/msg/String`` (JSON): when the status changes, and last.

Stamps are simulated time [s] (the first step at 0), header and log time alike.

:func:`replay_bag` is open loop: the recording drives, the agent only listens. It reads
the map, pose and detections topics (names settable), and steps a fresh agent once per
detections message with the latest map and pose at or before it (by log time), at the
time of the message's header stamp counted from the first frame's; the agent's commands are
logged (never fed back). It stops when the agent declares (``DONE``) or gives up
(``FAILED``), or at the end of the bag. The agent's classes are the class ids of the
bag's detections in order of first appearance (and the target), unless given; for a bag
that :func:`record_episode` wrote they are the simulator's classes in its order. With
``map_every=0`` (a map every step) a replay of a recording repeats the recorded agent's
decisions (same seed, same inputs up to the rounding of the polar <-> Cartesian detour of
the detections).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from semsearch import ros
from semsearch._io import atomic_write
from semsearch._validation import _short
from semsearch.types import Command, Observation

__all__ = [
    "DEFAULT_TOPICS",
    "ReplayResult",
    "read_bag_topics",
    "record_episode",
    "replay_bag",
    "write_replay",
]

#: Topic of each stream: keys map, pose, detections, cmd_vel, plan, status, tf.
DEFAULT_TOPICS: Mapping[str, str] = {
    "map": "/map",
    "pose": "/pose",
    "detections": "/detections",
    "cmd_vel": "/cmd_vel",
    "plan": "/plan",
    "status": "/search_status",
    "tf": "/tf",
}

_TYPES = {
    "map": "nav_msgs/msg/OccupancyGrid",
    "pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "detections": "vision_msgs/msg/Detection3DArray",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "plan": "nav_msgs/msg/Path",
    "status": "std_msgs/msg/String",
    "tf": "tf2_msgs/msg/TFMessage",
}
_STORAGES = ("mcap", "sqlite3")


def _topics(topics: Mapping[str, str] | None) -> dict[str, str]:
    out = dict(DEFAULT_TOPICS)
    for key, name in (topics or {}).items():
        if key not in DEFAULT_TOPICS:
            raise ValueError(f"topics key must be one of {sorted(DEFAULT_TOPICS)}, got {key!r}")
        if not isinstance(name, str) or not name.startswith("/"):
            raise ValueError(f"topics[{key!r}] must be a topic name starting with '/', got {_short(name)}")
        out[key] = name
    return out


def _rosbag2() -> Any:
    try:
        import rosbags.rosbag2 as rb2
    except ImportError as exc:
        raise ImportError("recording and replaying bags needs rosbags: pip install 'semsearch[ros]'") from exc
    return rb2


def _ns(t: float) -> int:
    return round(float(t) * 1e9)


# -- record -------------------------------------------------------------------------------------
def record_episode(
    world: Any,
    start: ArrayLike,
    target: str,
    out: str | os.PathLike[str],
    *,
    method: str = "full",
    seed: int = 0,
    time_budget: float = 1000.0,
    map_every: float = 1.0,
    storage: str = "mcap",
    topics: Mapping[str, str] | None = None,
    on_step: Callable[..., None] | None = None,
) -> Any:
    """Run one episode and write it as a rosbag2 folder ``out`` (which must not exist).

    Parameters
    ----------
    world, start, target, method, seed, time_budget
        As :func:`~semsearch.eval.run_episode`.
    out : path
        The bag folder to create (``metadata.yaml`` and one ``.mcap`` or ``.db3`` file).
    map_every : float
        [s] of simulated time between ``/map`` messages (0: every step); the first and the
        last step always have one. SLAM nodes publish their map every few seconds.
    storage : {"mcap", "sqlite3"}
        The rosbag2 storage plugin.
    topics : mapping, optional
        Topic names to replace in :data:`DEFAULT_TOPICS`.
    on_step : callable, optional
        Also called as ``on_step(obs, cmd, agent, info)`` after each step.

    Returns
    -------
    EpisodeResult
        The episode's result, as :func:`~semsearch.eval.run_episode` returns it.

    Raises
    ------
    ValueError
        On a bad ``storage`` or ``map_every``.
    OSError
        If ``out`` exists (nothing is overwritten).
    """
    from semsearch import __version__
    from semsearch.eval.episodes import run_episode

    if storage not in _STORAGES:
        raise ValueError(f"storage must be one of {_STORAGES}, got {storage!r}")
    map_every = float(map_every)
    if not math.isfinite(map_every) or map_every < 0.0:
        raise ValueError(f"map_every must be a finite time >= 0 [s], got {map_every!r}")
    names = _topics(topics)
    path = Path(out)
    if path.exists():
        raise FileExistsError(f"out {str(path)!r} exists; a bag is never overwritten")
    rb2 = _rosbag2()
    store = ros.humble_typestore()
    types = store.types
    plugin = rb2.StoragePlugin.MCAP if storage == "mcap" else rb2.StoragePlugin.SQLITE3
    names_of_classes = tuple(sorted({o.cls for o in world.objects} | {target}))
    state: dict[str, Any] = {"next_map": 0.0, "plan": None, "status": None, "last": None}
    writer = rb2.Writer(path, version=8, storage_plugin=plugin)
    writer.set_custom_data(
        "semsearch",
        json.dumps({"version": __version__, "world": world.name, "target": target, "method": method,
                    "seed": int(seed), "start": np.asarray(start, dtype=float).tolist()}),
    )
    writer.open()
    try:
        conns = {k: writer.add_connection(names[k], _TYPES[k], typestore=store) for k in _TYPES}

        def put(key: str, msg: Any, t: float) -> None:
            writer.write(conns[key], _ns(t), store.serialize_cdr(msg, _TYPES[key]))

        def step(obs: Observation, cmd: Command, agent: Any, info: dict[str, Any]) -> None:
            t = float(obs.time)
            ended = bool(info.get("terminated") or info.get("truncated"))
            if t + 1e-9 >= state["next_map"] or ended:
                put("map", ros.grid_to_ros(obs.grid, types, stamp=t), t)
                state["next_map"] = t + map_every
            put("tf", ros.tf_to_ros(obs.pose_mean, types, stamp=t), t)
            put("pose", ros.pose_to_ros(obs.pose_mean, obs.pose_cov, types, stamp=t), t)
            put("detections", ros.detections_to_ros(obs.detections, names_of_classes, types, stamp=t), t)
            put("cmd_vel", ros.command_to_twist(cmd, types), t)
            if state["plan"] is None or not np.array_equal(state["plan"], cmd.path):
                put("plan", ros.path_to_ros(cmd.path, types, stamp=t), t)
                state["plan"] = np.array(cmd.path)
            key = (cmd.status, None if cmd.declared is None else cmd.declared.object_id)
            if key != state["status"] or ended:
                put("status", ros.status_to_ros(cmd, types), t)
                state["status"] = key
            if on_step is not None:
                on_step(obs, cmd, agent, info)

        result = run_episode(world, start, target, method, seed, time_budget, classes=names_of_classes,
                             on_step=step)
    finally:
        writer.close()
    return result


# -- replay -------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class ReplayResult:
    """What a replay gave (``summary`` is what ``summary.json`` holds)."""

    summary: dict[str, Any]
    #: (time [s], v [m/s], omega [rad/s], status) per agent step.
    commands: list[tuple[float, float, float, str]] = field(repr=False)
    #: The frames for the GIF (:class:`~semsearch.eval.render.Frame`), when asked for.
    frames: list[Any] = field(repr=False, default_factory=list)


def read_bag_topics(bag: str | os.PathLike[str]) -> dict[str, tuple[str, int]]:
    """``topic -> (message type, message count)`` of a rosbag2 folder or file."""
    rb2 = _rosbag2()
    with rb2.Reader(Path(bag)) as reader:
        return {c.topic: (c.msgtype, int(c.msgcount)) for c in reader.connections}


def _open_reader(bag: str | os.PathLike[str]) -> Any:
    rb2 = _rosbag2()
    path = Path(bag)
    if not path.exists():
        raise FileNotFoundError(f"bag {str(path)!r} does not exist")
    try:
        reader = rb2.Reader(path)
        reader.open()
    except rb2.ReaderError as exc:
        raise OSError(f"bag {str(path)!r} is not a readable rosbag2: {exc}") from exc
    return reader


def _scan_classes(reader: Any, conns: list[Any], store: Any) -> list[str]:
    seen: dict[str, None] = {}
    for conn, _, raw in reader.messages(connections=conns):
        msg = store.deserialize_cdr(raw, conn.msgtype)
        for det in msg.detections:
            for hyp in det.results:
                seen.setdefault(str(hyp.hypothesis.class_id), None)
    return list(seen)


def replay_bag(
    bag: str | os.PathLike[str],
    target: str,
    *,
    method: str = "full",
    seed: int = 0,
    classes: Sequence[str] | None = None,
    topics: Mapping[str, str] | None = None,
    meas_cov: ArrayLike = ros.DEFAULT_MEAS_COV,
    sensor_pose: ArrayLike | None = None,
    prior: Any = None,
    config: Any = None,
    frame_every: float | None = None,
    on_step: Callable[..., None] | None = None,
) -> ReplayResult:
    """Run a fresh agent over a recorded bag, open loop (module docstring).

    Parameters
    ----------
    bag : path
        A rosbag2 folder (or its ``.mcap`` / ``.db3`` file).
    target : str
        The class to search for.
    method : str
        One of :data:`~semsearch.eval.episodes.METHODS`.
    seed : int
        Seeds the agent's solver.
    classes : sequence of str, optional
        The agent's classes; default the bag's class ids (module docstring). Names the
        prior resolves (``tv`` -> ``Television``) are replaced by its class names, the
        target's too, so that a detector's vocabulary and the prior's meet.
    topics : mapping, optional
        Topic names to replace in :data:`DEFAULT_TOPICS` (keys ``map``, ``pose``,
        ``detections``).
    meas_cov, sensor_pose
        As :func:`semsearch.ros.detections_from_ros`.
    prior : SemanticPrior, optional
        Default ``SemanticPrior.default()`` (its aliases resolve the class ids).
    config : AgentConfig, optional
        The agent's settings; default ``AgentConfig()``. A replay always plans in lock-step
        (``synchronous=True``, as :func:`~semsearch.eval.run_episode` does), so that it does
        not depend on how fast the machine is.
    frame_every : float, optional
        Keep a GIF frame every this many seconds [s] (:class:`~semsearch.eval.render.Recorder`).
    on_step : callable, optional
        Called as ``on_step(obs, cmd, agent, info)`` after each agent step.

    Raises
    ------
    OSError
        If the bag cannot be read.
    ValueError
        If the bag lacks the map, pose or detections topic (the message lists its topics),
        or on a bad argument.
    """
    from dataclasses import replace

    from semsearch.agent import AgentConfig
    from semsearch.eval.episodes import METHODS, make_agent

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not isinstance(target, str) or not target:
        raise TypeError(f"target must be a non-empty str, got {_short(target)}")
    names = _topics(topics)
    store = ros.humble_typestore()
    if prior is None and method != "frontier":
        from semsearch.prior import SemanticPrior

        prior = SemanticPrior.default()
    reader = _open_reader(bag)
    agent: Any = None
    try:
        by_topic = {c.topic: c for c in reader.connections}
        missing = [names[k] for k in ("map", "pose", "detections") if names[k] not in by_topic]
        if missing:
            raise ValueError(
                f"bag {str(bag)!r} has no topic {', '.join(missing)}; its topics: "
                f"{', '.join(sorted(by_topic)) or 'none'} (set the names with topics=)"
            )
        for k in ("map", "pose", "detections"):
            if by_topic[names[k]].msgtype != _TYPES[k]:
                raise ValueError(
                    f"bag topic {names[k]!r} has type {by_topic[names[k]].msgtype!r}, expected {_TYPES[k]!r}"
                )
        det_conn = by_topic[names["detections"]]

        def canonical(name: str) -> str:  # a detector's name -> the knowledge base's
            try:
                return str(prior.canonical_class(name)) if prior is not None else name
            except ValueError:
                return name

        raw = _scan_classes(reader, [det_conn], store) if classes is None else [str(c) for c in classes]
        vocab = list(dict.fromkeys(canonical(c) for c in raw))
        target = canonical(target)
        if target not in vocab:
            vocab.append(target)
        agent_classes = tuple(vocab)
        resolver = ros.ClassResolver(agent_classes, getattr(prior, "aliases", None))
        agent_config = replace(config if config is not None else AgentConfig(), synchronous=True)
        agent = make_agent(method, target, agent_classes, prior=prior, config=agent_config, rng=seed)
        recorder = None
        if frame_every is not None:
            from semsearch.eval.render import Recorder

            recorder = Recorder(every=float(frame_every), target=target)
        status_conn = by_topic.get(names["status"])
        wanted = [by_topic[names[k]] for k in ("map", "pose", "detections")]
        if status_conn is not None:
            wanted.append(status_conn)
        grid = None
        pose: tuple[Any, Any] | None = None
        pending: tuple[int, Any] | None = None
        t0: float | None = None
        commands: list[tuple[float, float, float, str]] = []
        changes: list[dict[str, Any]] = []
        recorded: dict[str, Any] | None = None
        declared: list[dict[str, Any]] = []
        n_skipped = 0
        done = False

        def step(stamp: float, msg: Any) -> bool:
            nonlocal n_skipped, t0
            if grid is None or pose is None:
                n_skipped += 1
                return False
            if t0 is None:
                t0 = stamp
            # header stamps from the first frame on, never backwards (a reordered frame keeps
            # the time of the one before it)
            now = max(stamp - t0, commands[-1][0] if commands else 0.0)
            dets = ros.detections_from_ros(msg, resolver, meas_cov=meas_cov, sensor_pose=sensor_pose)
            obs = Observation(time=now, grid=grid, pose_mean=pose[0], pose_cov=pose[1], detections=dets)
            cmd = agent.step(obs)
            commands.append((obs.time, cmd.v, cmd.omega, cmd.status))
            if cmd.declared is not None:
                declared.append({"time": obs.time, **cmd.declared.to_dict()})
            if not changes or changes[-1]["status"] != cmd.status:
                changes.append({"time": obs.time, "status": cmd.status})
            ended = cmd.status in ("DONE", "FAILED") or cmd.declared is not None
            info = {"terminated": ended, "truncated": False}
            if recorder is not None:
                recorder(obs, cmd, agent, info)
            if on_step is not None:
                on_step(obs, cmd, agent, info)
            return ended

        for conn, log_ns, raw in reader.messages(connections=wanted):
            if pending is not None and log_ns > pending[0]:  # everything up to its time is in
                done = step(*pending[1])
                pending = None
                if done:
                    break
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn is status_conn:
                recorded = ros.status_from_ros(msg)
            elif conn.topic == names["map"]:
                grid = ros.grid_from_ros(msg)
            elif conn.topic == names["pose"]:
                pose = ros.pose_from_ros(msg)
            else:
                pending = (log_ns, (ros.stamp_from_ros(msg.header.stamp), msg))
        if pending is not None and not done:
            done = step(*pending[1])
    finally:
        reader.close()
    if agent is not None and hasattr(agent, "close"):
        agent.close()
    summary = {
        "bag": str(bag),
        "target": target,
        "method": method,
        "seed": int(seed),
        "classes": list(agent_classes),
        "topics": {k: names[k] for k in ("map", "pose", "detections")},
        "steps": len(commands),
        "skipped_before_map_and_pose": n_skipped,
        "duration": commands[-1][0] if commands else 0.0,
        "final_status": commands[-1][3] if commands else "",
        "status": changes,
        "declared": declared[-1] if declared else None,
        "n_objects": 0 if agent.fused_map is None else len(agent.fused_map.objects),
        "planning_time": float(agent.planning_time),
        "recorded_status": recorded,
    }
    frames = [] if recorder is None else recorder.frames
    return ReplayResult(summary=summary, commands=commands, frames=frames)


def write_replay(result: ReplayResult, out: str | os.PathLike[str], *, title: str = "") -> list[Path]:
    """Write ``summary.json``, ``commands.csv`` and (with frames and the ``viz`` extra for
    fonts, Pillow otherwise) ``replay.gif`` into folder ``out``; the paths written."""
    from semsearch.eval.render import write_gif

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "summary.json", folder / "commands.csv"]
    with atomic_write(written[0], "w") as fh:
        json.dump(result.summary, fh, indent=1)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time", "v", "omega", "status"])
    w.writerows((f"{t:.9g}", f"{v:.17g}", f"{om:.17g}", s) for t, v, om, s in result.commands)
    with atomic_write(written[1], "w") as fh:
        fh.write(buf.getvalue())
    if result.frames:
        write_gif(result.frames, folder / "replay.gif", title=title)
        written.append(folder / "replay.gif")
    return written
