"""SearchAgent and FrontierBaseline in the closed loop, on small worlds with known answers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from semsearch import Command, Observation, SearchParams
from semsearch.agent import AgentConfig, FrontierBaseline, SearchAgent
from semsearch.mapping import OccupancyGrid
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator, World
from tests._maps import gap_map
from tests.sim._worlds import two_room_world

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")
#: Lock-step planning: these tests compare commands and outcomes, which a background replan
#: (the default, AgentConfig.synchronous=False) would make depend on the machine's speed.
SYNC = AgentConfig(synchronous=True)


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


def run(world: World, start, target="Television", *, seed=0, budget=300.0, agent_cls=SearchAgent,
        prior=None, record=False, **agent_kw):
    sim = Simulator(world, start, rng=seed, target=target, classes=CLASSES, time_budget=budget)
    agent_kw.setdefault("config", SYNC)
    agent = agent_cls(target, CLASSES, prior=prior, rng=seed, **agent_kw)
    obs = sim.reset(seed=seed)
    trace = []
    while True:
        cmd = agent.step(obs)
        if record:
            trace.append((obs, cmd))
        obs, info = sim.step(cmd)
        if info["terminated"] or info["truncated"]:
            break
    return sim.result(), agent, trace


def closed_door(world: World) -> World:
    occ = world.occupancy.data.copy()
    res = world.occupancy.resolution
    c = int(3.0 / res)
    occ[:, c - 1 : c + 1] = 1
    return replace(world, occupancy=world.occupancy.with_data(occ))


def without(world: World, cls: str) -> World:
    return replace(world, objects=tuple(o for o in world.objects if o.cls != cls))


def test_target_in_view_is_found(prior):
    res, agent, _ = run(two_room_world(), (4.3, 1.5, 0.0), prior=prior, budget=120.0)
    assert res.success, res.reason
    assert agent.status == "DONE"
    assert res.sim_time < 60.0
    assert res.collisions == 0


def test_target_in_the_other_room_is_found(prior):
    res, agent, _ = run(two_room_world(), (0.4, 2.5, np.pi), prior=prior, budget=400.0)
    assert res.success, res.reason
    assert res.shortest_path_length > 0.2
    assert 0.0 < res.spl <= 1.0
    assert res.path_length >= res.shortest_path_length - 0.2
    assert agent.cycles and all(c.wall_time >= c.solve_time >= 0 for c in agent.cycles)


def test_no_target_ends_failed_not_in_a_loop(prior):
    res, agent, _ = run(without(two_room_world(), "Television"), (0.4, 2.5, 0.0), prior=prior, budget=600.0)
    assert not res.success
    assert agent.status == "FAILED"
    assert res.terminated and not res.truncated, res.reason


def test_unreachable_target_ends_failed(prior):
    world = closed_door(two_room_world())
    res, agent, _ = run(world, (0.4, 2.5, 0.0), prior=prior, budget=600.0)
    assert res.shortest_path_length == np.inf
    assert agent.status == "FAILED" and res.terminated, res.reason


def test_frontier_baseline_finds_the_target():
    res, agent, _ = run(two_room_world(), (0.4, 2.5, np.pi), agent_cls=FrontierBaseline, budget=400.0)
    assert res.success, res.reason
    assert not agent.params.use_semantic_prior and not agent.params.use_uncertainty_reduction


def test_same_seed_same_episode(prior):
    a, _, ta = run(two_room_world(), (0.4, 2.5, np.pi), prior=prior, seed=3, budget=200.0, record=True)
    b, _, tb = run(two_room_world(), (0.4, 2.5, np.pi), prior=prior, seed=3, budget=200.0, record=True)
    assert len(ta) == len(tb)
    for (_, ca), (_, cb) in zip(ta, tb):
        assert (ca.v, ca.omega, ca.status) == (cb.v, cb.omega, cb.status)
    assert a.path_length == b.path_length and a.sim_time == b.sim_time


def test_the_loop_runs_on_recorded_observations_without_a_simulator(prior):
    """The agent is a library: fed the same observations, it gives the same commands."""
    _, _, trace = run(two_room_world(), (0.4, 2.5, np.pi), prior=prior, seed=5, budget=120.0, record=True)
    replay = SearchAgent("Television", CLASSES, prior=prior, rng=5, config=SYNC)
    for obs, cmd in trace:
        again = replay.step(obs)
        assert isinstance(again, Command)
        assert (again.v, again.omega, again.status) == (cmd.v, cmd.omega, cmd.status)


def test_a_saved_map_seeds_the_next_mission(prior, tmp_path):
    """A map saved after one mission starts the next: its objects are there from the first
    step, and the known target is looked at again (declared only once seen) before the
    declaration."""
    world = two_room_world()
    start = (0.4, 2.5, np.pi)
    first, agent, _ = run(world, start, prior=prior, seed=1, budget=400.0)
    assert first.success
    agent.fused_map.save(tmp_path / "house.npz")
    from semsearch.mapping import FusedMap

    old = FusedMap.load(tmp_path / "house.npz")
    seeded = SearchAgent("Television", CLASSES, prior=prior, fused_map=old, config=SYNC)
    assert [o.id for o in seeded._objects.objects] == [o.id for o in old.objects]
    second, agent2, _ = run(world, start, prior=prior, seed=2, budget=400.0, fused_map=old)
    assert second.success, second.reason
    assert agent2.fused_map.objects[0].n_observations >= old.objects[0].n_observations


def test_ablation_switches_reach_the_planner(prior):
    """Method-S: every frontier edge gets the uniform prior's constant; the full method asks
    the semantic prior, whose answers differ from it."""
    from semsearch.planning import UNIFORM_ROOM_PROBABILITY

    probs = {}
    for use_prior in (True, False):
        sim = Simulator(two_room_world(), (0.4, 2.5, 0.0), rng=0, target="Television", classes=CLASSES)
        agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC,
                            params=SearchParams(use_semantic_prior=use_prior))
        obs = sim.reset(seed=0)
        for _ in range(20):
            obs, _info = sim.step(agent.step(obs))
        assert agent.goal is not None and agent.goal.status.name == "EXPLORE"
        assert agent.goal.edge_probabilities.size > 0
        probs[use_prior] = agent.goal.edge_probabilities
    assert np.all(probs[False] == UNIFORM_ROOM_PROBABILITY)
    assert np.any(probs[True] != UNIFORM_ROOM_PROBABILITY)


def test_bad_input():
    with pytest.raises(ValueError, match="target must be one of the map's classes"):
        SearchAgent("Giraffe", CLASSES, prior=SemanticPrior.uniform())
    with pytest.raises(TypeError, match="observation must be an Observation"):
        SearchAgent("Television", CLASSES, prior=SemanticPrior.uniform()).step({"time": 0})
    with pytest.raises(ValueError, match="max_v must be > 0"):
        AgentConfig(max_v=0.0)
    with pytest.raises(ValueError, match="clearance must be finite and >= 0"):
        AgentConfig(clearance=-0.1)
    with pytest.raises(TypeError, match="prior must have target_probability"):
        SearchAgent("Television", CLASSES, prior=object())


def test_observation_type_is_the_core_one():
    assert Observation.__module__ == "semsearch.types"



@given(st.floats(-50.0, 50.0, allow_nan=False))
def test_angle_wrap_is_the_equivalent_angle_in_the_half_open_circle(a):
    """The controller's heading error: in (-pi, pi] and equal to ``a`` modulo 2 pi (a sign
    error here sent the robot the long way round every turn of more than pi)."""
    from semsearch.agent import _wrap

    w = _wrap(a)
    assert -np.pi < w <= np.pi
    assert np.cos(w) == pytest.approx(np.cos(a), abs=1e-9)
    assert np.sin(w) == pytest.approx(np.sin(a), abs=1e-9)


# -- confirmation before declaring (M-of-N), on synthetic observations ------------------------
def _room_with_wall():
    """A free 6 m x 4 m room (0.05 m cells) with a 0.6 m thick wall at x in [3, 3.6], y < 2,
    and unknown space beyond x = 5 (a frontier to explore, so the mission goes on)."""
    from semsearch.mapping import OccupancyGrid

    data = np.zeros((80, 120), np.int8)
    data[:40, 60:72] = 1
    data[[0, -1], :] = 1
    data[:, 0] = 1
    data[:, 100:] = -1
    return OccupancyGrid(data=data, resolution=0.05)


def _detection_at(pose, xy, classes, cls, p_true=0.9):
    from semsearch.types import Detection

    dx, dy = xy[0] - pose[0], xy[1] - pose[1]
    conf = np.full(len(classes), (1.0 - p_true) / (len(classes) - 1))
    conf[classes.index(cls)] = p_true
    return Detection(range=float(np.hypot(dx, dy)), bearing=float(np.arctan2(dy, dx) - pose[2]),
                     meas_cov=np.diag([8e-4, 1e-4]), confidences=conf)


def _feed(agent, xy, every, frames=120, other=None):
    """Hold the robot (almost) still facing the object; detect it in one frame of ``every``, and
    the ``other`` class at the same place in the other frames (if given)."""
    grid = _room_with_wall()
    for k in range(frames):
        pose = np.array([1.0 + 0.001 * k, 1.0, 0.0])  # a slow drift, 0.12 m in 120 frames
        if k % every == 0:
            dets = (_detection_at(pose, xy, CLASSES, "Television"),)
        else:
            dets = () if other is None else (_detection_at(pose, xy, CLASSES, other),)
        obs = Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6,
                          detections=dets)
        cmd = agent.step(obs)
        if cmd.status == "DONE":
            return cmd, k
    return cmd, frames


def test_an_object_detected_every_frame_is_declared_once_it_surely_exists(prior):
    """Born at existence 1/2, an object is declared only after the frames that follow have
    confirmed it: never on its first frame, and on the first frame where P(exists) x p(c_T)
    > 1 - epsilon by the agent's own beliefs."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    cmd, k = _feed(agent, (2.9, 1.0), every=1)
    assert cmd.status == "DONE" and cmd.declared is not None
    assert np.hypot(*(np.asarray(cmd.declared.mean) - (2.9, 1.0))) < 0.1
    assert k >= 1
    (obj,) = agent.fused_map.objects
    assert obj.existence * obj.class_probs[CLASSES.index("Television")] > 1.0 - agent.params.epsilon
    assert cmd.declared.class_probability == pytest.approx(
        obj.existence * obj.class_probs[CLASSES.index("Television")])


