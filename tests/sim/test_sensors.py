"""Range sensor and object detector against their definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.raycast import cast_rays
from semsearch.sim.sensors import (
    DEFAULT_TRUE_CLASS_ALPHA,
    DetectorConfig,
    ObjectDetector,
    RangeSensorConfig,
    beam_angles,
    scan,
)

from ._worlds import two_room_world

CLASSES = ["Television", "Sofa", "Toilet", "Bed"]  # TVStand is not recognised


def test_scan_matches_ray_casting_plus_noise():
    world = two_room_world()
    cfg = RangeSensorConfig(n_beams=90, max_range=4.0, range_noise_std=0.01)
    pose = np.array([1.5, 1.5, 0.3])
    a1, r1 = scan(world.occupancy, pose, cfg, rng=np.random.default_rng(5))
    _, r2 = scan(world.occupancy, pose, cfg, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(r1, r2)
    truth = cast_rays(world.occupancy, pose[:2], a1 + pose[2], 4.0)
    hit = truth < 4.0
    np.testing.assert_array_equal(np.isnan(r1), ~hit)
    res = r1[hit] - truth[hit]
    assert abs(res.mean()) < 0.004 and res.std() == pytest.approx(0.01, rel=0.3)
    assert beam_angles(cfg).shape == (90,)


def brute_visible(world, pose, obj, parent, fov, rmin, rmax):
    """Independent check: sample the segment; visible if it reaches a footprint cell first."""
    d = obj.xy - pose[:2]
    r = math.hypot(*d)
    b = math.atan2(d[1], d[0]) - pose[2]
    b = math.atan2(math.sin(b), math.cos(b))
    if not (rmin <= r <= rmax and abs(b) <= fov / 2):
        return False
    occ = world.occupancy
    res = occ.resolution
    t = np.linspace(0.0, 1.0, int(r / (res / 20)) + 2)
    pts = pose[:2] + t[:, None] * d
    rc = occ.world_to_cell(pts)
    centres = occ.cell_to_world(rc)
    inside = np.zeros(len(pts), bool)
    for o in (obj, parent):
        if o is None:
            continue
        half = np.maximum(o.size / 2, 0.75 * res)
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        u = (centres[:, 0] - o.xy[0]) * c + (centres[:, 1] - o.xy[1]) * s
        v = -(centres[:, 0] - o.xy[0]) * s + (centres[:, 1] - o.xy[1]) * c
        inside |= (np.abs(u) <= half[0]) & (np.abs(v) <= half[1])
    blocked = occ.data[rc[:, 0], rc[:, 1]] != 0
    first_in = np.argmax(inside) if inside.any() else len(pts)
    first_block = np.argmax(blocked) if blocked.any() else len(pts)
    return first_in <= first_block


def brute_agreement(world, det, by_id, pose, seen):
    """How many of the detector's objects :func:`brute_visible` agrees on, out of how many."""
    agree = 0
    for k, oid in enumerate(det.object_ids):
        o = by_id[int(oid)]
        agree += brute_visible(world, pose, o, by_id.get(o.parent), math.pi / 2, 0.1, 5.0) == seen[k]
    return agree, len(det.object_ids)


def test_no_detection_through_walls_or_outside_the_view():
    world = two_room_world()
    det = ObjectDetector(world, CLASSES)
    by_id = {o.id: o for o in world.objects}
    tv = by_id[3]
    rng = np.random.default_rng(0)
    free = np.argwhere(world.free_mask())
    poses = world.occupancy.cell_to_world(free[rng.choice(len(free), 1500)])
    poses = np.column_stack((poses, rng.uniform(-np.pi, np.pi, len(poses))))
    agree = total = tv_seen_from_room1 = 0
    for pose in poses:
        dets, ids = det.detect(pose, rng=rng)
        assert len(dets) == len(ids)
        seen = det.visible(pose)
        a, n = brute_agreement(world, det, by_id, pose, seen)
        agree += a
        total += n
        for oid in ids:
            o = by_id[oid]
            d = o.xy - pose[:2]
            b = math.atan2(d[1], d[0]) - pose[2]
            assert abs(math.atan2(math.sin(b), math.cos(b))) <= math.pi / 4 + 1e-12  # inside the FOV
            assert 0.1 <= math.hypot(*d) <= 5.0  # inside the range
            if pose[0] < 2.95 and o.xy[0] > 3.05:  # across the wall: only through the door
                y_at_wall = pose[1] + (3.0 - pose[0]) * d[1] / d[0]
                assert 1.2 < y_at_wall < 2.0, (pose, oid)
                tv_seen_from_room1 += oid == tv.id
        assert 2 not in ids  # TVStand is not a recognised class
    assert agree / total >= 0.99
    assert tv_seen_from_room1 > 0  # the door does let it through sometimes


