"""Goal forming: the three threshold regimes, FAILED, the ablation switches, rooms and plug-ins."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from semsearch.mapping import FusedMap, MapObject, OccupancyGrid
from semsearch.mapping.frontiers import detect_frontiers, detect_frontiers_canny
from semsearch.mapping.visibility import visibility_region
from semsearch.params import SearchParams
from semsearch.planning.goals import (
    UNIFORM_ROOM_PROBABILITY,
    Goal,
    MissionStatus,
    object_target_probabilities,
    room_target_probabilities,
    select_goal,
)
from semsearch.planning.rewards import (
    frontier_reward,
    gaussian_reward,
    position_kernel,
    uniform_frontier_reward,
)

CLASSES = ("tv", "couch", "toilet")
RES = 0.1
POSE_COV = np.diag([0.02, 0.01, 0.05])


class SpyPrior:
    """0.9 in a room with a couch, 0.1 with a toilet, 0.3 otherwise; records its calls."""

    def __init__(self):
        self.calls = []

    def target_probability(self, target, evidence=()):
        ev = set(evidence)
        self.calls.append((target, frozenset(ev)))
        return 0.9 if "couch" in ev else 0.1 if "toilet" in ev else 0.3


class ExplodingPrior:
    def target_probability(self, target, evidence=()):
        raise AssertionError("the prior must not be queried")


def two_room_map(*, unknown: bool = True) -> tuple[OccupancyGrid, np.ndarray]:
    """40 x 60 cells: room 1 (rows 0-19) and room 2 (rows 21-39), a wall with a door at row 20,
    unknown space east of column 49 (one frontier edge per room)."""
    data = np.zeros((40, 60), np.int8)
    data[20, :] = 1
    data[20, 10:14] = 0
    if unknown:
        data[:, 50:] = -1
    else:
        data[:, 50:] = 1
    rooms = np.zeros((40, 60), np.int32)
    rooms[:20, :50] = 1
    rooms[21:, :50] = 2
    rooms[20, 10:14] = 1
    return OccupancyGrid(data=data, resolution=RES), rooms


def make_map(p_tv: float | None, *, unknown: bool = True, enclosed: bool = False) -> FusedMap:
    grid, rooms = two_room_map(unknown=unknown)
    objects = []
    if p_tv is not None:
        mean = [2.05, 1.05]
        if enclosed:  # boxed in by walls: no free cell sees it
            data = np.array(grid.data)
            data[8:13, 18:23] = 1
            data[10, 20] = 0
            grid = grid.with_data(data)
        objects.append(
            MapObject(id=7, mean=np.array(mean), cov=np.eye(2) * 0.01,
                      class_probs=np.array([p_tv, 0.0, 1.0 - p_tv]), room_id=1)
        )
    objects.append(MapObject(id=3, mean=np.array([1.0, 3.0]), cov=np.eye(2) * 0.01,
                             class_probs=np.array([0.0, 0.8, 0.2]), room_id=2))
    return FusedMap(grid=grid, classes=CLASSES, objects=tuple(objects), rooms=rooms)


def union_mask(edges, shape):
    m = np.zeros(shape, bool)
    for e in edges:
        m[e.cells[:, 0], e.cells[:, 1]] = True
    return m


# --------------------------------------------------------------------------- the three regimes

REGIMES = [
    # p_I(c_T) of the object of interest, expected status (epsilon 0.01, tau 0.5)
    (0.0, MissionStatus.EXPLORE),
    (0.2, MissionStatus.EXPLORE),
    (0.5, MissionStatus.EXPLORE),  # p <= tau explores
    (0.5000001, MissionStatus.REDUCE_UNCERTAINTY),
    (0.8, MissionStatus.REDUCE_UNCERTAINTY),
    (0.99, MissionStatus.REDUCE_UNCERTAINTY),  # p <= 1 - epsilon is not done
    (0.9900001, MissionStatus.DONE),
    (1.0, MissionStatus.DONE),
]


@pytest.mark.parametrize(("p_tv", "status"), REGIMES)
def test_three_regimes(p_tv, status):
    fused = make_map(p_tv)
    goal = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV)
    assert goal.status is status
    # Object 3 (a couch) has p(tv) = 0: object 7 is the object of interest (the first on ties).
    assert goal.object_id == 7
    assert goal.object_probability == pytest.approx(p_tv)
    cov = POSE_COV[:2, :2]
    if status is MissionStatus.EXPLORE:
        edges = detect_frontiers(fused.grid, fused.rooms, 15)
        assert len(goal.edges) == len(edges) == 2
        assert all(a == b for a, b in zip(goal.edges, edges))
        np.testing.assert_array_equal(goal.target_mask, union_mask(edges, fused.grid.shape))
        # room 1 holds the toilet-tv object: evidence {"toilet"} (p = 1 - p_tv > 0.5) or {"tv"}
        assert goal.edge_probabilities.tolist() == [0.1 if 1 - p_tv > 0.5 else 0.3, 0.9]
        expected = frontier_reward(edges, goal.edge_probabilities, position_kernel(cov, RES), shape=(40, 60))
        np.testing.assert_allclose(goal.reward, expected, rtol=1e-12, atol=1e-15)
    elif status is MissionStatus.REDUCE_UNCERTAINTY:
        region = visibility_region(fused.grid, [2.05, 1.05], 0.1, 5.0)
        np.testing.assert_array_equal(goal.target_mask, region)
        np.testing.assert_allclose(goal.reward, gaussian_reward(region.astype(float), cov, RES), atol=1e-15)
        assert goal.edges == () and goal.edge_probabilities.shape == (0,)
    else:
        assert not goal.target_mask.any() and not goal.reward.any()
    assert goal.target_mask.dtype == np.bool_ and goal.reward.dtype == np.float64
    assert not goal.target_mask.flags.writeable and not goal.reward.flags.writeable
    assert goal.reason


def test_no_object_explores():
    grid, rooms = two_room_map()
    fused = FusedMap(grid=grid, classes=CLASSES, rooms=rooms)
    goal = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV)
    assert goal.status is MissionStatus.EXPLORE and goal.object_id is None
    assert goal.object_probability == 0.0
    assert goal.edge_probabilities.tolist() == [0.3, 0.3]  # no evidence anywhere


def test_thresholds_come_from_params():
    fused = make_map(0.6)
    assert select_goal(fused, "tv", SpyPrior(), SearchParams(tau=0.7), POSE_COV).status is MissionStatus.EXPLORE
    assert select_goal(fused, "tv", SpyPrior(), SearchParams(epsilon=0.45), POSE_COV).status is MissionStatus.DONE


# --------------------------------------------------------------------------- FAILED and fallbacks

FALLBACKS = [
    # (p_tv or None, unknown space?, enclosed object?, use_uncertainty_reduction, expected)
    (None, False, False, True, MissionStatus.FAILED),  # nothing to explore, no candidate
    (0.3, False, False, True, MissionStatus.REDUCE_UNCERTAINTY),  # explore wanted, candidate left
    (0.005, False, False, True, MissionStatus.FAILED),  # p <= epsilon: ruled out
    (0.3, False, False, False, MissionStatus.FAILED),  # Method-UR: no fallback
    (0.7, False, False, False, MissionStatus.FAILED),
    (0.7, True, True, True, MissionStatus.EXPLORE),  # V empty: explore instead
    (0.7, False, True, True, MissionStatus.FAILED),  # V empty and no frontier
    (0.995, False, True, True, MissionStatus.DONE),  # done needs neither
]


@pytest.mark.parametrize(("p_tv", "unknown", "enclosed", "use_ur", "status"), FALLBACKS)
def test_failed_and_fallbacks(p_tv, unknown, enclosed, use_ur, status):
    fused = make_map(p_tv, unknown=unknown, enclosed=enclosed)
    if p_tv is None:
        fused = FusedMap(grid=fused.grid, classes=CLASSES, rooms=fused.rooms)
    params = SearchParams(use_uncertainty_reduction=use_ur)
    goal = select_goal(fused, "tv", SpyPrior(), params, POSE_COV)
    assert goal.status is status, goal.reason
    if status is MissionStatus.FAILED:
        assert not goal.target_mask.any() and not goal.reward.any()
        assert "no frontier edge" in goal.reason
    if status is MissionStatus.REDUCE_UNCERTAINTY:
        assert goal.target_mask.any() and goal.reward.max() > 0


def test_small_frontiers_do_not_count():
    grid, rooms = two_room_map(unknown=False)
    data = np.array(grid.data)
    data[5:8, 30:33] = -1  # a 3 x 3 unknown pocket: a 16-cell frontier ring
    fused = FusedMap(grid=grid.with_data(data), classes=CLASSES, rooms=rooms)
    assert select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV).status is MissionStatus.EXPLORE
    params = SearchParams(delta=17)
    assert select_goal(fused, "tv", SpyPrior(), params, POSE_COV).status is MissionStatus.FAILED


# --------------------------------------------------------------------------- ablations


@pytest.mark.parametrize(("p_tv", "status"), REGIMES)
def test_method_s_changes_only_the_room_probabilities(p_tv, status):
    fused = make_map(p_tv)
    base = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV)
    abl = select_goal(fused, "tv", ExplodingPrior(), SearchParams(use_semantic_prior=False), POSE_COV)
    assert abl.status is base.status is status
    assert (abl.object_id, abl.object_probability) == (base.object_id, base.object_probability)
    np.testing.assert_array_equal(abl.target_mask, base.target_mask)
    if status is MissionStatus.EXPLORE:
        from semsearch.prior import SemanticPrior

        assert UNIFORM_ROOM_PROBABILITY == SemanticPrior.uniform().target_probability("tv")
        assert abl.edge_probabilities.tolist() == [UNIFORM_ROOM_PROBABILITY] * len(base.edges)
        kernel = position_kernel(POSE_COV[:2, :2], RES)
        np.testing.assert_allclose(
            abl.reward, uniform_frontier_reward(abl.edges, kernel, shape=(40, 60)), rtol=1e-12, atol=1e-15
        )
        assert not np.allclose(abl.reward, base.reward)  # the prior mattered in the base run
    else:
        np.testing.assert_array_equal(abl.reward, base.reward)


@pytest.mark.parametrize(("p_tv", "status"), REGIMES)
def test_method_ur_never_reduces_uncertainty(p_tv, status):
    fused = make_map(p_tv)
    base = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV)
    abl = select_goal(fused, "tv", SpyPrior(), SearchParams(use_uncertainty_reduction=False), POSE_COV)
    assert (abl.object_id, abl.object_probability) == (base.object_id, base.object_probability)
    if status is MissionStatus.REDUCE_UNCERTAINTY:
        assert abl.status is MissionStatus.EXPLORE
        explore = select_goal(make_map(0.2), "tv", SpyPrior(), SearchParams(), POSE_COV)
        np.testing.assert_array_equal(abl.target_mask, explore.target_mask)
    else:
        assert abl.status is base.status
        np.testing.assert_array_equal(abl.target_mask, base.target_mask)
        np.testing.assert_array_equal(abl.reward, base.reward)
        np.testing.assert_array_equal(abl.edge_probabilities, base.edge_probabilities)


# --------------------------------------------------------------------------- rooms and names


def test_room_evidence_uses_lambda_and_one_query_per_room():
    fused = make_map(0.3)  # object 7 in room 1: toilet 0.7; object 3 in room 2: couch 0.8
    spy = SpyPrior()
    goal = select_goal(fused, "tv", spy, SearchParams(), POSE_COV)
    assert goal.edge_probabilities.tolist() == [0.1, 0.9]
    assert sorted(spy.calls, key=lambda c: sorted(c[1])) == [("tv", frozenset({"couch"})), ("tv", frozenset({"toilet"}))]
    spy = SpyPrior()
    goal = select_goal(fused, "tv", spy, SearchParams(lambda_=0.75), POSE_COV)  # toilet 0.7 no longer counts
    assert goal.edge_probabilities.tolist() == [0.3, 0.9]
    assert ("tv", frozenset()) in spy.calls


def test_room_target_probabilities_directly():
    fused = make_map(0.3)
    assert room_target_probabilities(fused, "tv", SpyPrior(), [1, 2, 5]) == {1: 0.1, 2: 0.9, 5: 0.3}
    assert room_target_probabilities(
        fused, "tv", ExplodingPrior(), [1, 2], SearchParams(use_semantic_prior=False)
    ) == {1: 0.5, 2: 0.5}

    class Bad:
        def target_probability(self, target, evidence=()):
            return 1.5

    with pytest.raises(ValueError, match=r"must lie in \[0, 1\], got 1.5"):
        room_target_probabilities(fused, "tv", Bad(), [1])


def test_with_the_default_semantic_prior_and_aliases():
    from semsearch.prior import SemanticPrior

    prior = SemanticPrior.default()
    fused = make_map(0.3)
    # "Television" is not a map class; the prior maps it and the map's "tv" onto one class.
    goal = select_goal(fused, "Television", prior, SearchParams(), POSE_COV)
    assert goal.status is MissionStatus.EXPLORE and goal.object_probability == pytest.approx(0.3)
    by_room = dict(zip([e.room_id for e in goal.edges], goal.edge_probabilities))
    assert by_room[2] == prior.target_probability("Television", {"couch"})
    assert by_room[1] == prior.target_probability("Television", {"toilet"})
    assert by_room[2] > by_room[1]  # a TV is likelier in the room with the couch
    np.testing.assert_array_equal(object_target_probabilities(fused, "Television", prior), [0.3, 0.0])


def test_unknown_target_is_a_clear_error():
    fused = make_map(0.3)
    with pytest.raises(ValueError, match=r"target must be one of the map's classes .* got 'giraffe'"):
        select_goal(fused, "giraffe", SpyPrior(), SearchParams(), POSE_COV)
    from semsearch.prior import SemanticPrior

    with pytest.raises(ValueError, match="got 'giraffe'"):
        select_goal(fused, "giraffe", SemanticPrior.uniform(), SearchParams(), POSE_COV)


# --------------------------------------------------------------------------- covariance and plug-ins


def test_pose_covariance_is_rotated_into_the_grid_axes():
    seen = []

    def spy_builder(weights, cov_xy, resolution):
        seen.append(np.array(cov_xy))
        return gaussian_reward(weights, cov_xy, resolution)

    fused = make_map(0.2)
    turned = replace(fused.grid, origin=(0.0, 0.0, math.pi / 2))
    fused_t = FusedMap(grid=turned, classes=CLASSES, objects=fused.objects, rooms=fused.rooms)
    select_goal(fused_t, "tv", SpyPrior(), SearchParams(), np.diag([0.04, 0.01]), reward_builder=spy_builder)
    np.testing.assert_allclose(seen[-1], np.diag([0.01, 0.04]), atol=1e-15)
    a = select_goal(fused, "tv", SpyPrior(), SearchParams(), np.diag([0.04, 0.01, 0.3]))
    b = select_goal(fused, "tv", SpyPrior(), SearchParams(), np.diag([0.04, 0.01]))
    np.testing.assert_array_equal(a.reward, b.reward)


def test_plug_ins_are_used():
    fused = make_map(0.2)
    g = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV, frontier_detector=detect_frontiers_canny)
    assert g.status is MissionStatus.EXPLORE and g.edges
    fused = make_map(0.8)
    calls = []

    def tiny_model(grid, point_xy, d_min, d_max):
        calls.append((tuple(point_xy), d_min, d_max))
        m = np.zeros(grid.shape, bool)
        m[5, 5] = True
        return m

    g = select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV, visibility_model=tiny_model,
                    visibility_range=(0.2, 3.0))
    assert calls == [((2.05, 1.05), 0.2, 3.0)]
    assert np.argwhere(g.target_mask).tolist() == [[5, 5]]


def test_broken_plug_ins_and_bad_arguments_are_reported():
    fused = make_map(0.8)
    with pytest.raises(ValueError, match="visibility_model must return an"):
        select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV,
                    visibility_model=lambda g, p, a, b: np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match="reward_builder must return rewards >= 0"):
        select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV, reward_builder=lambda w, c, r: -w)
    with pytest.raises(TypeError, match="frontier_detector must return FrontierEdge"):
        select_goal(make_map(0.2), "tv", SpyPrior(), SearchParams(), POSE_COV,
                    frontier_detector=lambda g, r=None, m=15: [np.zeros((3, 2), int)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pose_cov must be a"):
        select_goal(fused, "tv", SpyPrior(), SearchParams(), np.eye(4))
    with pytest.raises(ValueError, match="visibility_range must be"):
        select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV, visibility_range=(2.0, 1.0))
    with pytest.raises(TypeError, match="params must be a SearchParams"):
        select_goal(fused, "tv", SpyPrior(), {"tau": 0.5}, POSE_COV)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="fused_map must be a FusedMap"):
        select_goal(fused.grid, "tv", SpyPrior(), SearchParams(), POSE_COV)  # type: ignore[arg-type]


def test_goal_validates():
    with pytest.raises(ValueError, match="reward must have target_mask's shape"):
        Goal(status=MissionStatus.DONE, object_id=1, object_probability=1.0,
             target_mask=np.zeros((2, 2), bool), reward=np.zeros((3, 3)))
    with pytest.raises(TypeError, match="status must be a MissionStatus"):
        Goal(status="done", object_id=1, object_probability=1.0,  # type: ignore[arg-type]
             target_mask=np.zeros((2, 2), bool), reward=np.zeros((2, 2)))


def test_an_object_on_a_table_can_be_observed():
    fused = make_map(0.8)
    data = np.array(fused.grid.data)
    data[9:12, 19:22] = 1  # a table under the object at (2.05, 1.05), cell (10, 20)
    on_table = FusedMap(grid=fused.grid.with_data(data), classes=CLASSES, objects=fused.objects,
                        rooms=fused.rooms)
    goal = select_goal(on_table, "tv", SpyPrior(), SearchParams(), POSE_COV)
    assert goal.status is MissionStatus.REDUCE_UNCERTAINTY
    assert goal.target_mask.sum() > 0.9 * select_goal(fused, "tv", SpyPrior(), SearchParams(), POSE_COV).target_mask.sum()
