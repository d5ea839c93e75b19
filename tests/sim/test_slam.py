"""The SLAM stand-in: pose-belief consistency (NEES) and log-odds mapping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from semsearch.mapping.raycast import lines_of_sight
from semsearch.sim.robot import unicycle_step
from semsearch.sim.sensors import RangeSensorConfig, scan
from semsearch.sim.slam import PERFECT_COV, PoseDrift, SlamConfig, SlamStandIn

from ._worlds import two_room_world


def _trajectory(rng, n, dt):
    """A wandering true trajectory (no map): random v in [0, 0.2], omega in [-0.4, 0.4]."""
    pose = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
    out = []
    for _ in range(n):
        pose = unicycle_step(pose, rng.uniform(0.0, 0.2), rng.uniform(-0.4, 0.4), dt)
        out.append(pose)
    return out


def nees_runs(config, n_runs, n_steps, dt=0.1, seed=0):
    """(n_runs, n_steps) NEES e' P^-1 e of the reported pose belief, yaw error wrapped."""
    root = np.random.default_rng(seed)
    out = np.empty((n_runs, n_steps))
    for i, g in enumerate(root.spawn(n_runs)):
        traj = _trajectory(g, n_steps, dt)
        drift = PoseDrift(config, [0.0, 0.0, traj[0][2]], rng=g)
        for t, pose in enumerate(traj):
            drift.step(pose, dt)
            e = drift.mean - pose
            e[2] = math.remainder(e[2], 2 * math.pi)
            out[i, t] = e @ np.linalg.solve(drift.cov, e)
    return out


def test_reported_covariance_is_consistent_nees():
    n_runs, n_steps = 100, 300  # 30 s: six corrections
    nees = nees_runs(SlamConfig(), n_runs, n_steps)
    # at every time step the run-average NEES times n_runs is chi2(3 n_runs)
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * n_runs) / n_runs
    per_step = nees.mean(axis=0)
    inside = np.mean((per_step > lo) & (per_step < hi))
    assert inside >= 0.85, (inside, per_step.min(), per_step.max())
    assert 2.7 < nees.mean() < 3.3  # about three standard errors (runs are correlated in time)
    # independent draws at one instant per run: a sharp two-sided test
    last = nees[:, -1]
    assert 0.001 < stats.chi2.cdf(last.sum(), 3 * n_runs) < 0.999


def test_a_wrong_covariance_fails_the_nees_test():
    """The test has teeth: a belief that under-reports its drift by 2x is caught."""
    class Overconfident(PoseDrift):
        @property
        def cov(self):  # type: ignore[override]
            return self._cov / 2.0

        @cov.setter
        def cov(self, value):
            self._cov = value

    cfg = SlamConfig()
    root = np.random.default_rng(3)
    vals = []
    for g in root.spawn(40):
        traj = _trajectory(g, 100, 0.1)
        d = Overconfident(cfg, [0.0, 0.0, traj[0][2]], rng=g)
        for pose in traj:
            d.step(pose, 0.1)
        e = d.mean - traj[-1]
        e[2] = math.remainder(e[2], 2 * math.pi)
        vals.append(e @ np.linalg.solve(d.cov, e))
    assert np.mean(vals) > stats.chi2.ppf(0.975, 120) / 40


def test_drift_grows_and_corrections_shrink():
    cfg = SlamConfig(correction_period=1.0)
    d = PoseDrift(cfg, [0.0, 0.0, 0.0], rng=np.random.default_rng(0))
    traces = []
    pose = np.zeros(3)
    for _ in range(20):
        pose = unicycle_step(pose, 0.2, 0.2, 0.1)
        d.step(pose, 0.1)
        traces.append(np.trace(d.cov))
    assert traces[8] > traces[0]  # grows while driving
    assert traces[9] < traces[8]  # the correction at 1 s shrinks it
    still = PoseDrift(SlamConfig(correction_period=math.inf), [0, 0, 0], rng=np.random.default_rng(0))
    for _ in range(10):
        still.step([0.0, 0.0, 0.0], 0.1)
    assert np.trace(still.cov) == pytest.approx(3e-6 + 3e-7, rel=1e-6)  # time floor only


def test_perfect_slam():
    d = PoseDrift(SlamConfig(perfect=True), [1.0, 2.0, 3.0], rng=np.random.default_rng(0))
    for pose in _trajectory(np.random.default_rng(1), 50, 0.1):
        d.step(pose, 0.1)
        np.testing.assert_array_equal(d.mean, np.array([pose[0], pose[1], math.remainder(pose[2], 2 * math.pi)]))
        np.testing.assert_array_equal(d.cov, PERFECT_COV)


