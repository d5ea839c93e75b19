"""The ProcTHOR houses shipped with the package: ``procthor:NAME`` sources, the paper suite
without a shared folder, ``semsearch worlds``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from semsearch.cli import main
from semsearch.eval import benchmark
from semsearch.sim import World
from semsearch.sim.houses import load_packaged_house, packaged_house_doc, packaged_houses


def test_all_24_houses_are_packaged_with_licence_and_notice():
    from importlib import resources

    names = packaged_houses()
    assert len(names) == 24 and len(set(names)) == 24
    assert sum(n.startswith("zg_") for n in names) == 21 and sum(n.startswith("mq_") for n in names) == 3
    assert set(benchmark.PAPER_PROCTHOR_HOUSES) <= set(names)
    data = resources.files("semsearch.sim").joinpath("data")
    assert "Apache License" in data.joinpath("LICENSE-procthor").read_text(encoding="utf-8")
    notice = data.joinpath("NOTICE").read_text(encoding="utf-8")
    assert "procthor/*.json.gz" in notice and "zhiyuan-gao/procthor" in notice and "michael-quinlan/procthor" in notice


def test_packaged_houses_equal_the_shared_files(shared_data):
    folder = shared_data / "procthor" / "houses"
    shared = sorted(p.stem for p in folder.glob("*.json"))
    assert sorted(packaged_houses()) == shared
    for name in shared:
        assert packaged_house_doc(name) == json.loads((folder / f"{name}.json").read_text(encoding="utf-8")), name


def test_procthor_source_gives_the_same_world_as_the_file(shared_data):
    path = shared_data / "procthor" / "houses" / "zg_houses20_2.json"
    packaged = benchmark.load_world("procthor:zg_houses20_2")
    from_file = benchmark.load_world(str(path))
    assert packaged.name == from_file.name == "zg_houses20_2"
    np.testing.assert_array_equal(packaged.occupancy.data, from_file.occupancy.data)
    np.testing.assert_array_equal(packaged.rooms, from_file.rooms)
    assert [(o.cls, o.id) for o in packaged.objects] == [(o.cls, o.id) for o in from_file.objects]


def test_load_packaged_house_without_shared_data():
    world = load_packaged_house("mq_hallway_2")
    assert isinstance(world, World) and world.name == "mq_hallway_2"
    doc = packaged_house_doc("mq_hallway_2")
    assert len({r for r in world.room_types}) == len(doc["rooms"])


def test_unknown_names_are_refused_with_the_list():
    with pytest.raises(ValueError, match="packaged ProcTHOR house, got 'zg_nope'.*zg_houses20_2"):
        packaged_house_doc("zg_nope")
    with pytest.raises(TypeError, match="name must be a str"):
        packaged_house_doc(3)
    with pytest.raises(ValueError, match="source 'procthor:zg_nope'"):
        benchmark.load_world("procthor:zg_nope")
    with pytest.raises(SystemExit, match="procthor:zg_nope"):
        main(["demo", "--world", "procthor:zg_nope"])


def test_paper_suite_falls_back_to_the_packaged_houses(monkeypatch, tmp_path):
    monkeypatch.setattr(benchmark, "_shared_procthor", lambda: None)
    entries = benchmark.suite("paper")
    houses = [e for e in entries if not e.source.startswith("procedural:")]
    assert [e.source for e in houses] == [f"procthor:{n}" for n in benchmark.PAPER_PROCTHOR_HOUSES]
    assert all(e.targets == ("Television", "Toilet") for e in houses)
    # A given folder still wins (its episode keys are the file paths, as before).
    folder = tmp_path / "houses"
    folder.mkdir()
    (folder / "zg_houses20_0.json").write_text("{}")
    given = benchmark.suite("paper", folder)
    assert [e.source for e in given if not e.source.startswith("procedural:")] == [str(folder / "zg_houses20_0.json")]


def test_paper_suite_keeps_shared_paths_when_the_folder_is_there(shared_data, monkeypatch):
    folder = shared_data / "procthor" / "houses"
    monkeypatch.setattr(benchmark, "_shared_procthor", lambda: folder)
    sources = [e.source for e in benchmark.suite("paper") if not e.source.startswith("procedural:")]
    assert sources == [str(folder / f"{n}.json") for n in benchmark.PAPER_PROCTHOR_HOUSES]


def test_cli_worlds_lists_every_packaged_house(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out
    for name in packaged_houses():
        assert f"procthor:{name} " in out
    assert "procedural" in out
    line = next(ln for ln in out.splitlines() if "procthor:mq_hallway_2 " in ln)
    assert " 1 room " in line and f"{len(packaged_house_doc('mq_hallway_2')['objects'])} objects" in line


def test_cli_demo_on_a_packaged_house(tmp_path):
    assert main(["demo", "--world", "procthor:mq_hallway_2", "--target", "Television", "--seed", "1",
                 "--out", str(tmp_path), "--time-budget", "3", "--frame-every", "100"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["world"] == "mq_hallway_2" and summary["sim_time"] <= 3.0 + 1e-9
