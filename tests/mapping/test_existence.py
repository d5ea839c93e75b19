"""Tests of the object existence filter (semsearch.mapping.existence) and of the
``existence`` field of MapObject / ObjectMap / FusedMap / object_target_probabilities.

Truth is independent of the code under test: Bayes over the two hypotheses enumerated by
hand, Monte Carlo of the generative model (fixed seeds), and closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.existence import (
    BIRTH_EXISTENCE,
    LOG_ODDS_LIMIT,
    ExistenceFilter,
    ExistenceModel,
    confusion_probability,
    existence_update,
)
from semsearch.mapping.fused import FusedMap
from semsearch.mapping.grid import OccupancyGrid
from semsearch.mapping.objects import MapObject, ObjectMap
from semsearch.planning.goals import object_target_probabilities

LO = st.floats(-8.0, 8.0, allow_nan=False)
PD = st.floats(0.0, 1.0, allow_nan=False)
PF = st.floats(1e-6, 1.0, allow_nan=False)
PF_MISS = st.floats(1e-6, 1.0 - 1e-9, allow_nan=False)  # p_f = 1 makes a miss impossible under both


def _logit(p: float) -> float:
    return math.log(p) - math.log1p(-p)


def _brute_force(lo: float, p_d: float, p_f: float, detected: bool) -> float:
    """Posterior log-odds by enumerating {exists, not} with their joint probabilities."""
    prior_exists = 1.0 / (1.0 + math.exp(-lo))
    prior_not = 1.0 / (1.0 + math.exp(lo))
    like_det_exists = p_d + (1.0 - p_d) * p_f  # a true detection, or a false one on it
    like_det_not = p_f
    if detected:
        l1, l0 = like_det_exists, like_det_not
    else:
        l1, l0 = (1.0 - p_d) * (1.0 - p_f), 1.0 - p_f
    joint1, joint0 = prior_exists * l1, prior_not * l0
    evidence = joint1 + joint0
    post1, post0 = joint1 / evidence, joint0 / evidence
    if post1 == 0.0:
        return -LOG_ODDS_LIMIT
    if post0 == 0.0:
        return LOG_ODDS_LIMIT
    return float(np.clip(math.log(post1) - math.log(post0), -LOG_ODDS_LIMIT, LOG_ODDS_LIMIT))


# --------------------------------------------------------------------------- existence_update


@settings(max_examples=300, deadline=None, derandomize=True)
@given(lo=LO, p_d=PD, p_f=PF)
def test_update_detected_matches_bayes(lo, p_d, p_f):
    got = float(existence_update(lo, p_d, p_f, True))
    assert got == pytest.approx(_brute_force(lo, p_d, p_f, True), abs=1e-7)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(lo=LO, p_d=PD, p_f=PF_MISS)
def test_update_missed_matches_bayes(lo, p_d, p_f):
    got = float(existence_update(lo, p_d, p_f, False))
    assert got == pytest.approx(_brute_force(lo, p_d, p_f, False), abs=1e-7)


def test_update_vectorised_matches_scalar():
    rng = np.random.default_rng(5)
    lo = rng.uniform(-8, 8, 50)
    pd = rng.uniform(0, 1, 50)
    pf = rng.uniform(1e-3, 0.999, 50)
    hit = rng.random(50) < 0.5
    got = existence_update(lo, pd, pf, hit)
    assert got.shape == (50,) and got.dtype == np.float64
    want = [_brute_force(*args) for args in zip(lo, pd, pf, hit)]
    np.testing.assert_allclose(got, want, atol=1e-7)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(lo=LO, p_d=PD, p_f=PF)
def test_detection_never_lowers_miss_never_raises(lo, p_d, p_f):
    up = float(existence_update(lo, p_d, p_f, True))
    down = float(existence_update(lo, p_d, p_f, False))
    clamped = float(np.clip(lo, -LOG_ODDS_LIMIT, LOG_ODDS_LIMIT))
    assert up >= clamped - 1e-12
    assert down <= clamped + 1e-12


@settings(max_examples=100, deadline=None, derandomize=True)
@given(lo=LO, p_f=PF, detected=st.booleans())
def test_zero_detection_probability_is_no_information(lo, p_f, detected):
    assert float(existence_update(lo, 0.0, p_f, detected)) == pytest.approx(lo, abs=1e-12)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(lo=st.floats(-3.0, 3.0), pd1=st.floats(0.0, 0.95), pf1=st.floats(1e-3, 1.0),
       h1=st.booleans(), pd2=st.floats(0.0, 0.95), pf2=st.floats(1e-3, 1.0), h2=st.booleans())
def test_two_updates_commute_away_from_clamp(lo, pd1, pf1, h1, pd2, pf2, h2):
    a1 = float(existence_update(lo, pd1, pf1, h1))
    b1 = float(existence_update(lo, pd2, pf2, h2))
    a2 = float(existence_update(a1, pd2, pf2, h2))
    b2 = float(existence_update(b1, pd1, pf1, h1))
    assume(max(abs(a1), abs(b1), abs(a2), abs(b2)) < LOG_ODDS_LIMIT - 1e-9)
    assert a2 == pytest.approx(b2, abs=1e-9)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(lo=st.floats(-1e3, 1e3), p_d=PD, p_f=PF, detected=st.booleans())
def test_output_within_clamp(lo, p_d, p_f, detected):
    out = float(existence_update(lo, p_d, p_f, detected))
    assert -LOG_ODDS_LIMIT <= out <= LOG_ODDS_LIMIT
    assert math.isfinite(out)


def test_monte_carlo_calibration():
    """Simulate the generative model; the filter's posterior matches the frequency of
    existence among the objects with the same detection pattern."""
    rng = np.random.default_rng(20261217)
    n, prior = 200_000, 0.3
    p_d = np.array([0.7, 0.35, 0.9])  # per frame (the view changes)
    p_f = np.array([0.2, 0.1, 0.3])
    exists = rng.random(n) < prior
    true_det = exists[:, None] & (rng.random((n, 3)) < p_d)
    false_det = rng.random((n, 3)) < p_f  # a false detection lands on the object either way
    det = true_det | false_det
    checked = 0
    for code in range(8):
        pattern = np.array([(code >> k) & 1 for k in range(3)], dtype=bool)
        sel = np.all(det == pattern, axis=1)
        m = int(sel.sum())
        if m < 1000:
            continue
        lo = _logit(prior)
        for k in range(3):
            lo = float(existence_update(lo, p_d[k], p_f[k], pattern[k]))
        post = 1.0 / (1.0 + math.exp(-lo))
        freq = float(exists[sel].mean())
        se = math.sqrt(max(post * (1.0 - post), 1e-4) / m)
        assert abs(post - freq) <= max(0.02, 5.0 * se), (pattern, m, post, freq)
        checked += 1
    assert checked >= 6


# --------------------------------------------------------------------------- confusion_probability


def _confusion_mc(model: DirichletDetectorModel, a: int, b: int, n: int = 200_000) -> float:
    out = model.sample(a, rng=np.random.default_rng(1000 * a + b), size=n)
    return float(np.mean(out[:, b] > out[:, a]))


def test_confusion_symmetric_closed_form_and_monte_carlo():
    m = DirichletDetectorModel.symmetric(4, true_class_alpha=2.0)
    assert confusion_probability(m, 0, 1) == pytest.approx(0.25, abs=1e-12)  # Beta(1, 2) > 1/2
    for a, b in [(0, 1), (2, 3), (3, 0)]:
        assert confusion_probability(m, a, b) == pytest.approx(_confusion_mc(m, a, b), abs=0.006)
    for c in range(4):
        assert confusion_probability(m, c, c) == 0.0


def test_confusion_asymmetric_monte_carlo():
    alphas = np.array([[3.0, 1.5, 0.5], [0.8, 2.0, 2.5], [1.0, 0.3, 4.0]])
    m = DirichletDetectorModel(alphas=alphas)
    for a in range(3):
        for b in range(3):
            if a == b:
                assert confusion_probability(m, a, b) == 0.0
                continue
            got = confusion_probability(m, a, b)
            assert 0.0 < got < 1.0
            assert got == pytest.approx(_confusion_mc(m, a, b), abs=0.006), (a, b)
    # asymmetric: a sofa looks like a tv more often than a tv like a sofa
    assert confusion_probability(m, 1, 2) > 0.5 > confusion_probability(m, 2, 1)


# --------------------------------------------------------------------------- view_probability


def _view_mc(model, mean, cov, pose, pose_cov, n=200_000, seed=0):
    rng = np.random.default_rng(seed)
    obj = rng.multivariate_normal(mean, cov, size=n)
    rob = rng.multivariate_normal(pose, pose_cov, size=n)
    d = obj - rob[:, :2]
    dist = np.hypot(d[:, 0], d[:, 1])
    bearing = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - rob[:, 2])))
    lo, hi = model.detection_range
    inside = (dist >= lo) & (dist <= hi) & (np.abs(bearing) <= 0.5 * model.fov)
    return float(inside.mean())


VIEW_CASES = [
    # (model, object mean, object cov, pose, pose cov): near the range edge, the FOV edge, both
    (ExistenceModel(), [4.42, 0.3], np.diag([0.01, 0.008]), [0.0, 0.0, 0.0], np.diag([0.002, 0.002, 1e-4])),
    (ExistenceModel(), [2.0 * math.cos(0.75), 2.0 * math.sin(0.75) + 1.0], np.eye(2) * 0.004,
     [0.0, 1.0, 0.0], np.diag([0.001, 0.001, 0.002])),
    (ExistenceModel(fov=1.2), [3.0 + 4.4 * math.cos(2.1), -1.0 + 4.4 * math.sin(2.1)],
     np.array([[0.012, 0.003], [0.003, 0.006]]), [3.0, -1.0, 2.1 + 0.58], np.diag([0.001, 0.002, 0.001])),
    (ExistenceModel(detection_range=(1.0, 4.5)), [0.0, 1.04], np.eye(2) * 0.002,
     [0.0, 0.0, math.pi / 2], np.diag([0.001, 0.001, 1e-4])),
    (ExistenceModel(fov=2 * math.pi), [-4.45, 0.0], np.eye(2) * 0.004, [0.0, 0.0, 0.0],
     np.diag([0.002, 0.002, 0.5])),
]


@pytest.mark.parametrize("case", range(len(VIEW_CASES)))
def test_view_probability_matches_monte_carlo(case):
    model, mean, cov, pose, pose_cov = VIEW_CASES[case]
    got = model.view_probability(np.array([mean]), np.array([cov]), np.array(pose), pose_cov)
    assert got.shape == (1,)
    want = _view_mc(model, mean, cov, pose, pose_cov, seed=case)
    assert 0.1 < want < 0.9  # an edge case, not a trivial one
    assert float(got[0]) == pytest.approx(want, abs=0.02)


def test_view_probability_batch_and_extremes():
    model = ExistenceModel()
    means = np.array([[2.0, 0.0], [-2.0, 0.0], [9.0, 0.0], [0.0, 2.0], [2.0, 0.3]])
    covs = np.repeat(np.eye(2)[None] * 0.001, 5, axis=0)
    got = model.view_probability(means, covs, np.zeros(3), np.diag([1e-4, 1e-4, 1e-5]))
    assert got[0] > 0.999 and got[4] > 0.999  # well inside
    assert got[1] < 1e-6 and got[2] < 1e-6 and got[3] < 1e-6  # behind, too far, at 90 degrees


# --------------------------------------------------------------------------- ExistenceModel validation


@pytest.mark.parametrize(("field", "value"), [
    ("recall", 0.0), ("recall", 1.5), ("recall", float("nan")), ("recall", -0.1),
    ("false_positive_rate", -0.1), ("false_positive_rate", float("inf")),
    ("false_positive_rate", float("nan")), ("false_positive_rate", True),
    ("fov", 0.0), ("fov", -1.0), ("fov", 7.0), ("fov", float("nan")),
    ("detection_range", (2.0, 1.0)), ("detection_range", (-1.0, 1.0)), ("detection_range", (1.0,)),
    ("detection_range", "ab"), ("detection_range", (1.0, float("inf"))), ("detection_range", None),
    ("gate_probability", 0.0), ("gate_probability", 1.0), ("gate_probability", 1.2),
])
def test_model_rejects_bad_field(field, value):
    with pytest.raises(ValueError, match=field):
        ExistenceModel(**{field: value})


def test_filter_rejects_wrong_types():
    with pytest.raises(TypeError, match="model"):
        ExistenceFilter(object(), DirichletDetectorModel.symmetric(2))
    with pytest.raises(TypeError, match="detector_model"):
        ExistenceFilter(ExistenceModel(), object())


# --------------------------------------------------------------------------- ExistenceFilter

GRID = OccupancyGrid(data=np.zeros((120, 120), np.int8), resolution=0.05)  # 6 m x 6 m, free
POSE = np.array([1.0, 3.0, 0.0])
POSE_COV = np.diag([1e-4, 1e-4, 1e-4])
DET_COV = np.eye(2) * 0.01


def _obj(oid, xy, cls=0, n_classes=2):
    probs = np.full(n_classes, 0.1 / (n_classes - 1))
    probs[cls] = 0.9
    return MapObject(id=oid, mean=xy, cov=np.eye(2) * 0.01, class_probs=probs)


def _filter(**kw):
    return ExistenceFilter(ExistenceModel(**kw), DirichletDetectorModel.symmetric(2, 2.0))


def test_birth_and_unborn_probability():
    f = _filter()
    assert f.probability(7) == 1.0  # never born: taken for real
    f.birth(7)
    assert f.probability(7) == pytest.approx(BIRTH_EXISTENCE)
    f.birth(8, 1.0)  # clamped, stays revisable
    assert f.probability(8) == pytest.approx(1.0 / (1.0 + math.exp(-LOG_ODDS_LIMIT)))
    assert set(f.probabilities()) == {7, 8}


def test_detected_every_frame_rises():
    f = _filter()
    o = _obj(1, [3.0, 3.0])
    f.birth(1)
    prev = f.probability(1)
    for _ in range(4):
        out = f.update([o], {1: (np.array([3.0, 3.0]), DET_COV)}, POSE, POSE_COV, GRID)
        assert out[1] > prev or out[1] == pytest.approx(1.0 / (1.0 + math.exp(-LOG_ODDS_LIMIT)))
        prev = out[1]
    assert prev > 0.99
    assert f.probability(1) == pytest.approx(prev)


def test_in_view_never_detected_falls_at_closed_form_rate():
    model = ExistenceModel()
    f = ExistenceFilter(model, DirichletDetectorModel.symmetric(2, 2.0))
    o = _obj(1, [3.0, 3.0])
    p_view = float(model.view_probability(np.array([o.mean]), np.array([o.cov]), POSE, POSE_COV)[0])
    assert p_view > 0.99
    p_d = model.recall * p_view
    f.birth(1)
    lo0 = _logit(BIRTH_EXISTENCE)
    for k in range(1, 6):
        out = f.update([o], {}, POSE, POSE_COV, GRID)
        want_lo = max(lo0 + k * math.log1p(-p_d), -LOG_ODDS_LIMIT)
        want = 1.0 / (1.0 + math.exp(-want_lo))
        assert out[1] == pytest.approx(want, rel=1e-9, abs=1e-15), k
    assert f.probability(1) < 0.01


def test_blocked_line_of_sight_is_no_information():
    """A wall between robot and object: not seeing it says nothing."""
    data = np.zeros((120, 120), np.int8)
    data[:, 38:41] = 1  # a wall at x = 1.9 .. 2.05 m
    grid = OccupancyGrid(data=data, resolution=0.05)
    f = _filter()
    o = _obj(1, [3.0, 3.0])
    f.birth(1)
    out = f.update([o], {}, POSE, POSE_COV, grid)
    assert out[1] == pytest.approx(BIRTH_EXISTENCE, abs=1e-12)


def test_behind_robot_unchanged():
    f = _filter()
    o = _obj(1, [0.2, 3.0])  # 0.8 m behind the robot, which faces +x
    f.birth(1, 0.7)
    for _ in range(3):
        out = f.update([o], {}, POSE, POSE_COV, GRID)
        assert out[1] == pytest.approx(0.7, abs=1e-9)


def test_unborn_object_not_updated():
    f = _filter()
    born, unborn = _obj(1, [3.0, 3.0]), _obj(2, [3.0, 4.0])
    f.birth(1)
    out = f.update([born, unborn], {2: (np.array([3.0, 4.0]), DET_COV)}, POSE, POSE_COV, GRID)
    assert set(out) == {1}
    assert 2 not in f.probabilities()
    assert f.probability(2) == 1.0


def test_far_object_not_updated():
    f = _filter(detection_range=(0.1, 2.0))
    far = _obj(1, [5.5, 3.0])  # 4.5 m away: beyond range + 1 m
    f.birth(1)
    assert f.update([far], {}, POSE, POSE_COV, GRID) == {}
    assert f.probability(1) == pytest.approx(BIRTH_EXISTENCE)


def test_merge_keeps_larger_belief():
    f = _filter()
    f.birth(1, 0.2)
    f.birth(2, 0.8)
    f.merge(1, 2)
    assert f.probability(1) == pytest.approx(0.8)
    assert set(f.probabilities()) == {1}
    f.birth(3, 0.9)
    f.birth(4, 0.1)
    f.merge(3, 4)
    assert f.probability(3) == pytest.approx(0.9)
    f.birth(5, 0.3)
    f.merge(6, 5)  # kept never born: takes the removed one's belief
    assert f.probability(6) == pytest.approx(0.3)
    assert 5 not in f.probabilities()


def test_forget_drops_beliefs():
    f = _filter()
    for k in (1, 2, 3):
        f.birth(k, 0.4)
    f.forget([1, 9])
    assert set(f.probabilities()) == {1}
    assert f.probability(2) == 1.0  # forgotten: no longer tracked


def test_colocated_duplicate_dies_real_object_stays():
    """A sofa (class 0) detected two frames in three; a 'tv' (class 1) at the same place,
    started by a confused detection, detected in the third: the tv's existence falls."""
    f = _filter()
    sofa, tv = _obj(1, [3.0, 3.0], cls=0), _obj(2, [3.0, 3.0], cls=1)
    f.birth(1, 0.99)
    f.birth(2)
    xy = np.array([3.0, 3.0])
    for frame in range(9):
        hit = 2 if frame % 3 == 0 else 1
        f.update([sofa, tv], {hit: (xy, DET_COV)}, POSE, POSE_COV, GRID)
    assert f.probability(2) < 0.05
    assert f.probability(1) > 0.9


