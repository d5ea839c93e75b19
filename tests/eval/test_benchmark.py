"""run_benchmark: sweep expansion, starts, resuming, executors and the summary table."""

from __future__ import annotations

import json
import math
import shutil
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

from semsearch.eval import benchmark as bm
from semsearch.eval.benchmark import (
    BenchmarkResults,
    EpisodeSpec,
    SuiteEntry,
    episode_specs,
    folder_suite,
    load_world,
    run_benchmark,
    start_pose,
    suite,
)
from semsearch.sim import save_scenario
from tests.sim._worlds import two_room_world

# Fields that measure the machine, not the episode.
CLOCK = ("wall_time", "planning_time")


@pytest.fixture(scope="module")
def world_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("worlds") / "two_rooms.json"
    save_scenario(two_room_world(), path)
    return str(path)


def _episode_fields(row):
    return {k: v for k, v in row.items() if k not in CLOCK}


def test_specs_expand_every_combination_in_a_fixed_order():
    ents = [SuiteEntry("procedural:0", ("Television", "Towel")), ("procedural:1", "Television")]
    specs = episode_specs(ents, ["full", "frontier"], starts=2, seeds=3, time_budget=50.0)
    assert len(specs) == (2 + 1) * 2 * 2 * 3
    assert len({s.key for s in specs}) == len(specs)
    assert specs[0] == EpisodeSpec("procedural:0", "Television", "full", 0, 0, 50.0)
    assert specs[1].method == "frontier" and specs[2].seed == 1
    assert specs == episode_specs(ents, ["full", "frontier"], starts=2, seeds=3, time_budget=50.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"methods": ["full", "magic"]}, "methods"),
        ({"starts": 0}, "starts"),
        ({"seeds": 1.5}, "seeds"),
        ({"time_budget": -1.0}, "time_budget"),
        ({"time_budget": math.inf}, "time_budget"),
    ],
)
def test_bad_sweeps_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        episode_specs([("procedural:0", ["Television"])], **kwargs)


def test_bad_entries_and_sources():
    with pytest.raises(ValueError, match="targets"):
        SuiteEntry("procedural:0", ())
    with pytest.raises(TypeError, match="suite entries"):
        episode_specs([42])
    with pytest.raises(ValueError, match="suite must hold"):
        episode_specs([])
    with pytest.raises(ValueError, match="no such file"):
        load_world("/nonexistent/house.json")
    with pytest.raises(ValueError, match="int seed"):
        load_world("procedural:abc")
    with pytest.raises(ValueError, match="suite must be one of"):
        suite("nope")


def test_starts_depend_on_the_world_target_and_index_only_and_do_not_see_the_target(world_file):
    from semsearch.sim.simulator import in_visibility_region

    w = load_world(world_file)
    a = start_pose(w, world_file, 3, "Television")
    assert np.array_equal(a, start_pose(load_world(world_file), world_file, 3, "Television"))
    assert not np.array_equal(a, start_pose(w, world_file, 4, "Television"))
    tv = w.objects_of_class("Television")[0]
    seen = 0
    for k in range(12):
        p = start_pose(w, world_file, k, "Television")
        rc = w.occupancy.world_to_cell(p[:2])[0]
        assert w.navigable_mask()[rc[0], rc[1]]
        assert not in_visibility_region(w, tv, p[None, :2])[0]
        seen += bool(in_visibility_region(w, tv, start_pose(w, world_file, k)[None, :2])[0])
    assert seen > 0  # without the target's rule, some starts do see the TV: the rule matters


def test_procedural_sources_place_every_target():
    w = load_world("procedural:3", ("Television", "Towel"))
    assert w.objects_of_class("Towel") and w.objects_of_class("Television")


def test_shipped_suites(tmp_path):
    smoke = suite("smoke")
    assert smoke and all(isinstance(e, SuiteEntry) for e in smoke)
    paper = suite("paper", procthor=tmp_path)  # an empty folder: the generated houses only
    assert [e.source for e in paper] == [f"procedural:{s}" for s in range(5)]
    assert all(e.targets == ("Television", "Towel") for e in paper)


def test_folder_suite_lists_world_files(tmp_path, world_file):
    (tmp_path / "a.json").write_text("{}")
    (tmp_path / "plans.jsonl").write_text('{"walls": []}\n\n{"walls": []}\n')
    (tmp_path / "notes.txt").write_text("x")
    ents = folder_suite(tmp_path, ["Television"])
    assert [e.source for e in ents] == [
        str(tmp_path / "a.json"),
        f"r2v:{tmp_path / 'plans.jsonl'}:0",
        f"r2v:{tmp_path / 'plans.jsonl'}:1",
    ]
    with pytest.raises(ValueError, match="is not a directory"):
        folder_suite(tmp_path / "a.json", ["Television"])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="holds no world"):
        folder_suite(empty, ["Television"])


