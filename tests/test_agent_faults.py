"""The agent under faults a real robot's stack produces: a clock that goes backwards, a pose
off its map, a lost pose belief (#16). Each fault is injected into the observations of the
simulator's closed loop, so the agent sees exactly what it would see on a robot."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from semsearch.agent import AgentConfig, SearchAgent, _position_sigma
from semsearch.planning.rewards import gaussian_reward
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator
from tests.sim._worlds import two_room_world

CLASSES = ("Bed", "Sofa", "TVStand", "Television", "Toilet")


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


def loop(prior, start, fault, *, frames=200, budget=300.0, seed=0, world=None, config=None):
    """Run the closed loop with ``fault(obs, k) -> obs`` applied to frame ``k``; return the
    agent, the commands and the simulator's result."""
    world = two_room_world() if world is None else world
    sim = Simulator(world, start, rng=seed, target="Television", classes=CLASSES, time_budget=budget)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=seed,
                        config=AgentConfig(synchronous=True) if config is None else config)
    obs = sim.reset(seed=seed)
    cmds = []
    for k in range(frames):
        cmd = agent.step(fault(obs, k))
        cmds.append(cmd)
        obs, info = sim.step(cmd)
        if info["terminated"] or info["truncated"]:
            break
    return agent, cmds, sim.result()


def test_time_going_backwards_is_refused_with_both_times(prior):
    world = two_room_world()
    sim = Simulator(world, (0.4, 2.5, 0.0), rng=0, target="Television", classes=CLASSES)
    agent = SearchAgent("Television", CLASSES, prior=prior, rng=0, config=AgentConfig(synchronous=True))
    obs = sim.reset(seed=0)
    for _ in range(5):
        obs, _info = sim.step(agent.step(obs))
    agent.step(obs)
    earlier = replace(obs, time=obs.time - 0.3)
    with pytest.raises(ValueError, match=r"observation\.time must not go backwards.*after"):
        agent.step(earlier)
    # A repeated stamp is a frame like any other (no error); the agent still plans.
    agent.step(obs)
    assert agent.cycles


def test_a_pose_off_the_map_never_ends_the_mission_failed(prior):
    """The pose belief puts the robot 0.5 m beyond the grid's edge for the first 30 frames
    (a SLAM that has not converged yet); the agent must not conclude that nothing is left
    to explore, and once the pose comes back it finds the TV."""
    def off_map(obs, k):
        if k >= 30:
            return obs
        g = obs.grid
        x0, y0 = g.origin[0], g.origin[1]
        return replace(obs, pose_mean=np.array([x0 - 0.5, y0 - 0.5, obs.pose_mean[2]]))

    _agent, cmds, res = loop(prior, (0.4, 2.5, np.pi), off_map, frames=4000, budget=400.0)
    assert all(c.status != "FAILED" for c in cmds[:30])
    assert res.success, res.reason


def test_a_lost_robot_explores_but_declares_nothing(prior):
    """Pose sigma 30 m, the robot starting in front of the TV (the unfaulted agent declares
    it within a minute, test_agent.test_target_in_view_is_found): the lost agent keeps
    exploring and never declares."""
    lost_cov = np.diag([900.0, 900.0, 0.5])

    def lost(obs, k):
        return replace(obs, pose_cov=lost_cov)

    agent, cmds, res = loop(prior, (4.3, 1.5, 0.0), lost, frames=600, budget=120.0)
    assert _position_sigma(lost_cov) == pytest.approx(30.0)
    assert agent.status != "DONE" and not res.success
    assert all(c.declared is None for c in cmds)
    assert any(abs(c.v) > 0.0 or abs(c.omega) > 0.0 for c in cmds)


def test_the_reward_kernel_of_a_lost_robot_is_clipped_to_the_map():
    """30 m of position sigma on a 5 cm grid would be a 3601 x 3601 kernel; clipped to a
    40 x 60 grid it is at most 79 x 119, and a single weight still spreads over the whole
    grid as the (renormalised) Gaussian says: nearly flat."""
    w = np.zeros((40, 60))
    w[20, 30] = 1.0
    r = gaussian_reward(w, np.diag([900.0, 900.0]), 0.05)
    assert r.shape == w.shape
    assert np.all(r > 0.0)
    assert r.max() / r.min() < 1.01
    # an absurd covariance (1e300 m^2) is bounded the same way
    r2 = gaussian_reward(w, np.diag([1e300, 1e300]), 0.05)
    assert np.all(np.isfinite(r2)) and np.all(r2 >= 0.0)