def test_confused_detection_is_weaker_evidence_than_lone_one():
    """A detection of the tv at a place where a sofa's detections land raises its belief
    less than the same detection of a tv alone, by exactly the closed form: the tv's p_F
    is the place's mean confusion exposure over its frames in view (sofa detected in its
    gate: phi(sofa -> tv) = 1/4 for the symmetric alpha = 2 model; the tv's own hit: 0),
    combined with the clutter of its gate."""
    xy = np.array([3.0, 3.0])
    alone = _filter()
    alone.birth(2)
    alone.update([_obj(2, xy, cls=1)], {2: (xy, DET_COV)}, POSE, POSE_COV, GRID)
    dup = _filter()
    dup.birth(1, 0.99)
    dup.birth(2)
    sofa, tv = _obj(1, xy, cls=0), _obj(2, xy, cls=1)
    for _ in range(2):  # the sofa detected at the place, the tv not
        dup.update([sofa, tv], {1: (xy, DET_COV)}, POSE, POSE_COV, GRID)
    before = dup._lo[2]
    dup.update([sofa, tv], {2: (xy, DET_COV)}, POSE, POSE_COV, GRID)
    step_dup, step_alone = dup._lo[2] - before, alone._lo[2]
    model = dup.model
    p_d = model.recall * model.view_probability(xy[None], tv.cov[None], POSE, POSE_COV)[0]
    clutter = model.clutter_probability((tv.cov + DET_COV)[None])[0]
    for step, conf in ((step_dup, (0.25 + 0.25 + 0.0) / 3), (step_alone, 0.0)):
        p_f = 1.0 - (1.0 - clutter) * (1.0 - conf)
        assert step == pytest.approx(np.log((p_d + (1 - p_d) * p_f) / p_f), rel=1e-9)
    assert 0.0 < step_dup < step_alone


