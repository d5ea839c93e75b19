"""The unicycle robot: motion, speed limits, noise, collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semsearch.mapping import OccupancyGrid
from semsearch.sim import _kernels as SK
from semsearch.sim.robot import Robot, RobotConfig, disc_collides, unicycle_step, wrap_angle

from ._worlds import two_room_world

QUIET = RobotConfig(v_noise_std=0.0, omega_noise_std=0.0)


def test_unicycle_known_answers():
    np.testing.assert_allclose(unicycle_step([1.0, 2.0, np.pi / 2], 0.5, 0.0, 2.0), [1.0, 3.0, np.pi / 2], atol=1e-12)
    # a full circle of radius v / omega comes back to the start
    pose = np.array([0.0, 0.0, 0.3])
    for _ in range(100):
        pose = unicycle_step(pose, 0.2, 2 * np.pi / 10.0, 0.1)
    np.testing.assert_allclose(pose, [0.0, 0.0, 0.3], atol=1e-9)
    # a quarter circle of radius 1 from the origin heading +x ends at (1, 1)
    np.testing.assert_allclose(unicycle_step([0, 0, 0], 1.0, 1.0, np.pi / 2), [1.0, 1.0, np.pi / 2], atol=1e-12)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi) and wrap_angle(-np.pi) == pytest.approx(np.pi)


def test_limits_and_noise():
    world = two_room_world()
    robot = Robot(world.occupancy, [1.5, 1.5, 0.0], RobotConfig())
    rng = np.random.default_rng(0)
    vs = np.array([robot.noisy_velocity(5.0, -5.0, rng=rng) for _ in range(4000)])
    # clipped to the authors' limits, then the documented noise
    assert vs[:, 0].mean() == pytest.approx(0.2, abs=0.002) and vs[:, 1].mean() == pytest.approx(-0.4, abs=0.004)
    assert vs[:, 0].std() == pytest.approx(0.02, rel=0.06) and vs[:, 1].std() == pytest.approx(0.04, rel=0.06)
    assert robot.noisy_velocity(0.0, 0.0, rng=rng) == (0.0, 0.0)  # standing still is exact


def test_collision_stops_the_robot_and_is_counted():
    world = two_room_world()
    robot = Robot(world.occupancy, [2.5, 0.8, 0.0], QUIET)  # heading to the wall at x = 2.95
    rng = np.random.default_rng(1)
    hits = [robot.step(0.2, 0.0, 0.1, rng=rng) for _ in range(60)]
    assert sum(hits) == robot.collisions >= 30
    # stopped at the last collision-free pose: within half a cell of touching the wall
    assert 2.95 - 0.18 - 0.025 - 1e-9 <= robot.pose[0] <= 2.95 - 0.18 + 1e-9
    assert not disc_collides(world.occupancy, robot.pose[:2], 0.18)
    before = robot.pose.copy()
    robot.step(0.2, 0.0, 0.1, rng=rng)
    np.testing.assert_array_equal(robot.pose, before)
    assert robot.path_length == pytest.approx(robot.pose[0] - 2.5)
    # turning in place never collides, and it can drive away again
    assert not robot.step(0.0, 0.4, 0.1, rng=rng)
    for _ in range(80):
        robot.step(0.0, 0.4, 0.1, rng=rng)
    assert math.cos(robot.pose[2]) < -0.99  # now facing away from the wall
    assert not robot.step(0.2, 0.0, 0.1, rng=rng)
    assert robot.pose[0] < before[0] - 0.015


def test_start_in_collision_raises():
    world = two_room_world()
    with pytest.raises(ValueError, match="collision free"):
        Robot(world.occupancy, [2.9, 0.8, 0.0])


def test_disc_kernel_jit_and_python_agree():
    rng = np.random.default_rng(2)
    blocked = rng.random((30, 30)) < 0.05
    g = OccupancyGrid(data=blocked.astype(np.int8), resolution=0.1)
    for _ in range(300):
        u, v, r = rng.uniform(-0.2, 3.2), rng.uniform(-0.2, 3.2), rng.uniform(0.05, 0.4)
        fast = SK.disc_collides(blocked, u, v, r, 0.1)
        assert fast == SK.disc_collides.py_func(blocked, u, v, r, 0.1)
        # brute force: sample the disc densely
        t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        rad = np.linspace(0, r * 0.999, 12)
        pts = np.array([u, v]) + (rad[:, None, None] * np.stack([np.cos(t), np.sin(t)], -1)[None]).reshape(-1, 2)
        rc = g.world_to_cell(pts)
        inside = g.cell_inside(rc)
        brute = (~inside).any() or blocked[rc[inside, 0], rc[inside, 1]].any()
        if brute:
            assert fast  # the sampled disc hits: so must the exact test
    assert disc_collides(g, [1.55, 1.55], 0.01) == bool(blocked[15, 15])
