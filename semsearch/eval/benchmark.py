"""Benchmark sweeps: many independent episodes, summarised like the paper's tables.

A *suite* is a list of :class:`SuiteEntry` (a world source and the target classes to search
for in it). :func:`run_benchmark` expands a suite into episodes (every world x target x
method x start x seed), runs them on any :class:`concurrent.futures.Executor` and returns a
:class:`BenchmarkResults` table.

World sources (strings, so that a sweep can be written down and shipped to workers):

- ``"procedural:SEED"``: :func:`semsearch.sim.generate_house` with that seed, ensuring one
  object of each of the entry's targets;
- a path to a ProcTHOR house JSON or a scenario file (``docs/scenario.md``);
- ``"r2v:PATH:INDEX"``: line ``INDEX`` (from 0) of an R2V ``.jsonl`` file.

Decided here where the issue is silent:

- **Starts.** Start ``k`` of a (world, target) is drawn by ``World.sample_start`` from
  ``numpy.random.default_rng([crc32(source), crc32(target), k])``, redrawn while it lies in
  the true visibility region of an instance of the target (an episode that starts with the
  target in view measures nothing: l_i = 0). It depends on the world, target and ``k``
  only: every method and seed shares it (paired comparisons). A scenario file's own
  episodes give its first starts.
- **Seeds.** Episode seed ``s`` (0 .. seeds - 1) drives the simulator's noise and the
  agent's solver; methods share it.
- **Determinism.** An episode is a pure function of its :class:`EpisodeSpec` (the agent's
  solver budget is a number of trials, not wall time), so a result never depends on which
  worker ran it. Wall-clock fields (``wall_time``, ``planning_time``) are the exception.
- **Resuming.** With ``out``, every finished episode is appended to ``out/episodes.jsonl``
  as one line (flushed and fsynced); a rerun with the same configuration skips the episodes
  already there (a torn last line is ignored) and refuses a different configuration, or
  different code: ``config.json`` records :func:`code_fingerprint`, and a sweep whose
  episodes would come from two versions of the code is refused (a folder from before
  fingerprints only warns).
- **Summary.** ``success`` and ``spl`` are means over all episodes; ``path_length``,
  ``time`` and ``planning_time`` are means over the successful ones (the cost of finding
  the target, as in the paper's comparison table), NaN when there are none.
"""

from __future__ import annotations

import ast
import csv
import hashlib
import io
import json
import math
import multiprocessing
import os
import platform
import sys
import warnings
import zlib
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from semsearch._io import atomic_write
from semsearch._validation import _short, check_positive
from semsearch.eval.episodes import METHODS, run_episode
from semsearch.sim import DetectorConfig

__all__ = [
    "ALL_METHODS",
    "SUITES",
    "SUITE_DEFAULTS",
    "SUMMARY_COLUMNS",
    "BenchmarkResults",
    "EpisodeSpec",
    "SuiteEntry",
    "code_fingerprint",
    "episode_specs",
    "folder_suite",
    "load_world",
    "run_benchmark",
    "slam_runs",
    "start_pose",
    "suite",
]

#: Every method a benchmark can run: :data:`~semsearch.eval.episodes.METHODS` plus the
#: ground-truth ``oracle`` (an upper bound for sanity).
ALL_METHODS = (*METHODS, "oracle")

#: Columns of the summary table, in order.
SUMMARY_COLUMNS = (
    "target",
    "method",
    "episodes",
    "success",
    "path_length",
    "spl",
    "time",
    "planning_time",
    "planning_share",
    "wall_time",
)


@dataclass(frozen=True, slots=True)
class SuiteEntry:
    """One world of a suite and the targets searched for in it."""

    source: str
    targets: tuple[str, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.source, str) or not self.source:
            raise TypeError(f"source must be a non-empty str, got {_short(self.source)}")
        targets = (self.targets,) if isinstance(self.targets, str) else tuple(self.targets)
        if not targets or not all(isinstance(t, str) and t for t in targets):
            raise ValueError(
                f"targets must be a non-empty sequence of class names, got {_short(self.targets)}"
            )
        object.__setattr__(self, "targets", targets)


@dataclass(frozen=True, slots=True)
class EpisodeSpec:
    """Everything that determines one episode (picklable, JSON-friendly)."""

    source: str
    target: str
    method: str
    start_index: int
    seed: int
    time_budget: float

    @property
    def key(self) -> str:
        """A unique name of the episode within a sweep."""
        return f"{self.source}|{self.target}|{self.method}|{self.start_index}|{self.seed}"