def test_summary_against_hand_computed_means():
    def row(target, method, ok, p, spl, t, plan, wall):
        return {"target": target, "method": method, "success": ok, "path_length": p, "spl": spl,
                "sim_time": t, "planning_time": plan, "wall_time": wall}

    rows = [
        row("TV", "full", True, 4.0, 0.5, 40.0, 2.0, 10.0),
        row("TV", "full", False, 9.0, 0.0, 300.0, 6.0, 30.0),
        row("TV", "full", True, 6.0, 0.7, 60.0, 4.0, 20.0),
        row("TV", "frontier", False, 9.0, 0.0, 300.0, 1.0, 30.0),
    ]
    s = BenchmarkResults(rows=rows).summary()
    assert [(r["target"], r["method"]) for r in s] == [("TV", "full"), ("TV", "frontier")]
    full, front = s
    assert full["episodes"] == 3 and full["success"] == pytest.approx(2 / 3)
    assert full["path_length"] == pytest.approx(5.0)  # successful episodes only
    assert full["spl"] == pytest.approx(0.4)  # every episode
    assert full["time"] == pytest.approx(50.0) and full["planning_time"] == pytest.approx(3.0)
    assert full["planning_share"] == pytest.approx(12.0 / 60.0)
    assert math.isnan(front["path_length"]) and front["success"] == 0.0
    md = BenchmarkResults(rows=rows).to_markdown()
    assert "| TV | full | 3 | 67% | 5.00 | 0.40 | 50 | 3.0 | 20% |" in md
    assert "| TV | frontier | 1 | 0% | - |" in md
    csv_lines = BenchmarkResults(rows=rows).to_csv().splitlines()
    assert csv_lines[0].split(",") == list(bm.SUMMARY_COLUMNS)
    assert csv_lines[2].split(",")[4] == ""  # NaN path length


@pytest.fixture(scope="module")
def serial(world_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    res = run_benchmark([(world_file, ["Television"])], ["full", "frontier"], starts=2, seeds=1,
                        time_budget=60.0, out=out, workers=1, record_trace=False)
    return out, res


def test_a_sweep_writes_its_tables_and_rows(serial):
    out, res = serial
    assert len(res.rows) == 4
    assert {r["method"] for r in res.rows} == {"full", "frontier"}
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(line)["key"] for line in lines)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["seeds"] == [0] and cfg["starts"] == 2 and cfg["semsearch"]
    assert (out / "table.md").read_text() == res.to_markdown()
    assert (out / "table.csv").read_text() == res.to_csv()
    for r in res.rows:  # the rows are what run_episode says about that start
        want = start_pose(load_world(r["source"]), r["source"], r["start_index"], r["target"])
        assert r["start"] == want.tolist()
        assert 0.0 <= r["spl"] <= 1.0


def test_a_rerun_resumes_without_running_finished_episodes(serial, world_file, monkeypatch):
    out, res = serial

    def boom(*a, **k):
        raise AssertionError("a finished episode was run again")

    monkeypatch.setattr(bm, "run_spec", boom)
    again = run_benchmark([(world_file, ["Television"])], ["full", "frontier"], starts=2, seeds=1,
                          time_budget=60.0, out=out, workers=1, record_trace=False)
    assert again.rows == res.rows


def test_a_torn_line_is_run_again_and_a_changed_config_is_refused(serial, world_file, tmp_path, monkeypatch):
    out, res = serial
    part = tmp_path / "part"
    part.mkdir()
    (part / "config.json").write_text((out / "config.json").read_text())
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (part / "episodes.jsonl").write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])
    ran = []
    real = bm.run_spec

    def counting(spec, *args):
        ran.append(spec.key)
        return real(spec, *args)

    monkeypatch.setattr(bm, "run_spec", counting)
    again = run_benchmark([(world_file, ["Television"])], ["full", "frontier"], starts=2, seeds=1,
                          time_budget=60.0, out=part, workers=1, record_trace=False)
    assert len(ran) == 2
    assert [_episode_fields(r) for r in again.rows] == [_episode_fields(r) for r in res.rows]
    with pytest.raises(ValueError, match="different configuration"):
        run_benchmark([(world_file, ["Television"])], ["full"], starts=2, seeds=1, time_budget=60.0,
                      out=part, workers=1, record_trace=False)


