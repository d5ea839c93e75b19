"""The simulator loop: determinism, termination, success rule, l_i against brute force."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from semsearch.sim.simulator import (
    Simulator,
    geodesic_distance,
    in_visibility_region,
    traversable_mask,
    visibility_region,
)
from semsearch.sim.slam import SlamConfig
from semsearch.types import Command, Declaration

from ._worlds import two_room_world

CLASSES = ["Bed", "Sofa", "Television", "Toilet"]


def commands(n, seed=0):
    rng = np.random.default_rng(seed)
    return [Command(v=float(rng.uniform(0, 0.2)), omega=float(rng.uniform(-0.4, 0.4))) for _ in range(n)]


def run(sim, cmds, seed):
    out = [sim.reset(seed=seed)]
    for c in cmds:
        obs, _ = sim.step(c)
        out.append(obs)
    return out


def same_obs(a, b):
    return (
        a.time == b.time
        and np.array_equal(a.grid.data, b.grid.data)
        and np.array_equal(a.pose_mean, b.pose_mean)
        and np.array_equal(a.pose_cov, b.pose_cov)
        and np.array_equal(a.scan_ranges, b.scan_ranges, equal_nan=True)
        and len(a.detections) == len(b.detections)
        and all(np.array_equal(d.z, e.z) and np.array_equal(d.confidences, e.confidences)
                for d, e in zip(a.detections, b.detections))
    )


def test_same_seed_same_commands_same_observations():
    world = two_room_world()
    cmds = commands(40)
    kw = dict(target="Television", classes=CLASSES)
    a = run(Simulator(world, [4.0, 1.5, 0.0], **kw), cmds, seed=3)
    b = run(Simulator(world, [4.0, 1.5, 0.0], 99, **kw), cmds, seed=3)
    assert all(same_obs(x, y) for x, y in zip(a, b))
    assert sum(len(o.detections) for o in a) > 0
    c = run(Simulator(world, [4.0, 1.5, 0.0], **kw), cmds, seed=4)
    assert not all(same_obs(x, y) for x, y in zip(a, c))
    # a random start is drawn from the seed too
    s1, s2 = Simulator(world, None, target="Television"), Simulator(world, None, target="Television")
    s1.reset(seed=5)
    s2.reset(seed=5)
    np.testing.assert_array_equal(s1.start_pose, s2.start_pose)


def declare(xy, cls="Television"):
    return Command(v=0.0, omega=0.0, status="DONE",
                   declared=Declaration(object_id=7, class_name=cls, class_probability=0.995,
                                        mean=xy, cov=np.eye(2) * 0.01))


@pytest.mark.parametrize(
    ("start", "cmd", "success", "reason"),
    [
        ([4.2, 1.5, 0.0], declare([5.5, 1.6]), True, ""),
        ([4.2, 1.5, 0.0], declare([4.0, 1.6]), False, "within 1.0 m"),  # 1.6 m off
        ([4.2, 1.5, 0.0], declare([5.6, 1.5], "Toilet"), False, "not the target"),
        ([2.0, 2.6, 0.0], declare([5.6, 1.5]), False, "visibility region"),  # behind the wall
        ([4.2, 1.5, 0.0], Command(v=0.0, omega=0.0, status="FAILED"), False, "without a declaration"),
    ],
)
def test_success_rule(start, cmd, success, reason):
    sim = Simulator(two_room_world(), start, 0, target="Television", classes=CLASSES,
                    slam=SlamConfig(perfect=True))
    sim.reset()
    sim.step(Command(v=0.0, omega=0.1))
    _, info = sim.step(cmd)
    assert info["terminated"] and not info["truncated"]
    out = sim.result()
    assert out.success is success and reason in out.reason
    p, l_i = out.path_length, out.shortest_path_length
    assert (l_i == 0.0) == (start[0] > 3.0)  # starting in view of the TV, or behind the wall
    assert p == 0.0  # declaring does not move the robot, nor does turning in place
    assert out.spl == (1.0 if success else 0.0)  # l = p = 0: the SPL term is S
    with pytest.raises(RuntimeError, match="ended"):
        sim.step(Command(v=0.0, omega=0.0))


def test_truncation_collisions_and_outcome():
    sim = Simulator(two_room_world(), [2.5, 0.8, 0.0], 1, target="Television", classes=CLASSES, time_budget=3.0)
    sim.reset()
    n = 0
    while True:
        _, info = sim.step(Command(v=0.2, omega=0.0))  # into the wall
        n += 1
        if info["truncated"]:
            break
    assert n == 30 and not info["terminated"]
    out = sim.result()
    assert not out.success and out.truncated and out.sim_time == pytest.approx(3.0)
    assert out.collisions == info["collisions"] > 0
    assert out.path_length < 0.3 and out.steps == 30
    assert 0.0 < out.shortest_path_length < 1.0  # a few steps to see the TV through the door
    assert out.to_dict()["collisions"] == out.collisions


def test_errors():
    world = two_room_world()
    with pytest.raises(ValueError, match="target must be one of"):
        Simulator(world, [1.5, 1.5, 0], target="Television", classes=["Sofa"])
    sim = Simulator(world, [1.5, 1.5, 0], target="Television")
    with pytest.raises(RuntimeError, match="reset"):
        sim.step(Command(v=0, omega=0))
    sim.reset()
    with pytest.raises(TypeError, match="Command"):
        sim.step((0.1, 0.0))


def brute_geodesic(trav, start, targets, res):
    """networkx Dijkstra on an explicitly built 8-connected graph (the documented rule)."""
    h, w = trav.shape
    g = nx.DiGraph()
    for r in range(h):
        for c in range(w):
            if not (trav[r, c] or (r, c) == start):
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w) or not trav[rr, cc]:
                        continue
                    if dr and dc and not (trav[r + dr, c] and trav[r, c + dc]):
                        continue
                    g.add_edge((r, c), (rr, cc), weight=math.hypot(dr, dc))
    goals = [tuple(x) for x in np.argwhere(targets & trav)]
    if targets[start]:
        return 0.0
    if start not in g:
        return math.inf
    dist = nx.single_source_dijkstra_path_length(g, start)
    best = min((dist[t] for t in goals if t in dist), default=math.inf)
    return best * res


def test_shortest_path_against_networkx_on_small_worlds():
    rng = np.random.default_rng(0)
    for _ in range(25):
        h, w = rng.integers(4, 16, 2)
        trav = rng.random((h, w)) > 0.3
        targets = rng.random((h, w)) > 0.93
        start = (int(rng.integers(h)), int(rng.integers(w)))
        got = geodesic_distance(trav, start, targets, 0.1)
        want = brute_geodesic(trav, start, targets, 0.1)
        assert got == pytest.approx(want, abs=1e-9) or (math.isinf(got) and math.isinf(want))
    # and the simulator's l_i on the two-room world at 0.1 m
    world = two_room_world(0.1)
    sim = Simulator(world, [0.4, 1.2, 0.0], 0, target="Television", classes=CLASSES)
    sim.reset()
    trav = traversable_mask(world.occupancy, 0.18)
    region = visibility_region(world, world.objects_of_class("Television")[0])
    start = tuple(world.occupancy.world_to_cell([0.4, 1.2])[0])
    l_i = sim.result().shortest_path_length
    assert l_i == pytest.approx(brute_geodesic(trav, start, region, 0.1))
    # at least the straight line to the nearest reachable region cell
    goal = world.occupancy.cell_to_world(np.argwhere(region & trav))
    assert l_i >= np.min(np.hypot(*(goal - world.occupancy.cell_to_world([start])).T)) - 1e-9 > 0


def test_visibility_region_matches_the_detector_rule():
    world = two_room_world()
    tv = world.objects_of_class("Television")[0]
    region = visibility_region(world, tv)
    occ = world.occupancy
    rc = np.argwhere(region)
    xy = occ.cell_to_world(rc)
    d = np.hypot(*(xy - tv.xy).T)
    assert np.all((d >= 0.1) & (d <= 5.0)) and np.all(occ.data[region] == 0)
    # nothing in room 1 except what sees through the door
    room1 = xy[:, 0] < 2.95
    y_at_wall = xy[room1, 1] + (3.0 - xy[room1, 0]) * (tv.xy[1] - xy[room1, 1]) / (tv.xy[0] - xy[room1, 0])
    assert np.all((y_at_wall > 1.2) & (y_at_wall < 2.0)) and room1.sum() > 10
    # behind the TV stand (east of it) the TV is hidden by nothing: the stand is its parent
    assert in_visibility_region(world, tv, [[5.8, 1.5]])[0]
    # the bed hides the TV from just behind the bed
    assert not in_visibility_region(world, tv, [[3.6, 0.4]])[0]


def test_detections_follow_the_mapping_conventions():
    """The agent's object filter, fed the simulator's observations, finds the true TV."""
    from semsearch.mapping.objects import init_object_position, update_object_position

    world = two_room_world()
    tv = world.objects_of_class("Television")[0]
    sim = Simulator(world, [4.0, 1.2, 0.3], 2, target="Television", classes=CLASSES)
    obs = sim.reset()
    mean = cov = None
    for _ in range(60):
        k = [i for i, oid in enumerate(sim.last_detected_ids) if oid == tv.id]
        if k:
            d = obs.detections[k[0]]
            if mean is None:
                mean, cov = init_object_position(obs.pose_mean, obs.pose_cov, d.z, d.meas_cov)
            else:
                mean, cov = update_object_position(mean, cov, obs.pose_mean, obs.pose_cov, d.z, d.meas_cov)
        obs, _ = sim.step(Command(v=0.0, omega=0.05))
    assert mean is not None
    err = mean - tv.xy
    assert np.hypot(*err) < 0.1 and err @ np.linalg.solve(cov, err) < 13.8  # chi2(2) 99.9 %