@pytest.mark.parametrize("perfect", [True, False])
def test_spinning_robot_maps_the_room_around_it(perfect):
    world = two_room_world()
    occ = world.occupancy
    start = np.array([1.8, 1.8, 0.0])
    slam = SlamStandIn(occ, start, SlamConfig(perfect=perfect), rng=np.random.default_rng(2))
    cfg = RangeSensorConfig(n_beams=360, max_range=4.0)
    rng = np.random.default_rng(3)
    pose = start.copy()
    for _ in range(160):  # two turns at 0.4 rad/s
        pose = unicycle_step(pose, 0.0, 0.4, 0.1)
        angles, ranges = scan(occ, pose, cfg, rng=rng)
        slam.update(pose, 0.1, angles, ranges, cfg.max_range)
    got = slam.grid().data
    rc = np.argwhere(np.ones(occ.shape, bool))
    centres = occ.cell_to_world(rc)
    dist = np.hypot(*(centres - start[:2]).T)
    near = dist < 2.5
    seen = np.zeros(len(rc), bool)
    seen[near] = lines_of_sight(occ, start[:2], centres[near])  # free line up to the cell
    true = occ.data[rc[:, 0], rc[:, 1]]
    mapped = got[rc[:, 0], rc[:, 1]]
    free_cells = seen & (true == 0)
    assert np.mean(mapped[free_cells] == 0) > 0.97
    # occupied cells of the map are walls or furniture (or touch them: sensor noise, drift)
    occupied = np.argwhere(got == 1)
    pad = np.pad(occ.data == 1, 1)
    touch = np.zeros(occ.shape, bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            touch |= pad[1 + dr : 1 + dr + occ.shape[0], 1 + dc : 1 + dc + occ.shape[1]]
    assert np.mean(touch[occupied[:, 0], occupied[:, 1]]) > 0.97
    assert np.mean(occ.data[occupied[:, 0], occupied[:, 1]] == 1) > (0.9 if perfect else 0.6)
    # the wall surface facing the robot is found: occupied cells reached by a free line
    walls = np.flatnonzero(near & (true == 1))
    cell = [np.array([[*centres[i], occ.resolution / 2, occ.resolution / 2, 0.0]]) for i in walls]
    hit_cells = np.zeros(len(rc), bool)
    hit_cells[walls] = lines_of_sight(occ, start[:2], centres[walls], see_through=cell)
    assert hit_cells.sum() > 100
    assert np.mean(mapped[hit_cells] == 1) > 0.8
    beyond = dist > cfg.max_range + 2 * occ.resolution
    assert beyond.sum() > 50 and np.all(mapped[beyond] == -1)  # nothing mapped out of reach


# --------------------------------------------------------------------------- faults (issue #16)


def test_a_pose_jump_moves_the_estimate_by_jump_size_at_its_time():
    """Without drift (zero variances, no corrections) the estimate is the truth until the
    first jump's time; at each jump time, and only then, the error steps by exactly
    ``jump_size`` with no yaw change, in a new direction each time; the reported covariance
    never changes."""
    cfg = SlamConfig(var_along=0.0, var_across=0.0, var_yaw_per_rad=0.0, var_yaw_per_m=0.0, var_time=0.0,
                     initial_cov=(0.0, 0.0, 0.0), correction_period=math.inf, jump_times=(1.0, 2.0), jump_size=0.5)
    d = PoseDrift(cfg, [0.0, 0.0, 0.0], rng=np.random.default_rng(4))
    errors = [np.zeros(3)]
    for pose in _trajectory(np.random.default_rng(5), 30, 0.1):
        d.step(pose, 0.1)
        errors.append(d.error.copy())
        np.testing.assert_array_equal(d.cov, np.zeros((3, 3)))
    steps = np.diff(np.array(errors), axis=0)  # steps[k]: the change at t = 0.1 (k + 1) s
    jumped = [k for k in range(len(steps)) if np.any(steps[k] != 0.0)]
    assert jumped == [9, 19]  # t = 1.0 s and 2.0 s
    for k in jumped:
        assert float(np.hypot(steps[k][0], steps[k][1])) == pytest.approx(0.5, abs=1e-12)
        assert steps[k][2] == 0.0
    assert not np.allclose(steps[9], steps[19])


def test_a_map_reset_forgets_the_map_and_maps_anew():
    world = two_room_world()
    occ = world.occupancy
    start = np.array([1.8, 1.8, 0.0])
    slam = SlamStandIn(occ, start, SlamConfig(perfect=True, reset_times=(10.0,)), rng=np.random.default_rng(2))
    cfg = RangeSensorConfig(n_beams=360, max_range=4.0)
    rng = np.random.default_rng(3)
    pose = start.copy()
    known = []
    for _ in range(120):  # turning at 0.4 rad/s; the reset at t = 10 s
        pose = unicycle_step(pose, 0.0, 0.4, 0.1)
        angles, ranges = scan(occ, pose, cfg, rng=rng)
        slam.update(pose, 0.1, angles, ranges, cfg.max_range)
        known.append(int(np.sum(slam.grid().data != -1)))
    assert known[98] > known[0]  # t = 9.9 s: mapped a turn and more
    assert known[99] < 0.5 * known[98]  # t = 10 s: one scan's worth of map
    assert known[-1] > known[99]


@pytest.mark.parametrize(("field", "value"), [
    ("jump_times", (1.0, -2.0)), ("jump_times", (float("nan"),)), ("jump_times", 5.0), ("jump_times", "1"),
    ("reset_times", (float("inf"),)), ("jump_size", -0.1), ("jump_size", float("nan")),
])
def test_fault_fields_are_validated(field, value):
    with pytest.raises((ValueError, TypeError), match=field):
        SlamConfig(**{field: value})