# --------------------------------------------------------------------------- MapObject.existence


def test_mapobject_existence_default_and_round_trip():
    o = MapObject(id=3, mean=[1.0, 2.0], cov=np.eye(2) * 0.01, class_probs=[0.2, 0.8])
    assert o.existence == 1.0
    r = MapObject(id=3, mean=[1.0, 2.0], cov=np.eye(2) * 0.01, class_probs=[0.2, 0.8], existence=0.37)
    d = r.to_dict()
    assert d["existence"] == 0.37
    back = MapObject.from_dict(d)
    assert back == r and back.existence == 0.37
    assert back != o
    del d["existence"]
    assert MapObject.from_dict(d).existence == 1.0


@pytest.mark.parametrize("bad", [-0.01, 1.01, float("nan"), float("inf")])
def test_mapobject_existence_rejected(bad):
    with pytest.raises(ValueError, match="existence"):
        MapObject(id=0, mean=[0.0, 0.0], cov=np.eye(2), class_probs=[1.0], existence=bad)
    with pytest.raises(ValueError, match="existence"):
        MapObject.from_dict({"id": 0, "mean": [0.0, 0.0], "cov": np.eye(2).tolist(),
                             "class_probs": [1.0], "existence": bad})


def test_with_existence_copies():
    o = MapObject(id=0, mean=[1.0, 0.0], cov=np.eye(2), class_probs=[1.0], room_id=4)
    r = o.with_existence(0.25)
    assert r.existence == 0.25 and o.existence == 1.0
    assert r.room_id == 4 and np.array_equal(r.mean, o.mean)