def test_a_duplicate_in_a_wall_detected_one_frame_in_ten_loses_its_existence(prior):
    """The map shows no line of sight to a point inside a wall; but the robot stands where it
    detected the object from, so the ray is known clear and the nine frames without a
    detection count against it: with recall 0.9, odds x 0.1 per miss."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    cmd, _ = _feed(agent, (3.5, 1.0), every=10)
    assert cmd.status != "DONE"
    (obj,) = agent.fused_map.objects
    assert obj.existence < 1e-3


def test_a_duplicate_that_takes_its_neighbours_frames_is_never_declared(prior):
    """Confused detections of a sofa in furniture cells (no line of sight on the map): one
    frame in three looks like a TV. They build a TV duplicate at the sofa, detected only in
    the frames the sofa is not: the sofa's detections show the place in view, and the
    duplicate's own hits are what the sofa's confusions would give."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    cmd, _ = _feed(agent, (3.5, 1.0), every=3, other="Sofa")
    assert cmd.status != "DONE"
    names = {CLASSES[o.most_likely_class]: o for o in agent.fused_map.objects}
    assert sorted(names) == ["Sofa", "Television"]  # the duplicate exists
    assert names["Television"].existence < 0.05
    assert names["Sofa"].existence > 0.95


def _room_with_opening(width_cells, unknown_beyond=True):
    """A closed 4 m x 4 m room (0.05 m cells) whose east wall has an opening ``width_cells``
    wide onto unknown space (or onto a sealed one-cell unknown sliver against a wall)."""
    from semsearch.mapping import OccupancyGrid

    data = np.full((80, 120), -1, np.int8)
    data[:, :81] = 0
    data[[0, -1], :81] = 1
    data[:, 0] = 1
    data[:, 80] = 1
    lo = 40 - width_cells // 2
    data[lo:lo + width_cells, 80] = 0 if unknown_beyond else -1
    if not unknown_beyond:
        data[:, 81] = 1  # the wall's far face: the gap cells are a sliver inside the wall
        data[:, 82:] = 0
        data[[0, -1], 81:] = 1
        data[:, -1] = 1
    return OccupancyGrid(data=data, resolution=0.05)


