"""Tests of object-level semantic SLAM (Qian, Fu, Xiao, Section "Semantic SLAM")."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import chi2

from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.objects import (
    DEFAULT_MIN_CLASS_OVERLAP,
    MIN_RANGE,
    MapObject,
    ObjectMap,
    ObjectMapUpdate,
    associate,
    init_object_position,
    update_object_position,
)
from semsearch.types import Detection
from tests.strategies import covariances, pose_covariances, poses

# --------------------------------------------------------------------------- independent truth


def h(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The measurement model, vectorised over leading axes of m and x."""
    d = m - x[..., :2]
    return np.stack([np.hypot(d[..., 0], d[..., 1]), np.arctan2(d[..., 1], d[..., 0]) - x[..., 2]], -1)


def wrap(a):
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def jacobians_fd(m: np.ndarray, x: np.ndarray, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """dh/dm (2, 2) and dh/dx (2, 3) by central differences."""
    k1 = np.empty((2, 2))
    k2 = np.empty((2, 3))
    for i in range(2):
        e = np.zeros(2)
        e[i] = eps
        k1[:, i] = wrap(h(m + e, x) - h(m - e, x)) / (2 * eps)
    for i in range(3):
        e = np.zeros(3)
        e[i] = eps
        k2[:, i] = wrap(h(m, x + e) - h(m, x - e)) / (2 * eps)
    return k1, k2


def printed_update(mean, cov, pose_mean, pose_cov, z, sd):
    """The paper's closed form, with Psi, literally (needs an invertible pose covariance)."""
    inv = np.linalg.inv
    k1, k2 = jacobians_fd(mean, pose_mean)
    dz = z - h(mean, pose_mean)
    dz[1] = wrap(dz[1])
    sdi = inv(sd)
    psi = inv(k2.T @ sdi @ k2 + inv(pose_cov))
    sigma = inv(k1.T @ sdi @ k1 + inv(cov) - k1.T @ sdi @ k2 @ psi @ k2.T @ sdi @ k1)
    mu = mean + sigma @ k1.T @ (sdi - sdi @ k2 @ psi @ k2.T @ sdi) @ dz
    return mu, sigma


def mahalanobis(e: np.ndarray, cov: np.ndarray) -> float:
    return float(np.sqrt(e @ np.linalg.solve(cov, e)))


def relerr(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _mc_case():
    m0 = np.array([4.0, 1.5])
    cov0 = np.array([[0.02, 0.005], [0.005, 0.015]])
    pose = np.array([0.3, -0.2, 0.25])
    pose_cov = np.array([[0.004, 0.001, 0.0], [0.001, 0.003, 0.0002], [0.0, 0.0002, 0.0004]])
    sd = np.diag([0.08**2, 0.015**2])
    z = h(m0, pose) + np.array([0.1, -0.02])
    return m0, cov0, pose, pose_cov, z, sd


# --------------------------------------------------------------------------- position update


@given(
    pose=poses(extent=20.0),
    rng_bearing=st.tuples(st.floats(1.0, 15.0), st.floats(-np.pi, np.pi)),
    cov=covariances(2, 0.05, 1.0),
    pose_cov=covariances(3, 0.05, 0.5),
    sd=covariances(2, 0.05, 0.5),
    offset=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.3, 0.3)),
)
def test_update_equals_the_printed_closed_form(pose, rng_bearing, cov, pose_cov, sd, offset) -> None:
    r, b = rng_bearing
    mean = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    z = h(mean, pose) + np.array(offset)
    z[1] = wrap(z[1])
    mu, sigma = update_object_position(mean, cov, pose, pose_cov, z, sd)
    mu_p, sigma_p = printed_update(mean, cov, pose, pose_cov, z, sd)
    np.testing.assert_allclose(sigma, sigma_p, rtol=1e-5, atol=1e-7 * np.abs(cov).max())
    np.testing.assert_allclose(mu, mu_p, rtol=1e-6, atol=1e-6 * np.sqrt(np.abs(cov).max()))


@given(
    pose=poses(extent=20.0),
    rng_bearing=st.tuples(st.floats(0.05, 30.0), st.floats(-np.pi, np.pi)),
    cov=covariances(2, 1e-3, 3.0),
    pose_cov=pose_covariances(),
    sd=covariances(2, 1e-3, 1.0),
    offset=st.tuples(st.floats(-1.0, 1.0), st.floats(-np.pi, np.pi)),
)
def test_update_keeps_covariance_spd_and_never_grows(pose, rng_bearing, cov, pose_cov, sd, offset):
    r, b = rng_bearing
    mean = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    z = np.array([max(r + offset[0], 0.01), b + offset[1]])
    mu, sigma = update_object_position(mean, cov, pose, pose_cov, z, sd)
    assert np.all(np.isfinite(mu))
    assert np.array_equal(sigma, sigma.T)
    scale = np.abs(cov).max()
    assert np.linalg.eigvalsh(sigma)[0] > 0.0
    assert np.linalg.eigvalsh(cov - sigma)[0] >= -1e-9 * scale


def test_update_matches_monte_carlo_bayes_integral() -> None:
    """Sample object and pose from their Gaussians, weight by p(z | m, x): eq. "filter"."""
    m0, cov0, pose, pose_cov, z, sd = _mc_case()
    rng = np.random.default_rng(20260513)
    n = 400_000
    m = rng.multivariate_normal(m0, cov0, n)
    x = rng.multivariate_normal(pose, pose_cov, n)
    r = z - h(m, x)
    r[:, 1] = wrap(r[:, 1])
    w = np.exp(-0.5 * np.einsum("ni,ij,nj->n", r, np.linalg.inv(sd), r))
    w /= w.sum()
    assert 1.0 / np.sum(w**2) > 20_000  # enough effective samples
    mc_mean = w @ m
    mc_cov = (m - mc_mean).T @ ((m - mc_mean) * w[:, None])

    mean, cov = update_object_position(m0, cov0, pose, pose_cov, z, sd)
    assert mahalanobis(mc_mean - mean, cov) < 0.05
    assert relerr(cov, mc_cov) < 0.04
    # The test has teeth: ignoring the pose uncertainty is far off.
    mean0, cov0_naive = update_object_position(m0, cov0, pose, np.zeros((3, 3)), z, sd)
    assert relerr(cov0_naive, mc_cov) > 0.3
    assert mahalanobis(mc_mean - mean0, cov0_naive) > 0.2


