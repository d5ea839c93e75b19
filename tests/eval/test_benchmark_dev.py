"""Issue 14: the ``dev`` suite, clean-start sweeps, old result folders and replays."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from PIL import Image

from semsearch.eval import benchmark as bm
from semsearch.eval.benchmark import SuiteEntry, run_benchmark, suite
from semsearch.eval.replay import replay_episode, replay_slug
from semsearch.sim import save_scenario
from tests.sim._worlds import two_room_world


def _ipa_pair(folder, name):
    occ = np.full((80, 120), 255, np.uint8)
    occ[:2, :] = occ[-2:, :] = 0
    occ[:, :2] = occ[:, -2:] = 0
    occ[:, 59:61] = 0
    gt = occ.copy()
    occ[30:48, 59:61] = 255  # a door
    Image.fromarray(np.flipud(occ)).save(folder / f"{name}_furnitures.png")
    Image.fromarray(np.flipud(gt)).convert("RGB").save(folder / f"{name}_gt_segmentation.png")


@pytest.fixture()
def data(tmp_path, shared_data):
    """A small copy of the shared data's layout: 2 ProcTHOR houses, 3 R2V plans, 1 ipa pair."""
    root = tmp_path / "data"
    houses = root / "procthor" / "houses"
    houses.mkdir(parents=True)
    for name in ("zg_houses20_0", "mq_hallway_0"):
        shutil.copy(shared_data / "procthor" / "houses" / f"{name}.json", houses)
    (root / "r2v").mkdir()
    lines = (shared_data / "r2v" / "r2v_floorplans.jsonl").read_text().splitlines()[:3]
    (root / "r2v" / "r2v_floorplans.jsonl").write_text("\n".join(lines) + "\n")
    (root / "ipa_room_maps").mkdir()
    _ipa_pair(root / "ipa_room_maps", "office_a")
    return root, [json.loads(line) for line in lines]


def test_the_dev_suite_covers_every_family_with_clean_starts(data, tmp_path, monkeypatch):
    root, plans = data
    monkeypatch.setenv("SEMSEARCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("SEMSEARCH_DATA", str(root))
    ents = suite("dev", procthor=root / "procthor" / "houses")
    fams = [bm.world_family(e.source) for e in ents]
    assert fams.count("procthor_zg") == 1 and fams.count("procthor_mq") == 1
    assert fams.count("r2v") == 3 and fams.count("generated") == len(bm.DEV_GENERATED_SEEDS)
    assert fams.count("ipa") == 1
    assert all(e.start_rule == "clean" for e in ents)
    for e, plan in zip([e for e in ents if e.source.startswith("r2v:")], plans):
        has_tub = any(o["class"] == "bathtub" for o in plan["objects"])
        assert e.targets == (("Toilet", "Bathtub") if has_tub else ("Toilet",))
    (ipa,) = [e for e in ents if bm.world_family(e.source) == "ipa"]
    assert ipa.targets == ("Toilet", "Fridge") and str(tmp_path / "cache") in ipa.source
    w = bm.load_world(ipa.source)
    assert w.objects_of_class("Toilet") and w.objects_of_class("Fridge")  # ensured

    # A second build reads the cache instead of building again.
    def boom(*a, **k):
        raise AssertionError("the cached ipa world was built again")

    monkeypatch.setattr("semsearch.sim.ipa.room_map_world", boom)
    assert [e.source for e in suite("dev", procthor=root / "procthor" / "houses")] == [e.source for e in ents]
    # The paper suite keeps its episodes' rule.
    assert all(e.start_rule == "paper" for e in suite("paper", procthor=root / "procthor" / "houses"))


def test_a_clean_sweep_records_its_rule_and_old_rows_still_summarise(tmp_path):
    world = tmp_path / "two.json"
    save_scenario(two_room_world(), world)
    out = tmp_path / "sweep"
    res = run_benchmark([SuiteEntry(str(world), ("Toilet",), "clean")], ["frontier"], starts=1, seeds=1,
                        time_budget=8.0, out=out, workers=1, record_trace=False)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["suite"] == [{"source": str(world), "targets": ["Toilet"], "start_rule": "clean"}]
    (row,) = res.rows
    assert row["start_rule"] == "clean" and row["family"] == "other" and row["category"] == "reachable"
    want = bm.start_pose(bm.load_world(str(world)), str(world), 0, "Toilet", rule="clean")
    assert row["start"] == want.tolist()
    assert row["failure"] in ("success", "timeout_exploring", "stuck") and row["path_overlap"] is not None
    # A row of a folder from before issue 14 has none of the new fields: the tables still work.
    old = {k: v for k, v in row.items()
           if k not in ("start_rule", "family", "category", "failure", "stuck_intervals", "path_overlap")}
    md = bm.BenchmarkResults(rows=[old]).to_markdown()
    assert "| other | Toilet | frontier | 1 | 1 | 0 |" in md
    assert bm.BenchmarkResults(rows=[old]).family_summary()[0]["stuck_episodes"] != 0.0  # NaN: unknown


def test_a_replay_is_the_logged_episode_and_writes_a_gif(tmp_path, capsys):
    from semsearch.cli import main

    world = tmp_path / "two.json"
    save_scenario(two_room_world(), world)
    out = tmp_path / "sweep"
    res = run_benchmark([SuiteEntry(str(world), ("Television",), "clean")], ["full"], starts=1, seeds=1,
                        time_budget=8.0, out=out, workers=1, record_trace=False)
    key = res.rows[0]["key"]
    summary = replay_episode(out, key, tmp_path / "replay", frame_every=3.0)
    assert summary["logged_matches"], summary["differing_fields"]
    assert summary["path_length"] == res.rows[0]["path_length"] and summary["frames"] > 0
    assert (tmp_path / "replay" / "episode.gif").stat().st_size > 0
    assert json.loads((tmp_path / "replay" / "summary.json").read_text())["key"] == key
    # A tampered log is caught, through the command line (exit status 1).
    lines = (out / "episodes.jsonl").read_text().splitlines()
    row = json.loads(lines[0])
    row["path_length"] += 1.0
    (out / "episodes.jsonl").write_text(json.dumps(row) + "\n")
    assert main(["bench", "--replay", key, "--out", str(out)]) == 1
    assert "differs from the logged episode in path_length" in capsys.readouterr().out
    assert (out / "replays" / replay_slug(key) / "episode.gif").is_file()
    with pytest.raises(SystemExit, match="is not an episode of sweep"):
        main(["bench", "--replay", "nope|x|full|0|0", "--out", str(out)])