# -- worlds ---------------------------------------------------------------------------------------
def _check_source(source: str) -> None:
    if not isinstance(source, str) or not source:
        raise TypeError(f"source must be a non-empty str, got {_short(source)}")


@lru_cache(maxsize=16)
def _load_world(source: str, ensure: tuple[str, ...]) -> Any:
    from semsearch.sim import World, generate_house, load_r2v, read_r2v

    if source.startswith("procedural:"):
        text = source.split(":", 1)[1]
        try:
            seed = int(text)
        except ValueError:
            raise ValueError(f"source {source!r}: 'procedural:' must be followed by an int seed") from None
        return generate_house(seed, ensure=ensure or ("Television",), name=f"procedural_{seed}")
    if source.startswith("r2v:"):
        r2v_path, _, index = source[4:].rpartition(":")
        if not r2v_path or not index.isdigit():
            raise ValueError(f"source {source!r}: expected 'r2v:PATH:INDEX'")
        records = list(read_r2v(r2v_path))
        k = int(index)
        if k >= len(records):
            raise ValueError(f"source {source!r}: index {k} out of range, the file has {len(records)} plans")
        return load_r2v(records[k])
    path = Path(source)
    if not path.is_file():
        raise ValueError(f"source {source!r}: no such file (or use 'procedural:SEED' / 'r2v:PATH:INDEX')")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"source {source!r} is not a JSON file: {exc}") from exc
    if isinstance(doc, dict) and "rooms" in doc and "walls" in doc:
        # ProcTHOR houses carry no name: the file's stem tells the tables which house it was.
        return replace(World.from_procthor(doc), name=path.stem)
    return World.from_scenario(path)


def load_world(source: str, targets: Sequence[str] = ()) -> Any:
    """The :class:`~semsearch.sim.World` of a source string (module docstring); cached.

    ``targets`` matter for ``procedural:`` sources only (the generator places one of each).
    """
    _check_source(source)
    ensure = tuple(sorted(set(targets))) if source.startswith("procedural:") else ()
    return _load_world(source, ensure)


#: Redraws of a start pose that sees the target before giving up on the rule.
_START_DRAWS = 200


def start_pose(world: Any, source: str, k: int, target: str | None = None) -> np.ndarray:
    """Start ``k`` of a world for ``target`` (module docstring: shared by all methods and
    seeds; outside the target's true visibility region when some start is)."""
    episodes = getattr(world, "episodes", ()) or ()
    if k < len(episodes):
        return np.asarray(episodes[k].start, dtype=np.float64)
    key = [zlib.crc32(source.encode("utf-8")), int(k)]
    if target is not None:
        key.insert(1, zlib.crc32(target.encode("utf-8")))
    rng = np.random.default_rng(key)
    first = np.asarray(world.sample_start(rng), dtype=np.float64)
    instances = world.objects_of_class(target) if target is not None else ()
    if not instances:
        return first
    from semsearch.sim.simulator import in_visibility_region

    pose = first
    for _ in range(_START_DRAWS):
        if not any(in_visibility_region(world, o, pose[None, :2])[0] for o in instances):
            return pose
        pose = np.asarray(world.sample_start(rng), dtype=np.float64)
    return first


# -- suites ---------------------------------------------------------------------------------------
def _shared_procthor() -> Path | None:
    """The shared ProcTHOR houses, if a checkout has them (never needed at run time)."""
    env = os.environ.get("SEMSEARCH_PROCTHOR")
    candidates = [Path(env)] if env else []
    candidates += [Path.cwd() / "../shared/data/procthor/houses", Path.cwd() / "shared/data/procthor/houses"]
    for c in candidates:
        if c.is_dir() and any(c.glob("*.json")):
            return c.resolve()
    return None


#: The ProcTHOR houses of the ``paper`` suite: the first five ``zg_houses20_*`` of the shared
#: set, in numeric order, that hold a television and a toilet that a robot can reach.
#: ``zg_houses20_1`` is left out: its only television stands where no free cell of a robot
#: of radius 0.18 m sees it (l_i is infinite from every start), so an episode there can
#: only measure how the agent fails, never how it searches.
PAPER_PROCTHOR_HOUSES = ("zg_houses20_0", "zg_houses20_2", "zg_houses20_3", "zg_houses20_4", "zg_houses20_5")