def test_init_matches_monte_carlo() -> None:
    _, _, pose, pose_cov, z, sd = _mc_case()
    rng = np.random.default_rng(99)
    n = 200_000
    x = rng.multivariate_normal(pose, pose_cov, n)
    zz = z - rng.multivariate_normal(np.zeros(2), sd, n)
    phi = x[:, 2] + zz[:, 1]
    m = x[:, :2] + zz[:, :1] * np.stack([np.cos(phi), np.sin(phi)], -1)
    mean, cov = init_object_position(pose, pose_cov, z, sd)
    assert mahalanobis(m.mean(axis=0) - mean, cov) < 0.05
    assert relerr(cov, np.cov(m.T)) < 0.03
    np.testing.assert_allclose(h(mean, pose), z, atol=1e-12)  # it inverts h
    _, cov_naive = init_object_position(pose, np.zeros((3, 3)), z, sd)
    assert relerr(cov_naive, np.cov(m.T)) > 0.3


def test_update_known_answer_object_straight_ahead() -> None:
    """Object on the robot's x axis, exact pose: range fuses along x, bearing*range along y."""
    a, b, sr, sb, r = 0.04, 0.09, 0.1, 0.05, 3.0
    mean, cov = update_object_position(
        [r, 0.0], np.diag([a, b]), [0.0, 0.0, 0.0], np.zeros((3, 3)), [r + 0.2, 0.0], np.diag([sr**2, sb**2])
    )
    lat = (r * sb) ** 2
    np.testing.assert_allclose(cov, np.diag([a * sr**2 / (a + sr**2), b * lat / (b + lat)]), atol=1e-15)
    np.testing.assert_allclose(mean, [r + 0.2 * a / (a + sr**2), 0.0], atol=1e-15)
    # Yaw uncertainty of the robot acts like extra bearing noise here.
    _, cov_yaw = update_object_position(
        [r, 0.0], np.diag([a, b]), [0.0, 0.0, 0.0], np.diag([0.0, 0.0, sb**2]), [r, 0.0],
        np.diag([sr**2, sb**2])
    )
    lat2 = 2 * lat
    np.testing.assert_allclose(cov_yaw[1, 1], b * lat2 / (b + lat2), rtol=1e-12)


def test_update_wraps_the_bearing_residual() -> None:
    mean = np.array([-3.0, 0.03])  # bearing just below pi
    args = (np.eye(2) * 0.01, [0.0, 0.0, 0.0], np.diag([1e-4, 1e-4, 0.0]))
    sd = np.diag([0.01, 0.001])
    m1, c1 = update_object_position(mean, *args, [3.0, -np.pi + 0.02], sd)
    m2, c2 = update_object_position(mean, *args, [3.0, np.pi + 0.02], sd)
    np.testing.assert_allclose(m1, m2, atol=1e-12)
    np.testing.assert_allclose(c1, c2, atol=1e-15)
    assert np.linalg.norm(m1 - mean) < 0.1  # a small correction, not a 2 pi jump


def test_singular_pose_covariance_is_continuous() -> None:
    m0, cov0, pose, pose_cov, z, sd = _mc_case()
    sing = pose_cov.copy()
    sing[2, :] = sing[:, 2] = 0.0
    near = sing.copy()
    near[2, 2] = 1e-14
    mu_s, cov_s = update_object_position(m0, cov0, pose, sing, z, sd)
    mu_n, cov_n = update_object_position(m0, cov0, pose, near, z, sd)
    np.testing.assert_allclose(mu_s, mu_n, atol=1e-9)
    np.testing.assert_allclose(cov_s, cov_n, atol=1e-12)
    _, cov_i = init_object_position(pose, sing, z, sd)
    assert np.linalg.eigvalsh(cov_i)[0] > 0


def test_update_does_not_modify_inputs() -> None:
    m0, cov0, pose, pose_cov, z, sd = _mc_case()
    copies = [a.copy() for a in (m0, cov0, pose, pose_cov, z, sd)]
    update_object_position(m0, cov0, pose, pose_cov, z, sd)
    init_object_position(pose, pose_cov, z, sd)
    for a, b in zip((m0, cov0, pose, pose_cov, z, sd), copies):
        assert np.array_equal(a, b)