@pytest.mark.parametrize("cov", [np.diag([0.04, 0.01]), np.array([[0.05, 0.02], [0.02, 0.03]]), np.zeros((2, 2))])
def test_position_sigma_is_the_largest_eigenvalue(cov):
    full = np.zeros((3, 3))
    full[:2, :2] = cov
    assert _position_sigma(full) == pytest.approx(math.sqrt(np.linalg.eigvalsh(cov).max()), abs=1e-12)


def test_lost_sigma_is_validated():
    with pytest.raises(ValueError, match="lost_sigma"):
        AgentConfig(lost_sigma=0.0)


def _regrown(obs, pad):
    """The same map in the same world frame, grown by ``pad`` unknown cells on every side
    (a SLAM that re-origins and resizes its grid as it maps)."""
    g = obs.grid
    data = np.pad(np.asarray(g.data), pad, constant_values=-1)
    ox, oy, yaw = g.origin
    grid = type(g)(data=data, resolution=g.resolution, origin=(ox - pad * g.resolution, oy - pad * g.resolution, yaw))
    return replace(obs, grid=grid)


def test_a_map_re_origined_and_resized_mid_mission_is_followed(prior):
    """From frame 40 on the SLAM grid is 30 cells larger on every side (origin moved by
    1.5 m); the agent re-segments, replans in the new frame and still finds the TV."""
    agent, cmds, res = loop(prior, (0.4, 2.5, np.pi), lambda o, k: _regrown(o, 30) if k >= 40 else o,
                            frames=4000, budget=400.0)
    assert res.success, res.reason
    h, w = two_room_world().occupancy.shape
    assert agent.fused_map.grid.shape == (h + 60, w + 60)
    assert all(c.status != "FAILED" for c in cmds)


def test_a_map_reset_mid_mission_is_no_reason_to_fail(prior):
    """At frame 60 the SLAM restarts: five frames of an all-unknown map, then its map grows
    again from the scans. The agent must neither crash nor end the mission FAILED."""
    def reset(obs, k):
        if 60 <= k < 65:
            return replace(obs, grid=obs.grid.with_data(np.full(obs.grid.shape, -1, np.int8)))
        return obs

    _agent, cmds, res = loop(prior, (0.4, 2.5, np.pi), reset, frames=4000, budget=400.0)
    assert all(c.status != "FAILED" for c in cmds)
    assert res.success, res.reason


def test_a_pose_jump_after_a_loop_closure_keeps_the_mission_going(prior):
    """At frame 50 the pose estimate jumps by 0.5 m (a loop closure corrects it) and stays
    corrected: no crash, no FAILED, the TV is found."""
    def jump(obs, k):
        if k < 50:
            return replace(obs, pose_mean=obs.pose_mean + np.array([0.5, 0.0, 0.0]))
        return obs

    _agent, cmds, res = loop(prior, (0.4, 2.5, np.pi), jump, frames=4000, budget=400.0)
    assert all(c.status != "FAILED" for c in cmds)
    assert res.success, res.reason


def test_the_simulators_slam_faults_keep_the_mission_going(prior):
    """The same faults as the simulator's options (``SlamConfig.jump_times``,
    ``reset_times``), with a detector that misses and sees phantoms, through
    ``run_episode``: a 0.5 m pose jump at 3 s and a map restart at 6 s. No crash, never
    FAILED, and the television is found."""
    from semsearch.eval import run_episode
    from semsearch.sim import DetectorConfig, SlamConfig

    statuses = []
    res = run_episode(
        two_room_world(), (0.4, 2.5, np.pi), "Television", seed=0, time_budget=400.0, classes=CLASSES,
        prior=prior, slam=SlamConfig(jump_times=(3.0,), reset_times=(6.0,)),
        detector=DetectorConfig(false_positive_rate=0.05, miss_probability=0.2),
        on_step=lambda obs, cmd, agent, info: statuses.append(cmd.status),
    )
    assert "FAILED" not in statuses
    assert res.success, res.reason
    assert len(statuses) > 60  # past both faults