def _paper(procthor: str | os.PathLike[str] | None) -> list[SuiteEntry]:
    entries = [SuiteEntry(f"procedural:{s}", ("Television", "Towel")) for s in range(5)]
    folder = Path(procthor) if procthor is not None else _shared_procthor()
    if folder is not None:
        for name in PAPER_PROCTHOR_HOUSES:
            p = folder / f"{name}.json"
            if p.is_file():
                entries.append(SuiteEntry(str(p), ("Television", "Toilet")))
    return entries


def _smoke(procthor: str | os.PathLike[str] | None) -> list[SuiteEntry]:
    return [SuiteEntry("procedural:0", ("Television",))]


#: Suites shipped as code: name -> builder(procthor_folder or None) -> entries.
SUITES: dict[str, Callable[[Any], list[SuiteEntry]]] = {"paper": _paper, "smoke": _smoke}

#: Starts, seeds and time budget each shipped suite is meant to run with.
SUITE_DEFAULTS: dict[str, dict[str, Any]] = {
    "paper": {"starts": 5, "seeds": 5, "time_budget": 1000.0},
    "smoke": {"starts": 1, "seeds": 1, "time_budget": 300.0},
}


def suite(name: str, procthor: str | os.PathLike[str] | None = None) -> list[SuiteEntry]:
    """A shipped suite by name.

    ``paper``: five procedurally generated houses (targets Television and Towel) and, when
    a folder of ProcTHOR houses is given (or ``SEMSEARCH_PROCTHOR`` names one, or
    ``../shared/data/procthor/houses`` exists), the five of :data:`PAPER_PROCTHOR_HOUSES`
    (targets Television and Toilet). ``smoke``: one small generated house, Television.
    """
    if name not in SUITES:
        raise ValueError(f"suite must be one of {sorted(SUITES)}, got {name!r}")
    return SUITES[name](procthor)


def folder_suite(folder: str | os.PathLike[str], targets: Sequence[str]) -> list[SuiteEntry]:
    """A suite over a folder of user worlds: ProcTHOR JSON and scenario files (``*.json``,
    ``*.yaml``, ``*.yml``) and R2V ``*.jsonl`` files (one world per line), sorted by name."""
    root = Path(folder)
    if not root.is_dir():
        raise ValueError(f"folder {str(folder)!r} is not a directory")
    tgts = tuple(targets)
    out: list[SuiteEntry] = []
    for p in sorted(root.iterdir()):
        if p.suffix in (".json", ".yaml", ".yml") and p.is_file():
            out.append(SuiteEntry(str(p), tgts))
        elif p.suffix == ".jsonl" and p.is_file():
            with p.open(encoding="utf-8") as fh:
                n = sum(1 for line in fh if line.strip())
            out.extend(SuiteEntry(f"r2v:{p}:{k}", tgts) for k in range(n))
    if not out:
        raise ValueError(f"folder {str(folder)!r} holds no world file (*.json, *.yaml, *.jsonl)")
    return out


def _entries(entries: Iterable[Any]) -> list[SuiteEntry]:
    out = []
    for e in entries:
        if isinstance(e, SuiteEntry):
            out.append(e)
        elif isinstance(e, (tuple, list)) and len(e) == 2:
            out.append(SuiteEntry(str(e[0]), tuple(e[1]) if not isinstance(e[1], str) else (e[1],)))
        else:
            raise TypeError(f"suite entries must be SuiteEntry or (source, targets), got {_short(e)}")
    if not out:
        raise ValueError("suite must hold at least one entry")
    return out


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an int >= 1, got {value!r}")
    return int(value)


def episode_specs(
    entries: Iterable[Any],
    methods: Sequence[str] = METHODS,
    starts: int = 5,
    seeds: int = 5,
    time_budget: float = 1000.0,
) -> list[EpisodeSpec]:
    """Every episode of a sweep, in a fixed order (world, target, start, seed, method)."""
    ents = _entries(entries)
    meths = (methods,) if isinstance(methods, str) else tuple(methods)
    for m in meths:
        if m not in ALL_METHODS:
            raise ValueError(f"methods must be among {ALL_METHODS}, got {m!r}")
    if not meths:
        raise ValueError("methods must name at least one method")
    n_starts, n_seeds = _count("starts", starts), _count("seeds", seeds)
    if not (isinstance(time_budget, (int, float)) and math.isfinite(time_budget) and time_budget > 0):
        raise ValueError(f"time_budget must be a finite number > 0 [s], got {time_budget!r}")
    return [
        EpisodeSpec(e.source, t, m, k, s, float(time_budget))
        for e in ents
        for t in e.targets
        for k in range(n_starts)
        for s in range(n_seeds)
        for m in meths
    ]