def test_results_do_not_depend_on_the_executor(serial, world_file):
    """Episodes are deterministic given their spec: a process pool (spawned workers) and a
    thread pool give the rows of the serial run, whatever finishes first."""
    _, res = serial
    args = ([(world_file, ["Television"])], ["full", "frontier"])
    kw = {"starts": 2, "seeds": 1, "time_budget": 60.0, "record_trace": False}
    with ProcessPoolExecutor(2, mp_context=get_context("spawn"), initializer=bm._init_worker) as ex:
        procs = run_benchmark(*args, executor=ex, **kw)
    with ThreadPoolExecutor(2) as ex:
        threads = run_benchmark(*args, executor=ex, **kw)
    want = [_episode_fields(r) for r in res.rows]
    assert [_episode_fields(r) for r in procs.rows] == want
    assert [_episode_fields(r) for r in threads.rows] == want


def test_dask_distributed_executor(serial, world_file):
    distributed = pytest.importorskip("distributed")
    _, res = serial
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        got = run_benchmark([(world_file, ["Television"])], ["full", "frontier"], starts=2, seeds=1,
                            time_budget=60.0, executor=client.get_executor(), record_trace=False)
    assert [_episode_fields(r) for r in got.rows] == [_episode_fields(r) for r in res.rows]


def test_rows_carry_the_per_second_slam_trace(world_file):
    """record_trace: run_episode's EpisodeResult (and so every sweep row) holds the semantic
    SLAM metrics once per simulated second, against the world's true objects."""
    row = bm.run_spec(EpisodeSpec(world_file, "Television", "full", 0, 0, 30.0), record_trace=True)
    trace = row["trace"]
    times = np.array(trace["time"])
    assert len(times) >= 3 and np.allclose(np.diff(times[:-1]), 1.0)  # plus the last frame
    assert 0.0 < times[-1] - times[-2] <= 1.0 + 1e-9
    assert {len(v) for v in trace.values()} == {len(times)}
    assert trace["n_objects"][-1] == row["n_objects"]
    assert row["snapshots"] and row["snapshots"][-1]["time"] == pytest.approx(row["sim_time"], abs=0.2)
    json.dumps(bm._clean(row), allow_nan=False)
    plain = bm.run_spec(EpisodeSpec(world_file, "Television", "full", 0, 0, 30.0), record_trace=False)
    assert "trace" not in plain
    assert _episode_fields({k: v for k, v in row.items() if k not in ("trace", "snapshots")}) == \
        _episode_fields(plain)  # tracing only reads the episode


def test_the_paper_suites_procthor_targets_are_reachable_from_every_start(shared_data):
    """The criterion PAPER_PROCTHOR_HOUSES is chosen by: every episode of the suite can
    succeed (a finite shortest path l_i from each of its five starts)."""
    from semsearch.sim import Simulator

    folder = shared_data / "procthor" / "houses"
    entries = [e for e in suite("paper", procthor=folder) if not e.source.startswith("procedural:")]
    assert [Path(e.source).stem for e in entries] == list(bm.PAPER_PROCTHOR_HOUSES)
    for e in entries:
        world = load_world(e.source, e.targets)
        for target in e.targets:
            for k in range(5):
                start = start_pose(world, e.source, k, target)
                l_i = Simulator(world, start, 0, target=target).shortest_path_length(start)
                assert math.isfinite(l_i) and l_i > 0.0, (e.source, target, k, l_i)


def test_the_code_fingerprint_sees_code_and_data_not_documentation(tmp_path):
    (tmp_path / "eval").mkdir()
    mod = tmp_path / "agent.py"
    mod.write_text('"""Module doc."""\n\ndef f(x):\n    """Doc."""\n    return x + 1  # comment\n')
    (tmp_path / "prior.json").write_text('{"a": 1}')
    (tmp_path / "eval" / "plots.py").write_text("A = 1\n")
    base = bm._fingerprint(tmp_path)
    assert len(base) == 16 and base == bm._fingerprint(tmp_path)
    mod.write_text('"""Other doc."""\n\ndef f(x):\n    """More doc,\n    two lines."""\n    return x + 1\n')
    assert bm._fingerprint(tmp_path) == base  # docstrings and comments
    (tmp_path / "eval" / "plots.py").write_text("A = 2\n")
    assert bm._fingerprint(tmp_path) == base  # plots cannot change an episode
    mod.write_text('"""Other doc."""\n\ndef f(x):\n    return x + 2\n')
    changed = bm._fingerprint(tmp_path)
    assert changed != base
    (tmp_path / "prior.json").write_text('{"a": 2}')
    assert bm._fingerprint(tmp_path) != changed

    # The installed package's fingerprint depends on its content, not where it lies: a
    # copy elsewhere (another clone, CI) agrees, and a code edit in the copy is seen.
    package = Path(bm.__file__).resolve().parents[1]
    copy = tmp_path / "copy" / "semsearch"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    assert bm._fingerprint(copy) == bm.code_fingerprint()
    agent = copy / "agent.py"
    agent.write_text(agent.read_text() + "\nEXTRA = 1\n")
    assert bm._fingerprint(copy) != bm.code_fingerprint()


