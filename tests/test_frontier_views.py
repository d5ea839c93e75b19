"""Frontiers no plan reaches, looked at from where they are seen (#14: FAILED only when
nothing the robot can reach remains unexplored)."""

from __future__ import annotations

import numpy as np
import pytest

from semsearch.agent import AgentConfig, SearchAgent, _seen_cells
from semsearch.mapping import OccupancyGrid
from semsearch.prior import SemanticPrior
from semsearch.types import Observation
from tests._maps import gap_map

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")
SYNC = AgentConfig(synchronous=True)


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


def test_a_toilet_behind_an_alcove_the_robot_cannot_enter_is_found(shared_data, prior):
    """R2V plan 21 of the shared plans, the dev suite's start: the toilet stands behind the
    sink in a bathroom corner; the last frontier lies in the alcove beside it, where the
    robot does not fit. That frontier was set aside, the robot looked around where it
    stood, and the mission ended FAILED at 106 s with the toilet 1.2 m of driving away
    (the world's true geodesic). From a cell the robot reaches the alcove is seen, and from
    there the toilet."""
    from semsearch.eval.benchmark import load_world, start_pose
    from semsearch.eval.episodes import run_episode

    src = f"r2v:{shared_data / 'r2v' / 'r2v_floorplans.jsonl'}:21"
    world = load_world(src, ("Toilet",))
    start = start_pose(world, src, 0, "Toilet", rule="clean")
    res = run_episode(world, start, "Toilet", seed=0, prior=prior, config=SYNC, time_budget=150.0)
    assert np.isfinite(res.shortest_path_length) and res.shortest_path_length < 1.5  # reachable
    assert res.success, res.reason


def test_a_frontier_seen_through_a_gap_too_narrow_for_the_robot_is_looked_at_then_exhausted(prior):
    """The only frontier lies behind a 0.2 m gap (the robot needs 0.46 m), 2.5 m away and in
    line with the robot through the gap: it is set aside as unreachable, and the robot,
    standing where its middle is seen from, exhausts the cells it sees of it; FAILED comes
    once the retry finds the rest out of reach, never while a view remains."""
    data = gap_map()
    grid = OccupancyGrid(data=data, resolution=0.05)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    pose = np.array([1.0, 2.0, 0.0])
    frontier = np.argwhere((data == 0) & (np.arange(data.shape[1]) == 71)[None, :])
    seen = _seen_cells(grid, frontier, pose, agent.config.visibility_range[1])
    assert seen.any() and not seen.all()  # through the gap the robot sees part of it
    viewed_at = None
    for k in range(450):
        status = agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6)).status
        if viewed_at is None and agent.cycles[-1].reason == "where a frontier no plan reaches is seen from; turning to it":
            viewed_at = 0.1 * k
            # Exhausted then, before their retry, the cells seen through the gap; not the others.
            ex = agent._exhausted
            assert ex is not None
            assert ex[frontier[seen, 0], frontier[seen, 1]].all()
            assert not ex[frontier[~seen, 0], frontier[~seen, 1]].all()
            assert status != "FAILED"
    assert viewed_at is not None and viewed_at < agent.config.unreachable_retry
    assert agent.status == "FAILED"


def test_seen_cells_are_those_in_range_with_a_clear_line_of_sight():
    """_seen_cells against a brute-force walk along each segment (unknown blocks)."""
    from semsearch.mapping.raycast import line_of_sight

    rng = np.random.default_rng(3)
    data = rng.choice(np.array([-1, 0, 1], np.int8), size=(30, 30), p=[0.1, 0.8, 0.1])
    data[15, 15] = 0
    grid = OccupancyGrid(data=data, resolution=0.1)
    pose = np.array([*grid.cell_to_world(np.array([[15, 15]]))[0], 0.0])
    cells = np.argwhere(data == 0)
    got = _seen_cells(grid, cells, pose, 1.2)
    xy = grid.cell_to_world(cells)
    want = np.array([np.hypot(*(p - pose[:2])) <= 1.2 and line_of_sight(grid, p, pose[:2], block_unknown=True)
                     for p in xy])
    np.testing.assert_array_equal(got, want)


def _holey_room() -> np.ndarray:
    """A mapped 4 m x 4 m room (0.05 m cells) with a doorway in its east wall to unknown
    space, and a patch of salt holes (a checkerboard of unknown cells, one 8-connected
    pocket of 18 cells) 1 m from the robot's start at (1.0, 2.0)."""
    data = np.full((84, 100), -1, np.int8)
    data[2:82, 2:82] = 0
    data[2, 2:82] = data[81, 2:82] = data[2:82, 2] = data[2:82, 81] = 1
    data[34:50, 81] = 0  # the doorway, 0.8 m
    rows, cols = np.mgrid[36:42, 36:42]
    data[rows[(rows + cols) % 2 == 0], cols[(rows + cols) % 2 == 0]] = -1
    return data