# -- one episode on a worker ------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _prior(combine: str) -> Any:
    from semsearch.prior import SemanticPrior

    return SemanticPrior.default(combine=combine)


def run_spec(
    spec: EpisodeSpec, record_trace: bool = True, combine: str | None = None,
    detector_alpha: float | None = None,
) -> dict[str, Any]:
    """Run one episode of a sweep and return its row (JSON-friendly).

    ``combine`` chooses the shipped prior's network combination (``SemanticPrior``'s
    ``combine``); None: the agent's default prior. ``detector_alpha``: the simulated
    detector's ``true_class_alpha`` (the agent gets the matching model); None: the default.
    """
    world = load_world(spec.source, (spec.target,))
    start = start_pose(world, spec.source, spec.start_index, spec.target)
    prior = None if combine is None or spec.method in ("frontier", "oracle") else _prior(combine)
    res = run_episode(
        world, start, spec.target, spec.method, spec.seed, spec.time_budget, prior=prior,
        record_trace=record_trace,
        detector=None if detector_alpha is None else DetectorConfig(true_class_alpha=detector_alpha),
    )
    row: dict[str, Any] = {"key": spec.key, **asdict(spec), "start": start.tolist(), **res.to_dict()}
    if not record_trace:
        row.pop("trace", None)
        row.pop("snapshots", None)
    return row


def _init_worker() -> None:
    """Process-pool initializer: one numba thread per worker (the workers are the parallelism).

    ``NUMBA_NUM_THREADS`` is set only if numba has not been imported yet: numba re-reads
    its environment whenever it compiles, and refuses a thread count that differs from the
    one it launched its threads with (a cold cache would then fail in every worker).
    """
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # pragma: no cover - numba without threading layer
        pass


def default_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A local process pool: forkserver where available, else spawn (numba's threading
    layer is not fork-safe), one worker per core by default."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    n = workers if workers is not None else (os.cpu_count() or 1)
    return ProcessPoolExecutor(max_workers=_count("workers", n), mp_context=ctx, initializer=_init_worker)


# -- results -------------------------------------------------------------------------------------------
def _nanmean(values: Sequence[float]) -> float:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.mean(vals)) if vals else math.nan


@dataclass
class BenchmarkResults:
    """The rows of a sweep (one dict per episode, spec order) and their summary."""

    rows: list[dict[str, Any]]
    config: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> list[dict[str, Any]]:
        """One row per (target, method), columns :data:`SUMMARY_COLUMNS` (module docstring)."""
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in self.rows:
            groups.setdefault((r["target"], r["method"]), []).append(r)
        order = {m: i for i, m in enumerate(ALL_METHODS)}
        out = []
        keys = sorted(groups, key=lambda k: (k[0], order.get(k[1], 99)))
        for target, method in keys:
            rows = groups[(target, method)]
            ok = [r for r in rows if r["success"]]
            wall = sum(float(r["wall_time"]) for r in rows)
            plan = sum(float(r["planning_time"]) for r in rows)
            out.append(
                {
                    "target": target,
                    "method": method,
                    "episodes": len(rows),
                    "success": float(np.mean([bool(r["success"]) for r in rows])),
                    "path_length": _nanmean([r["path_length"] for r in ok]),
                    "spl": float(np.mean([float(r["spl"]) for r in rows])),
                    "time": _nanmean([r["sim_time"] for r in ok]),
                    "planning_time": _nanmean([r["planning_time"] for r in ok]),
                    "planning_share": plan / wall if wall > 0 else math.nan,
                    "wall_time": wall,
                }
            )
        return out

    def to_csv(self) -> str:
        """The summary as CSV (NaN written as empty)."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(SUMMARY_COLUMNS), lineterminator="\n")
        w.writeheader()
        for r in self.summary():
            w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()})
        return buf.getvalue()

    def to_markdown(self) -> str:
        """The paper's "Comparison study" table: rows target x method; columns success, path
        length, SPL, time, planning time (means as the module docstring says)."""

        def f(v: float, fmt: str) -> str:
            return "-" if isinstance(v, float) and math.isnan(v) else format(v, fmt)

        lines = [
            "| target | method | episodes | success | path length [m] | SPL | time [s] | planning time [s] "
            "| planning share |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in self.summary():
            lines.append(
                f"| {r['target']} | {r['method']} | {r['episodes']} | {f(r['success'], '.0%')} "
                f"| {f(r['path_length'], '.2f')} | {f(r['spl'], '.2f')} | {f(r['time'], '.0f')} "
                f"| {f(r['planning_time'], '.1f')} | {f(r['planning_share'], '.0%')} |"
            )
        return "\n".join(lines) + "\n"

    def write(self, out: str | os.PathLike[str]) -> None:
        """Write ``table.md`` and ``table.csv`` into folder ``out`` (atomically)."""
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_write(folder / "table.md", "w") as fh:
            fh.write(self.to_markdown())
        with atomic_write(folder / "table.csv", "w") as fh:
            fh.write(self.to_csv())


# Files whose content cannot change an episode.
_NOT_EPISODE_CODE = frozenset({"cli.py", "eval/plots.py", "eval/render.py", "prior/viz.py"})


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash of the code and data an episode depends on (16 hex digits).

    Every ``.py`` file of the package (but the command line, plots and rendering) as its
    syntax tree without docstrings, so comments and documentation can change freely, plus
    the shipped data files byte for byte. Two installations with the same fingerprint run
    the same episodes; the Python version can change it (``ast.dump`` may differ).
    """
    return _fingerprint(Path(__file__).resolve().parents[1])