def test_set_existence():
    a = MapObject(id=0, mean=[1.0, 0.0], cov=np.eye(2), class_probs=[1.0, 0.0])
    b = MapObject(id=1, mean=[3.0, 0.0], cov=np.eye(2), class_probs=[0.0, 1.0])
    om = ObjectMap.from_objects(("a", "b"), [a, b])
    om.set_existence({1: 0.125})
    assert [o.existence for o in om.objects] == [1.0, 0.125]
    with pytest.raises(ValueError, match="5"):
        om.set_existence({0: 0.5, 5: 0.5})
    with pytest.raises(ValueError, match="existence"):
        om.set_existence({0: 1.5})
    assert [o.existence for o in om.objects] == [1.0, 0.125]  # nothing changed on error


def test_fused_objects_take_max_existence():
    a = MapObject(id=0, mean=[1.0, 0.0], cov=np.eye(2) * 0.01, class_probs=[0.9, 0.1], existence=0.3)
    b = MapObject(id=1, mean=[1.0, 0.01], cov=np.eye(2) * 0.01, class_probs=[0.8, 0.2], existence=0.6)
    assert ObjectMap._fused(a, b).existence == 0.6
    assert ObjectMap._fused(b, a).existence == 0.6


def test_fused_map_save_load_keeps_existence(tmp_path):
    grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
    objs = (
        MapObject(id=0, mean=[1.0, 1.0], cov=np.eye(2) * 0.01, class_probs=[0.7, 0.3], existence=0.2),
        MapObject(id=1, mean=[0.5, 1.5], cov=np.eye(2) * 0.02, class_probs=[0.1, 0.9]),
    )
    fused = FusedMap(grid=grid, classes=("cup", "tv"), objects=objs, stamp=2.0)
    path = tmp_path / "map.npz"
    fused.save(path)
    back = FusedMap.load(path)
    assert back == fused
    assert [o.existence for o in back.objects] == [0.2, 1.0]


