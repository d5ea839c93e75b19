"""The conformance checkers accept the defaults and reject broken plug-ins."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from semsearch.mapping.frontiers import FrontierEdge, detect_frontiers, detect_frontiers_canny
from semsearch.mapping.visibility import visibility_region
from semsearch.planning.rewards import expected_reward, gaussian_reward, position_kernel
from semsearch.testing import check_frontier_detector, check_reward_builder, check_visibility_model


def test_defaults_conform():
    check_frontier_detector(detect_frontiers)
    check_frontier_detector(detect_frontiers_canny)
    check_visibility_model(visibility_region)
    check_visibility_model(lambda g, p, a, b: visibility_region(g, p, a, b, block_unknown=False))
    check_reward_builder(gaussian_reward)
    check_reward_builder(gaussian_reward, rng=np.random.default_rng(99))
    check_reward_builder(lambda w, cov, res: expected_reward(w, position_kernel(cov, res, n_sigma=4.0)))


# --------------------------------------------------------------------------- frontier detectors


def _shift(edges, dr):
    return [
        FrontierEdge(cells=e.cells + np.array([dr, 0]), centroid=e.centroid + np.array([dr, 0]), centroid_xy=e.centroid_xy,
                     room_id=e.room_id)
        for e in edges
    ]


def _counter_detector():
    count = itertools.count()

    def detector(grid, rooms=None, min_size=15):
        edges = detect_frontiers(grid, rooms, min_size)
        return edges[: max(len(edges) - next(count) % 2, 0)]

    return detector


def _mutating_detector(grid, rooms=None, min_size=15):
    if rooms is not None:
        rooms[0, 0] = 99
    return detect_frontiers(grid, rooms, min_size)


def _with_room(value):
    def detector(grid, rooms=None, min_size=15):
        return [FrontierEdge(cells=e.cells, centroid=e.centroid, centroid_xy=e.centroid_xy, room_id=value)
                for e in detect_frontiers(grid, rooms, min_size)]

    return detector


def _bad_centroid(grid, rooms=None, min_size=15):
    return [FrontierEdge(cells=e.cells, centroid=e.centroid + 50.0, centroid_xy=e.centroid_xy,
                         room_id=e.room_id) for e in detect_frontiers(grid, rooms, min_size)]


def _duplicated(grid, rooms=None, min_size=15):
    edges = detect_frontiers(grid, rooms, min_size)
    return edges + edges[:1]


def _all_free_touching(grid, rooms=None, min_size=15):
    """Ignores min_size: returns every frontier component."""
    return detect_frontiers(grid, rooms, 1)


BROKEN_DETECTORS = [
    (lambda g, r=None, m=15: None, TypeError, "must return a sequence"),
    (lambda g, r=None, m=15: [e.cells for e in detect_frontiers(g, r, m)], TypeError, "expected FrontierEdge"),
    (lambda g, r=None, m=15: [], ValueError, "found no frontier edge"),
    (lambda g, r=None, m=15: _shift(detect_frontiers(g, r, m), 1), ValueError, "not free|off the grid"),
    (_all_free_touching, ValueError, "min_size"),
    (_duplicated, ValueError, "shares cells"),
    (_counter_detector(), ValueError, "deterministic"),
    (_mutating_detector, ValueError, "must not modify rooms"),
    (_with_room(42), ValueError, "room_id 42 is not a label"),
    (_bad_centroid, ValueError, "centroid"),
]


@pytest.mark.parametrize(("detector", "exc", "match"), BROKEN_DETECTORS)
def test_broken_detectors_are_rejected(detector, exc, match):
    with pytest.raises(exc, match=match):
        check_frontier_detector(detector)


def test_a_detector_that_finds_frontiers_in_known_maps_is_rejected():
    def detector(grid, rooms=None, min_size=15):
        data = np.asarray(grid.data)
        if (data == -1).any():
            return detect_frontiers(grid, rooms, min_size)
        free = np.argwhere(data == 0)[:min_size]
        return [FrontierEdge(cells=free, centroid=free.mean(0), centroid_xy=np.zeros(2))]

    with pytest.raises(ValueError, match="has no unknown cell"):
        check_frontier_detector(detector)


# --------------------------------------------------------------------------- visibility models


def _annulus_only(grid, p, d_min, d_max):
    """Ignores walls: every free cell in range."""
    rc = np.argwhere(np.ones(grid.shape, bool))
    d = np.hypot(*(grid.cell_to_world(rc) - np.asarray(p)).T).reshape(grid.shape)
    return (d >= d_min) & (d <= d_max) & (np.asarray(grid.data) == 0)


def _flickering_model():
    count = itertools.count()

    def model(grid, p, d_min, d_max):
        out = visibility_region(grid, p, d_min, d_max)
        if next(count) % 2:
            out[np.nonzero(out)[0][:1], np.nonzero(out)[1][:1]] = False
        return out

    return model


BROKEN_MODELS = [
    (lambda g, p, a, b: visibility_region(g, p, a, b).astype(np.uint8), TypeError, "bool ndarray"),
    (lambda g, p, a, b: visibility_region(g, p, a, b)[:-1], ValueError, "grid's shape"),
    (lambda g, p, a, b: visibility_region(g, p, a, b) | (np.asarray(g.data) == 1), ValueError, "non-free"),
    (lambda g, p, a, b: visibility_region(g, p, 0.0, 2 * b), ValueError, "outside the range"),
    (_annulus_only, ValueError, "sees through a wall"),
    (_flickering_model(), ValueError, "deterministic"),
]


@pytest.mark.parametrize(("model", "exc", "match"), BROKEN_MODELS)
def test_broken_visibility_models_are_rejected(model, exc, match):
    with pytest.raises(exc, match=match):
        check_visibility_model(model)


# --------------------------------------------------------------------------- reward builders


def _mutating_builder(w, cov, res):
    out = gaussian_reward(w, cov, res)
    w[...] = 0.0
    return out


BROKEN_BUILDERS = [
    (lambda w, c, r: gaussian_reward(w, c, r).astype(np.float32), TypeError, "float64 ndarray"),
    (lambda w, c, r: gaussian_reward(w, c, r)[1:], ValueError, "weights' shape"),
    (lambda w, c, r: gaussian_reward(w, c, r) - 1e-3, ValueError, ">= 0"),
    (lambda w, c, r: gaussian_reward(w, c, r) + 1e-3, ValueError, "zero reward for zero weights"),
    (lambda w, c, r: gaussian_reward(w, c, r) ** 2, ValueError, "linear"),
    (lambda w, c, r: 0.5 * gaussian_reward(w, c, r), ValueError, "total weight"),
    (lambda w, c, r: 3.0 * gaussian_reward(w, c, r), ValueError, "exceeds the largest weight"),
    (lambda w, c, r: np.roll(gaussian_reward(w, c, r), 1, axis=0), ValueError, "at that cell"),
    (_mutating_builder, ValueError, "must not modify"),
]


@pytest.mark.parametrize(("builder", "exc", "match"), BROKEN_BUILDERS)
def test_broken_reward_builders_are_rejected(builder, exc, match):
    with pytest.raises(exc, match=match):
        check_reward_builder(builder)


def test_not_callable():
    for check in (check_frontier_detector, check_visibility_model, check_reward_builder):
        with pytest.raises(TypeError, match="must be callable"):
            check(42)  # type: ignore[arg-type]