def _statuses(agent, grid, frames):
    pose = np.array([1.0, 2.0, 0.0])
    out = []
    for k in range(frames):
        cmd = agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6))
        out.append(cmd.status)
    return out


def test_an_opening_the_robot_fits_through_is_explored_though_its_frontier_is_short(prior):
    """A 0.6 m opening onto unknown space leaves a 12-cell frontier, under delta = 15 cells:
    the paper's frontier set is empty, but a 0.46 m robot (with clearance) fits, so the
    agent explores it instead of ending FAILED."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    assert agent.params.delta > 12
    statuses = _statuses(agent, _room_with_opening(12), 20)
    assert "FAILED" not in statuses
    assert agent.goal is not None and agent.goal.status.name == "EXPLORE"
    assert len(agent.path) > 0 and agent.path[-1][0] > 3.0  # heading for the opening


def test_an_opening_narrower_than_the_robot_leaves_nothing_to_explore(prior):
    """A 0.25 m gap (5 cells) is no way for the robot: with nothing else unknown in reach
    the mission ends FAILED (after the retry of the set-aside frontier)."""
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0,
                        config=replace(SYNC, unreachable_retry=2.0))
    statuses = _statuses(agent, _room_with_opening(5), 60)
    assert statuses[-1] == "FAILED"


def test_unknown_cells_inside_a_wall_are_no_frontier(prior):
    """Free space on both sides of a wall whose line of hits has a gap of unknown cells
    (ray-casting aliasing): the free cells by the gap touch unknown space only through
    cells against the wall, so there is nothing to explore and the mission ends FAILED
    at once, where the bare frontier rule would send the robot into the wall."""
    from semsearch.mapping import detect_frontiers

    grid = _room_with_opening(20, unknown_beyond=False)
    assert detect_frontiers(grid, None, 15)  # what the paper's rule alone sees
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    statuses = _statuses(agent, grid, 3)
    assert statuses[-1] == "FAILED"


def test_a_frontier_the_scans_swept_from_close_by_that_stays_is_exhausted(prior):
    """The map's only frontier, 0.8 m ahead across a corridor's width, never resolves (the grid is fixed) although the
    range scans sweep it from within exhausted_radius: after the replan that saw it swept
    it is marked exhausted and the mission ends FAILED. Without scans the same robot keeps
    exploring: it has not stood at the frontier, and nothing showed it unresolvable."""
    from semsearch.mapping import OccupancyGrid

    data = np.full((80, 120), -1, np.int8)
    data[30:51, :61] = 0
    data[[30, 50], :61] = 1
    data[30:51, 0] = 1
    grid = OccupancyGrid(data=data, resolution=0.05)  # a 1 m wide corridor, unknown beyond x = 3.05
    pose = np.array([2.25, 2.0, 0.0])
    angles = np.linspace(-np.pi, np.pi, 180, endpoint=False)

    def run(scans):
        # The map's frontier rule alone: the pose is fixed, so the detector could never be
        # turned to the corridor's unfaced parts (camera coverage would wait for that).
        agent = SearchAgent("Television", CLASSES, prior=prior, rng=0,
                            config=replace(SYNC, camera_coverage=False))
        out = []
        for k in range(160):  # 16 s: three replans (replan_period 5 s)
            kw = {"scan_angles": angles, "scan_ranges": np.full(180, np.nan)} if scans else {}
            out.append(agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose,
                                              pose_cov=np.eye(3) * 1e-6, **kw)).status)
        return out

    assert run(scans=True)[-1] == "FAILED"
    assert "FAILED" not in run(scans=False)


def test_a_doorway_off_the_planning_cells_alignment_is_driven_through(prior):
    """A 0.5 m doorway in a wall: the robot's configuration space (radius + clearance
    0.23 m) passes it on the fine grid, but on the 0.2 m planning grid no cell centre falls
    in the free band, so the coarse grid says the rooms are apart. The agent asks again on
    a finer grid before setting the frontier beyond the door aside, and plans through."""
    from scipy import ndimage

    from semsearch.mapping import OccupancyGrid
    from semsearch.planning.mdp import planning_grid

    data = np.full((80, 160), -1, np.int8)
    data[:, :100] = 0  # unknown beyond x = 5: the frontier is behind the door
    data[[0, -1], :100] = 1
    data[:, 0] = 1
    data[:, 60] = 1
    data[31:41, 60] = 0  # the doorway, 10 cells
    grid = OccupancyGrid(data=data, resolution=0.05)

    def connected(factor):
        coarse, free = planning_grid(grid, 0.23, factor, rule="center")
        lab, _ = ndimage.label(free)
        a, b = coarse.world_to_cell(np.array([[1.0, 2.0], [4.5, 2.0]]))
        return bool(lab[a[0], a[1]]) and lab[a[0], a[1]] == lab[b[0], b[1]]

    assert connected(1) and not connected(4)  # the truth, and the coarse grid's mistake
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    statuses = _statuses(agent, grid, 10)
    assert statuses[-1] == "EXPLORE"
    assert len(agent.path) and agent.path[:, 0].max() > 3.2  # through the door


def test_a_frontier_out_of_reach_is_retried_before_the_mission_fails(prior):
    """The only frontier lies behind a 0.2 m gap (the robot needs 0.46 m). The agent looks
    around instead of failing at once (the map may show a way later), and fails once
    ``unreachable_retry`` has passed without the map growing."""
    grid = OccupancyGrid(data=gap_map(), resolution=0.05)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    pose = np.array([1.0, 2.0, 0.0])
    statuses = {}
    for k in range(450):
        obs = Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6)
        statuses[k] = agent.step(obs).status
    assert statuses[100] == "EXPLORE"  # 10 s: still looking around
    assert statuses[449] == "FAILED"  # 45 s: the retry found the map unchanged
    first_failed = min(k for k, s in statuses.items() if s == "FAILED")
    assert 0.1 * first_failed >= agent.config.unreachable_retry


def test_a_frontier_out_of_reach_comes_back_once_however_the_map_grows(prior):
    """The frontier behind the 0.2 m gap again, on a map that gains known cells every frame
    far from it (as a SLAM map does by noise): the growth lets it come back at its first
    retry, and out of reach then too it is exhausted, so the mission ends FAILED soon
    after that retry instead of bringing it back every ``unreachable_retry`` forever."""
    data = gap_map(width=160)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    pose = np.array([1.0, 2.0, 0.0])
    retry = agent.config.unreachable_retry
    statuses = []
    for k in range(int(3.5 * retry / 0.1)):
        data[1 + k % 78, 100 + k // 78] = 1  # a hit deep in the unknown: the map grows
        grid = OccupancyGrid(data=data.copy(), resolution=0.05)
        statuses.append(agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose,
                                               pose_cov=np.eye(3) * 1e-6)).status)
    first_failed = statuses.index("FAILED")
    assert retry <= 0.1 * first_failed <= 2.0 * retry + 5.0
    assert agent._exhausted is not None and agent._exhausted[:, 71].sum() >= 70


def test_a_detector_that_misses_needs_its_recall_known():
    """A detector that misses 70 % of frames: with the agent told its recall
    (run_episode passes ``detection_probability = 1 - miss_probability``) the search
    declares the true TV. With the recall left at 1 the same search rejected the TV for
    its misses and declared another object at 738 s (session 4)."""
    from semsearch.eval import benchmark as bm
    from semsearch.eval.episodes import run_episode
    from semsearch.sim import DetectorConfig

    world = bm.load_world("procedural:0", ("Television",))
    start = bm.start_pose(world, "procedural:0", 2, "Television")
    res = run_episode(world, start, "Television", "full", 0, 400.0, detector=DetectorConfig(miss_probability=0.7))
    assert res.success and res.declared is not None
    truth = [o.xy for o in world.objects if o.cls == "Television"]
    assert min(np.hypot(*(np.asarray(t) - res.declared["mean"])) for t in truth) < 1.0


@pytest.mark.parametrize("q", [0.0, -0.1, 1.5, True, "0.5"])
def test_detection_probability_is_checked(q):
    with pytest.raises(ValueError, match="detection_probability must lie in \\(0, 1\\]"):
        AgentConfig(detection_probability=q)


@given(st.integers(0, 10_000), st.floats(0.2, 3.8), st.floats(0.2, 2.8), st.floats(0.2, 3.8), st.floats(0.2, 2.8))
def test_the_controllers_disk_check_matches_a_brute_force_over_the_whole_map(seed, x0, y0, x1, y1):
    """``_disk_clear`` looks at the segment's window of the map only: it must agree with the
    same test over every occupied cell of the map (distance from the segment to the cell's
    centre, less half a cell, above the robot radius)."""
    from semsearch.mapping import FusedMap, OccupancyGrid

    rng = np.random.default_rng(seed)
    data = (rng.random((60, 80)) < 0.01).astype(np.int8)
    grid = OccupancyGrid(data=data, resolution=0.05)
    agent = SearchAgent("Television", CLASSES, prior=SemanticPrior.uniform(), config=SYNC)
    agent._fused = FusedMap(grid=grid, classes=CLASSES)
    pts = grid.cell_to_world(np.argwhere(data == 1))
    a, b = np.array([x0, y0]), np.array([x1, y1])
    t = np.clip(((pts - a) @ (b - a)) / max(float((b - a) @ (b - a)), 1e-12), 0.0, 1.0)
    gap = np.hypot(*(pts - (a + t[:, None] * (b - a))).T) - 0.025
    assert agent._disk_clear(x0, y0, x1, y1) == bool(np.all(gap > agent.config.robot_radius))


@given(
    st.integers(1, 5),
    st.integers(1, 6),
    st.integers(1, 6),
    st.randoms(use_true_random=False),
)
def test_the_target_states_of_a_look_goal_are_those_that_hold_a_cell_seeing_the_object(factor, hc, wc, rnd):
    """_seeing_states against a loop over the planning cells: a target state stays one
    (and keeps its reward) exactly when a fine cell of its block lies in the sight
    region; a state outside the targets keeps its reward. _seeing_cell picks the block's
    sight cell nearest a given cell, by brute force."""
    from semsearch.agent import _seeing_cell, _seeing_states

    rs = np.random.default_rng(rnd.randint(0, 2**32 - 1))
    h, w = hc * factor - rs.integers(0, factor), wc * factor - rs.integers(0, factor)
    sees = rs.random((h, w)) < 0.3
    term = rs.random((hc, wc)) < 0.6
    reward = rs.random((hc, wc))
    t2, r2 = term.copy(), reward.copy()
    _seeing_states(t2, r2, sees, factor)
    cell = np.array([rs.integers(0, h), rs.integers(0, w)])
    for R in range(hc):
        for C in range(wc):
            block = sees[R * factor : (R + 1) * factor, C * factor : (C + 1) * factor]
            keep = bool(term[R, C]) and bool(block.any())
            assert t2[R, C] == keep
            assert r2[R, C] == (reward[R, C] if keep or not term[R, C] else 0.0)
            if block.any():
                got = _seeing_cell(sees, (R, C), factor, cell)
                assert sees[got]
                assert R * factor <= got[0] < (R + 1) * factor and C * factor <= got[1] < (C + 1) * factor
                best = min((R * factor + r - cell[0]) ** 2 + (C * factor + c - cell[1]) ** 2
                           for r, c in zip(*np.nonzero(block)))
                assert (got[0] - cell[0]) ** 2 + (got[1] - cell[1]) ** 2 == best


@given(st.integers(2, 9), st.integers(2, 9), st.randoms(use_true_random=False))
def test_a_terminal_is_reachable_exactly_when_a_grid_search_finds_one(h, w, rnd):
    """GridMDP.reaches_terminal against a breadth-first search over the free cells' 8-neighbours
    (the MDP's intended moves, which cut no corner), on random grids with random terminals."""
    from collections import deque

    from semsearch.planning import GridMDP

    rs = np.random.default_rng(rnd.randint(0, 2**32 - 1))
    free = rs.random((h, w)) < 0.55
    if not free.any():
        free[0, 0] = True
    term = free & (rs.random((h, w)) < 0.1)
    mdp = GridMDP.from_grid(free, np.where(term, 1.0, 0.01), term, 0.2)
    starts = np.argwhere(free)
    start = tuple(int(v) for v in starts[rs.integers(0, len(starts))])
    seen, todo, found = {start}, deque([start]), False
    while todo:
        r, c = todo.popleft()
        if term[r, c]:
            found = True
            break
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                q = (r + dr, c + dc)
                inside = (dr or dc) and 0 <= q[0] < h and 0 <= q[1] < w
                # no corner cutting: a diagonal needs both orthogonal neighbours free
                if inside and free[q] and free[r + dr, c] and free[r, c + dc] and q not in seen:
                    seen.add(q)
                    todo.append(q)
    assert mdp.reaches_terminal(mdp.state_of(start)) == found


@given(st.integers(2, 5), st.randoms(use_true_random=False))
def test_the_seeing_cell_a_robot_steps_to_is_clear_of_obstacles_when_one_is(factor, rnd):
    """_seeing_cell with the map's cells: among the block's sight cells farther than the
    radius from every occupied cell, the nearest (brute force); the nearest of all when no
    sight cell is that clear."""
    from semsearch.agent import _seeing_cell

    rs = np.random.default_rng(rnd.randint(0, 2**32 - 1))
    n = 4 * factor
    sees = rs.random((n, n)) < 0.4
    data = np.where(rs.random((n, n)) < 0.05, 1, 0).astype(np.int8)
    radius = float(rs.uniform(0.5, 2.5))
    block = (int(rs.integers(0, 4)), int(rs.integers(0, 4)))
    r0, c0 = block[0] * factor, block[1] * factor
    cand = [(r, c) for r in range(r0, r0 + factor) for c in range(c0, c0 + factor) if sees[r, c]]
    if not cand:
        return
    cell = np.array([rs.integers(0, n), rs.integers(0, n)])
    occ = np.argwhere(data == 1)
    clear = [q for q in cand if not len(occ) or np.min(np.sum((occ - q) ** 2, axis=1)) > radius**2]
    pool = clear or cand
    best = min((r - cell[0]) ** 2 + (c - cell[1]) ** 2 for r, c in pool)
    got = _seeing_cell(sees, block, factor, cell, data, radius)
    assert got in pool
    assert (got[0] - cell[0]) ** 2 + (got[1] - cell[1]) ** 2 == best


def test_agent_config_has_no_look_timeout():
    """#14: a look ends by the existence belief (a detection, or misses where the planner
    put the robot to look), not by a timer."""
    assert "look_timeout" not in AgentConfig.__dataclass_fields__


def _plan_east(agent):
    """A plan on 0.2 m planning cells along row 2, eastward from cell (2, 2)."""
    coarse = OccupancyGrid(data=np.zeros((10, 10), np.int8), resolution=0.2)
    agent._coarse = coarse
    agent._path_xy = coarse.cell_to_world(np.array([[2, c] for c in range(2, 8)])).astype(np.float64)
    agent._approach = True
    return agent._path_xy


def test_inside_the_start_states_cell_the_robot_follows_the_plan():
    """A new plan starts at the robot's planning cell; anywhere inside that cell the robot
    is on the plan and steers as on any plan, never turning to the cell's centre first
    (from a corner of its cell, 0.12 m from the centre, it turned up to 180 degrees, and
    each replan's centre lay in another direction: 35 s of turning in place, ipa lab_intel).
    Checked on a lattice of the cell (corners included) and eight headings."""
    agent = SearchAgent("Television", CLASSES, prior=SemanticPrior.uniform(), config=SYNC)
    offsets = np.linspace(-0.099, 0.099, 9)
    for dx in offsets:
        for dy in offsets:
            for yaw in np.linspace(-np.pi, np.pi, 8, endpoint=False):
                path = _plan_east(agent)
                pose = np.array([path[0, 0] + dx, path[0, 1] + dy, yaw])
                got = agent._control(pose)
                agent._approach = False
                assert got == agent._control(pose), (dx, dy, yaw)


def test_off_the_start_states_cell_the_robot_first_turns_to_it():
    """Outside its start state's cell (too near an obstacle to be a state) the robot turns
    to that state before driving, where following the path would already drive."""
    agent = SearchAgent("Television", CLASSES, prior=SemanticPrior.uniform(), config=SYNC)
    path = _plan_east(agent)
    pose = np.array([path[0, 0] - 0.15, path[0, 1], np.pi / 4])  # west of the cell, facing NE
    v, w = agent._control(pose)
    assert v == 0.0 and w < 0.0  # turning right, toward the state due east
    agent._approach = False
    assert agent._control(pose)[0] > 0.0


def test_an_object_whose_detections_rank_other_classes_first_is_not_declared(prior):
    """Detections at one place alternate between looking most like a sofa and most like a
    bed, each with a television close behind (several objects in one gate: a side table and
    a pen after a pose jump). The product of their likelihoods makes the track a television
    with p > 0.99 though none of them ranks it first, so the television is not the class
    most of them vote for and the track is not declared (soak run, session 14: a toilet
    declared in a house that has none). The same place detected as a television first,
    every frame, is declared (the test above)."""
    from semsearch.types import Detection

    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC)
    grid = _room_with_wall()
    xy = (2.9, 1.0)
    tv = CLASSES.index("Television")
    statuses = []
    for k in range(120):
        pose = np.array([1.0 + 0.001 * k, 1.0, 0.0])
        conf = np.full(len(CLASSES), 0.08 / (len(CLASSES) - 2))
        conf[CLASSES.index("Sofa" if k % 2 else "Bed")] = 0.5
        conf[tv] = 0.42
        dx, dy = xy[0] - pose[0], xy[1] - pose[1]
        det = Detection(range=float(np.hypot(dx, dy)), bearing=float(np.arctan2(dy, dx) - pose[2]),
                        meas_cov=np.diag([8e-4, 1e-4]), confidences=conf)
        cmd = agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6,
                                     detections=(det,)))
        statuses.append(cmd.status)
    assert "DONE" not in statuses
    (obj,) = agent.fused_map.objects
    assert obj.existence * obj.class_probs[tv] > 1.0 - agent.params.epsilon  # the old rule declared it


