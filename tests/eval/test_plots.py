"""The paper's semantic SLAM figures (PNG files) and table (Markdown)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from semsearch.eval.metrics import SLAM_FIELDS
from semsearch.eval.plots import (
    TABLE_ROWS,
    plot_bells,
    plot_covariance_optimality,
    plot_cross_entropy,
    plot_entropy,
    plot_object_count,
    plot_position_error,
    plot_room_posteriors,
    slam_table,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def make_trace(n=20, seed=0, period=1.0):
    rng = np.random.default_rng(seed)
    t = [k * period for k in range(n)]
    trace = {"time": t}
    for f in SLAM_FIELDS:
        if f.startswith("n_"):
            trace[f] = [int(v) for v in np.minimum(np.arange(n) // 3, 6)]
        else:
            vals = list(rng.uniform(0.01, 1.0, n))
            vals[0] = math.nan  # no objects yet
            trace[f] = vals
    return trace


def make_snapshot(t, sd):
    objects = [
        {"id": k, "mean": [float(x), float(y)], "cov": [[sd**2, 0.0], [0.0, (1.5 * sd) ** 2]],
         "class_probs": [0.5, 0.5], "room_id": 1 + k % 2}
        for k, (x, y) in enumerate([(0.0, 0.0), (2.0, 1.0), (4.0, -1.0)])
    ]
    posts = {"1": {"Bedroom": 0.6, "Kitchen": 0.4}, "2": {"Bedroom": 0.1, "Kitchen": 0.9}}
    return {"time": t, "objects": objects, "room_posteriors": posts}


def assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000
    assert data[:8] == PNG_MAGIC
    # atomic write: no temporary file left behind
    assert [p.name for p in path.parent.iterdir() if p.name.endswith(".tmp")] == []


@pytest.mark.parametrize(
    ("fn", "n_axes"),
    [
        (plot_position_error, 3),
        (plot_object_count, 1),
        (plot_cross_entropy, 1),
        (plot_entropy, 1),
        (plot_covariance_optimality, 3),
    ],
)
def test_time_plots_write_png(tmp_path, fn, n_axes):
    pytest.importorskip("matplotlib")
    traces = [make_trace(seed=s) for s in range(3)]
    path = tmp_path / f"{fn.__name__}.png"
    fig = fn(traces, path)
    assert_png(path)
    assert len(fig.axes) == n_axes
    assert all(len(ax.lines) == 3 for ax in fig.axes)  # one curve per run


def test_time_plots_accept_json_traces(tmp_path):
    pytest.importorskip("matplotlib")
    trace = make_trace()
    as_json = json.loads(json.dumps({k: [None if isinstance(v, float) and math.isnan(v) else v
                                         for v in vals] for k, vals in trace.items()}))
    fig = plot_position_error([as_json], tmp_path / "p.png")
    assert_png(tmp_path / "p.png")
    y = fig.axes[0].lines[0].get_ydata()
    assert math.isnan(y[0]) and np.allclose(y[1:], trace["pos_err_median"][1:])


def test_plot_overwrites_existing_file(tmp_path):
    pytest.importorskip("matplotlib")
    path = tmp_path / "count.png"
    path.write_bytes(b"old")
    plot_object_count([make_trace()], path)
    assert_png(path)


@pytest.mark.parametrize("kind", ["image", "surface"])
def test_plot_bells(tmp_path, kind):
    pytest.importorskip("matplotlib")
    snaps = [make_snapshot(8.0, 0.3), make_snapshot(70.0, 0.1)]
    path = tmp_path / f"bells_{kind}.png"
    fig = plot_bells(snaps, path, kind=kind, resolution=60)
    assert_png(path)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["t = 8 s (3 objects)", "t = 70 s (3 objects)"]


def test_plot_bells_image_is_the_density_sum(tmp_path):
    pytest.importorskip("matplotlib")
    snap = {"time": 1.0, "objects": [{"id": 0, "mean": [0.0, 0.0], "cov": [[0.04, 0.0], [0.0, 0.04]]}]}
    fig = plot_bells([snap], tmp_path / "b.png", resolution=201)
    z = fig.axes[0].images[0].get_array()
    # the peak of N(0, 0.04 I) is 1 / (2 pi 0.04); the symmetric grid has a node at the mean
    assert float(np.max(z)) == pytest.approx(1.0 / (2 * math.pi * 0.04), rel=1e-6)


def test_plot_bells_of_an_empty_map(tmp_path):
    pytest.importorskip("matplotlib")
    plot_bells([{"time": 0.0, "objects": []}], tmp_path / "e.png")
    assert_png(tmp_path / "e.png")


def test_plot_room_posteriors(tmp_path):
    pytest.importorskip("matplotlib")
    start = make_snapshot(8.0, 0.3)
    end = make_snapshot(70.0, 0.1)
    end["room_posteriors"]["3"] = {"Bathroom": 1.0}
    path = tmp_path / "rooms.png"
    fig = plot_room_posteriors(start, end, path)
    assert_png(path)
    heights_end = sorted(round(p.get_height(), 6) for p in fig.axes[1].patches if not math.isnan(p.get_height()))
    assert heights_end == sorted([0.6, 0.4, 0.1, 0.9, 1.0])


def final_row(value, **over):
    row = {f: (2 if f.startswith("n_") else value) for f in SLAM_FIELDS}
    row.update(over)
    return row


def test_slam_table_layout_and_averages():
    rows = [final_row(0.1), final_row(0.3, entropy=None), final_row(0.5, d_opt=math.nan)]
    text = slam_table(rows)
    lines = text.splitlines()
    assert lines[0] == "| Metrics | T1 | T2 | T3 | Average |"
    assert lines[1].count("|") == 6
    body = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    assert [b[0] for b in body] == [
        "MEDIAN(m)", "MEAN(m)", "RMSE(m)", "Cross Entropy", "Entropy", "A-OPT", "D-OPT", "E-OPT",
    ]
    assert [b[0] for b in body] == [label for label, _ in TABLE_ROWS]
    by_label = {b[0]: b[1:] for b in body}
    assert by_label["MEAN(m)"] == ["0.1", "0.3", "0.5", "0.3"]
    assert by_label["Entropy"] == ["0.1", "n/a", "0.5", "0.3"]  # mean of 0.1 and 0.5
    assert by_label["D-OPT"] == ["0.1", "0.3", "n/a", "0.2"]


def test_slam_table_labels_and_all_missing():
    rows = [final_row(None), final_row(None)]
    text = slam_table(rows, labels=["run a", "run b"])
    assert text.splitlines()[0] == "| Metrics | run a | run b | Average |"
    assert "| MEDIAN(m) | n/a | n/a | n/a |" in text


def test_slam_table_small_values_keep_their_digits():
    text = slam_table([final_row(6.95e-06)])
    assert "| D-OPT | 6.95e-06 | 6.95e-06 |" in text


@pytest.mark.parametrize(
    ("args", "exc", "word"),
    [
        (([],), ValueError, "final_rows"),
        (({"a": 1},), TypeError, "final_rows"),
        (([{"pos_err_median": 1.0}],), ValueError, "pos_err_mean"),
        (([final_row(0.1, entropy="x")],), TypeError, "entropy"),
        (([final_row(0.1)], ["a", "b"]), ValueError, "labels"),
        (([7],), TypeError, r"final_rows\[0\]"),
    ],
)
def test_slam_table_bad_inputs(args, exc, word):
    with pytest.raises(exc, match=word):
        slam_table(*args)


@pytest.mark.parametrize(
    ("traces", "exc", "word"),
    [
        ([], ValueError, "traces"),
        (make_trace(), TypeError, "traces"),
        ([{"time": [0.0, 1.0]}], ValueError, "pos_err_median"),
        ([make_trace() | {"pos_err_mean": [1.0]}], ValueError, "pos_err_mean"),
        ([make_trace() | {"time": ["a"] * 20}], TypeError, "time"),
        (["trace"], TypeError, r"traces\[0\]"),
    ],
)
def test_time_plot_bad_inputs(tmp_path, traces, exc, word):
    pytest.importorskip("matplotlib")
    with pytest.raises(exc, match=word):
        plot_position_error(traces, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_plot_bad_path(tmp_path):
    pytest.importorskip("matplotlib")
    with pytest.raises(ValueError, match="folder"):
        plot_entropy([make_trace()], tmp_path / "missing" / "x.png")
    with pytest.raises(TypeError, match="path"):
        plot_entropy([make_trace()], 3)


@pytest.mark.parametrize(
    ("snaps", "kw", "exc", "word"),
    [
        ([], {}, ValueError, "snapshots"),
        ([{"objects": []}], {}, ValueError, "time"),
        ([{"time": 1.0, "objects": [{"mean": [0.0], "cov": [[1.0]]}]}], {}, ValueError, "objects"),
        ([{"time": 1.0, "objects": [{"mean": [0, 0], "cov": [[0, 0], [0, 0]]}]}], {}, ValueError, "cov"),
        ([{"time": 1.0, "objects": []}], {"kind": "3d"}, ValueError, "kind"),
        ([{"time": 1.0, "objects": []}], {"resolution": 2}, ValueError, "resolution"),
    ],
)
def test_plot_bells_bad_inputs(tmp_path, snaps, kw, exc, word):
    pytest.importorskip("matplotlib")
    with pytest.raises(exc, match=word):
        plot_bells(snaps, tmp_path / "b.png", **kw)


def test_plot_room_posteriors_bad_inputs(tmp_path):
    pytest.importorskip("matplotlib")
    good = make_snapshot(1.0, 0.1)
    with pytest.raises(ValueError, match="snapshot_start"):
        plot_room_posteriors({"time": 1.0}, good, tmp_path / "r.png")
    with pytest.raises(TypeError, match="snapshot_end"):
        plot_room_posteriors(good, {"time": 2.0, "room_posteriors": {"1": {"Bedroom": "high"}}},
                             tmp_path / "r.png")
