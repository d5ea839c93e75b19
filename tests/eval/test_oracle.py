"""OracleAgent: the ground-truth upper bound succeeds near-optimally, and fails at once when
no target instance can be reached."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

from semsearch import Command, Declaration
from semsearch.eval.oracle import OracleAgent, make_oracle
from semsearch.sim import Simulator, World
from tests.sim._worlds import two_room_world

HOUSE = "/work/shared/data/procthor/houses/zg_houses20_0.json"


def run(world: World, start, target: str, *, seed: int = 0, budget: float = 400.0, **kw):
    """The loop of :func:`semsearch.eval.run_episode`, with the oracle as the agent."""
    sim = Simulator(world, start, rng=seed, target=target, time_budget=budget)
    agent = make_oracle(world, target, **kw)
    obs = sim.reset(seed=seed)
    cmds: list[Command] = []
    while True:
        cmd = agent.step(obs)
        cmds.append(cmd)
        obs, info = sim.step(cmd)
        if info["terminated"] or info["truncated"]:
            break
    return sim.result(), agent, cmds


def far_starts(world: World, target: str, n: int, min_l: float = 2.5) -> list[np.ndarray]:
    """``n`` starts of ``world.sample_start`` whose l_i is at least ``min_l`` [m] (near the
    region the SPL term is dominated by the declaration margin)."""
    out = []
    for k in range(200):
        start = world.sample_start(np.random.default_rng(k))
        sim = Simulator(world, start, rng=0, target=target)
        try:
            sim.reset(seed=0)
        except ValueError:  # a start whose disc touches an obstacle
            continue
        if sim.shortest_path_length() >= min_l:
            out.append(start)
            if len(out) == n:
                break
    assert len(out) == n
    return out


def closed_door(world: World) -> World:
    occ = world.occupancy.data.copy()
    c = int(3.0 / world.occupancy.resolution)
    occ[:, c - 1 : c + 1] = 1
    return replace(world, occupancy=world.occupancy.with_data(occ))


# Starts in the living room out of the television's sight through the door. (Much of the
# living room sees it through the door within 5 m but not within the oracle's 4.5 m: from
# there l_i is a few decimetres and the SPL term says little.)
@pytest.mark.parametrize("start", [(1.8, 2.6, -np.pi / 2), (2.5, 0.35, 0.0), (2.6, 2.6, np.pi)])
def test_two_rooms_from_the_other_room(start):
    res, agent, cmds = run(two_room_world(), start, "Television")
    assert res.success, res.reason
    assert agent.status == "DONE" and cmds[-1].status == "DONE"
    assert res.collisions == 0
    assert res.shortest_path_length > 0.4
    assert res.spl >= 0.8, (res.spl, res.path_length, res.shortest_path_length)
    dec = cmds[-1].declared
    assert isinstance(dec, Declaration) and dec.class_name == "Television" and dec.class_probability == 1.0
    assert dec.object_id == agent.goal_object_id == res.matched_object_id == 3
    # Speed limits, and a path that starts at the robot and ends in the region.
    assert all(abs(c.v) <= 0.2 + 1e-12 and abs(c.omega) <= 0.4 + 1e-12 for c in cmds)
    assert np.hypot(*(agent.path[0] - np.asarray(start[:2]))) < 0.1
    assert agent.fused_map is None and agent.cycles == [] and agent.planning_time > 0.0


def test_two_rooms_sampled_starts():
    world = two_room_world()
    for k, start in enumerate(
        [world.sample_start(np.random.default_rng(k)) for k in range(4)]
        + [(0.4, 2.5, np.pi), (0.4, 1.5, 0.0)]
    ):
        res, _, _ = run(world, start, "Television", seed=k)
        assert res.success, (k, res.reason)
        assert res.collisions == 0


@pytest.mark.skipif(not os.path.exists(HOUSE), reason="ProcTHOR house not available")
@pytest.mark.parametrize("target", ["Toilet", "Fridge"])
def test_procthor_house(target):
    world = World.from_procthor(HOUSE)
    for k, start in enumerate(far_starts(world, target, 3)):
        res, _, _ = run(world, start, target, seed=k)
        assert res.success, (k, res.reason)
        assert res.collisions == 0
        assert res.spl >= 0.8, (k, res.spl, res.path_length, res.shortest_path_length)


def test_unreachable_target_fails_at_once():
    res, agent, cmds = run(closed_door(two_room_world()), (0.4, 2.5, 0.0), "Television")
    assert agent.status == "FAILED" and len(cmds) == 1 and cmds[0].status == "FAILED"
    assert res.terminated and not res.success and res.sim_time == 0.0


def test_absent_target_fails_at_once():
    world = two_room_world()
    world = replace(world, objects=tuple(o for o in world.objects if o.cls != "Television"))
    sim = Simulator(world, (0.4, 2.5, 0.0), rng=0, target="Television", classes=("Sofa", "Television"))
    agent = OracleAgent(world, "Television")
    obs = sim.reset(seed=0)
    cmd = agent.step(obs)
    assert cmd.status == "FAILED" and cmd.declared is None and cmd.v == 0.0
    _, info = sim.step(cmd)
    assert info["terminated"]
    assert agent.step(obs).status == "FAILED"  # stays failed


def test_start_in_view_declares_at_once():
    res, _, cmds = run(two_room_world(), (4.3, 1.5, 0.0), "Television")
    assert res.success and len(cmds) == 1 and res.path_length == 0.0 and res.spl == 1.0


def test_validation():
    world = two_room_world()
    with pytest.raises(TypeError):
        OracleAgent(object(), "Television")
    with pytest.raises(TypeError):
        OracleAgent(world, "")
    with pytest.raises(ValueError):
        OracleAgent(world, "Television", max_v=0.0)
    with pytest.raises(ValueError):
        OracleAgent(world, "Television", visibility_range=(2.0, 1.0))
    with pytest.raises(TypeError):
        OracleAgent(world, "Television").step("not an observation")  # type: ignore[arg-type]