def _fingerprint(root: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        if not path.is_file() or "__pycache__" in rel or rel in _NOT_EPISODE_CODE:
            continue
        if path.suffix == ".py":
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                body = getattr(node, "body", None)
                if (
                    isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                    and body
                    and isinstance(body[0], ast.Expr)
                    and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)
                ):
                    node.body = body[1:] or [ast.Pass()]
            data = ast.dump(tree).encode()
        elif path.suffix in (".json", ".npz", ".yaml", ".csv"):
            data = path.read_bytes()
        else:
            continue
        h.update(rel.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest()[:16]


def _config(
    specs: Sequence[EpisodeSpec], entries: Sequence[SuiteEntry], methods: Sequence[str], starts: int,
    seeds: int, time_budget: float,
) -> dict[str, Any]:
    from semsearch import __version__

    return {
        "suite": [{"source": e.source, "targets": list(e.targets)} for e in entries],
        "methods": list(methods),
        "starts": starts,
        "seeds": list(range(seeds)),
        "time_budget": float(time_budget),
        "episodes": len(specs),
        "semsearch": __version__,
        "code": code_fingerprint(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


_COMPARED = ("suite", "methods", "starts", "seeds", "time_budget", "combine", "detector_alpha")


def _read_done(path: Path) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return done
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a torn last line of an interrupted sweep
            if isinstance(row, dict) and "key" in row:
                done[row["key"]] = row
    return done


def _append(fh: Any, row: dict[str, Any]) -> None:
    fh.write(json.dumps(row, allow_nan=False, default=_json_default) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON-serialisable: {_short(v)}")


def _clean(v: Any) -> Any:
    """NaN/inf -> None recursively (JSON has neither)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def run_benchmark(
    entries: Iterable[Any],
    methods: Sequence[str] = METHODS,
    starts: int = 5,
    seeds: int = 5,
    executor: Executor | None = None,
    *,
    time_budget: float = 1000.0,
    out: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    record_trace: bool = True,
    combine: str | None = None,
    detector_alpha: float | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> BenchmarkResults:
    """Run every episode of a sweep and return the results table.

    Parameters
    ----------
    entries : iterable of SuiteEntry or (source, targets)
        The suite (see :func:`suite`, :func:`folder_suite`).
    methods : sequence of str
        Among :data:`ALL_METHODS`.
    starts, seeds : int
        Start poses per world and seeds per start (module docstring).
    executor : concurrent.futures.Executor, optional
        Where episodes run: any Executor, e.g. a Dask ``Client.get_executor()``. Default: a
        local process pool (:func:`default_executor`) of ``workers`` processes, or the
        calling process when ``workers == 1``.
    time_budget : float
        [s] of simulated time per episode.
    out : path, optional
        Folder for ``config.json``, ``episodes.jsonl`` (resumable), ``table.md`` and
        ``table.csv``.
    record_trace : bool
        Record the per-second semantic SLAM metrics and snapshots in every row.
    combine : {'max', 'mixture'} or None
        The shipped prior's network combination for the semantic methods (None: the
        agent's default); part of the configuration.
    detector_alpha : float or None
        The simulated detector's concentration on the true class (``DetectorConfig``'s
        ``true_class_alpha``; the agents get the matching detector model). None: the
        default detector. Part of the configuration.
    progress : callable, optional
        ``progress(done, total, row)`` after every finished episode (and for resumed ones).
    """
    ents = _entries(entries)
    specs = episode_specs(ents, methods, starts, seeds, time_budget)
    if combine is not None and combine not in ("max", "mixture"):
        raise ValueError(f"combine must be None, 'max' or 'mixture', got {combine!r}")
    config = _config(specs, ents, methods, starts, seeds, time_budget)
    config["combine"] = combine
    if detector_alpha is not None:
        check_positive("detector_alpha", detector_alpha)
        detector_alpha = float(detector_alpha)
    config["detector_alpha"] = detector_alpha
    done: dict[str, dict[str, Any]] = {}
    log = None
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        cfg_path = folder / "config.json"
        if cfg_path.is_file():
            old = json.loads(cfg_path.read_text(encoding="utf-8"))
            diff = [k for k in _COMPARED if old.get(k) != config[k]]
            if diff:
                raise ValueError(
                    f"out {str(out)!r} holds a sweep with a different configuration ({', '.join(diff)}); "
                    "use another folder"
                )
            if old.get("code") is None:
                warnings.warn(
                    f"out {str(out)!r} records no code fingerprint (written before they were): "
                    "its episodes are taken as run by this code",
                    stacklevel=2,
                )
            elif old["code"] != config["code"]:
                raise ValueError(
                    f"out {str(out)!r} holds episodes run by other code (code fingerprint "
                    f"{old['code']}, this installation {config['code']}): a table would mix two "
                    "versions; use another folder (or, if the change cannot affect an episode, "
                    "set \"code\" in its config.json to the new fingerprint)"
                )
        with atomic_write(cfg_path, "w") as fh:
            json.dump(config, fh, indent=1)
        done = _read_done(folder / "episodes.jsonl")
        log = (folder / "episodes.jsonl").open("a", encoding="utf-8")
    wanted = {s.key for s in specs}
    done = {k: v for k, v in done.items() if k in wanted}
    total = len(specs)
    n_done = 0
    for row in done.values():
        n_done += 1
        if progress is not None:
            progress(n_done, total, row)
    todo = [s for s in specs if s.key not in done]
    results: dict[str, dict[str, Any]] = dict(done)

    def finish(row: dict[str, Any]) -> None:
        nonlocal n_done
        row = _clean(row)
        results[row["key"]] = row
        n_done += 1
        if log is not None:
            _append(log, row)
        if progress is not None:
            progress(n_done, total, row)

    try:
        if todo and executor is None and workers == 1:
            for s in todo:
                finish(run_spec(s, record_trace, combine, detector_alpha))
        elif todo:
            own = executor is None
            ex = default_executor(workers) if own else executor
            assert ex is not None
            try:
                futures: list[Future[dict[str, Any]]] = [
                    ex.submit(run_spec, s, record_trace, combine, detector_alpha) for s in todo
                ]
                for fut in as_completed(futures):
                    finish(fut.result())
            finally:
                if own:
                    ex.shutdown(wait=True, cancel_futures=True)
    finally:
        if log is not None:
            log.close()
    table = BenchmarkResults(rows=[results[s.key] for s in specs], config=config)
    if out is not None:
        table.write(out)
    return table


def slam_runs(results: BenchmarkResults, n: int = 5) -> list[dict[str, Any]]:
    """The runs of the paper's "Semantic SLAM results" table: the full method's episodes of
    the first (world, target) of the sweep from its first start, by seed, at most ``n``
    (the paper: five runs from start position 1). Empty without a full-method row."""
    full = [r for r in results.rows if r["method"] == "full"]
    if not full:
        return []
    first = full[0]
    same = [
        r for r in full
        if r["source"] == first["source"] and r["target"] == first["target"]
        and r["start_index"] == first["start_index"]
    ]
    return sorted(same, key=lambda r: r["seed"])[:n]