def test_detection_noise_matches_the_configured_covariance():
    world = two_room_world()
    cfg = DetectorConfig()
    det = ObjectDetector(world, CLASSES, cfg)
    pose = np.array([4.2, 1.5, 0.0])  # the TV 1.4 m ahead
    rng = np.random.default_rng(7)
    tv = next(o for o in world.objects if o.cls == "Television")
    d = tv.xy - pose[:2]
    truth = np.array([math.hypot(*d), math.atan2(d[1], d[0]) - pose[2]])
    z = []
    for _ in range(3000):
        dets, ids = det.detect(pose, rng=rng)
        k = ids.index(tv.id)
        z.append(dets[k].z)
        np.testing.assert_array_equal(dets[k].meas_cov, np.diag([8e-4, 0.01]))
    res = np.array(z) - truth
    res[:, 1] = np.arctan2(np.sin(res[:, 1]), np.cos(res[:, 1]))
    m2 = np.einsum("ni,ij,nj->n", res, np.linalg.inv(cfg.meas_cov), res)
    n = len(m2)
    # sum of Mahalanobis distances ~ chi2(2n); two-sided test at 0.1 %
    p = stats.chi2.cdf(m2.sum(), 2 * n)
    assert 0.0005 < p < 0.9995, (m2.mean(), p)
    # and the distribution of each one is chi2(2) (Kolmogorov-Smirnov)
    assert stats.kstest(m2, stats.chi2(2).cdf).pvalue > 0.001
    assert abs(np.corrcoef(res.T)[0, 1]) < 0.06


def test_class_filter_misses_and_false_positives():
    world = two_room_world()
    pose = np.array([4.2, 1.5, 0.0])
    only_sofa = ObjectDetector(world, ["Sofa"])
    assert only_sofa.detect(pose, rng=np.random.default_rng(0))[1] == []
    rng = np.random.default_rng(1)
    missy = ObjectDetector(world, CLASSES, DetectorConfig(miss_probability=0.3))
    hits = sum(len(missy.detect(pose, rng=rng)[1]) for _ in range(2000))
    assert hits / 2000 == pytest.approx(0.7, abs=0.04)
    noisy = ObjectDetector(world, CLASSES, DetectorConfig(false_positive_rate=0.5))
    fps = [noisy.detect(pose, rng=rng)[1].count(-1) for _ in range(2000)]
    assert np.mean(fps) == pytest.approx(0.5, abs=0.05)
    with pytest.raises(ValueError, match="classes must be"):
        ObjectDetector(world, [])


def test_default_concentration_confirms_within_a_few_frames_but_not_one():
    """Monte Carlo of the documented choice: posterior > 0.99 within a few frames, never
    from the first frame alone (over a house-sized vocabulary and more)."""
    n_classes = 172  # the shipped knowledge base's vocabulary
    model = DirichletDetectorModel.symmetric(n_classes, DEFAULT_TRUE_CLASS_ALPHA)
    rng = np.random.default_rng(11)
    frames = []
    for _ in range(150):
        true = int(rng.integers(n_classes))
        post = np.full(n_classes, 1.0 / n_classes)
        n_frames = 1000
        for k in range(1, 101):
            post = model.update(post, model.sample(true, rng=rng))
            if post[true] > 0.99:
                n_frames = k
                break
        frames.append(n_frames)
    frames = np.array(frames)
    assert np.median(frames) <= 4 and np.mean(frames <= 8) >= 0.95
    assert frames.min() >= 2
    # the authors' 1.1 would not do it within 100 frames
    weak = DirichletDetectorModel.symmetric(n_classes, 1.1)
    post = np.full(n_classes, 1.0 / n_classes)
    for _ in range(100):
        post = weak.update(post, weak.sample(0, rng=rng))
    assert post[0] < 0.99


def test_detector_on_a_procthor_house(shared_data):
    """On a real house: every detection passes the brute-force line-of-sight check."""
    from semsearch.sim import World

    world = World.from_procthor(shared_data / "procthor" / "houses" / "zg_houses20_0.json", 0.05)
    classes = sorted({o.cls for o in world.objects})
    det = ObjectDetector(world, classes)
    by_id = {o.id: o for o in world.objects}
    rng = np.random.default_rng(4)
    n_det = agree = total = 0
    for _ in range(300):
        pose = world.sample_start(rng)
        seen = det.visible(pose)
        a, n = brute_agreement(world, det, by_id, pose, seen)
        agree += a
        total += n
        n_det += int(seen.sum())
    assert n_det > 100 and agree / total >= 0.99