def test_object_target_probabilities_times_existence():
    grid = OccupancyGrid(data=np.zeros((4, 4), np.int8), resolution=0.5)
    objs = (
        MapObject(id=0, mean=[1.0, 1.0], cov=np.eye(2) * 0.01, class_probs=[0.7, 0.3], existence=0.5),
        MapObject(id=1, mean=[0.5, 1.5], cov=np.eye(2) * 0.01, class_probs=[0.1, 0.9]),
        MapObject(id=2, mean=[1.5, 0.5], cov=np.eye(2) * 0.01, class_probs=[0.4, 0.6], existence=0.0),
    )
    fused = FusedMap(grid=grid, classes=("cup", "tv"), objects=objs)
    got = object_target_probabilities(fused, "tv")
    np.testing.assert_allclose(got, [0.5 * 0.3, 0.9, 0.0], rtol=1e-12)
    np.testing.assert_allclose(object_target_probabilities(fused, "cup"), [0.35, 0.1, 0.0], rtol=1e-12)


def _wall_grid(stand: bool, opening: tuple[int, int] | None = None):
    """6 m x 6 m, a wall along x = 2.0 .. 2.1 m from y = 0 to 6. With ``stand``, a 0.35 m
    deep stand against its east face, y in [2.5, 3.5]. ``opening``: rows (0.05 m each) where
    the wall is open (a door, or the wall's end), joining the free space of its two sides."""
    data = np.zeros((120, 120), np.int8)
    data[:, 40:42] = 1
    if opening is not None:
        data[opening[0]:opening[1], 40:42] = 0
    if stand:
        data[50:70, 42:49] = 1  # x = 2.1 .. 2.45 m
    return OccupancyGrid(data=data, resolution=0.05)


