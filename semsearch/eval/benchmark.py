"""Benchmark sweeps: many independent episodes, summarised like the paper's tables.

A *suite* is a list of :class:`SuiteEntry` (a world source and the target classes to search
for in it). :func:`run_benchmark` expands a suite into episodes (every world x target x
method x start x seed), runs them on any :class:`concurrent.futures.Executor` and returns a
:class:`BenchmarkResults` table.

World sources (strings, so that a sweep can be written down and shipped to workers):

- ``"procedural:SEED"``: :func:`semsearch.sim.generate_house` with that seed, ensuring one
  object of each of the entry's targets;
- a path to a ProcTHOR house JSON or a scenario file (``docs/scenario.md``);
- ``"procthor:NAME"``: a ProcTHOR house shipped with the package
  (:func:`semsearch.sim.houses.packaged_houses`, ``semsearch worlds``);
- ``"r2v:PATH:INDEX"``: line ``INDEX`` (from 0) of an R2V ``.jsonl`` file.

Decided here where the issue is silent:

- **Starts.** Start ``k`` of a (world, target) is drawn by ``World.sample_start`` from
  ``numpy.random.default_rng([crc32(name), crc32(target), k])``, ``name`` the source with
  every folder stripped from its paths (:func:`start_key`: ``r2v:plans.jsonl:3``, not
  ``r2v:/home/me/data/plans.jsonl:3``), so that a checkout anywhere draws the same starts
  (keyed on the whole path, the starts of the shared worlds followed the folder the
  checkout was in), redrawn while it lies in
  the true visibility region of an instance of the target (an episode that starts with the
  target in view measures nothing: l_i = 0). It depends on the world, target and ``k``
  only: every method and seed shares it (paired comparisons). A scenario file's own
  episodes give its first starts. The ``dev`` suite and folder suites use the ``clean``
  rule instead (``SuiteEntry.start_rule``, issue 14, as Habitat ObjectNav's episode
  generation): the same draws, redrawn while the start lies less than
  :data:`CLEAN_START_MARGIN` (1 m) of geodesic distance from the target's visibility region
  (:func:`semsearch.eval.triage.distance_to_region`); the ``paper`` suite keeps its starts.
- **Categories.** A search whose target's visibility region cannot be reached from the start
  (l_i infinite) is ``absent`` (its right outcome: FAILED without a declaration), the others
  ``reachable``; every row records ``family`` (:func:`world_family`), ``category``,
  ``failure`` (:func:`semsearch.eval.triage.classify_episode`), ``stuck_intervals`` and
  ``path_overlap``; l_i itself is ``shortest_path_length`` (None when infinite).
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
  ``success_reachable`` and ``spl_reachable`` are over reachable searches,
  ``correct_failed`` over absent ones (:meth:`BenchmarkResults.family_summary`); the
  tables add the per-family rows, the failure breakdown and :func:`paired_spl`.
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
import re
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
from semsearch.sim import DetectorConfig, SlamConfig

__all__ = [
    "ALL_METHODS",
    "CLEAN_START_MARGIN",
    "DEV_GENERATED_SEEDS",
    "START_RULES",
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
    "paired_spl",
    "run_benchmark",
    "slam_runs",
    "start_key",
    "start_pose",
    "suite",
    "world_family",
]

#: How start poses are drawn (:func:`start_pose`).
START_RULES = ("paper", "clean")
#: [m] of geodesic distance a ``clean`` start keeps from the target's visibility region.
CLEAN_START_MARGIN = 1.0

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
    "family",
    "reachable",
    "absent",
    "success_reachable",
    "spl_reachable",
    "correct_failed",
    "wrong_declarations",
    "stuck_episodes",
    "path_overlap",
    *(f"n_{c}" for c in ("success", "correct_failed", "stuck", "timeout_exploring", "false_failed",
                         "wrong_declaration", "absent_not_failed", "other")),
)


@dataclass(frozen=True, slots=True)
class SuiteEntry:
    """One world of a suite and the targets searched for in it.

    ``start_rule`` (:data:`START_RULES`): ``"paper"``, starts outside the target's
    visibility region (the ``paper`` suite's episodes); ``"clean"``, starts at least
    :data:`CLEAN_START_MARGIN` of geodesic distance outside it (module docstring).
    """

    source: str
    targets: tuple[str, ...]
    start_rule: str = "paper"

    def __post_init__(self) -> None:
        if not isinstance(self.source, str) or not self.source:
            raise TypeError(f"source must be a non-empty str, got {_short(self.source)}")
        if self.start_rule not in START_RULES:
            raise ValueError(f"start_rule must be one of {START_RULES}, got {self.start_rule!r}")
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
    start_rule: str = "paper"

    @property
    def key(self) -> str:
        """A unique name of the episode within a sweep (the start rule is the suite's)."""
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
    if source.startswith("procthor:"):
        from semsearch.sim.houses import load_packaged_house

        try:
            return load_packaged_house(source.split(":", 1)[1])
        except ValueError as exc:
            raise ValueError(f"source {source!r}: {exc}") from None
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


def start_key(source: str) -> str:
    """The name a source's starts are drawn by: ``source`` with the folders of its paths
    removed (each run of characters other than ``:`` and ``|`` that ends in ``/`` or
    ``\\``). Two files of the same name in different folders share their starts.

    >>> start_key("r2v:/data/r2v/plans.jsonl:3"), start_key("../shared/h/zg_houses20_0.json")
    ('r2v:plans.jsonl:3', 'zg_houses20_0.json')
    >>> start_key("procthor:zg_houses20_0")
    'procthor:zg_houses20_0'
    """
    return re.sub(r"[^:|]*[/\\]", "", source)


def start_pose(
    world: Any, source: str, k: int, target: str | None = None, *, rule: str = "paper"
) -> np.ndarray:
    """Start ``k`` of a world for ``target`` (module docstring: shared by all methods and
    seeds; outside the target's true visibility region when some start is).

    ``rule="clean"`` (the ``dev`` suite's): from the same draws, the first start whose
    geodesic distance to the target's visibility region is at least
    :data:`CLEAN_START_MARGIN` (or infinite: an absent search), else the farthest of
    :data:`_START_DRAWS` draws.
    """
    if rule not in START_RULES:
        raise ValueError(f"rule must be one of {START_RULES}, got {rule!r}")
    episodes = getattr(world, "episodes", ()) or ()
    if k < len(episodes):
        return np.asarray(episodes[k].start, dtype=np.float64)
    key = [zlib.crc32(start_key(source).encode("utf-8")), int(k)]
    if target is not None:
        key.insert(1, zlib.crc32(target.encode("utf-8")))
    rng = np.random.default_rng(key)
    first = np.asarray(world.sample_start(rng), dtype=np.float64)
    if rule == "clean" and target is not None:
        return _clean_start(world, target, first, rng)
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


# Distance fields of recent (world, target) pairs: id(world) -> (world, target, field); the
# world is kept so that its id stays its own.
_DISTANCES: dict[tuple[int, str], tuple[Any, np.ndarray]] = {}


def _region_distance(world: Any, target: str) -> np.ndarray:
    from semsearch.eval.triage import distance_to_region
    from semsearch.sim import RobotConfig

    key = (id(world), target)
    hit = _DISTANCES.get(key)
    if hit is not None and hit[0] is world:
        return hit[1]
    field_ = distance_to_region(world, target, RobotConfig().radius)
    if len(_DISTANCES) >= 8:
        _DISTANCES.pop(next(iter(_DISTANCES)))
    _DISTANCES[key] = (world, field_)
    return field_


def _clean_start(world: Any, target: str, first: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    dist = _region_distance(world, target)
    best, best_d = first, -math.inf
    pose = first
    for i in range(_START_DRAWS):
        if i:
            pose = np.asarray(world.sample_start(rng), dtype=np.float64)
        rc = world.occupancy.world_to_cell(pose[None, :2])[0]
        d = float(dist[rc[0], rc[1]])
        if d >= CLEAN_START_MARGIN:
            return pose
        if d > best_d:
            best, best_d = pose, d
    return best


def world_family(source: str) -> str:
    """The world family of a source, for the per-family tables.

    ``procedural:`` -> ``"generated"``; ``r2v:`` -> ``"r2v"``; ``procthor:NAME`` and files
    whose stem starts ``zg_`` / ``mq_`` -> ``"procthor_zg"`` / ``"procthor_mq"`` (the two
    generator runs of the shared houses; other packaged houses ``"procthor"``); files whose
    stem starts ``ipa_`` -> ``"ipa"``; any other file -> ``"other"``.
    """
    _check_source(source)
    if source.startswith("procedural:"):
        return "generated"
    if source.startswith("r2v:"):
        return "r2v"
    stem = source.split(":", 1)[1] if source.startswith("procthor:") else Path(source).stem
    for prefix, fam in (("zg_", "procthor_zg"), ("mq_", "procthor_mq"), ("ipa_", "ipa")):
        if stem.startswith(prefix):
            return fam
    return "procthor" if source.startswith("procthor:") else "other"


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
    else:  # an installed package: the same houses, shipped with it
        entries += [SuiteEntry(f"procthor:{n}", ("Television", "Toilet")) for n in PAPER_PROCTHOR_HOUSES]
    return entries


def _smoke(procthor: str | os.PathLike[str] | None) -> list[SuiteEntry]:
    return [SuiteEntry("procedural:0", ("Television",))]


def _shared_data(procthor: Path | None) -> Path | None:
    """The shared data folder (``SEMSEARCH_DATA``, the ProcTHOR folder's grandparent,
    ``../shared/data`` or ``shared/data``), if a checkout has one."""
    env = os.environ.get("SEMSEARCH_DATA")
    candidates = [Path(env)] if env else []
    if procthor is not None and len(procthor.resolve().parents) > 1:
        candidates.append(procthor.resolve().parents[1])
    candidates += [Path.cwd() / "../shared/data", Path.cwd() / "shared/data"]
    for c in candidates:
        if (c / "r2v").is_dir() or (c / "ipa_room_maps").is_dir():
            return c.resolve()
    return None


#: Seeds of the generated houses of the ``dev`` suite (the ``paper`` suite has 0-4).
DEV_GENERATED_SEEDS = tuple(range(100, 110))
#: Targets per family of the ``dev`` suite.
DEV_TARGETS = {
    "procthor": ("Television", "Toilet"),
    "r2v": ("Toilet",),
    "generated": ("Television", "Towel"),
}


def _dev(procthor: str | os.PathLike[str] | None) -> list[SuiteEntry]:
    """The ``dev`` suite (see :func:`suite`); every entry has clean starts."""
    from semsearch.eval.devsuite import IPA_TARGETS, ipa_scenarios

    entries: list[SuiteEntry] = []
    folder = Path(procthor) if procthor is not None else _shared_procthor()
    if folder is not None:
        entries += [
            SuiteEntry(str(p), DEV_TARGETS["procthor"], "clean") for p in sorted(folder.glob("*.json"))
        ]
    data = _shared_data(folder)
    r2v = None if data is None else data / "r2v" / "r2v_floorplans.jsonl"
    if r2v is not None and r2v.is_file():
        with r2v.open(encoding="utf-8") as fh:
            lines = [line for line in fh if line.strip()]
        for k, line in enumerate(lines):
            rec = json.loads(line)
            kinds = {str(o.get("class", o.get("type", ""))) for o in rec.get("objects", [])}
            targets = DEV_TARGETS["r2v"] + (("Bathtub",) if "bathtub" in kinds else ())
            entries.append(SuiteEntry(f"r2v:{r2v}:{k}", targets, "clean"))
    entries += [SuiteEntry(f"procedural:{s}", DEV_TARGETS["generated"], "clean") for s in DEV_GENERATED_SEEDS]
    ipa = None if data is None else data / "ipa_room_maps"
    if ipa is not None and ipa.is_dir():
        entries += [SuiteEntry(str(p), IPA_TARGETS, "clean") for p in ipa_scenarios(ipa)]
    return entries


#: Suites shipped as code: name -> builder(procthor_folder or None) -> entries.
SUITES: dict[str, Callable[[Any], list[SuiteEntry]]] = {"paper": _paper, "smoke": _smoke, "dev": _dev}

#: Starts, seeds and time budget each shipped suite is meant to run with.
SUITE_DEFAULTS: dict[str, dict[str, Any]] = {
    "paper": {"starts": 5, "seeds": 5, "time_budget": 1000.0},
    "smoke": {"starts": 1, "seeds": 1, "time_budget": 300.0},
    "dev": {"starts": 2, "seeds": 1, "time_budget": 1000.0},
}


def suite(name: str, procthor: str | os.PathLike[str] | None = None) -> list[SuiteEntry]:
    """A shipped suite by name.

    ``paper``: five procedurally generated houses (targets Television and Towel) and, when
    a folder of ProcTHOR houses is given (or ``SEMSEARCH_PROCTHOR`` names one, or
    ``../shared/data/procthor/houses`` exists), the five of :data:`PAPER_PROCTHOR_HOUSES`
    (targets Television and Toilet), from that folder; without one, the same five houses
    shipped with the package (sources ``procthor:NAME``). ``smoke``: one small generated house, Television.

    ``dev`` (issue 14; clean starts, :data:`START_RULES`): every ProcTHOR house of the
    folder (the 24 shared ones: both generator families; Television, Toilet), the R2V plans
    of ``r2v/r2v_floorplans.jsonl`` in the shared data folder (Toilet, and Bathtub where
    the plan has one), the generated houses :data:`DEV_GENERATED_SEEDS` (Television,
    Towel) and the ipa buildings of ``ipa_room_maps`` built into the cache by
    :func:`semsearch.eval.devsuite.ipa_scenarios` (Toilet, Fridge). Families whose data
    is absent are left out.
    """
    if name not in SUITES:
        raise ValueError(f"suite must be one of {sorted(SUITES)}, got {name!r}")
    return SUITES[name](procthor)


def folder_suite(folder: str | os.PathLike[str], targets: Sequence[str]) -> list[SuiteEntry]:
    """A suite over a folder of user worlds: ProcTHOR JSON and scenario files (``*.json``,
    ``*.yaml``, ``*.yml``) and R2V ``*.jsonl`` files (one world per line), sorted by name.
    Starts follow the ``clean`` rule (a scenario file's own episodes come first)."""
    root = Path(folder)
    if not root.is_dir():
        raise ValueError(f"folder {str(folder)!r} is not a directory")
    tgts = tuple(targets)
    out: list[SuiteEntry] = []
    for p in sorted(root.iterdir()):
        if p.suffix in (".json", ".yaml", ".yml") and p.is_file():
            out.append(SuiteEntry(str(p), tgts, "clean"))
        elif p.suffix == ".jsonl" and p.is_file():
            with p.open(encoding="utf-8") as fh:
                n = sum(1 for line in fh if line.strip())
            out.extend(SuiteEntry(f"r2v:{p}:{k}", tgts, "clean") for k in range(n))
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
        EpisodeSpec(e.source, t, m, k, s, float(time_budget), e.start_rule)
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
    detector_alpha: float | None = None, *, on_step: Callable[..., None] | None = None,
    detector: DetectorConfig | None = None, slam: SlamConfig | None = None,
) -> dict[str, Any]:
    """Run one episode of a sweep and return its row (JSON-friendly).

    ``combine`` chooses the shipped prior's network combination (``SemanticPrior``'s
    ``combine``); None: the agent's default prior. ``detector_alpha``: the simulated
    detector's ``true_class_alpha`` (the agent gets the matching model); None: the default.
    ``on_step``: passed on to :func:`~semsearch.eval.episodes.run_episode` (e.g. a GIF
    recorder; it cannot change the episode). ``detector``: the simulated detector's whole
    configuration (misses, false positives), instead of ``detector_alpha``. ``slam``: the
    simulated SLAM's :class:`~semsearch.sim.SlamConfig` (its faults: pose jumps, map
    restarts); None: the default.
    """
    world = load_world(spec.source, (spec.target,))
    start = start_pose(world, spec.source, spec.start_index, spec.target, rule=spec.start_rule)
    prior = None if combine is None or spec.method in ("frontier", "oracle") else _prior(combine)
    res = run_episode(
        world, start, spec.target, spec.method, spec.seed, spec.time_budget, prior=prior,
        record_trace=record_trace,
        detector=detector if detector is not None else (
            None if detector_alpha is None else DetectorConfig(true_class_alpha=detector_alpha)),
        on_step=on_step, slam=slam,
    )
    row: dict[str, Any] = {"key": spec.key, **asdict(spec), "start": start.tolist(), **res.to_dict()}
    if not record_trace:
        row.pop("trace", None)
        row.pop("snapshots", None)
    return _triage_fields(row)


def _triage_fields(row: dict[str, Any]) -> dict[str, Any]:
    """Add ``family``, ``category`` and ``failure`` (:mod:`semsearch.eval.triage`) to a row."""
    from semsearch.eval.triage import category_of, classify_episode

    row["family"] = world_family(row["source"])
    row["category"] = category_of(row.get("shortest_path_length"))
    row["failure"] = classify_episode(row)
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
def _nanmean(values: Sequence[float | None]) -> float:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.mean(vals)) if vals else math.nan


@dataclass
class BenchmarkResults:
    """The rows of a sweep (one dict per episode, spec order) and their summary."""

    rows: list[dict[str, Any]]
    config: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> list[dict[str, Any]]:
        """One row per (target, method) over all worlds (``family`` "all"), columns
        :data:`SUMMARY_COLUMNS` (module docstring; the triage columns as in
        :meth:`family_summary`)."""
        return _summarise(self.rows, lambda r: "all")

    def family_summary(self) -> list[dict[str, Any]]:
        """One row per (world family, target, method) (:func:`world_family`).

        Beside the paper's columns: ``reachable`` / ``absent`` (counts of the two
        categories, :mod:`semsearch.eval.triage`), ``success_reachable`` and
        ``spl_reachable`` (means over reachable searches), ``correct_failed`` (share of
        absent searches that ended FAILED without a declaration), ``wrong_declarations``
        (share of all searches that declared something that was not a success),
        ``stuck_episodes`` (share with a stuck interval), ``path_overlap`` (mean) and the
        count of every episode class ``n_<class>``. NaN where a share has no episode or
        the rows predate the field.
        """
        return _summarise(self.rows, _family_of)

    def to_csv(self) -> str:
        """The summary rows (family "all") and then the per-family rows as CSV (NaN written
        as empty)."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(SUMMARY_COLUMNS), lineterminator="\n")
        w.writeheader()
        for r in [*self.summary(), *self.family_summary()]:
            w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()})
        return buf.getvalue()

    def to_markdown(self) -> str:
        """The paper's "Comparison study" table: rows target x method; columns success, path
        length, SPL, time, planning time (means as the module docstring says), then success
        and SPL over reachable searches, correct FAILED over absent ones and wrong
        declarations; followed by the same per world family, the failure breakdown and the
        paired SPL comparisons of the full method (:func:`paired_spl`)."""

        def f(v: float, fmt: str) -> str:
            return "-" if isinstance(v, float) and math.isnan(v) else format(v, fmt)

        lines = [
            "| target | method | episodes | success | path length [m] | SPL | time [s] | planning time [s] "
            "| planning share | success (reachable) | SPL (reachable) | correct FAILED (absent) "
            "| wrong declarations |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in self.summary():
            lines.append(
                f"| {r['target']} | {r['method']} | {r['episodes']} | {f(r['success'], '.0%')} "
                f"| {f(r['path_length'], '.2f')} | {f(r['spl'], '.2f')} | {f(r['time'], '.0f')} "
                f"| {f(r['planning_time'], '.1f')} | {f(r['planning_share'], '.0%')} "
                f"| {f(r['success_reachable'], '.0%')} | {f(r['spl_reachable'], '.2f')} "
                f"| {f(r['correct_failed'], '.0%')} | {f(r['wrong_declarations'], '.1%')} |"
            )
        fam = self.family_summary()
        lines += [
            "",
            "Per world family (reachable: the target's visibility region can be reached from the start; "
            "absent: it cannot, the right outcome is FAILED):",
            "",
            "| family | target | method | episodes | reachable | absent | success (reachable) "
            "| SPL (reachable) | correct FAILED (absent) | wrong declarations | path overlap |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in fam:
            lines.append(
                f"| {r['family']} | {r['target']} | {r['method']} | {r['episodes']} | {r['reachable']} "
                f"| {r['absent']} | {f(r['success_reachable'], '.0%')} | {f(r['spl_reachable'], '.2f')} "
                f"| {f(r['correct_failed'], '.0%')} | {f(r['wrong_declarations'], '.1%')} "
                f"| {f(r['path_overlap'], '.2f')} |"
            )
        lines += [
            "",
            "Failure breakdown (episodes per class, semsearch.eval.triage; stuck: moved < 0.2 m in 30 s "
            "with a plan):",
            "",
            "| family | target | method | episodes | success | correct FAILED | stuck | time-out exploring "
            "| false FAILED | wrong declaration | absent, not FAILED | other | with a stuck interval |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in fam:
            st = r["stuck_episodes"]
            lines.append(
                f"| {r['family']} | {r['target']} | {r['method']} | {r['episodes']} | {r['n_success']} "
                f"| {r['n_correct_failed']} | {r['n_stuck']} | {r['n_timeout_exploring']} "
                f"| {r['n_false_failed']} | {r['n_wrong_declaration']} | {r['n_absent_not_failed']} "
                f"| {r['n_other']} | {f(st, '.0%')} |"
            )
        paired = paired_spl(self.rows)
        if paired:
            lines += [
                "",
                "Paired SPL over reachable searches (same world, target, start and seed): full minus "
                "the other method, Wilcoxon signed-rank p (two-sided):",
                "",
                "| family | other | pairs | mean SPL full | mean SPL other | difference | p |",
                "|---|---|---|---|---|---|---|",
            ]
            for r in paired:
                lines.append(
                    f"| {r['family']} | {r['other']} | {r['pairs']} | {f(r['spl_full'], '.2f')} "
                    f"| {f(r['spl_other'], '.2f')} | {f(r['difference'], '+.2f')} | {f(r['p'], '.3g')} |"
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


def _family_of(row: dict[str, Any]) -> str:
    fam = row.get("family")
    if isinstance(fam, str):
        return fam
    return world_family(row["source"]) if isinstance(row.get("source"), str) and row["source"] else "other"


def _category(row: dict[str, Any]) -> str:
    from semsearch.eval.triage import category_of

    cat = row.get("category")
    if cat in ("reachable", "absent"):
        return str(cat)
    if "shortest_path_length" in row:
        return category_of(row["shortest_path_length"])
    return "reachable"  # a hand-made row without l_i


def _failure(row: dict[str, Any]) -> str:
    from semsearch.eval.triage import classify_episode

    cls = row.get("failure")
    return str(cls) if isinstance(cls, str) else classify_episode(row)


def _share(flags: Sequence[bool]) -> float:
    return float(np.mean(flags)) if len(flags) else math.nan


def _summarise(
    rows: Sequence[dict[str, Any]], family: Callable[[dict[str, Any]], str]
) -> list[dict[str, Any]]:
    from semsearch.eval.triage import EPISODE_CLASSES

    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((family(r), r["target"], r["method"]), []).append(r)
    order = {m: i for i, m in enumerate(ALL_METHODS)}
    out = []
    for fam, target, method in sorted(groups, key=lambda k: (k[0], k[1], order.get(k[2], 99))):
        rs = groups[(fam, target, method)]
        ok = [r for r in rs if r["success"]]
        reach = [r for r in rs if _category(r) == "reachable"]
        absent = [r for r in rs if _category(r) == "absent"]
        classes = [_failure(r) for r in rs]
        wall = sum(float(r["wall_time"]) for r in rs)
        plan = sum(float(r["planning_time"]) for r in rs)
        with_stuck = [r for r in rs if r.get("stuck_intervals") is not None]
        row = {
            "target": target,
            "method": method,
            "episodes": len(rs),
            "success": float(np.mean([bool(r["success"]) for r in rs])),
            "path_length": _nanmean([r["path_length"] for r in ok]),
            "spl": float(np.mean([float(r["spl"]) for r in rs])),
            "time": _nanmean([r["sim_time"] for r in ok]),
            "planning_time": _nanmean([r["planning_time"] for r in ok]),
            "planning_share": plan / wall if wall > 0 else math.nan,
            "wall_time": wall,
            "family": fam,
            "reachable": len(reach),
            "absent": len(absent),
            "success_reachable": _share([bool(r["success"]) for r in reach]),
            "spl_reachable": _nanmean([r["spl"] for r in reach]),
            "correct_failed": _share([_failure(r) == "correct_failed" for r in absent]),
            "wrong_declarations": _share([c == "wrong_declaration" for c in classes]),
            "stuck_episodes": _share([bool(r["stuck_intervals"]) for r in with_stuck]),
            "path_overlap": _nanmean([r.get("path_overlap") for r in rs]),
        }
        for c in EPISODE_CLASSES:
            row[f"n_{c}"] = sum(1 for x in classes if x == c)
        out.append(row)
    return out


def paired_spl(rows: Sequence[dict[str, Any]], reference: str = "full") -> list[dict[str, Any]]:
    """Paired comparisons of ``reference``'s SPL with every other method, per world family,
    over reachable searches that both ran (same source, target, start and seed).

    One dict per (family, other method): ``pairs``, ``spl_full`` and ``spl_other``
    (means), ``difference`` (mean of reference minus other) and ``p``, the two-sided
    Wilcoxon signed-rank test's p-value (``scipy.stats.wilcoxon``, zero differences
    dropped; NaN with fewer than one non-zero difference). Empty without the reference.
    """
    from scipy.stats import wilcoxon

    by: dict[tuple[str, str, str, int, int], dict[str, float]] = {}
    for r in rows:
        if _category(r) != "reachable" or "source" not in r:
            continue
        k = (_family_of(r), r["source"], r["target"], int(r["start_index"]), int(r["seed"]))
        by.setdefault(k, {})[r["method"]] = float(r["spl"])
    others = sorted({m for v in by.values() for m in v if m != reference},
                    key=lambda m: ALL_METHODS.index(m) if m in ALL_METHODS else 99)
    out = []
    for fam in sorted({k[0] for k in by}):
        for m in others:
            pairs = [(v[reference], v[m]) for k, v in by.items() if k[0] == fam and reference in v and m in v]
            if not pairs:
                continue
            a = np.array([p[0] for p in pairs])
            b = np.array([p[1] for p in pairs])
            d = a - b
            p = math.nan
            if np.count_nonzero(d) >= 1:
                p = float(wilcoxon(a, b, zero_method="wilcox", alternative="two-sided").pvalue)
            out.append({"family": fam, "other": m, "pairs": len(pairs), "spl_full": float(a.mean()),
                        "spl_other": float(b.mean()), "difference": float(d.mean()), "p": p})
    return out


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
        "suite": [
            {"source": e.source, "targets": list(e.targets)}
            | ({} if e.start_rule == "paper" else {"start_rule": e.start_rule})
            for e in entries
        ],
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