def test_a_weak_detectors_target_is_declared_though_most_detections_rank_another_class(prior):
    """A weak detector (true_class_alpha 1.5 over five classes): about a third of the
    television's detections rank it first, the rest spread over the other four classes.
    The television wins the plurality and is declared, at a frame where a majority rule
    would not have declared it (and with a third of the votes, seldom ever)."""
    from semsearch.mapping import DirichletDetectorModel
    from semsearch.types import Detection

    model = DirichletDetectorModel.symmetric(len(CLASSES), 1.5)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=SYNC, detector_model=model)
    grid = _room_with_wall()
    xy = (2.9, 1.0)
    tv = CLASSES.index("Television")
    rng = np.random.default_rng(7)
    ranked_first = []
    cmd = None
    for k in range(300):
        pose = np.array([1.0 + 0.001 * k, 1.0, 0.0])
        conf = model.sample(tv, rng=rng)
        ranked_first.append(int(np.argmax(model.log_likelihood(conf))) == tv)
        dx, dy = xy[0] - pose[0], xy[1] - pose[1]
        det = Detection(range=float(np.hypot(dx, dy)), bearing=float(np.arctan2(dy, dx) - pose[2]),
                        meas_cov=np.diag([8e-4, 1e-4]), confidences=conf)
        cmd = agent.step(Observation(time=0.1 * k, grid=grid, pose_mean=pose, pose_cov=np.eye(3) * 1e-6,
                                     detections=(det,)))
        if cmd.status == "DONE":
            break
    assert cmd is not None and cmd.status == "DONE"
    assert np.hypot(*(np.asarray(cmd.declared.mean) - xy)) < 0.1
    assert 2 * sum(ranked_first) <= len(ranked_first)  # no majority ranked it first