@pytest.mark.parametrize("opening", [None, (76, 96), (72, 120)], ids=["no door", "door 0.8 m away", "wall ends 0.6 m away"])
@pytest.mark.parametrize(
    "stand, xy",
    [(False, [2.125, 3.0]),  # hung on the wall's east face: the object's cell is free
     (False, [2.075, 3.0]),  # its estimate inside the wall
     (True, [2.3, 3.0])],  # on a stand against the wall
)
def test_an_object_against_a_wall_is_not_missed_from_behind_the_wall(stand, xy, opening):
    """The robot stands 1 m west of the wall, the object against its east face: the wall
    hides it, so not seeing it says nothing. (A ray that stopped SUPPORT_DEPTH short of
    the object never reached the wall, and counted a miss; and when a door or the wall's
    end joined the two sides within 1.5 m of the object, its exposed free space took in
    the far side of the wall, and the robot there counted misses of a remembered
    television on a stand, or mounted on a wall, until it gave it up.) From the east side,
    1 m in front of the object, the same frame is a miss."""
    grid = _wall_grid(stand, opening)
    west = np.array([1.0, 3.0, 0.0])
    east = np.array([float(xy[0]) + 1.0, 3.0, math.pi])
    for pose, missed in ((west, False), (east, True)):
        f = _filter()
        o = _obj(1, xy)
        f.birth(1)
        out = f.update([o], {}, pose, POSE_COV, grid)
        if missed:
            assert out[1] < BIRTH_EXISTENCE - 0.1
        else:
            assert out[1] == pytest.approx(BIRTH_EXISTENCE, abs=1e-12)