def test_salt_holes_in_a_mapped_room_are_no_frontier(prior, monkeypatch):
    """Unknown cells enclosed by mapped ones, fewer than the robot's footprint, are no way
    into unexplored space (R2V plan 7 of the dev sample: the robot drove back and forth for
    230 s toward holes in a room it had mapped through a wall). The first plan heads for
    the doorway, not the holes 1 m away; with the holes taken for a frontier it does not."""
    import semsearch.agent as agent_module

    data = _holey_room()
    grid = OccupancyGrid(data=data, resolution=0.05)
    door = grid.cell_to_world(np.array([[42, 81]]))[0]
    holes = grid.cell_to_world(np.array([[38, 38], [39, 39]])).mean(axis=0)

    def first_plan_end() -> np.ndarray:
        agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
        cmd = agent.step(Observation(time=0.0, grid=grid, pose_mean=np.array([1.0, 2.0, 0.0]),
                                     pose_cov=np.eye(3) * 1e-6))
        assert cmd.status == "EXPLORE" and len(cmd.path)
        return np.asarray(cmd.path[-1])

    end = first_plan_end()
    assert np.hypot(*(end - door)) < 0.6, end
    monkeypatch.setattr(agent_module, "unknown_pockets", lambda data, n: np.zeros(data.shape, bool))
    end = first_plan_end()
    assert np.hypot(*(end - holes)) < 0.6, end  # the test's premise: holes attract the old plan


def test_a_frontier_behind_the_wall_the_robot_stands_at_is_set_aside_not_exhausted(prior):
    """The robot stands at a wall; beyond it, 0.2-0.7 m away, lies a frontier of a strip it
    cannot enter, which the frontier reward's Gaussian (position sigma 0.3 m) reaches
    through the wall, so the plan goes nowhere. The frontier cells within
    ``exhausted_radius`` are not in the sensor's line of sight: they are set aside as
    hidden, not exhausted (traced on an R2V plan: a toilet room's frontier exhausted from the
    far side of its wall; the search ended FAILED with the toilet 2 m of driving away)."""
    data = np.full((70, 100), -1, np.int8)
    data[2:40, 2:98] = 0
    data[1, 1:99] = data[40:42, 1:99] = 1
    data[1:42, 1] = data[1:42, 98] = 1
    data[42:50, 2:98] = 0  # the strip beyond the wall; its frontier is row 49
    data[42:51, 1] = data[42:51, 98] = 1
    grid = OccupancyGrid(data=data, resolution=0.05)
    pose = np.array([2.5, 1.85, np.pi / 2])
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    frontier = np.argwhere((data == 0) & (np.arange(70) == 49)[:, None])
    near = np.hypot(*(grid.cell_to_world(frontier) - pose[:2]).T) <= agent.config.exhausted_radius
    assert near.sum() >= 15 and not _seen_cells(grid, frontier, pose, 10.0).any()  # the premise
    for k in range(60):
        agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.diag([0.09, 0.09, 1e-4])))
    ex = agent._exhausted
    assert ex is None or not ex[frontier[:, 0], frontier[:, 1]].any()
    hidden = agent._hidden
    assert hidden is not None and hidden[frontier[near, 0], frontier[near, 1]].all()


def _wall_strip_map(east_opening: bool) -> np.ndarray:
    """A room (0.05 m cells) whose north wall has a 0.15 m gap; beyond the wall, a strip
    the robot cannot enter whose frontier lies 0.6 m from the robot's start at (2.5, 1.85);
    optionally an opening in the room's east wall to unknown space (another frontier)."""
    data = np.full((70, 100), -1, np.int8)
    data[2:40, 2:98] = 0
    data[1, 1:99] = data[40:42, 1:99] = 1
    data[1:42, 1] = data[1:42, 98] = 1
    data[42:50, 36:65] = 0  # the strip; its frontier is row 49
    data[42:51, 35] = data[42:51, 65] = 1
    data[40:42, 61:64] = 0  # the gap, 0.15 m: a view, not a way
    if east_opening:
        data[10:30, 98] = 0
    return data


def test_hidden_frontier_cells_are_looked_at_from_where_they_are_seen(prior):
    """The strip's frontier, hidden behind the wall the robot stands at, is set aside; then
    another frontier keeps the robot busy for longer than ``unreachable_retry`` on a map
    that does not grow. Once that frontier is gone the robot plans to where the strip is
    seen from, instead of ending FAILED (R2V plan 11 of the dev sample: a toilet room's
    frontier set aside from behind its wall was exhausted at its retry because the map had
    not grown, and the search ended FAILED with the toilet 4.5 m of driving away). A view
    the robot does not get to ends after ``unreachable_retry`` of view plans."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    pose, cov = np.array([2.5, 1.85, np.pi / 2]), np.diag([0.09, 0.09, 1e-4])
    alone = OccupancyGrid(data=_wall_strip_map(False), resolution=0.05)
    busy = OccupancyGrid(data=_wall_strip_map(True), resolution=0.05)
    retry, period = agent.config.unreachable_retry, agent.config.replan_period
    t_busy, t_back = 2.0, 2.0 + retry + 10.0
    reasons, statuses = [], []
    for k in range(int((t_back + period + retry) / 0.1) + 50):
        t = 0.1 * k
        grid = busy if t_busy <= t < t_back else alone
        cmd = agent.step(Observation(time=t, grid=grid, pose_mean=pose, pose_cov=cov))
        if k == int(t_busy / 0.1) - 1:
            assert agent._hidden is not None  # the strip's frontier was set aside as hidden
        if t >= t_back:
            reasons.append(agent.cycles[-1].reason)
            statuses.append((t, cmd.status))
    views = [t for (t, _), r in zip(statuses, reasons) if r == "every frontier left is unreachable for now; to where one is seen from"]
    assert views and views[0] <= t_back + period + 0.5, reasons[:3]  # at the next replan
    # The robot (its pose held fixed here) never gets to the view: after unreachable_retry
    # of view plans the hidden cells are exhausted, and the mission ends, not before.
    failed = [t for t, st in statuses if st == "FAILED"]
    assert failed and views[0] + retry <= failed[0] <= views[0] + retry + period + 0.5, failed[:1]