def test_position_errors() -> None:
    m0, cov0, pose, pose_cov, z, sd = _mc_case()
    with pytest.raises(ValueError, match=r"z\[0\] \(range\) must be >= MIN_RANGE = 0.001 \[m\], got 0.0"):
        update_object_position(m0, cov0, pose, pose_cov, [0.0, 0.1], sd)
    with pytest.raises(ValueError, match=r"z\[0\] \(range\) must be >= MIN_RANGE"):
        init_object_position(pose, pose_cov, [MIN_RANGE / 2, 0.1], sd)
    with pytest.raises(ValueError, match="z must be finite, got"):
        update_object_position(m0, cov0, pose, pose_cov, [np.nan, 0.1], sd)
    with pytest.raises(ValueError, match="mean must be finite"):
        update_object_position([np.nan, 1.0], cov0, pose, pose_cov, z, sd)
    with pytest.raises(ValueError, match="pose_mean must be finite"):
        init_object_position([0.0, np.inf, 0.0], pose_cov, z, sd)
    with pytest.raises(ValueError, match=r"mean must be >= MIN_RANGE = 0.001 \[m\] from the robot"):
        update_object_position(pose[:2], cov0, pose, pose_cov, z, sd)
    with pytest.raises(ValueError, match="cov must be positive definite"):
        update_object_position(m0, np.diag([0.01, 0.0]), pose, pose_cov, z, sd)
    with pytest.raises(ValueError, match="pose_cov must be positive semi-definite"):
        update_object_position(m0, cov0, pose, -np.eye(3), z, sd)
    with pytest.raises(ValueError, match="meas_cov must be symmetric"):
        update_object_position(m0, cov0, pose, pose_cov, z, [[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"pose_mean must have shape \(3\), got shape \(2,\)"):
        update_object_position(m0, cov0, pose[:2], pose_cov, z, sd)


# --------------------------------------------------------------------------- MapObject


def _mo(**kw: Any) -> MapObject:
    """A MapObject from lists (its constructor takes array_like; the fields are typed as arrays)."""
    return MapObject(**kw)


def _obj(**kw: Any) -> MapObject:
    base: dict[str, Any] = dict(id=0, mean=[1.0, 2.0], cov=np.eye(2) * 0.01, class_probs=[0.25, 0.75])
    base.update(kw)
    return _mo(**base)


def test_map_object_stores_readonly_copies() -> None:
    mean = np.array([1.0, 2.0])
    o = _obj(mean=mean, room_id=3, n_observations=4, last_seen=2.5)
    assert not o.mean.flags.writeable and not o.cov.flags.writeable
    assert not o.class_probs.flags.writeable
    mean[0] = 99.0
    assert o.mean[0] == 1.0 and mean.flags.writeable
    assert o.most_likely_class == 1
    assert o.with_room(5).room_id == 5 and o.room_id == 3


def test_map_object_dict_round_trip_through_json() -> None:
    o = _obj(id=12, room_id=2, n_observations=7, last_seen=13.25)
    d = json.loads(json.dumps(o.to_dict()))
    assert MapObject.from_dict(d) == o
    assert MapObject.from_dict(d) != o.with_room(1)
    with pytest.raises(ValueError, match=r"data is missing key\(s\) \['cov'\]"):
        MapObject.from_dict({k: v for k, v in d.items() if k != "cov"})
    with pytest.raises(ValueError, match=r"data has unknown key\(s\) \['colour'\]"):
        MapObject.from_dict({**d, "colour": "red"})
    assert MapObject.from_dict({k: d[k] for k in ("id", "mean", "cov", "class_probs")}).room_id == 0


@pytest.mark.parametrize(
    ("kw", "exc", "match"),
    [
        ({"cov": [[1.0, 0.0], [0.0, -1.0]]}, ValueError, "cov must be positive definite"),
        ({"cov": np.eye(3)}, ValueError, r"cov must have shape \(2, 2\)"),
        ({"mean": [1.0, 2.0, 3.0]}, ValueError, r"mean must have shape \(2\)"),
        ({"mean": [np.nan, 0.0]}, ValueError, "mean must be finite"),
        ({"class_probs": [0.5, 0.4]}, ValueError, r"class_probs must be >= 0 and sum to 1, got \[0.5, 0.4\]"),
        ({"class_probs": [1.2, -0.2]}, ValueError, "class_probs must be >= 0"),
        ({"id": -1}, ValueError, "id must be >= 0, got -1"),
        ({"id": True}, TypeError, "id must be an int"),
        ({"room_id": -2}, ValueError, "room_id must be >= 0, got -2"),
        ({"n_observations": 1.5}, TypeError, "n_observations must be an int"),
        ({"last_seen": np.inf}, ValueError, "last_seen must be finite"),
    ],
)
def test_map_object_validation(kw, exc, match) -> None:
    with pytest.raises(exc, match=match):
        _obj(**kw)


# --------------------------------------------------------------------------- ObjectMap


SD = np.diag([0.05**2, 0.02**2])


def _det(z, conf, sd=SD) -> Detection:
    return Detection(range=float(z[0]), bearing=float(z[1]), meas_cov=sd, confidences=conf)


def test_two_objects_tracked_from_a_moving_noisy_pose() -> None:
    rng = np.random.default_rng(42)
    model = DirichletDetectorModel(alphas=np.ones((3, 3)) + 9.0 * np.eye(3))
    # With the default gates, a true detection starts a duplicate with probability about
    # 1e-5 (beyond the new-object gate) + 1.5e-5 (class gate); about 1 % are discarded.
    om = ObjectMap(("chair", "towel", "tv"), detector_model=model)
    truth = np.array([[3.0, 1.0], [-2.0, 4.0]])
    classes = [0, 2]
    pose_cov = np.diag([0.03**2, 0.03**2, 0.01**2])
    pose_chol = np.linalg.cholesky(pose_cov)
    for k in range(150):
        t = 0.05 * k
        true_pose = np.array([1.5 * np.cos(t), 1.5 * np.sin(t), t + np.pi / 2])
        est_pose = true_pose + pose_chol @ rng.standard_normal(3)  # SLAM error ~ N(0, pose_cov)
        dets = []
        for m, c in zip(truth, classes):
            z = h(m, true_pose) + np.linalg.cholesky(SD) @ rng.standard_normal(2)
            dets.append(_det([z[0], wrap(z[1])], model.sample(c, rng=rng)))
        order = list(rng.permutation(2))  # detection order must not matter
        res = om.update([dets[i] for i in order], est_pose, pose_cov, time=float(k))
        ids = [res.assignment[order.index(i)] for i in range(2)]  # object id of truth i
        assert res.merged == ()
        if k == 0:
            assert res.created == (0, 1)
            first_ids = ids
            n_fused = [1, 1]
        else:
            assert res.created == ()
            assert sorted(res.updated) == sorted(i for i in ids if i >= 0)
            assert sorted(res.discarded) == sorted(order.index(i) for i in range(2) if ids[i] < 0)
            for i in range(2):
                assert ids[i] in (first_ids[i], -1)  # fused into its object, or discarded
                n_fused[i] += ids[i] >= 0
    assert len(om) == 2
    assert 296 <= sum(n_fused) < 300  # 150 + 150 detections, about 1 % discarded
    for oid, m, c, n in zip(first_ids, truth, classes, n_fused):
        o = om[oid]
        assert np.linalg.norm(o.mean - m) < 0.03
        assert mahalanobis(o.mean - m, o.cov) < np.sqrt(chi2.ppf(0.999, 2))  # consistent
        assert o.most_likely_class == c and o.class_probs[c] > 0.999
        assert o.n_observations == n and o.last_seen == 149.0


def _one_object_map(**kw) -> tuple[ObjectMap, np.ndarray, np.ndarray]:
    """A map with one object at (4, 1); the robot at pose (0.5, 0.2, 0.3)."""
    o = _mo(id=0, mean=[4.0, 1.0], cov=[[0.02, 0.004], [0.004, 0.01]], class_probs=[0.5, 0.3, 0.2])
    om = ObjectMap.from_objects(("a", "b", "c"), [o], **kw)
    pose = np.array([0.5, 0.2, 0.3])
    pose_cov = np.array([[0.004, 0.001, 0.0], [0.001, 0.003, 0.0], [0.0, 0.0, 0.0]])
    return om, pose, pose_cov


def test_far_detection_creates_a_new_object() -> None:
    om, pose, pose_cov = _one_object_map()
    far = h(np.array([4.0, 3.0]), pose)  # 2 m from the object, tens of sigmas
    res = om.update([_det(far, [1, 1, 1])], pose, pose_cov, time=1.0)
    assert res == ObjectMapUpdate(created=(1,), updated=(), assignment=(1,))
    assert len(om) == 2
    np.testing.assert_allclose(om[1].mean, [4.0, 3.0], atol=1e-12)
    assert om[0] == _one_object_map()[0][0]  # untouched


def _innovation_cov(om: ObjectMap, pose: np.ndarray, pose_cov: np.ndarray) -> np.ndarray:
    """S of object 0 computed independently (finite-difference Jacobians)."""
    o = om[0]
    k1, k2 = jacobians_fd(np.asarray(o.mean), pose)
    return k1 @ o.cov @ k1.T + k2 @ pose_cov @ k2.T + SD


def _z_at(om: ObjectMap, pose: np.ndarray, s: np.ndarray, d2: float, direction=(0.6, -0.8)) -> np.ndarray:
    """A measurement at squared Mahalanobis distance d2 from object 0's prediction."""
    unit = np.linalg.cholesky(s) @ np.array(direction)  # d2 = 1 along it
    return h(np.asarray(om[0].mean), pose) + np.sqrt(d2) * unit


@pytest.mark.parametrize(
    ("gate", "factor", "zone"),
    [("inner", 0.95, "assigned"), ("inner", 1.05, "discarded"),
     ("outer", 0.95, "discarded"), ("outer", 1.05, "new")],
)
def test_three_zones_are_chi_square_on_the_full_innovation_covariance(gate, factor, zone) -> None:
    """Known answer: d2 just inside / outside the 0.99 gate (9.21) and the 0.99999 gate (23.03)."""
    om, pose, pose_cov = _one_object_map()
    s = _innovation_cov(om, pose, pose_cov)
    inner, outer = chi2.ppf(0.99, 2), chi2.ppf(0.99999, 2)
    assert om.gate == pytest.approx(inner) and om.new_object_gate == pytest.approx(outer)
    assert (om.gate_probability, om.new_object_gate_probability) == (0.99, 0.99999)
    z = _z_at(om, pose, s, factor * (inner if gate == "inner" else outer))
    before = om[0]
    res = om.update([_det(z, [1, 1, 1])], pose, pose_cov, time=1.0)
    expected = {
        "assigned": ObjectMapUpdate(created=(), updated=(0,), assignment=(0,)),
        "discarded": ObjectMapUpdate(created=(), updated=(), assignment=(-1,), discarded=(0,)),
        "new": ObjectMapUpdate(created=(1,), updated=(), assignment=(1,)),
    }[zone]
    assert res == expected
    assert len(om) == (2 if zone == "new" else 1)
    assert (om[0] == before) is (zone != "assigned")  # a discarded detection changes nothing
    # The same detection with the second gate disabled (the single-gate association).
    single, _, _ = _one_object_map(new_object_gate_probability=0.99)
    res1 = single.update([_det(z, [1, 1, 1])], pose, pose_cov, time=1.0)
    assert res1.discarded == () and (res1.updated == (0,)) is (zone == "assigned")


def test_three_zones_in_one_frame() -> None:
    """One frame: d2 = 4 (fused), 16 (ambiguous), 30 (new), and a second detection at d2 = 5
    that loses object 0 to the first (ambiguous: it is not allowed to start a duplicate)."""
    om, pose, pose_cov = _one_object_map()
    s = _innovation_cov(om, pose, pose_cov)
    dets = [_det(_z_at(om, pose, s, d2, u), [1, 1, 1])
            for d2, u in [(30.0, (0.6, -0.8)), (4.0, (0.6, -0.8)), (16.0, (-0.8, 0.6)), (5.0, (0.0, 1.0))]]
    model = om.detector_model
    assert associate(dets, om.objects, pose, pose_cov, detector_model=model).tolist() == [-1, 0, -2, -2]
    # Single gate: d2 = 16 starts a duplicate; the loser at d2 = 5 is inside a gate still.
    assert associate(dets, om.objects, pose, pose_cov, detector_model=model,
                     new_object_gate_probability=0.99).tolist() == [-1, 0, -1, -2]
    # d2 = 30 is inside a wider gate still: ambiguous too.
    assert associate(dets, om.objects, pose, pose_cov, detector_model=model,
                     new_object_gate_probability=1 - 1e-9).tolist() == [-2, 0, -2, -2]
    res = om.update(dets, pose, pose_cov, time=2.0)
    assert res == ObjectMapUpdate(created=(1,), updated=(0,), assignment=(1, 0, -1, -1), discarded=(2, 3))
    assert len(om) == 2 and om[0].n_observations == 2 and om[1].n_observations == 1
    # No object: everything is new.
    assert associate(dets, [], pose, pose_cov, detector_model=model).tolist() == [-1] * 4


def test_class_incompatible_objects_do_not_make_a_detection_ambiguous() -> None:
    sharp = DirichletDetectorModel(alphas=np.ones((3, 3)) + 20 * np.eye(3))
    o = _mo(id=0, mean=[4.0, 1.0], cov=np.eye(2) * 0.01, class_probs=[0.9998, 1e-4, 1e-4])
    pose, pose_cov = np.array([0.0, 0.0, 0.0]), np.zeros((3, 3))
    om = ObjectMap.from_objects(("a", "b", "c"), [o], detector_model=sharp)
    s = _innovation_cov(om, pose, pose_cov)
    z = _z_at(om, pose, s, 16.0)  # ambiguous for a compatible detection
    assert associate([_det(z, [0.98, 0.01, 0.01])], [o], pose, pose_cov, detector_model=sharp).tolist() == [-2]
    assert om.update([_det(z, [0.01, 0.98, 0.01])], pose, pose_cov, time=0.0).created == (1,)


def test_class_compatibility_gate() -> None:
    sharp = DirichletDetectorModel(alphas=np.ones((3, 3)) + 20 * np.eye(3))
    o = _mo(id=4, mean=[4.0, 1.0], cov=np.eye(2) * 0.01, class_probs=[0.9998, 1e-4, 1e-4])
    pose, pose_cov = np.array([0.0, 0.0, 0.0]), np.zeros((3, 3))
    z = h(np.array([4.0, 1.0]), pose)
    det = _det(z, [0.01, 0.98, 0.01])  # confidently class 1 at the object's exact position
    q = sharp.update(np.full(3, 1 / 3), det.confidences)
    overlap = q @ o.class_probs
    assert overlap < 1e-3
    strict = ObjectMap.from_objects(("a", "b", "c"), [o], detector_model=sharp)
    assert strict.update([det], pose, pose_cov, time=0.0).created == (5,)
    lax = ObjectMap.from_objects(("a", "b", "c"), [o], detector_model=sharp, min_class_overlap=0.0)
    assert lax.update([det], pose, pose_cov, time=0.0).updated == (4,)
    # A detection of the object's own class at the same place is fused.
    same = _det(z, [0.98, 0.01, 0.01])
    assert ObjectMap.from_objects(("a", "b", "c"), [o], detector_model=sharp).update(
        [same], pose, pose_cov, time=0.0
    ).updated == (4,)


def test_joint_assignment_beats_greedy_nearest_neighbour() -> None:
    """d1 is nearest to B, but only A can take d1 if B is to take d2 (d2 is out of A's gate)."""
    pose, pose_cov = np.array([0.0, 0.0, 0.0]), np.zeros((3, 3))
    r = 5.0
    sd = np.diag([0.07**2, (0.07 / r) ** 2])  # about 0.07 m in every direction at 5 m
    cov = np.eye(2) * 0.07**2
    a = _mo(id=0, mean=[r, 0.0], cov=cov, class_probs=[0.5, 0.5])
    b = _mo(id=1, mean=[r, 0.25], cov=cov, class_probs=[0.5, 0.5])
    d1 = _det(h(np.array([r, 0.15]), pose), [1, 1], sd)
    d2 = _det(h(np.array([r, 0.40]), pose), [1, 1], sd)
    om = ObjectMap.from_objects(("x", "y"), [a, b])
    # Independent check that the case is a trap for greedy nearest neighbour.
    dist = {(i, j): np.linalg.norm(p - o.mean) for i, p in enumerate([(r, 0.15), (r, 0.40)])
            for j, o in enumerate([a, b])}
    assert dist[0, 1] < dist[0, 0] < dist[1, 1]
    radius = np.sqrt(om.gate * 2 * 0.07**2)
    assert dist[1, 0] > radius > dist[1, 1]
    res = om.update([d1, d2], pose, pose_cov, time=1.0)
    assert res.assignment == (0, 1) and res.created == () and res.updated == (0, 1)
    assert associate([d2, d1], [a, b], pose, pose_cov,
                     detector_model=om.detector_model).tolist() == [1, 0]


def test_from_objects_counts_ids_after_the_max_and_rooms() -> None:
    objs = [_obj(id=3), _obj(id=9, mean=[-5.0, 0.0])]
    om = ObjectMap.from_objects(("a", "b"), objs)
    assert om.next_id == 10 and [o.id for o in om.objects] == [3, 9]
    res = om.update([_det([2.0, 0.0], [1.0, 0.0])], [20.0, 0.0, 0.0], np.zeros((3, 3)), time=0.0)
    assert res.created == (10,)
    out = om.assign_rooms({9: 2, 10: 1})
    assert [o.room_id for o in out] == [0, 2, 1] and om[9].room_id == 2
    with pytest.raises(ValueError, match="rooms names object id 42, which is not in the map"):
        om.assign_rooms({3: 5, 42: 1})
    assert om[3].room_id == 0  # nothing changed
    with pytest.raises(ValueError, match=r"rooms\[3\] must be >= 0, got -1"):
        om.assign_rooms({3: -1})
    with pytest.raises(ValueError, match="objects\\[1\\].id must be unique, got duplicate id 3"):
        ObjectMap.from_objects(("a", "b"), [_obj(id=3), _obj(id=3)])
    with pytest.raises(ValueError, match=r"objects\[0\].class_probs must have length 3"):
        ObjectMap.from_objects(("a", "b", "c"), [_obj()])
    assert ObjectMap.from_objects(("a",), []).next_id == 0
    assert 9 in om and 4 not in om
    with pytest.raises(KeyError, match="object_id 4 is not in the map"):
        om[4]


def test_empty_frame_changes_nothing() -> None:
    om, pose, pose_cov = _one_object_map()
    before = om.objects
    assert om.update([], pose, pose_cov, time=3.0) == ObjectMapUpdate(created=(), updated=(), assignment=())
    assert om.objects == before


def test_object_map_input_errors_leave_the_map_unchanged() -> None:
    om, pose, pose_cov = _one_object_map()
    before = om.objects
    good = _det(h(np.array([4.0, 1.0]), pose), [1, 1, 1])
    with pytest.raises(ValueError, match=r"detections\[1\].confidences must have length 3 .*got length 2"):
        om.update([good, _det([2.0, 0.0], [0.5, 0.5])], pose, pose_cov, time=1.0)
    with pytest.raises(ValueError, match=r"detections\[0\].range must be >= MIN_RANGE = 0.001 \[m\], got 0.0"):
        om.update([_det([0.0, 0.0], [1, 1, 1]), good], pose, pose_cov, time=1.0)
    with pytest.raises(TypeError, match=r"detections\[0\] must be a Detection"):
        om.update([(2.0, 0.0)], pose, pose_cov, time=1.0)  # type: ignore[list-item]
    with pytest.raises(TypeError, match="detections must be a sequence of Detection"):
        om.update(good, pose, pose_cov, time=1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pose_mean must be finite"):
        om.update([good], [np.nan, 0.0, 0.0], pose_cov, time=1.0)
    with pytest.raises(ValueError, match="pose_cov must be positive semi-definite"):
        om.update([good], pose, np.diag([1.0, -1.0, 0.0]), time=1.0)
    with pytest.raises(ValueError, match="time must be finite, got nan"):
        om.update([good], pose, pose_cov, time=float("nan"))
    with pytest.raises(ValueError, match="range must be >= 0"):
        _det([-1.0, 0.0], [1, 1, 1])
    assert om.objects == before and om.next_id == 1


def test_object_map_constructor_errors() -> None:
    with pytest.raises(ValueError, match=r"classes must be unique, got duplicates \['a'\]"):
        ObjectMap(("a", "b", "a"))
    with pytest.raises(ValueError, match="classes must not be empty"):
        ObjectMap(())
    with pytest.raises(TypeError, match="classes must be a sequence of str"):
        ObjectMap("abc")
    with pytest.raises(ValueError, match="detector_model must have 2 classes"):
        ObjectMap(("a", "b"), detector_model=DirichletDetectorModel.symmetric(3))
    with pytest.raises(ValueError, match=r"gate_probability must lie in \(0, 1\), got 1.0"):
        ObjectMap(("a",), gate_probability=1.0)
    with pytest.raises(TypeError, match="merge must be a bool, got 'yes'"):
        ObjectMap(("a",), merge="yes")  # type: ignore[arg-type]
    assert ObjectMap(["a", "b"]).classes == ("a", "b")
    assert ObjectMap(["a", "b"]).detector_model == DirichletDetectorModel.symmetric(2)


def test_association_wraps_the_bearing_residual() -> None:
    """An object behind the robot (bearing near pi) matches a detection at bearing near -pi."""
    o = _mo(id=0, mean=[-3.0, 0.01], cov=np.eye(2) * 0.01, class_probs=[1.0])
    om = ObjectMap.from_objects(("a",), [o])
    res = om.update([_det([3.0, -np.pi + 0.01], [1.0])], [0.0, 0.0, 0.0], np.zeros((3, 3)), time=0.0)
    assert res.updated == (0,)
    assert np.linalg.norm(om[0].mean - [-3.0, 0.0]) < 0.05


# --------------------------------------------------------------------------- duplicates


POSE_COV = np.diag([0.03**2, 0.03**2, 0.01**2])


def _circle_pose(k: int, n: int) -> np.ndarray:
    """The robot's true pose at frame k of n: once round a 1.5 m circle, facing along it."""
    t = 2 * np.pi * k / n
    return np.array([1.5 * np.cos(t), 1.5 * np.sin(t), t + np.pi / 2])


def _noisy_frame(truth, true_pose, rng) -> tuple[list[Detection], np.ndarray]:
    """Detections of the objects at ``truth`` from the true pose, and the SLAM's pose estimate."""
    est_pose = true_pose + np.linalg.cholesky(POSE_COV) @ rng.standard_normal(3)
    dets = []
    for m in truth:
        z = h(np.asarray(m), true_pose) + np.linalg.cholesky(SD) @ rng.standard_normal(2)
        dets.append(_det([z[0], wrap(z[1])], rng.dirichlet([2.0, 1.0, 1.0])))
    return dets, est_pose


def _one_object_seen(n: int, seed: int, *, stop_at_duplicate: bool = False, **kw) -> tuple[int, int]:
    """(objects in the map, detections discarded) after n frames seeing one object."""
    rng = np.random.default_rng(seed)
    om = ObjectMap(("chair", "towel", "tv"), **kw)
    n_discarded = 0
    for k in range(n):
        dets, est_pose = _noisy_frame([(3.0, 1.0)], _circle_pose(k, n), rng)
        res = om.update(dets, est_pose, POSE_COV, time=float(k))
        n_discarded += len(res.discarded)
        if stop_at_duplicate and k > 0 and res.created:
            break
    return len(om), n_discarded


def test_one_object_seen_300_times_stays_one_object() -> None:
    """Monte Carlo: 20 runs of 300 noisy detections of one object (ranges 1.7 to 4.6 m).

    Expected: with the defaults a duplicate in 1 - (1 - 1e-5)^300 = 0.3 % of runs and about
    1 % of the detections discarded; with a single gate (the second disabled) a duplicate
    in 1 - 0.99^300 = 95 % of runs. (Measured over 200 runs: 0 % and 0.97 %; 95 %.)
    """
    runs = [_one_object_seen(300, seed) for seed in range(20)]
    assert sum(n_obj == 1 for n_obj, _ in runs) >= 19
    n_discarded = sum(d for _, d in runs)
    assert 30 <= n_discarded <= 100  # of 6000; expected 60 +- 8
    single = [_one_object_seen(300, seed, stop_at_duplicate=True, new_object_gate_probability=0.99)
              for seed in range(20)]
    assert sum(n_obj > 1 for n_obj, _ in single) >= 15  # the fix matters
    assert all(d == 0 for _, d in single)


@pytest.mark.parametrize("together", [True, False])
def test_two_nearby_objects_of_one_class_stay_two(together) -> None:
    """Two chairs 0.6 m apart, seen in every frame together, or alternately (then only the
    merge test, not the detector, tells them apart)."""
    rng = np.random.default_rng(7)
    truth = np.array([[3.0, 1.0], [3.6, 1.0]])
    om = ObjectMap(("chair", "towel", "tv"))
    n = 200
    for k in range(n):
        seen = truth if together else truth[k % 2:k % 2 + 1]
        dets, est_pose = _noisy_frame(seen, _circle_pose(k, n), rng)
        res = om.update(dets, est_pose, POSE_COV, time=float(k))
        assert res.merged == ()
    assert len(om) == 2
    near = sorted(int(np.argmin(np.linalg.norm(truth - o.mean, axis=1))) for o in om.objects)
    assert near == [0, 1]
    for o in om.objects:
        m = truth[np.argmin(np.linalg.norm(truth - o.mean, axis=1))]
        assert np.linalg.norm(o.mean - m) < 0.05 and o.n_observations > 0.9 * n / (1 if together else 2)
    # Mapped with small covariances, they stay apart too.
    objs = [_mo(id=i, mean=m, cov=np.eye(2) * 0.02**2, class_probs=[0.9, 0.05, 0.05])
            for i, m in enumerate(truth)]
    om2 = ObjectMap.from_objects(("chair", "towel", "tv"), objs)
    for k in range(40):
        dets, est_pose = _noisy_frame(truth[k % 2:k % 2 + 1], _circle_pose(k, 40), rng)
        res = om2.update(dets, est_pose, POSE_COV, time=float(k))
        assert res.created == () and res.merged == ()
    assert len(om2) == 2


# --------------------------------------------------------------------------- merging


MERGE_SD = np.diag([0.05**2, 0.0125**2])


def _duplicate_pair(**kw) -> tuple[MapObject, MapObject, Detection]:
    """A (id 0) and a duplicate D (id 1) 0.1 m apart, and a detection that D takes."""
    a = _mo(id=0, mean=[4.0, 0.0], cov=np.eye(2) * 0.0025, class_probs=[0.7, 0.2, 0.1],
            n_observations=50, last_seen=3.0)
    d = _mo(id=1, mean=[4.1, 0.0], cov=np.eye(2) * 0.01, class_probs=[0.4, 0.3, 0.3], room_id=4,
            last_seen=2.0, **kw)
    det = Detection(range=4.1, bearing=0.0, meas_cov=MERGE_SD, confidences=np.array([0.5, 0.3, 0.2]))
    return a, d, det


def _product(*beliefs: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Information-form product of Gaussians, with explicit inverses (independent of _fuse)."""
    info = sum(np.linalg.inv(c) for _, c in beliefs)
    cov = np.linalg.inv(info)
    return cov @ sum(np.linalg.inv(c) @ m for m, c in beliefs), cov


def _merge_d2(a: MapObject, b: MapObject) -> float:
    e = np.asarray(a.mean) - b.mean
    return float(e @ np.linalg.solve(a.cov + b.cov, e))


def test_merge_known_answer() -> None:
    a, d, det = _duplicate_pair()
    zero = np.zeros((3, 3))
    om = ObjectMap.from_objects(("a", "b", "c"), [a, d])
    # Preconditions, computed independently: D takes the detection, then D and A are
    # indistinguishable at the 0.99 level.
    pose = np.zeros(3)
    k1, _ = jacobians_fd(np.asarray(a.mean), pose)
    e = np.array([4.1, 0.0]) - h(np.asarray(a.mean), pose)
    d2_a = float(e @ np.linalg.solve(k1 @ a.cov @ k1.T + MERGE_SD, e))
    assert d2_a == pytest.approx(2.0) and d2_a < chi2.ppf(0.99, 2)  # A could take it, but ...
    mean_d, cov_d = update_object_position(d.mean, d.cov, pose, zero, [4.1, 0.0], MERGE_SD)
    np.testing.assert_allclose(mean_d, d.mean, atol=1e-12)  # ... to D its d2 is 0
    d_upd = _mo(id=1, mean=mean_d, cov=cov_d, class_probs=[1 / 3] * 3)
    assert _merge_d2(a, d_upd) < chi2.ppf(0.99, 2)

    res = om.update([det], [0.0, 0.0, 0.0], zero, time=5.0)
    assert res == ObjectMapUpdate(created=(), updated=(0,), assignment=(0,), merged=((0, 1),))
    assert len(om) == 1 and 1 not in om and om.next_id == 2
    o = om[0]
    mean, cov = _product((np.asarray(a.mean), np.asarray(a.cov)), (mean_d, cov_d))
    np.testing.assert_allclose(o.mean, mean, rtol=1e-12)
    np.testing.assert_allclose(o.cov, cov, rtol=1e-10)
    p_d = om.detector_model.update(d.class_probs, det.confidences)
    np.testing.assert_allclose(o.class_probs, a.class_probs * p_d / (a.class_probs @ p_d), rtol=1e-12)
    assert (o.n_observations, o.last_seen, o.room_id) == (52, 5.0, 4)

    # Without merging the duplicate stays.
    off = ObjectMap.from_objects(("a", "b", "c"), [a, d], merge=False)
    res = off.update([det], [0.0, 0.0, 0.0], zero, time=5.0)
    assert res.updated == (1,) and res.merged == () and len(off) == 2 and not off.merge


def test_merge_chains_and_reports_surviving_ids() -> None:
    """D merges with B (nearest) first; the result then with A. The product is order-free."""
    a, d, det = _duplicate_pair()
    b = _mo(id=2, mean=[4.2, 0.02], cov=np.eye(2) * 0.01, class_probs=[0.5, 0.3, 0.2], last_seen=1.0)
    om = ObjectMap.from_objects(("a", "b", "c"), [a, d, b])
    res = om.update([det], [0.0, 0.0, 0.0], np.zeros((3, 3)), time=5.0)
    assert res.merged == ((1, 2), (0, 1))
    assert res.updated == (0,) and res.assignment == (0,)
    assert [o.id for o in om.objects] == [0]
    mean_d, cov_d = update_object_position(d.mean, d.cov, [0, 0, 0], np.zeros((3, 3)), [4.1, 0.0], MERGE_SD)
    mean, cov = _product(*[(np.asarray(o.mean), np.asarray(o.cov)) for o in (a, b)], (mean_d, cov_d))
    np.testing.assert_allclose(om[0].mean, mean, rtol=1e-12)
    np.testing.assert_allclose(om[0].cov, cov, rtol=1e-10)
    assert om[0].n_observations == 53


def test_objects_seen_in_one_frame_are_never_merged() -> None:
    a, d, det = _duplicate_pair()
    zero = np.zeros((3, 3))
    om = ObjectMap.from_objects(("a", "b", "c"), [a, d])
    # Frame 1: the detector reports two objects, one at each.
    both = [Detection(range=4.0, bearing=0.0, meas_cov=MERGE_SD, confidences=np.array([0.5, 0.3, 0.2])), det]
    res = om.update(both, [0.0, 0.0, 0.0], zero, time=4.0)
    assert res.assignment == (0, 1) and res.merged == ()
    after = om.objects
    # Frame 2: only D's detection. The pair is indistinguishable, but was seen as two.
    res = om.update([det], [0.0, 0.0, 0.0], zero, time=5.0)
    assert res.updated == (1,) and res.merged == () and len(om) == 2
    # A map restored from the same objects has no such memory, and merges them.
    restored = ObjectMap.from_objects(("a", "b", "c"), after)
    assert restored.update([det], [0.0, 0.0, 0.0], zero, time=5.0).merged == ((0, 1),)


@pytest.mark.parametrize("merge", [True, False])
def test_a_class_gate_duplicate_does_not_capture_its_objects_detections(merge) -> None:
    """A sharp detector's confidently wrong detection fails the class gate of its object and
    starts a duplicate wherever it lies. Later detections are assigned by position *and*
    class: one that favours the object's class goes to the object even when it lies at the
    duplicate (the class term of the cost outweighs the small d2 difference), one that
    confirms the wrong class goes to the duplicate."""
    sharp = DirichletDetectorModel(alphas=np.ones((3, 3)) + 4 * np.eye(3))
    pose = np.zeros(3)
    a = _mo(id=0, mean=[3.0, 1.0], cov=np.eye(2) * 0.01**2, class_probs=[1 - 2e-12, 1e-12, 1e-12],
            n_observations=270)
    om = ObjectMap.from_objects(("a", "b", "c"), [a], detector_model=sharp, merge=merge)
    wrong = [0.02, 0.5, 0.48]
    assert sharp.update([1 / 3] * 3, wrong) @ a.class_probs < om.min_class_overlap
    res = om.update([_det(h(np.array([3.03, 1.0]), pose), wrong)], pose, POSE_COV, time=1.0)
    assert res.created == (1,)  # the duplicate
    favours_a = [0.6, 0.2, 0.2]
    at_dup = h(np.asarray(om[1].mean), pose)
    res = om.update([_det(at_dup, favours_a)], pose, POSE_COV, time=2.0)
    assert res.updated == (0,) and res.assignment == (0,)
    assert om[0].n_observations == 271 and om[1].n_observations == 1
    res = om.update([_det(at_dup, wrong)], pose, POSE_COV, time=3.0)
    assert res.updated == (1,) and om[1].n_observations == 2 and len(om) == 2


def test_class_incompatible_objects_are_not_merged() -> None:
    sharp = DirichletDetectorModel(alphas=np.ones((3, 3)) + 20 * np.eye(3))
    a, d, det = _duplicate_pair()
    a = _mo(**{**a.to_dict(), "class_probs": [0.9998, 1e-4, 1e-4]})
    d = _mo(**{**d.to_dict(), "class_probs": [1e-4, 0.9998, 1e-4]})
    det = Detection(range=4.1, bearing=0.0, meas_cov=MERGE_SD, confidences=np.array([0.1, 0.8, 0.1]))
    om = ObjectMap.from_objects(("a", "b", "c"), [a, d], detector_model=sharp)
    res = om.update([det], [0.0, 0.0, 0.0], np.zeros((3, 3)), time=5.0)
    assert res.updated == (1,) and res.merged == () and len(om) == 2
    # Disjoint class supports are never merged, even with the class gate off.
    a0 = _mo(**{**a.to_dict(), "class_probs": [1.0, 0.0, 0.0]})
    d0 = _mo(**{**d.to_dict(), "class_probs": [0.0, 1.0, 0.0]})
    lax = ObjectMap.from_objects(("a", "b", "c"), [a0, d0], detector_model=sharp, min_class_overlap=0.0)
    res = lax.update([det], [0.0, 0.0, 0.0], np.zeros((3, 3)), time=5.0)
    assert res.updated == (1,) and res.merged == () and len(lax) == 2


def test_gate_parameter_errors_and_defaults() -> None:
    with pytest.raises(ValueError, match=r"new_object_gate_probability must be >= gate_probability, got "
                       r"new_object_gate_probability=0.9 < gate_probability=0.99"):
        ObjectMap(("a",), new_object_gate_probability=0.9)
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(ValueError, match=r"new_object_gate_probability must (lie in \(0, 1\)|be finite)"):
            ObjectMap(("a",), new_object_gate_probability=bad)
    with pytest.raises(ValueError, match="new_object_gate_probability=0.995 < gate_probability=0.999"):
        ObjectMap.from_objects(("a",), [], gate_probability=0.999, new_object_gate_probability=0.995)
    om, pose, pose_cov = _one_object_map()
    det = _det(h(np.array([4.0, 1.0]), pose), [1, 1, 1])
    with pytest.raises(ValueError, match="new_object_gate_probability=0.5 < gate_probability=0.99"):
        associate([det], om.objects, pose, pose_cov, detector_model=om.detector_model,
                  new_object_gate_probability=0.5)
    with pytest.raises(ValueError, match=r"gate_probability must lie in \(0, 1\), got 0.0"):
        associate([det], om.objects, pose, pose_cov, detector_model=om.detector_model, gate_probability=0.0)
    # The default second gate is 0.99999, or the first gate if that is wider.
    assert ObjectMap(("a",)).new_object_gate_probability == 0.99999
    wide = ObjectMap(("a",), gate_probability=0.999999)
    assert wide.new_object_gate_probability == 0.999999 and wide.new_object_gate == wide.gate
    single = ObjectMap(("a",), new_object_gate_probability=0.99)
    assert single.new_object_gate == single.gate == pytest.approx(chi2.ppf(0.99, 2))
    assert ObjectMap.from_objects(("a",), [], new_object_gate_probability=0.9999).new_object_gate == (
        pytest.approx(chi2.ppf(0.9999, 2)))


def _pair_cost(det: Detection, obj: MapObject, pose: np.ndarray, pose_cov: np.ndarray,
               model: DirichletDetectorModel) -> tuple[float, float]:
    """(d2, class overlap) of one pair, computed independently of the association code
    (numerical Jacobians, explicit innovation covariance)."""
    m = np.asarray(obj.mean, float)
    eps = 1e-6
    k1 = np.column_stack([(h(m + eps * e, pose) - h(m - eps * e, pose)) / (2 * eps) for e in np.eye(2)])
    k2 = np.column_stack([(h(m, pose + eps * e) - h(m, pose - eps * e)) / (2 * eps) for e in np.eye(3)])
    s = k1 @ np.asarray(obj.cov) @ k1.T + k2 @ pose_cov @ k2.T + np.asarray(det.meas_cov)
    dz = np.array([det.range, det.bearing]) - h(m, pose)
    dz[1] = (dz[1] + np.pi) % (2 * np.pi) - np.pi
    q = model.update(np.full(model.n_classes, 1.0 / model.n_classes), det.confidences)
    return float(dz @ np.linalg.solve(s, dz)), float(q @ np.asarray(obj.class_probs))


@given(seed=st.integers(0, 2**31 - 1))
def test_clutter_assignment_is_the_joint_maximum_likelihood(seed) -> None:
    """Brute force over every assignment: in a cluster of small objects of different classes
    (all inside each other's gates), associate picks the feasible assignment with the most
    pairs and, among those, the least total d2 - 2 log(overlap)."""
    import itertools

    rng = np.random.default_rng(seed)
    n_cls = 5
    model = DirichletDetectorModel.symmetric(n_cls, 5.0)
    pose = np.array([0.0, 0.0, 0.2])
    objs = []
    for i in range(3):
        probs = np.full(n_cls, 0.02)
        probs[i] = 1.0 - 0.02 * (n_cls - 1)
        objs.append(_mo(id=i, mean=[2.0 + rng.uniform(-0.15, 0.15), 0.5 + rng.uniform(-0.15, 0.15)],
                        cov=np.eye(2) * 0.02**2, class_probs=probs))
    dets = []
    for i in rng.permutation(3):
        z = h(np.asarray(objs[i].mean) + rng.normal(0, 0.05, 2), pose)
        dets.append(Detection(range=z[0], bearing=z[1], meas_cov=np.diag([8e-4, 0.01]),
                              confidences=model.sample(int(i), rng=rng)))
    gate = chi2.ppf(0.99, 2)
    cost = np.full((3, 3), np.inf)
    for a, d in enumerate(dets):
        for b, o in enumerate(objs):
            d2, ov = _pair_cost(d, o, pose, POSE_COV, model)
            if d2 <= gate and ov >= DEFAULT_MIN_CLASS_OVERLAP:
                cost[a, b] = d2 - 2.0 * np.log(ov)
    best = None
    for perm in itertools.permutations(range(3)):
        pairs = [(a, perm[a]) for a in range(3) if np.isfinite(cost[a, perm[a]])]
        key = (-len(pairs), sum(cost[a, b] for a, b in pairs))
        if best is None or key < best[0]:
            best = (key, dict(pairs))
    got = associate(dets, objs, pose, POSE_COV, detector_model=model).tolist()
    assert best is not None
    got_pairs = {a: b for a, b in enumerate(got) if b >= 0}
    got_key = (-len(got_pairs), sum(cost[a, b] for a, b in got_pairs.items()))
    assert got_key[0] == best[0][0]
    assert got_key[1] == pytest.approx(best[0][1], rel=1e-6, abs=1e-6)


def test_with_room_copies_without_changing_the_belief() -> None:
    o = MapObject(id=3, mean=[1.0, 2.0], cov=[[0.02, 0.01], [0.01, 0.03]], class_probs=[0.2, 0.8],
                  n_observations=4, last_seen=2.5)
    assert o.with_room(0) is o  # unchanged: no copy
    p = o.with_room(7)
    assert p.room_id == 7 and o.room_id == 0
    assert p == MapObject(id=3, mean=[1.0, 2.0], cov=[[0.02, 0.01], [0.01, 0.03]],
                          class_probs=[0.2, 0.8], room_id=7, n_observations=4, last_seen=2.5)
    with pytest.raises(ValueError, match="room_id"):
        o.with_room(-1)
    with pytest.raises(TypeError, match="room_id"):
        o.with_room(1.5)  # type: ignore[arg-type]


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(1e-6, 1e3))
def test_property_two_by_two_covariance_check_agrees_with_eigvalsh(a, b, d, scale) -> None:
    """The closed-form 2x2 test accepts exactly the matrices whose eigvalsh is above the
    tolerance (away from the tolerance itself, where rounding may go either way)."""
    from semsearch._validation import check_covariance

    m = scale * np.array([[a, b], [b, d]])
    low = np.linalg.eigvalsh(m)[0]
    tol = 1e-12 * max(float(np.max(np.abs(m))), 1e-300)
    if abs(low - tol) < 1e-9 * max(scale, 1.0):
        return
    if low > tol:
        np.testing.assert_array_equal(check_covariance("cov", m, 2, allow_singular=False), m)
    else:
        with pytest.raises(ValueError, match="cov must be positive definite"):
            check_covariance("cov", m, 2, allow_singular=False)