def test_a_sweep_run_by_other_code_is_refused(serial, world_file, tmp_path, monkeypatch):
    out, res = serial
    part = tmp_path / "other"
    part.mkdir()
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["code"] == bm.code_fingerprint()
    (part / "episodes.jsonl").write_text((out / "episodes.jsonl").read_text())
    kw = dict(starts=2, seeds=1, time_budget=60.0, out=part, workers=1, record_trace=False)
    entries, methods = [(world_file, ["Television"])], ["full", "frontier"]
    (part / "config.json").write_text(json.dumps({**cfg, "code": "0123456789abcdef"}))
    with pytest.raises(ValueError, match="run by other code"):
        run_benchmark(entries, methods, **kw)
    del cfg["code"]  # a folder from before fingerprints: resumed, with a warning
    (part / "config.json").write_text(json.dumps(cfg))
    monkeypatch.setattr(bm, "run_spec", lambda *a, **k: pytest.fail("a finished episode ran again"))
    with pytest.warns(UserWarning, match="no code fingerprint"):
        again = run_benchmark(entries, methods, **kw)
    assert [_episode_fields(r) for r in again.rows] == [_episode_fields(r) for r in res.rows]
    assert json.loads((part / "config.json").read_text())["code"] == bm.code_fingerprint()


def _compile_in_worker(x: int) -> tuple[int, int]:
    """Compile a function numba has never seen (no cache), as a worker does on a cold cache."""
    import numba

    return int(numba.njit(lambda v: v + 1)(x)), numba.get_num_threads()


def test_workers_compile_on_a_cold_cache():
    """A worker that has to compile a kernel (first run, empty numba cache) must not trip
    numba's "Cannot set NUMBA_NUM_THREADS ... once the threads have been launched": the
    initializer used to change the variable after numba had read it."""
    with bm.default_executor(2) as ex:
        got = list(ex.map(_compile_in_worker, [1, 2, 3]))
    assert got == [(2, 1), (3, 1), (4, 1)]


def test_a_weaker_detector_is_simulated_and_known_to_the_agent(world_file, monkeypatch):
    """run_episode(detector=...): the simulator's detector and the agent's detector model
    are the same Dirichlet (a calibrated detector), and the episode changes with it."""
    from semsearch.eval import episodes
    from semsearch.eval.episodes import run_episode
    from semsearch.mapping import DirichletDetectorModel
    from semsearch.sim import DetectorConfig, Simulator

    world = bm.load_world(world_file)
    start = bm.start_pose(world, world_file, 0, "Television")
    seen = {}

    class Recording(Simulator):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            seen["sim"] = self

    def grab(obs, cmd, agent, info):
        seen["agent"] = agent._objects

    monkeypatch.setattr(episodes, "Simulator", Recording)
    weak = run_episode(world, start, "Television", "full", 0, 60.0, detector=DetectorConfig(true_class_alpha=1.5),
                       on_step=grab)
    names = sorted({o.cls for o in world.objects} | {"Television"})
    want = DirichletDetectorModel.symmetric(len(names), 1.5).alphas
    np.testing.assert_array_equal(seen["sim"].detector.model.alphas, want)
    np.testing.assert_array_equal(seen["agent"].detector_model.alphas, want)
    sharp = run_episode(world, start, "Television", "full", 0, 60.0)
    assert (weak.sim_time, weak.path_length) != (sharp.sim_time, sharp.path_length)


def test_a_sweep_records_its_detector_and_refuses_another(serial, world_file, tmp_path):
    out, res = serial
    kw = dict(starts=2, seeds=1, time_budget=60.0, workers=1, record_trace=False)
    with pytest.raises(ValueError, match="different configuration .*detector_alpha"):
        run_benchmark([(world_file, ["Television"])], ["full", "frontier"], out=out, detector_alpha=1.5, **kw)
    weak = run_benchmark([(world_file, ["Television"])], ["full", "frontier"], out=tmp_path, detector_alpha=1.5,
                         **kw)
    assert json.loads((tmp_path / "config.json").read_text())["detector_alpha"] == 1.5
    assert [_episode_fields(r) for r in weak.rows] != [_episode_fields(r) for r in res.rows]
    with pytest.raises(ValueError, match="detector_alpha must be > 0"):
        run_benchmark([(world_file, ["Television"])], ["full"], detector_alpha=0.0, **kw)
