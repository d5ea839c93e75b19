"""Exploring the space the detector has faced (AgentConfig.camera_coverage), not only the
range sensor's map: a 360 degree scan maps a room in one frame, a 90 degree camera has not
looked at most of it yet."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from semsearch.agent import AgentConfig, SearchAgent
from semsearch.mapping import OccupancyGrid
from semsearch.mapping.lifelong import MissionCoverage
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator, World, WorldObject

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")
SYNC = AgentConfig(synchronous=True)


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


def closed_room(tv: bool = True, res: float = 0.05) -> World:
    """A closed 3 m x 3 m room; a television on the floor by the west wall at (0.35, 1.5)."""
    n = round(3.0 / res)
    xs = (np.arange(n) + 0.5) * res
    X, Y = np.meshgrid(xs, xs)
    occ = np.zeros((n, n), np.int8)
    occ[(X < 0.1) | (X > 2.9) | (Y < 0.1) | (Y > 2.9)] = 1
    objects = (
        (WorldObject(id=1, cls="Television", xy=(0.35, 1.5), size=(0.1, 0.6), room_id=1),) if tv else ()
    ) + (WorldObject(id=2, cls="Bed", xy=(2.2, 0.6), size=(1.0, 0.6), room_id=1),)
    rooms = np.where(occ == 0, 1, 0).astype(np.int32)
    return World(occupancy=OccupancyGrid(data=occ, resolution=res), rooms=rooms,
                 room_types={1: "LivingRoom"}, objects=objects, doors=np.zeros((0, 2, 2)), name="closed_room")


def run(world, config, prior, budget=120.0, seed=0):
    # Facing east, away from the television: the first scan maps the whole room.
    sim = Simulator(world, (1.8, 1.5, 0.0), rng=seed, target="Television", classes=CLASSES, time_budget=budget)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=seed, config=config)
    obs = sim.reset(seed=seed)
    while True:
        obs, info = sim.step(agent.step(obs))
        if info["terminated"] or info["truncated"]:
            return sim.result(), agent


def test_a_target_behind_the_robot_in_a_room_the_scan_mapped_at_once_is_found(prior):
    """The scan's map of the room is complete after the first frames, so the scan's own
    frontiers are gone and the paper's rule ends the mission FAILED with the television
    1.5 m behind the robot; exploring the faced space, the robot turns to what its camera
    has not seen and finds it."""
    res, _agent = run(closed_room(), SYNC, prior)
    assert res.success, res.reason
    old, old_agent = run(closed_room(), replace(SYNC, camera_coverage=False), prior)
    assert not old.success and old_agent.status == "FAILED"
    # ... by the paper's rule, before the robot has turned to the television
    assert old_agent.cycles[-1].reason.startswith("no frontier edge")
    assert old.sim_time < res.sim_time


def test_without_the_target_the_mission_ends_failed_once_the_room_is_faced(prior):
    """No television: the robot looks over the whole room with its camera, then ends FAILED
    (nothing the detector has not faced is left), well inside the budget."""
    res, agent = run(closed_room(tv=False), SYNC, prior, budget=300.0)
    assert agent.status == "FAILED" and res.terminated, res.reason
    assert agent._facing  # it got there through the faced space's frontiers
    cov = agent._faced_cov
    grid = agent.fused_map.grid
    free = grid.data == 0
    # What it faced: nearly all of the room's free space (the rest lies behind the bed).
    assert np.count_nonzero(cov.mask(grid) & free) >= 0.9 * np.count_nonzero(free)


def test_coverage_counts_the_central_part_of_the_view():
    """A scan sweeps only the beams within coverage_fov / 2 of the heading, up to the reach:
    the cells swept equal a brute-force wedge test on the grid."""
    grid = OccupancyGrid(data=np.zeros((81, 81), np.int8), resolution=0.05)
    cov = MissionCoverage(reach=1.5, fov=0.25 * np.pi)
    pose = np.array([2.025, 2.025, 0.3])
    angles = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    cov.update(grid, pose, angles, np.full(720, np.nan))
    rc = np.argwhere(np.ones(grid.shape, bool))
    xy = grid.cell_to_world(rc)
    d = np.hypot(*(xy - pose[:2]).T)
    bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(*(xy - pose[:2]).T[::-1]) - pose[2]))))
    inner = (d < 1.4) & (d > 0.1) & (bearing < 0.25 * np.pi / 2 - 0.06)
    # Outside the wedge by more than a cell's half-diagonal as seen from the pose.
    margin = np.arcsin(np.minimum(1.0, 0.75 * grid.resolution / np.maximum(d, 1e-9)))
    outer = ((d > 1.6) | (bearing > 0.25 * np.pi / 2 + margin)) & (d > 0.1)
    swept = cov.mask(grid)[rc[:, 0], rc[:, 1]]
    assert swept[inner].all()
    assert not swept[outer].any()


@pytest.mark.parametrize("bad", [0.0, -1.0, 7.0, float("nan")])
def test_coverage_fov_is_checked(bad):
    with pytest.raises(ValueError, match="coverage_fov"):
        AgentConfig(coverage_fov=bad)


def test_camera_coverage_must_be_a_bool():
    with pytest.raises(TypeError, match="camera_coverage"):
        AgentConfig(camera_coverage="yes")  # type: ignore[arg-type]


def test_the_default_coverage_is_half_the_detector_view():
    assert AgentConfig().coverage_field_of_view() == pytest.approx(0.25 * np.pi)
    assert AgentConfig(coverage_fov=1.0).coverage_field_of_view() == 1.0
    assert AgentConfig(camera_coverage=False).coverage_field_of_view() == pytest.approx(0.25 * np.pi)


def test_until_the_maps_frontiers_run_out_the_search_is_the_papers():
    """Camera coverage only acts once no frontier of the map is left: a search that ends
    before then is the same, step for step, with it and without it."""
    from semsearch.eval import run_episode
    from semsearch.eval.benchmark import load_world, start_pose

    world = load_world("procedural:0", ("Television",))
    start = start_pose(world, "procedural:0", 0, "Television")
    seen = []

    def log(obs, cmd, agent, info):
        if not seen:
            seen.append(agent)

    on = run_episode(world, start, "Television", seed=0, time_budget=200.0, config=SYNC, on_step=log)
    off = run_episode(world, start, "Television", seed=0, time_budget=200.0,
                      config=replace(SYNC, camera_coverage=False))
    reasons = [c.reason for c in seen[0].cycles]
    assert on.success and reasons
    assert not any("not faced" in r for r in reasons)
    for f in ("sim_time", "path_length", "n_cycles", "success"):
        assert getattr(on, f) == getattr(off, f), f


def test_a_coverage_view_follows_every_scan():
    """The view is remembered for one grid between scans, and a new scan (or a new grid)
    gives the view of what is swept now, as computed from scratch."""
    grid = OccupancyGrid(data=np.zeros((40, 40), np.int8), resolution=0.05)
    cov = MissionCoverage(reach=0.8, fov=0.5 * np.pi)
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    cov.update(grid, [1.0, 1.0, 0.0], angles, np.full(360, np.nan))
    first = cov.view(grid)
    assert cov.view(grid) is first
    cov.update(grid, [1.0, 1.0, np.pi], angles, np.full(360, np.nan))
    second = cov.view(grid)
    assert np.count_nonzero(second.data == 0) > np.count_nonzero(first.data == 0)
    fresh = MissionCoverage(reach=0.8, fov=0.5 * np.pi)
    for yaw in (0.0, np.pi):
        fresh.update(grid, [1.0, 1.0, yaw], angles, np.full(360, np.nan))
    assert np.array_equal(second.data, fresh.view(grid).data)
    other = grid.with_data(np.asarray(grid.data).copy())
    assert cov.view(other) is not second and np.array_equal(cov.view(other).data, second.data)


def run_dropping_scans(world, config, prior, drop, budget=120.0, seed=0):
    """:func:`run`, with the scan taken out of the frames whose index ``drop`` accepts."""
    sim = Simulator(world, (1.8, 1.5, 0.0), rng=seed, target="Television", classes=CLASSES, time_budget=budget)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=seed, config=config)
    obs = sim.reset(seed=seed)
    k = 0
    while True:
        if drop(k):
            obs = replace(obs, scan_ranges=None, scan_angles=None)
        obs, info = sim.step(agent.step(obs))
        k += 1
        if info["terminated"] or info["truncated"]:
            return sim.result(), agent


def test_a_frame_without_a_scan_does_not_end_camera_coverage(prior):
    """A dropped scan message (frame 3 here) adds nothing to the faced space, and the
    robot still turns to the television behind it once the scan's frontiers are gone."""
    res, agent = run_dropping_scans(closed_room(), SYNC, prior, drop=lambda k: k == 3)
    assert res.success, res.reason
    assert agent._facing  # found through the faced space's frontiers, as with every scan


def test_without_any_scan_the_mission_ends_by_the_papers_rule(prior):
    """Never a scan: what the detector faced is unknown, so the faced space is not
    explored and the mission ends FAILED when the map's frontiers run out (the
    television behind the robot is not found: the same end as camera_coverage=False)."""
    res, agent = run_dropping_scans(closed_room(), SYNC, prior, drop=lambda k: True)
    assert agent.status == "FAILED" and not res.success
    assert not agent._facing
    assert agent.cycles[-1].reason.startswith("no frontier edge")
