"""Semantic SLAM metrics: matching against brute force, metrics against closed forms, the tracer."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from semsearch.eval.metrics import (
    PROBABILITY_FLOOR,
    SLAM_FIELDS,
    SlamMetrics,
    SlamTracer,
    match_objects,
    slam_metrics,
)
from semsearch.mapping import MapObject
from semsearch.sim import WorldObject
from tests.sim._worlds import two_room_world

CLASSES = ("Bed", "Sofa", "Television")


def obj(k, mean, cov=None, probs=None, room_id=0):
    cov = np.eye(2) * 0.01 if cov is None else cov
    probs = np.full(len(CLASSES), 1.0 / len(CLASSES)) if probs is None else probs
    return MapObject(id=k, mean=mean, cov=cov, class_probs=probs, room_id=room_id)


def truth(k, cls, xy):
    return WorldObject(id=k, cls=cls, xy=xy)


# --------------------------------------------------------------------------- match_objects


def brute_force(est, true, gate):
    """(most pairs within the gate, least total distance) over every injection."""
    n, m = len(est), len(true)
    best = (0, 0.0)
    if n == 0 or m == 0:
        return best
    d = np.hypot(*(est[:, None, :] - true[None, :, :]).transpose(2, 0, 1))
    small, large = (n, m) if n <= m else (m, n)
    for perm in itertools.permutations(range(large), small):
        pairs = [(i, perm[i]) for i in range(small)] if n <= m else [(perm[j], j) for j in range(small)]
        ok = [d[i, j] for i, j in pairs if d[i, j] <= gate]
        cand = (len(ok), float(sum(ok)))
        if cand[0] > best[0] or (cand[0] == best[0] and cand[1] < best[1]):
            best = cand
    return best


points = st.integers(0, 5).flatmap(
    lambda n: hnp.arrays(np.float64, (n, 2), elements=st.floats(-3.0, 3.0, allow_nan=False))
)


@given(points, points, st.sampled_from([0.5, 1.0, 2.0, math.inf]))
def test_match_objects_is_the_brute_force_optimum(est, true, gate):
    pairs = match_objects(est, true, max_distance=gate)
    # one-to-one, sorted, within the gate
    assert len({i for i, _ in pairs}) == len(pairs) == len({j for _, j in pairs})
    assert pairs == sorted(pairs)
    d = [math.hypot(*(est[i] - true[j])) for i, j in pairs]
    assert all(x <= gate for x in d)
    count, total = brute_force(est, true, gate)
    assert len(pairs) == count
    assert sum(d) == pytest.approx(total, abs=1e-9)


def test_match_objects_gate_drops_far_pairs():
    est = [[0.0, 0.0], [10.0, 0.0]]
    true = [[0.5, 0.0], [10.0, 1.5]]
    assert match_objects(est, true, max_distance=1.0) == [(0, 0)]
    assert match_objects(est, true, max_distance=2.0) == [(0, 0), (1, 1)]
    assert match_objects(est, true, max_distance=math.inf) == [(0, 0), (1, 1)]
    assert match_objects(np.zeros((0, 2)), true) == []
    assert match_objects(est, np.zeros((0, 2))) == []


def test_match_objects_prefers_more_matches_over_a_shorter_one():
    # The closest pair (est 0, true 1) would leave est 1 unmatched inside a 1 m gate.
    est = [[0.0, 0.0], [1.6, 0.0]]
    true = [[-0.9, 0.0], [0.7, 0.0]]
    assert match_objects(est, true, max_distance=1.0) == [(0, 0), (1, 1)]


@pytest.mark.parametrize(
    ("kwargs", "exc", "word"),
    [
        ({"est_xy": [[0.0, 0.0, 0.0]], "true_xy": [[0.0, 0.0]]}, ValueError, "est_xy"),
        ({"est_xy": [[0.0, 0.0]], "true_xy": [0.0, 0.0]}, ValueError, "true_xy"),
        ({"est_xy": [[np.nan, 0.0]], "true_xy": [[0.0, 0.0]]}, ValueError, "est_xy"),
        ({"est_xy": "ab", "true_xy": [[0.0, 0.0]]}, TypeError, "est_xy"),
        ({"est_xy": [[0.0, 0.0]], "true_xy": [[0.0, 0.0]], "max_distance": 0.0}, ValueError, "max_distance"),
        ({"est_xy": [[0.0, 0.0]], "true_xy": [[0.0, 0.0]], "max_distance": "1"}, TypeError, "max_distance"),
    ],
)
def test_match_objects_bad_inputs(kwargs, exc, word):
    with pytest.raises(exc, match=word):
        match_objects(**kwargs)


# --------------------------------------------------------------------------- slam_metrics


def test_position_errors_known_answer():
    objects = [obj(0, [1.3, 0.0]), obj(1, [5.0, 2.4])]
    true = [truth(1, "Sofa", (1.0, 0.0)), truth(2, "Bed", (5.0, 2.0)), truth(3, "Bed", (20.0, 20.0))]
    m = slam_metrics(objects, CLASSES, true)
    assert (m.n_objects, m.n_matched) == (2, 2)
    assert m.pos_err_median == pytest.approx(0.35)
    assert m.pos_err_mean == pytest.approx(0.35)
    assert m.pos_err_rmse == pytest.approx(math.sqrt(0.125))


def test_median_of_three_and_unmatched_estimates():
    objects = [obj(0, [0.1, 0.0]), obj(1, [3.0, 0.5]), obj(2, [6.0, 0.0]), obj(3, [50.0, 50.0])]
    true = [truth(1, "Sofa", (0.0, 0.0)), truth(2, "Bed", (3.0, 0.0)), truth(3, "Bed", (6.0, 0.9))]
    m = slam_metrics(objects, CLASSES, true)
    assert (m.n_objects, m.n_matched) == (4, 3)
    assert m.pos_err_median == pytest.approx(0.5)
    assert m.pos_err_mean == pytest.approx(0.5)
    assert m.pos_err_rmse == pytest.approx(math.sqrt((0.01 + 0.25 + 0.81) / 3))


def test_covariance_criteria_of_diagonal_covariances():
    objects = [obj(0, [0.0, 0.0], np.diag([0.01, 0.04])), obj(1, [4.0, 0.0], np.diag([0.09, 0.01]))]
    m = slam_metrics(objects, CLASSES, [])
    assert m.a_opt == pytest.approx((0.05 + 0.10) / 2)
    assert m.d_opt == pytest.approx((0.0004 + 0.0009) / 2)
    assert m.e_opt == pytest.approx((0.04 + 0.09) / 2)
    assert m.n_matched == 0 and math.isnan(m.pos_err_mean) and math.isnan(m.cross_entropy)


def test_rotated_covariance_criteria_are_of_its_eigenvalues():
    c, s = math.cos(0.7), math.sin(0.7)
    rot = np.array([[c, -s], [s, c]])
    cov = rot @ np.diag([0.02, 0.005]) @ rot.T
    m = slam_metrics([obj(0, [0.0, 0.0], cov)], CLASSES, [])
    assert (m.a_opt, m.d_opt, m.e_opt) == pytest.approx((0.025, 1e-4, 0.02))


def test_one_hot_belief_of_the_true_class_has_zero_entropies():
    o = obj(0, [0.0, 0.0], probs=[0.0, 1.0, 0.0])
    m = slam_metrics([o], CLASSES, [truth(1, "Sofa", (0.0, 0.0))])
    assert m.entropy == 0.0
    assert m.cross_entropy == 0.0


def test_uniform_belief_gives_log_c():
    o = obj(0, [0.0, 0.0])
    m = slam_metrics([o], CLASSES, [truth(1, "Bed", (0.2, 0.0))])
    assert m.entropy == pytest.approx(math.log(3))
    assert m.cross_entropy == pytest.approx(math.log(3))


def test_cross_entropy_known_answer_and_floor():
    objects = [obj(0, [0.0, 0.0], probs=[0.25, 0.75, 0.0]), obj(1, [5.0, 0.0], probs=[0.5, 0.5, 0.0])]
    true = [truth(1, "Sofa", (0.0, 0.1)), truth(2, "Television", (5.0, 0.1))]
    m = slam_metrics(objects, CLASSES, true)
    assert m.cross_entropy == pytest.approx((-math.log(0.75) - math.log(PROBABILITY_FLOOR)) / 2)
    expected_h = (-(0.25 * math.log(0.25) + 0.75 * math.log(0.75)) + math.log(2)) / 2
    assert m.entropy == pytest.approx(expected_h)
    # a true class outside the vocabulary counts as the floor
    m2 = slam_metrics(objects[:1], CLASSES, [truth(1, "Toilet", (0.0, 0.0))])
    assert m2.cross_entropy == pytest.approx(-math.log(PROBABILITY_FLOOR))


def test_matching_is_class_agnostic():
    # The nearer true object has another class: it is still the match.
    o = obj(0, [0.0, 0.0], probs=[1.0, 0.0, 0.0])
    true = [truth(1, "Sofa", (0.1, 0.0)), truth(2, "Bed", (0.5, 0.0))]
    m = slam_metrics([o], CLASSES, true)
    assert m.pos_err_mean == pytest.approx(0.1)
    assert m.cross_entropy == pytest.approx(-math.log(PROBABILITY_FLOOR))


def test_empty_map():
    m = slam_metrics([], (), [truth(1, "Sofa", (0.0, 0.0))])
    assert (m.n_objects, m.n_matched) == (0, 0)
    d = m.to_dict()
    assert set(d) == set(SLAM_FIELDS)
    assert all(d[f] is None for f in SLAM_FIELDS if not f.startswith("n_"))
    json.dumps(d, allow_nan=False)


def test_to_dict_is_json_friendly():
    m = slam_metrics([obj(0, [0.0, 0.0])], CLASSES, [truth(1, "Bed", (0.3, 0.0))])
    d = m.to_dict()
    assert list(d) == list(SLAM_FIELDS)
    assert isinstance(d["n_objects"], int) and isinstance(d["entropy"], float)
    assert SlamMetrics(**d) == m
    json.dumps(d, allow_nan=False)


@st.composite
def random_objects(draw):
    n = draw(st.integers(1, 5))
    c = len(CLASSES)
    out = []
    for k in range(n):
        w = draw(hnp.arrays(np.float64, c, elements=st.floats(0.0, 1.0)))
        if w.sum() <= 1e-6:
            w = np.ones(c)
        a = draw(hnp.arrays(np.float64, (2, 2), elements=st.floats(-1.0, 1.0)))
        cov = a @ a.T + np.eye(2) * draw(st.floats(1e-4, 1.0))
        mean = draw(hnp.arrays(np.float64, 2, elements=st.floats(-5.0, 5.0)))
        out.append(obj(k, mean, cov, w / w.sum()))
    return out


@given(random_objects(), st.lists(st.tuples(st.sampled_from((*CLASSES, "Toilet")),
                                            st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)), max_size=5))
def test_metric_bounds(objects, true_spec):
    true = [truth(k + 1, cls, (x, y)) for k, (cls, x, y) in enumerate(true_spec)]
    m = slam_metrics(objects, CLASSES, true, max_distance=3.0)
    assert -1e-12 <= m.entropy <= math.log(len(CLASSES)) + 1e-12
    assert m.n_objects == len(objects) and 0 <= m.n_matched <= min(len(objects), len(true))
    if m.n_matched:
        assert m.cross_entropy >= 0.0
        assert 0.0 <= m.pos_err_mean <= m.pos_err_rmse + 1e-12
        assert m.pos_err_rmse <= 3.0 + 1e-9
    else:
        assert math.isnan(m.cross_entropy)
    tol = 1e-12
    assert m.a_opt + tol >= m.e_opt >= m.a_opt / 2 - tol
    # AM-GM, det <= (trace / 2)^2, holds per object, so for the means only as
    # mean(det) <= mean((trace / 2)^2) (Jensen: (mean trace / 2)^2 can be smaller).
    traces = np.array([np.trace(o.cov) for o in objects])
    assert m.d_opt <= np.mean((traces / 2) ** 2) + tol
    one = slam_metrics(objects[:1], CLASSES, [])
    assert one.d_opt <= (one.a_opt / 2) ** 2 + tol
    assert one.a_opt + tol >= one.e_opt >= one.a_opt / 2 - tol


@pytest.mark.parametrize(
    ("args", "exc", "word"),
    [
        (("not objects", CLASSES, []), TypeError, "objects"),
        (([object()], CLASSES, []), TypeError, r"objects\[0\]"),
        (([obj(0, [0.0, 0.0])], ("Bed", "Sofa"), []), ValueError, "class_probs"),
        (([obj(0, [0.0, 0.0])], "BedSofaTV", []), TypeError, "classes"),
        (([obj(0, [0.0, 0.0])], ("Bed", "Bed", "Sofa"), []), ValueError, "classes"),
        (([obj(0, [0.0, 0.0])], (), []), ValueError, "classes"),
        (([obj(0, [0.0, 0.0])], CLASSES, [(1.0, 2.0)]), TypeError, r"truth\[0\]"),
    ],
)
def test_slam_metrics_bad_inputs(args, exc, word):
    with pytest.raises(exc, match=word):
        slam_metrics(*args)


def test_slam_metrics_bad_gate():
    with pytest.raises(ValueError, match="max_distance"):
        slam_metrics([], (), [], max_distance=-1.0)


# --------------------------------------------------------------------------- tracer


@pytest.fixture(scope="module")
def traced():
    from semsearch.eval import run_episode

    world = two_room_world()
    tracer = SlamTracer(world, period=2.0, snapshot_times=(8.0, 30.0))
    # Start in the living room facing away from the door: the target is in the bedroom.
    result = run_episode(world, (0.4, 2.5, 0.0), "Television", "full", 0, time_budget=60.0, on_step=tracer)
    return world, tracer, result


def test_tracer_samples_every_period(traced):
    _, tracer, result = traced
    t = np.array(tracer.trace["time"])
    assert len(t) >= 3
    assert t[0] == pytest.approx(0.0, abs=1e-6)
    gaps = np.diff(t)
    assert np.allclose(gaps[:-1], 2.0, atol=1e-6)
    assert 0.0 < gaps[-1] <= 2.0 + 1e-6
    assert t[-1] <= result.sim_time + 1e-6
    assert set(tracer.trace) == {"time", *SLAM_FIELDS}
    assert all(len(v) == len(t) for v in tracer.trace.values())


def test_tracer_values(traced):
    _, tracer, result = traced
    tr = tracer.trace
    assert tr["n_objects"][-1] == result.n_objects
    assert tr["n_objects"][-1] >= 1
    for k, n in enumerate(tr["n_objects"]):
        if n > 0:
            for f in ("entropy", "a_opt", "d_opt", "e_opt"):
                assert math.isfinite(tr[f][k]), (f, k)
        if tr["n_matched"][k] > 0:
            for f in ("pos_err_median", "pos_err_mean", "pos_err_rmse", "cross_entropy"):
                assert math.isfinite(tr[f][k]), (f, k)
    assert any(m > 0 for m in tr["n_matched"])


def test_tracer_snapshots(traced):
    _, tracer, result = traced
    snaps = tracer.snapshots
    times = [s["time"] for s in snaps]
    assert times == sorted(times) and len(set(times)) == len(times)
    # one at the first step at or after each snapshot time reached, and one at the end
    reached = [s for s in tracer.snapshot_times if s <= result.sim_time]
    for s in reached:
        assert any(s - 1e-6 <= t < s + 0.5 for t in times), (s, times)
    assert len(snaps) in (len(reached), len(reached) + 1)
    assert times[-1] == tracer.trace["time"][-1]
    text = json.dumps(snaps, allow_nan=False)
    assert json.loads(text) == snaps
    last = snaps[-1]
    assert len(last["objects"]) == tracer.trace["n_objects"][-1]
    for o in last["objects"]:
        assert set(o) >= {"id", "mean", "cov", "class_probs"}
        assert len(o["mean"]) == 2 and np.array(o["cov"]).shape == (2, 2)
        assert sum(o["class_probs"]) == pytest.approx(1.0)
    rooms = {o["room_id"] for o in last["objects"]} - {0}
    assert set(last["room_posteriors"]) == {str(r) for r in rooms}
    for room, post in last["room_posteriors"].items():
        assert room != "0" and int(room) > 0
        assert sum(post.values()) == pytest.approx(1.0)
    json.dumps(tracer.to_dict(), allow_nan=False)


def test_tracer_last_sample_matches_slam_metrics():
    world = two_room_world()

    class FakeAgent:
        prior = None

        def __init__(self, objects):
            from semsearch.mapping import FusedMap, OccupancyGrid

            grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
            self.fused_map = FusedMap(grid=grid, classes=CLASSES, objects=tuple(objects))

    class Obs:
        def __init__(self, t):
            self.time = t

    tracer = SlamTracer(world, period=1.0, snapshot_times=(0.5,))
    objs = [obj(0, [1.1, 0.5], probs=[0.0, 1.0, 0.0], room_id=1)]
    for k in range(26):
        t = round(0.1 * k, 9)
        tracer(Obs(t), None, FakeAgent(objs if t >= 0.3 else []), {"terminated": False, "truncated": k == 25})
    assert tracer.trace["time"] == pytest.approx([0.0, 1.0, 2.0, 2.5])
    assert tracer.trace["n_objects"] == [0, 1, 1, 1]
    expected = slam_metrics(objs, CLASSES, world.objects)
    assert {f: tracer.trace[f][-1] for f in SLAM_FIELDS} == pytest.approx(expected.to_dict())
    assert [s["time"] for s in tracer.snapshots] == pytest.approx([0.5, 2.5])
    assert tracer.snapshots[0]["room_posteriors"] == {}  # the prior is None
    # calls after the end change nothing
    tracer(Obs(3.0), None, FakeAgent(objs), {"terminated": True, "truncated": False})
    assert len(tracer.trace["time"]) == 4


@pytest.mark.parametrize(
    ("kwargs", "exc", "word"),
    [
        ({"world": "w"}, TypeError, "world"),
        ({"period": 0.0}, ValueError, "period"),
        ({"period": "1"}, TypeError, "period"),
        ({"snapshot_times": (8.0, -1.0)}, ValueError, r"snapshot_times\[1\]"),
        ({"snapshot_times": 8.0}, TypeError, "snapshot_times"),
    ],
)
def test_tracer_bad_inputs(kwargs, exc, word):
    args = {"world": two_room_world()} | kwargs
    with pytest.raises(exc, match=word):
        SlamTracer(**args)
