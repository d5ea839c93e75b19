"""Planning in the background (AgentConfig.synchronous=False, the default): step() goes on
while a replan runs, the robot following its previous plan, and adopts the plan when it is
done (#15). The tests hold a replan back with an event instead of timing anything: a step
that waited for the replan would never return before the event is set."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from semsearch.agent import AgentConfig, SearchAgent
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator
from tests.sim._worlds import two_room_world

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


class HeldBack(SearchAgent):
    """An agent whose replans wait for ``release`` (a building-size map's slow replan)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.release = threading.Event()
        self.started = threading.Event()

    def _replan(self, *args, **kwargs):
        self.started.set()
        if not self.release.wait(timeout=60.0):
            raise AssertionError("the replan was never released: a step waited for it")
        return super()._replan(*args, **kwargs)


def _sim(start=(0.4, 2.5, np.pi), seed=0, budget=400.0):
    return Simulator(two_room_world(), start, rng=seed, target="Television", classes=CLASSES, time_budget=budget)


def test_a_step_returns_while_its_replan_is_held_back(prior):
    sim = _sim()
    agent = HeldBack("Television", CLASSES, prior=prior, rng=0, config=AgentConfig(step_budget=0.01))
    obs = sim.reset(seed=0)
    cmds = []
    for _ in range(5):
        cmd = agent.step(obs)  # would block for 60 s (and fail) if it waited for the replan
        cmds.append(cmd)
        obs, _info = sim.step(cmd)
    assert agent.started.is_set()
    assert agent._job is not None and not agent.cycles  # the replan is still under way
    # Meanwhile the robot has no plan yet: it turns in place to look around.
    assert all(c.v == 0.0 and c.omega > 0.0 and len(c.path) == 0 for c in cmds)
    agent.release.set()
    for _ in range(200):
        cmd = agent.step(obs)
        obs, _info = sim.step(cmd)
        if agent.cycles:
            break
    assert agent.cycles, "the finished replan was never adopted"
    assert agent.planning_grid is not None
    agent.close()
    assert agent._executor is None


def test_a_plan_asked_for_while_one_runs_is_made_after_it(prior):
    """The control loop invalidates the plan (a back-off, a rejected candidate) while a
    replan runs: the adopted plan is then replaced at the next step."""
    sim = _sim()
    agent = HeldBack("Television", CLASSES, prior=prior, rng=0, config=AgentConfig(step_budget=0.01))
    obs = sim.reset(seed=0)
    agent.step(obs)
    assert agent._job is not None
    agent._invalidate_plan()
    agent.release.set()
    agent._collect_plan(None)
    assert agent.cycles and not agent._planned
    agent.close()


def test_the_background_agent_finds_the_target(prior):
    """Unpaced, the simulator steps as fast as the agent answers; the background replans
    are adopted a few frames late, and the search still ends with the TV found."""
    sim = _sim()
    with SearchAgent("Television", CLASSES, prior=prior, rng=0) as agent:
        assert not agent.config.synchronous
        obs = sim.reset(seed=0)
        while True:
            obs, info = sim.step(agent.step(obs))
            if info["terminated"] or info["truncated"]:
                break
    res = sim.result()
    assert res.success, res.reason
    assert agent.cycles


def test_a_replan_error_is_raised_by_the_step_that_adopts_it(prior):
    class Broken(SearchAgent):
        def _replan(self, *args, **kwargs):
            raise RuntimeError("planner broke")

    sim = _sim()
    agent = Broken("Television", CLASSES, prior=prior, rng=0)
    obs = sim.reset(seed=0)
    with pytest.raises(RuntimeError, match="planner broke"):
        for _ in range(50):
            obs, _info = sim.step(agent.step(obs))
    agent.close()


def test_synchronous_and_step_budget_are_validated():
    with pytest.raises(TypeError, match="synchronous"):
        AgentConfig(synchronous=1)
    with pytest.raises(ValueError, match="step_budget"):
        AgentConfig(step_budget=0.0)
