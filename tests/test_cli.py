"""`semsearch demo`: the main job runs end to end and writes what it promises."""

from __future__ import annotations

import json

import pytest

from semsearch.cli import main


def test_demo_writes_summary_and_gif(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    code = main(["demo", "--seed", "0", "--out", str(tmp_path), "--time-budget", "200", "--frame-every", "10"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in ("success", "path_length", "spl", "sim_time", "planning_time", "n_objects", "world", "target"):
        assert key in summary
    assert summary["target"] == "Television" and summary["world"] == "generated_house"
    assert 0.0 <= summary["spl"] <= 1.0 and summary["sim_time"] <= 200.0 + 1e-9
    from PIL import Image

    with Image.open(tmp_path / "episode.gif") as im:
        assert im.format == "GIF" and im.n_frames >= 2
    out = capsys.readouterr().out
    assert "success" in out and "summary.json" in out


def test_demo_rejects_a_missing_world(tmp_path):
    with pytest.raises(SystemExit, match="no such file"):
        main(["demo", "--world", str(tmp_path / "nope.json"), "--out", str(tmp_path)])


def test_demo_on_a_procthor_house(shared_data, tmp_path):
    house = shared_data / "procthor" / "houses" / "zg_houses20_2.json"
    code = main(["demo", "--world", str(house), "--seed", "1", "--out", str(tmp_path), "--time-budget", "100"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["sim_time"] <= 100.0 + 1e-9


def test_bench_names_a_bad_detector_alpha(tmp_path):
    with pytest.raises(SystemExit, match=r"detector_alpha must be > 0, got -1\.0"):
        main(["bench", "--suite", "smoke", "--detector-alpha", "-1", "--out", str(tmp_path)])
    assert not (tmp_path / "episodes.jsonl").exists()
