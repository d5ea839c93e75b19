"""Solvers against exact value iteration, hand-solved examples, edge cases, warm starts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.planning import GridMDP, Solution, _kernels, admissible_heuristic, solve

from .reference import dense_model, exact_values, policy_value, q_values
from .strategies import grid_problems


def _truth(free, reward, terminal, slip, gamma):
    P, _ = dense_model(free, slip)
    rr, cc = np.nonzero(free)
    r, t = reward[rr, cc], terminal[rr, cc]
    return P, r, t, exact_values(P, r, t, gamma)


def _check_against_vi(sol, P, r, t, gamma, vstar, tol):
    s0 = sol.start
    scale = abs(vstar[s0])
    fp = 1e-12 * (1.0 + np.abs(vstar).max())  # the reference's own accuracy
    # values within tolerance on the states the greedy policy reaches from the start
    # (relative to their own value or the start's: the solvers' certificate)
    reach = (sol.policy >= 0) | (np.arange(len(vstar)) == s0)
    err = np.abs(sol.values - vstar)[reach]
    allowed = tol * np.maximum(np.abs(vstar[reach]), scale) * 1.01 + fp
    assert (err <= allowed).all(), (err.max(), scale)
    assert abs(sol.values[s0] - vstar[s0]) <= tol * scale * 1.01 + fp
    # policy loss at the start
    vpi = policy_value(P, r, t, gamma, np.asarray(sol.policy))
    assert vpi[s0] >= vstar[s0] - tol * scale * 1.01 - fp
    # the reported bound really bounds the error at the start
    assert sol.residual >= abs(sol.values[s0] - vstar[s0]) - fp


@given(grid_problems(), st.sampled_from(["lrtdp", "rtdp", "vi", "auto"]), st.integers(0, 2**32))
def test_solvers_match_exact_vi(problem, method, seed):
    free, reward, terminal, slip, gamma, start = problem
    P, r, t, vstar = _truth(free, reward, terminal, slip, gamma)
    mdp = GridMDP.from_grid(free, reward, terminal, slip)
    tol = 1e-6
    sol = solve(mdp, start, gamma=gamma, method=method, tol=tol, rng=seed,
                max_trials=200_000)
    assert sol.converged
    _check_against_vi(sol, P, r, t, gamma, vstar, tol)
    if method in ("lrtdp", "rtdp"):
        assert (sol.values >= vstar - 1e-12).all()  # upper bound everywhere


@given(grid_problems(max_side=9), st.booleans(), st.booleans())
def test_heuristic_admissible_and_consistent(problem, truncated, slip_aware):
    free, reward, terminal, slip, gamma, start = problem
    P, r, t, vstar = _truth(free, reward, terminal, slip, gamma)
    mdp = GridMDP.from_grid(free, reward, terminal, slip)
    h = admissible_heuristic(mdp, gamma, start if truncated else None, margin_steps=2.0,
                             slip_aware=slip_aware)
    assert (h >= vstar - 1e-12).all()
    backup = q_values(P, r, t, gamma, h).max(axis=0)
    assert (h[~t] >= backup[~t] - 1e-12 * (1 + h[~t])).all()
    assert (h[t] == 0).all()


def test_heuristic_is_exact_relaxation_without_slip():
    # with slip 0 the relaxation is the problem itself, so h = V*
    free = np.ones((6, 7), bool)
    free[1:5, 3] = False
    reward = np.zeros(free.shape)
    terminal = np.zeros(free.shape, bool)
    reward[5, 6] = 1.0
    terminal[5, 6] = True
    reward[0, 0] = 0.5
    terminal[0, 0] = True
    _P, _r, _t, vstar = _truth(free, reward, terminal, 0.0, 0.9)
    mdp = GridMDP.from_grid(free, reward, terminal, 0.0)
    np.testing.assert_allclose(admissible_heuristic(mdp, 0.9), vstar, atol=1e-12)
    np.testing.assert_allclose(admissible_heuristic(mdp, 0.9, slip_aware=True), vstar,
                               atol=1e-12)


def test_slip_aware_heuristic_is_tighter():
    # a 1-wide corridor: every slip is blocked and stays, which the slip-aware bound
    # solves exactly (h = V*), while the relaxation assumes no slip (h = gamma ** (d - 1))
    free = np.zeros((3, 30), bool)
    free[1] = True
    reward = np.zeros(free.shape)
    reward[1, 29] = 1.0
    *_, vstar = _truth(free, reward, reward > 0, 0.2, 0.9)
    mdp = GridMDP.from_grid(free, reward, reward > 0)
    loose = admissible_heuristic(mdp, 0.9)
    tight = admissible_heuristic(mdp, 0.9, slip_aware=True)
    np.testing.assert_allclose(tight, vstar, rtol=1e-12)
    assert loose[0] > 1.5 * vstar[0]
    sol = solve(mdp, (1, 0), heuristic="slip", rng=0, tol=1e-6)
    assert sol.converged and abs(sol.values[0] - vstar[0]) <= 1e-6 * vstar[0]


def test_hand_solved_three_by_three():
    # corridor in the middle row, walls above and below: slips N/S are blocked and stay.
    free = np.zeros((3, 3), bool)
    free[1] = True
    reward = np.zeros((3, 3))
    reward[1, 2] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0, slip=0.2)
    g = 0.9
    v_mid = 0.8 / (1 - 0.2 * g)            # V = 0.8 * 1 + 0.2 * g * V
    v_left = 0.8 * g * v_mid / (1 - 0.2 * g)
    for method in ("lrtdp", "rtdp", "vi"):
        sol = solve(mdp, (1, 0), gamma=g, method=method, tol=1e-9, rng=1)
        assert sol.value_at((1, 1)) == pytest.approx(v_mid, rel=1e-8)
        assert sol.value_at((1, 0)) == pytest.approx(v_left, rel=1e-8)
        assert sol.action_at((1, 0)) == 2 and sol.action_at((1, 1)) == 2  # E
        assert sol.path((1, 0)).tolist() == [[1, 0], [1, 1], [1, 2]]


def test_hand_solved_deterministic_ring():
    # 3x3 with the centre blocked, no slip: corners cannot be cut, so the way from (0, 0)
    # to the target (2, 2) is 4 moves around the ring: V = 0.9 ** 3.
    free = np.ones((3, 3), bool)
    free[1, 1] = False
    reward = np.zeros((3, 3))
    reward[2, 2] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0, slip=0.0)
    sol = solve(mdp, (0, 0), method="vi", tol=1e-12)
    expect = {(0, 0): 0.729, (0, 1): 0.81, (0, 2): 0.9, (1, 2): 1.0, (1, 0): 0.81,
              (2, 0): 0.9, (2, 1): 1.0}
    for cell, v in expect.items():
        assert sol.value_at(cell) == pytest.approx(v, abs=1e-12)
    assert sol.action_at((0, 0)) == 0  # N and E tie: lowest index


def test_start_on_terminal():
    free = np.ones((2, 2), bool)
    reward = np.zeros((2, 2))
    reward[0, 0] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0)
    for method in ("lrtdp", "rtdp", "vi"):
        sol = solve(mdp, (0, 0), method=method)
        assert sol.converged and sol.value_at((0, 0)) == 0.0 and sol.action_at((0, 0)) == -1
        assert sol.path((0, 0)).tolist() == [[0, 0]]


def test_no_reachable_reward():
    free = np.ones((4, 4), bool)
    free[:, 2] = False
    reward = np.zeros((4, 4))
    reward[0, 3] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0)
    for method in ("lrtdp", "rtdp", "vi"):
        sol = solve(mdp, (0, 0), method=method)
        assert sol.converged and sol.value_at((0, 0)) == 0.0
        left = mdp.cells[:, 1] < 2
        assert (sol.values[left] == 0).all() and (sol.policy[left] == -1).all()


def test_start_off_free_space():
    free = np.ones((3, 3), bool)
    free[1, 1] = False
    mdp = GridMDP.from_grid(free, np.zeros((3, 3)), np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match=r"start: cell must be a free cell.*\(1, 1\)"):
        solve(mdp, (1, 1))
    with pytest.raises(ValueError, match="start must be a state in"):
        solve(mdp, 99)
    assert solve(mdp, mdp.state_of((1, 1), snap=True)).converged


def test_one_by_one():
    # every action stays, and a move that stays arrives nowhere: the reward is never paid
    mdp = GridMDP.from_grid(np.ones((1, 1), bool), np.full((1, 1), 0.5), np.zeros((1, 1), bool))
    for method in ("lrtdp", "rtdp", "vi"):
        sol = solve(mdp, (0, 0), method=method, tol=1e-8)
        assert sol.converged
        assert sol.value_at((0, 0)) == pytest.approx(0.0, abs=1e-12)
        assert sol.action_at((0, 0)) == -1  # every action is worth the same: nothing to choose


def test_pressing_into_a_wall_pays_nothing():
    # A dead end with a little reward (the Gaussian's share on a state next to a wall) and
    # a target two cells away, no slip, gamma 0.9. Were the reward paid on every blocked
    # move, staying would be worth 0.1 / (1 - 0.9) = 1.0 > 0.9 (the target), and the greedy
    # path would end where it starts; it is worth nothing, so the robot goes: V(0) = 0.9,
    # V(1) = 1 (the way back and forth, 0.1 / (1 - 0.81) = 0.53, is worth less).
    free = np.ones((1, 3), bool)
    reward = np.array([[0.1, 0.0, 1.0]])
    terminal = np.array([[False, False, True]])
    mdp = GridMDP.from_grid(free, reward, terminal, slip=0.0)
    for method in ("lrtdp", "rtdp", "vi"):
        sol = solve(mdp, (0, 0), gamma=0.9, method=method, tol=1e-10, rng=0)
        assert sol.value_at((0, 0)) == pytest.approx(0.9, rel=1e-8)
        assert sol.value_at((0, 1)) == pytest.approx(1.0, rel=1e-8)
        assert sol.path((0, 0)).tolist() == [[0, 0], [0, 1], [0, 2]]


def test_argument_errors():
    mdp = GridMDP.from_grid(np.ones((2, 2), bool), np.zeros((2, 2)), np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="gamma must lie in"):
        solve(mdp, 0, gamma=1.0)
    with pytest.raises(ValueError, match="method must be one of"):
        solve(mdp, 0, method="pi")
    with pytest.raises(ValueError, match="tol must be > 0"):
        solve(mdp, 0, tol=0.0)
    with pytest.raises(ValueError, match="max_trials must be an int >= 1"):
        solve(mdp, 0, max_trials=0)
    with pytest.raises(TypeError, match="mdp must be a GridMDP"):
        solve("x", 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"value_init must be a Solution or a \(4,\) array"):
        solve(mdp, 0, value_init=np.zeros(3))


def maze(n_cells: int, rng: np.random.Generator) -> np.ndarray:
    """A perfect maze of n_cells x n_cells rooms (randomised DFS), (2n+1) square."""
    side = 2 * n_cells + 1
    free = np.zeros((side, side), bool)
    seen = np.zeros((n_cells, n_cells), bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    free[1, 1] = True
    while stack:
        r, c = stack[-1]
        nbrs = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < n_cells and 0 <= c + dc < n_cells and not seen[r + dr, c + dc]]
        if not nbrs:
            stack.pop()
            continue
        r2, c2 = nbrs[rng.integers(len(nbrs))]
        seen[r2, c2] = True
        free[2 * r2 + 1, 2 * c2 + 1] = True
        free[r + r2 + 1, c + c2 + 1] = True
        stack.append((r2, c2))
    return free


@pytest.mark.parametrize("seed", [0, 1])
def test_maze_against_exact_vi(seed):
    rng = np.random.default_rng(seed)
    free = maze(6, rng)
    reward = np.zeros(free.shape)
    reward[11, 11] = 1.0
    reward[1, 11] = 0.3
    terminal = reward > 0
    P, r, t, vstar = _truth(free, reward, terminal, 0.2, 0.95)
    mdp = GridMDP.from_grid(free, reward, terminal)
    for method in ("lrtdp", "rtdp", "vi", "auto"):
        sol = solve(mdp, (1, 1), gamma=0.95, method=method, tol=1e-6, rng=rng)
        assert sol.converged
        _check_against_vi(sol, P, r, t, 0.95, vstar, 1e-6)


def test_determinism():
    free = np.ones((12, 12), bool)
    free[3:9, 6] = False
    reward = np.zeros(free.shape)
    reward[6, 11] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0)
    a = solve(mdp, (6, 0), rng=42)
    b = solve(mdp, (6, 0), rng=42)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.n_backups == b.n_backups and a.n_trials == b.n_trials


def _open_arrays(side=40):
    free = np.ones((side, side), bool)
    free[side // 8: side - side // 8, side // 2] = False
    reward = np.zeros(free.shape)
    reward[side // 2, side - 1] = 1.0
    return free, reward, reward > 0


def _open_problem(side=40):
    return GridMDP.from_grid(*_open_arrays(side))


def test_anytime_and_continuation():
    mdp = _open_problem()
    part = solve(mdp, (20, 0), max_trials=1, rng=0, tol=1e-6)
    assert not part.converged and part.residual > 1e-6 * part.values[part.start]
    assert part.action_at((20, 0)) >= 0  # a policy at once
    more = solve(mdp, (20, 0), value_init=part, rng=1, tol=1e-6)
    assert more.converged
    exact = solve(mdp, (20, 0), method="vi", tol=1e-10)
    assert more.values[more.start] == pytest.approx(exact.values[exact.start], rel=1e-6)
    # the robot moved: continue from its new cell, keeping values and labels
    moved = solve(mdp, (20, 3), value_init=more, rng=2, tol=1e-6)
    assert moved.converged
    assert moved.values[moved.start] == pytest.approx(exact.value_at((20, 3)), rel=1e-6)
    cold = solve(mdp, (20, 3), rng=2, tol=1e-6)
    assert moved.n_backups < cold.n_backups


def test_time_budget_returns_best_so_far():
    mdp = _open_problem(60)
    sol = solve(mdp, (20, 0), method="rtdp", time_budget=1e-4, rng=0, tol=1e-9)
    assert isinstance(sol, Solution) and not sol.converged
    # best so far: a usable value function (speed itself belongs in benchmarks/bench_planning.py)
    assert np.all(np.isfinite(sol.values)) and sol.elapsed >= 0.0


@settings(max_examples=25)
@given(grid_problems(), st.integers(0, 2**32))
def test_warm_start_from_another_model_stays_admissible(problem, seed):
    free, reward, terminal, slip, gamma, start = problem
    rng = np.random.default_rng(seed)
    old = GridMDP.from_grid(free, reward, terminal, slip)
    prev = solve(old, start, gamma=gamma, rng=rng)
    # the map changes: rewards move, some targets appear
    reward2 = np.where(rng.random(free.shape) < 0.3, rng.random(free.shape), reward)
    terminal2 = terminal | (rng.random(free.shape) < 0.1)
    new = GridMDP.from_grid(free, reward2, terminal2, slip)
    P, r, t, vstar = _truth(free, reward2, terminal2, slip, gamma)
    sol = solve(new, start, gamma=gamma, value_init=prev, rng=rng, tol=1e-6)
    assert sol.converged
    assert (sol.values >= vstar - 1e-12).all()
    _check_against_vi(sol, P, r, t, gamma, vstar, 1e-6)


def test_repair_gives_upper_bound_from_garbage():
    free, reward, terminal = _open_arrays(12)
    mdp = GridMDP.from_grid(free, reward, terminal)
    h = admissible_heuristic(mdp, 0.9)
    _P, _r, _t, vstar = _truth(free, reward, terminal, 0.2, 0.9)
    U = np.minimum(h, np.random.default_rng(0).random(mdp.n_states) * 0.5)
    U[mdp.terminal] = 0
    from semsearch.planning.solvers import _model_args, _predecessors

    ip, ix = _predecessors(mdp)
    raised = _kernels.repair_upper_bound(ip, ix, *_model_args(mdp), mdp.reward, mdp.terminal,
                                         0.9, h, U, 1e-12)
    assert raised > 0
    assert (U >= vstar - 1e-12).all()


def _kernel_variants(kernel):
    yield kernel
    if hasattr(kernel, "py_func"):
        yield kernel.py_func


def test_solver_kernels_py_func_match_jit():
    mdp = _open_problem(10)
    from semsearch.planning.solvers import _model_args, _predecessors

    m = _model_args(mdp)
    ip, ix = _predecessors(mdp)
    n = mdp.n_states
    names = ("predecessor_csr", "relaxation_bound", "value_iteration", "lrtdp", "rtdp",
             "greedy_closure", "error_bound", "greedy_all", "repair_upper_bound")
    results = []
    for variant in ("jit", "py_func"):
        k = {name: getattr(_kernels, name) for name in names}
        if variant == "py_func":
            if not hasattr(k["lrtdp"], "py_func"):
                continue  # NUMBA_DISABLE_JIT=1: the kernels are plain functions already
            k = {name: fn.py_func for name, fn in k.items()}
        ip2 = np.zeros(n + 1, np.int64)
        ix2 = np.empty(n * 24, np.int32)
        nnz = k["predecessor_csr"](mdp.next_state, mdp.prob, mdp.nbr, True, mdp.terminal, ip2,
                                   ix2)
        ip3 = np.zeros(n + 1, np.int64)
        ix3 = np.empty(n * 24, np.int32)
        nnz3 = k["predecessor_csr"](mdp.next_state, mdp.prob, mdp.nbr, False, mdp.terminal,
                                    ip3, ix3)
        np.testing.assert_array_equal(ip2, ip3)
        np.testing.assert_array_equal(np.sort(ix2[:nnz]), np.sort(ix3[:nnz3]))
        src = np.where(mdp.terminal, mdp.reward, 0.0)
        h = np.empty(n)
        k["relaxation_bound"](ip, ix, mdp.terminal, src, 0.9, -1, 0.0, h)
        out = [ip2, ix2[:nnz], h]
        for structured in (True, False):
            mm = (*m[:5], structured)
            v = h.copy()
            st_ = np.zeros(4)
            out.append(k["value_iteration"](np.arange(n), 0, *mm, mdp.reward, mdp.terminal,
                                            0.9, v, 1e-8, 1e-300, 500, st_))
            out += [v.copy(), st_]
            v = h.copy()
            solved = np.array(mdp.terminal)
            st_ = np.zeros(4)
            out.append(k["lrtdp"](0, *mm, mdp.reward, mdp.terminal, 0.9, v, solved, 1e-8,
                                  1e-300, 1e-9, 10_000, 500, np.random.default_rng(3), st_))
            pol = np.full(n, -1, np.int8)
            closure = np.empty(n, np.int64)
            rho = np.zeros(n)
            cnt = k["greedy_closure"](0, *mm, mdp.reward, mdp.terminal, 0.9, v, pol, closure,
                                      rho)
            bound = k["error_bound"](0, *m[:5], structured, mdp.terminal, 0.9, v, pol,
                                     closure, cnt, rho, 1e-9, 1e-300, 100)
            out += [v, solved, st_, cnt, pol, closure[:cnt], bound]
            pol2 = np.full(n, -1, np.int8)
            out += [k["greedy_all"](*mm, mdp.reward, mdp.terminal, 0.9, v, pol2), pol2]
            v = h.copy()
            st_ = np.zeros(4)
            out.append(k["rtdp"](0, *mm, mdp.reward, mdp.terminal, 0.9, v, 1e-6, 1e-300, 300,
                                 500, 8, np.random.default_rng(3), st_))
            out += [v, st_]
            u = np.minimum(h, 0.01)
            u[mdp.terminal] = 0
            out += [k["repair_upper_bound"](ip, ix, *mm, mdp.reward, mdp.terminal, 0.9, h, u,
                                            1e-12), u]
        results.append(out)
    for other in results[1:]:
        assert len(other) == len(results[0])
        for a, b in zip(results[0], other):
            np.testing.assert_array_equal(a, b)
    # the structured fast path and the general tensor give the same VI values
    r0 = results[0]
    half = (len(r0) - 3) // 2
    np.testing.assert_allclose(r0[4], r0[4 + half], rtol=1e-12)


@given(grid_problems(max_side=9))
def test_symmetric_reverse_graph_matches_csr(problem):
    # (the relaxation is unique; the slip-aware bound depends on how ties settle)
    free, reward, terminal, slip, gamma, _start = problem
    mdp = GridMDP.from_grid(free, reward, terminal, slip)
    assert mdp.symmetric or not mdp.structured
    # the same model with outcomes 1 and 2 swapped: not structured, so a real CSR is built
    other = GridMDP(next_state=np.asarray(mdp.next_state)[:, :, [0, 2, 1]],
                    prob=np.asarray(mdp.prob)[:, :, [0, 2, 1]], reward=mdp.reward,
                    terminal=mdp.terminal, cells=mdp.cells, shape=mdp.shape)
    a = admissible_heuristic(mdp, gamma)
    b = admissible_heuristic(other, gamma)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)
