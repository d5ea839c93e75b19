"""SearchAgent and FrontierBaseline in the closed loop, on small worlds with known answers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from semsearch import Command, Observation, SearchParams
from semsearch.agent import AgentConfig, FrontierBaseline, SearchAgent
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator, World
from tests.sim._worlds import two_room_world

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


def run(world: World, start, target="Television", *, seed=0, budget=300.0, agent_cls=SearchAgent,
        prior=None, record=False, **agent_kw):
    sim = Simulator(world, start, rng=seed, target=target, classes=CLASSES, time_budget=budget)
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
    replay = SearchAgent("Television", CLASSES, prior=prior, rng=5)
    for obs, cmd in trace:
        again = replay.step(obs)
        assert isinstance(again, Command)
        assert (again.v, again.omega, again.status) == (cmd.v, cmd.omega, cmd.status)


def test_a_saved_map_seeds_the_next_mission(prior, tmp_path):
    """A map saved after one mission starts the next: its objects are there from the first
    step, and the known target is looked at again (declared only once seen) before the
    declaration. (That the second search is shorter *on average* is not shown yet.)"""
    world = two_room_world()
    start = (0.4, 2.5, np.pi)
    first, agent, _ = run(world, start, prior=prior, seed=1, budget=400.0)
    assert first.success
    agent.fused_map.save(tmp_path / "house.npz")
    from semsearch.mapping import FusedMap

    old = FusedMap.load(tmp_path / "house.npz")
    seeded = SearchAgent("Television", CLASSES, prior=prior, fused_map=old)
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
        agent = SearchAgent("Television", CLASSES, prior=prior, rng=0,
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

