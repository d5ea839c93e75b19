"""Solvers of the grid MDP: LRTDP, RTDP and value iteration (the paper's "Probabilistic
Planning" and "Adaptation"; METHOD.md section 7).

Value (rewards on arrival, absorbing targets, ``0 < gamma < 1``)::

    V(s) = max_a sum_k prob[s, a, k] * (reward[s'] [s' != s] + gamma * V(s') * (not terminal[s'])),
    V = 0 on terminal states.

A blocked move (``s' = s``) arrives nowhere and pays no reward: paid on every blocked
move, a state's reward made pressing against a wall worth ``reward / (1 - gamma)``.

Heuristic
---------
:func:`admissible_heuristic` is the value of the *deterministic relaxation*, in which the
robot may pick the outcome of every move: ``h(s) = max over successors s' of
(R(s') + gamma * h(s'))``. Since a maximum bounds an expectation, ``h >= T h``
(consistent) and hence ``h >= V*`` (admissible). It is computed exactly, in
``O(E log S)``, as two max-product Dijkstra searches from the rewarding states: one over
terminal rewards (``h_T``: each target is worth its own reward, discounted by
``gamma ** (steps - 1)``), one over non-terminal rewards, which a robot may collect
again and again (``h_N = gamma ** (steps - 1) * max R_nonterminal / (1 - gamma)``);
``h = h_T + h_N`` is again consistent (each part bounds its share of every backup).
The search stops once values fall below ``gamma ** margin_steps * h(start)``; every
state not reached by then gets the last value, which still bounds it. It ignores slip.

``slip_aware=True`` (``solve(..., heuristic="slip")``) replaces ``h_T`` by a
label-setting bound that charges slips: states settle in decreasing order of their
arrival value ``A = gamma * h``; a state is bounded by ``max_a sum_k p_k X(s'_k)`` with
``X = A`` for settled successors and, for the others, the current heap top ``tau``,
which bounds every unsettled value because new keys never exceed ``gamma * tau``; a move
that stays is solved exactly. Every successor's final ``A`` is at most the ``X`` used,
so ``h >= T h`` again. It is exact in a 1-wide corridor and at 30 steps in the benchmark
worlds about 1.04 V* instead of 1.27 V*, but it costs 2-4 times as much and did not make
LRTDP consistently faster (fewer backups on some problems, more on others).

Convergence is always relative to the value scale, never an absolute residual that a
tiny ``V(start)`` would pass at once. A solution is ``converged`` when it is certified:

- LRTDP / RTDP: for the greedy policy ``pi`` on the states it reaches from the start,
  ``B = (I - gamma P_pi)^-1 |V - T V|`` bounds ``V - V^pi``, and so ``V - V*`` since the
  values stay upper bounds (admissible start, monotone backups). Converged when
  ``B(s) <= tol * max(|V(s)|, |V(start)|)`` on every such state; ``residual = B(start)``.
  The policy's loss at the start is then at most ``tol * V(start)`` too.
- VI: the Gauss-Seidel bound ``gamma / (1 - gamma) * max |V_k - V_{k-1}|`` on
  ``max_s |V(s) - V*(s)|`` is at most ``tol * |V(start)|``; ``residual`` is that bound.

LRTDP labels a state when its residual is at most ``max(eps, delta * |V(s)|)``, with
``eps = tol (1 - gamma) / 2 * |V(start)|`` (enough alone for the guarantee) and a
relative ``delta`` that lets states near the targets, whose values are large, stop
early when the start is far and its value tiny; the certificate is checked when the start
is labelled, and ``delta`` shrinks (the labels are redone) until it holds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import check_finite_scalar, check_positive, check_rng, readonly
from semsearch.planning.mdp import GridMDP

if TYPE_CHECKING:
    from semsearch.planning import _kernels
else:  # numba is imported, and the kernels decorated, at the first solve
    _kernels = lazy_module("semsearch.planning._kernels")

__all__ = ["AUTO_LRTDP_BACKUPS", "METHODS", "Solution", "admissible_heuristic", "choose_method", "solve"]

METHODS = ("lrtdp", "rtdp", "vi", "auto")

#: ``method="auto"``: LRTDP backups per state after which ordered VI takes over.
AUTO_LRTDP_BACKUPS = 15


@dataclass(frozen=True, slots=True, kw_only=True)
class Solution:
    """The result of :func:`solve` (pass it back as ``value_init`` to continue).

    Attributes
    ----------
    values : (S,) ndarray of float64
        Value estimates. For LRTDP/RTDP an upper bound on ``V*`` everywhere (the heuristic
        off the explored envelope); 0 on terminal states.
    policy : (S,) ndarray of int8
        Greedy action (index into :data:`~semsearch.planning.mdp.ACTIONS`); -1 at terminal
        states, states the greedy policy does not reach from ``start`` (LRTDP/RTDP), and
        states where all actions are worth the same (e.g. no reachable reward).
    converged : bool
        Certified to ``tol`` (module docstring): at least ``|values[start] - V*(start)|
        <= tol * |values[start]|``, and the greedy policy loses at most that at the start.
    residual : float
        Error bound on ``values[start]`` (same units as the rewards).
    n_backups, n_trials : int
        Bellman backups, and trials plus VI sweeps, of this call.
    elapsed : float
        Wall time of this call [s], heuristic included.
    start : int
        The start state.
    method : str
        The method that ran: "lrtdp", "rtdp", "vi", or "lrtdp+vi" (``method="auto"``
        handed over from LRTDP to VI, see :func:`choose_method`).
    gamma, tol : float
        As passed.
    mdp : GridMDP
        The model solved.
    heuristic : (S,) ndarray of float64
        The admissible heuristic used (kept for continuation).
    solved : (S,) ndarray of bool
        LRTDP's labels (terminal states for the other methods), kept for continuation.
    """

    values: NDArray[np.float64] = field(repr=False)
    policy: NDArray[np.int8] = field(repr=False)
    converged: bool
    residual: float
    n_backups: int
    n_trials: int
    elapsed: float
    start: int
    method: str
    gamma: float
    tol: float
    mdp: GridMDP = field(repr=False, compare=False)
    heuristic: NDArray[np.float64] = field(repr=False, compare=False)
    solved: NDArray[np.bool_] = field(repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.mdp.n_states
        for name, dtype in (("values", np.float64), ("policy", np.int8),
                            ("heuristic", np.float64), ("solved", np.bool_)):
            arr = np.asarray(getattr(self, name))
            if arr.shape != (n,) or arr.dtype != dtype:
                raise ValueError(f"{name} must be a ({n},) {np.dtype(dtype)} array, "
                                 f"got shape {arr.shape}, dtype {arr.dtype}")
            object.__setattr__(self, name, readonly(arr))

    def value_at(self, cell: ArrayLike) -> float:
        """Value of the state at ``cell`` (row, col); ValueError if it is not a state."""
        return float(self.values[self.mdp.state_of(cell)])

    def action_at(self, cell: ArrayLike) -> int:
        """Greedy action at ``cell`` (row, col), -1 if none (see :attr:`policy`)."""
        return int(self.policy[self.mdp.state_of(cell)])

    def path(self, start: ArrayLike, max_len: int = 1000) -> NDArray[np.intp]:
        """Cells ``(n, 2)`` (row, col) visited from ``start`` by the greedy action's most
        likely outcome, ``start`` included; stops at a terminal state, a state without an
        action (-1), a most likely outcome that stays, or after ``max_len`` moves."""
        if isinstance(max_len, bool) or not isinstance(max_len, (int, np.integer)) or max_len < 0:
            raise ValueError(f"max_len must be an int >= 0 [moves], got {max_len!r}")
        s = self.mdp.state_of(start)
        out = [s]
        ns, pr, tm = self.mdp.next_state, self.mdp.prob, self.mdp.terminal
        for _ in range(int(max_len)):
            a = int(self.policy[s])
            if tm[s] or a < 0:
                break
            nxt = int(ns[s, a, int(np.argmax(pr[s, a]))])
            if nxt == s:
                break
            s = nxt
            out.append(s)
        return np.asarray(self.mdp.cells[out], dtype=np.intp)


def _model_args(mdp: GridMDP) -> tuple[Any, ...]:
    return (mdp.next_state, mdp.prob, mdp.nbr, mdp.p0, mdp.p1, mdp.structured)


def _predecessors(mdp: GridMDP) -> tuple[NDArray[np.int64], NDArray[np.int32]]:
    """The reverse graph (CSR); a superset that may include terminal predecessors."""
    n = mdp.n_states
    if mdp.structured and mdp.symmetric:
        return np.arange(0, 8 * (n + 1), 8, dtype=np.int64), np.asarray(mdp.nbr).reshape(-1)
    indptr = np.zeros(n + 1, np.int64)
    indices = np.empty(n * 24, np.int32)
    nnz = _kernels.predecessor_csr(mdp.next_state, mdp.prob, mdp.nbr, mdp.structured,
                                   mdp.terminal, indptr, indices)
    return indptr, indices[:nnz].copy()


def _certify(mdp: GridMDP, s0: int, gamma: float, values: NDArray[np.float64], tol: float,
             floor: float) -> tuple[NDArray[np.int8], float, bool]:
    """Greedy policy on the start's closure, the bound on ``values[s0] - V*(s0)``, and
    whether every closure state is within ``tol`` (see :func:`_kernels.error_bound`)."""
    n = mdp.n_states
    policy = np.full(n, -1, np.int8)
    closure = np.empty(n, np.int64)
    rho = np.zeros(n)
    model = _model_args(mdp)
    count = _kernels.greedy_closure(s0, *model, mdp.reward, mdp.terminal, gamma, values,
                                    policy, closure, rho)
    b0, worst = _kernels.error_bound(s0, *model, mdp.terminal, gamma, values, policy, closure,
                                     count, rho, tol, floor, 10_000)
    return policy, float(b0), bool(worst <= 1.0)


def _initial_delta(mdp: GridMDP, h: NDArray[np.float64], s0: int, gamma: float,
                   tol: float) -> float:
    """Relative residual threshold for LRTDP labels: ``tol / (2 * max(1/(1-gamma), d))``
    with ``d`` the start's distance to the rewards implied by the heuristic (a residual
    ``delta * V(s)`` at every step of a ``d``-step way costs about ``d * delta * V(s0)``)."""
    top = max(float(h.max()), 1e-300)
    d = 1.0
    if h[s0] > 0.0:
        ratio = float(h[s0]) / top
        # a subnormal h[s0] can underflow the ratio to 0: take the logs apart then
        log_ratio = math.log(ratio) if ratio > 0.0 else math.log(float(h[s0])) - math.log(top)
        d = 1.0 + log_ratio / math.log(gamma)
    return tol / (2.0 * max(1.0 / (1.0 - gamma), d))


def _check_gamma(gamma: Any) -> float:
    g = check_finite_scalar("gamma", gamma)
    if not 0.0 < g < 1.0:
        raise ValueError(f"gamma must lie in (0, 1), got {g!r}")
    return g


def _heuristic(mdp: GridMDP, gamma: float, start: int, margin_steps: float,
               csr: tuple[NDArray[np.int64], NDArray[np.int32]],
               slip_aware: bool = False) -> NDArray[np.float64]:
    indptr, indices = csr
    r = mdp.reward
    tm = mdp.terminal
    src_t = np.where(tm, np.maximum(r, 0.0), 0.0)
    nonterm_pos = (~tm) & (r > 0.0)
    rn = float(r[nonterm_pos].max()) if nonterm_pos.any() else 0.0
    src_n = np.where(nonterm_pos, rn / (1.0 - gamma), 0.0)
    margin = gamma ** margin_steps if math.isfinite(margin_steps) else 0.0
    h = np.zeros(mdp.n_states)
    part = np.empty(mdp.n_states)
    if src_t.any():
        if slip_aware:
            _kernels.slip_bound(indptr, indices, *_model_args(mdp), tm, src_t, gamma, start,
                                margin, part)
        else:
            _kernels.relaxation_bound(indptr, indices, tm, src_t, gamma, start, margin, part)
        h += part
    if src_n.any():
        _kernels.relaxation_bound(indptr, indices, tm, src_n, gamma, start, margin, part)
        h += part
    return h


def admissible_heuristic(mdp: GridMDP, gamma: float = 0.9, start: ArrayLike | int | None = None,
                         *, margin_steps: float = 40.0,
                         slip_aware: bool = False) -> NDArray[np.float64]:
    """An admissible, consistent upper bound ``h >= V*`` (module docstring).

    Parameters
    ----------
    mdp : GridMDP
    gamma : float
        Discount in (0, 1).
    start : int or (row, col), optional
        With a start, the search stops early (``margin_steps`` beyond the start's value);
        without, it covers every state and ``h`` is the exact relaxation value.
    margin_steps : float
        [moves], > 0.
    slip_aware : bool
        Bound the terminal rewards with :func:`_kernels.slip_bound` (charges slips at the
        neighbours' bounds, tighter: at 30 steps about 1.04 V* instead of 1.27 V*) instead
        of the deterministic relaxation. It costs 2-4 times as much and, measured, does
        not make LRTDP consistently faster, so it is off by default.

    Returns
    -------
    (S,) ndarray of float64
        0 on terminal states and where no positive reward is reachable.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.planning import GridMDP
    >>> free = np.ones((1, 4), bool); reward = np.zeros((1, 4)); reward[0, 3] = 1.0
    >>> mdp = GridMDP.from_grid(free, reward, reward > 0)
    >>> admissible_heuristic(mdp, 0.5).tolist()   # 0.5 ** (steps - 1)
    [0.25, 0.5, 1.0, 0.0]
    """
    if not isinstance(mdp, GridMDP):
        raise TypeError(f"mdp must be a GridMDP, got {type(mdp).__name__}")
    g = _check_gamma(gamma)
    s0 = -1 if start is None else _start_state(mdp, start)
    m = check_positive("margin_steps", margin_steps, "moves") if start is not None else math.inf
    return _heuristic(mdp, g, s0, m, _predecessors(mdp), bool(slip_aware))


def _start_state(mdp: GridMDP, start: Any) -> int:
    if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
        s = int(start)
        if not 0 <= s < mdp.n_states:
            raise ValueError(f"start must be a state in [0, {mdp.n_states}) or a (row, col) "
                             f"cell, got {start!r}")
        return s
    try:
        return mdp.state_of(start)
    except ValueError as exc:
        raise ValueError(f"start: {exc}") from None


def choose_method(mdp: GridMDP, heuristic: NDArray[np.float64], start: int, gamma: float) -> str:
    """"lrtdp" or "vi" for ``method="auto"``, by the problem's shape.

    LRTDP works on the states it visits between the start and the targets; ordered value
    iteration (Gauss-Seidel in order of the heuristic, i.e. of distance from the targets)
    backs every state up in a few tens of sweeps. The states at least as close to the
    targets as the start (heuristic at least ``gamma ** 2 * h(start)``) bound what LRTDP
    may need: when they are more than 90% of all states, VI is chosen at once. Otherwise
    LRTDP runs, and :func:`solve` hands over to VI (warm-started from LRTDP's values, an
    upper bound) once LRTDP has spent :data:`AUTO_LRTDP_BACKUPS` backups per state, about
    what VI would need; the Solution then reports ``method="lrtdp+vi"``. Targets near the
    start, as frontiers usually are, stay with LRTDP. ``benchmarks/bench_planning.py``
    checks the choice against both.
    """
    h0 = float(heuristic[start])
    if h0 <= 0.0 or mdp.terminal[start]:
        return "lrtdp"
    envelope = int(np.count_nonzero(heuristic >= gamma ** 2 * h0))
    return "vi" if envelope > 0.9 * mdp.n_states else "lrtdp"


def _map_values(prev: Solution, mdp: GridMDP) -> NDArray[np.float64] | None:
    """Previous values carried to ``mdp``'s states by cell (+inf where unknown).

    Only values the previous solve improved on its own heuristic are carried: elsewhere
    the new heuristic is as good, and skipping them keeps the repair to the old envelope.
    """
    old = prev.mdp
    improved = np.asarray(prev.values) < np.asarray(prev.heuristic)
    if old.grid is not None and mdp.grid is not None:
        if not math.isclose(float(old.grid.resolution), float(mdp.grid.resolution)):
            return None
        cells = mdp.grid.world_to_cell(old.grid.cell_to_world(old.cells))
    elif old.shape == mdp.shape:
        cells = np.asarray(old.cells)
    else:
        return None
    h, w = mdp.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
    inside &= improved
    out = np.full(mdp.n_states, np.inf)
    new_s = mdp.index[cells[inside, 0], cells[inside, 1]]
    ok = new_s >= 0
    out[new_s[ok]] = np.asarray(prev.values)[inside][ok]
    return out


def solve(mdp: GridMDP, start: ArrayLike | int, gamma: float = 0.9, method: str = "lrtdp",
          tol: float = 1e-4, time_budget: float | None = None, max_trials: int | None = None,
          value_init: Solution | ArrayLike | None = None, rng: Any = None, *,
          margin_steps: float = 40.0, max_sweeps: int = 100_000,
          heuristic: str = "relaxed") -> Solution:
    """Solve the MDP from ``start`` by LRTDP, RTDP or Gauss-Seidel value iteration.

    Parameters
    ----------
    mdp : GridMDP
    start : (row, col) cell or int state
        The robot's state ``s0`` (snap an off-grid position with
        :meth:`GridMDP.state_of` ``(cell, snap=True)`` first).
    gamma : float
        Discount in (0, 1) (the paper: 0.9).
    method : {"lrtdp", "rtdp", "vi", "auto"}
        "auto" picks LRTDP or ordered VI (:func:`choose_method`).
    tol : float
        Relative accuracy: converged when certified that ``|V(s) - V*(s)| <= tol *
        max(|V(s)|, |V(start)|)`` on the states the greedy policy reaches (LRTDP/RTDP) or
        ``<= tol * |V(start)|`` everywhere (VI).
    time_budget : float, optional
        [s]. The best policy so far is returned when it runs out (``converged=False``).
    max_trials : int, optional
        Cap on trials (LRTDP/RTDP) or sweeps (VI) of this call.
    value_init : Solution or (S,) array_like, optional
        A previous :class:`Solution` of the same ``mdp`` and ``gamma`` continues exactly
        where it stopped (values and labels), from the new ``start``. A Solution of another
        model (the map changed) or an array is reused where it stays admissible: the
        initial values are ``min(h, old)``, and every state where that breaks
        consistency is raised back to ``h``, so they are an upper bound on ``V*`` again.
    rng : int, Generator or None
        Randomness of the trials.
    margin_steps : float
        See :func:`admissible_heuristic` [moves].
    max_sweeps : int
        Cap on VI sweeps when ``max_trials`` is not given.
    heuristic : {"relaxed", "slip"}
        The admissible heuristic (:func:`admissible_heuristic`, ``slip_aware``).

    Returns
    -------
    Solution

    Raises
    ------
    ValueError, TypeError
        On bad arguments; a start that is not a state.

    Examples
    --------
    >>> import numpy as np
    >>> from semsearch.planning import GridMDP, solve
    >>> free = np.ones((3, 3), bool); reward = np.zeros((3, 3)); reward[2, 2] = 1.0
    >>> mdp = GridMDP.from_grid(free, reward, reward > 0)
    >>> sol = solve(mdp, (0, 0), rng=0)
    >>> sol.converged, sol.action_at((0, 0)), sol.path((0, 0)).tolist()
    (True, 1, [[0, 0], [1, 1], [2, 2]])
    """
    t0 = time.perf_counter()
    if not isinstance(mdp, GridMDP):
        raise TypeError(f"mdp must be a GridMDP, got {type(mdp).__name__}")
    g = _check_gamma(gamma)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    tol_f = check_positive("tol", tol)
    deadline = math.inf
    if time_budget is not None:
        deadline = t0 + check_positive("time_budget", time_budget, "s")
    if max_trials is not None and (isinstance(max_trials, bool)
                                   or not isinstance(max_trials, (int, np.integer))
                                   or max_trials < 1):
        raise ValueError(f"max_trials must be an int >= 1, got {max_trials!r}")
    s0 = _start_state(mdp, start)
    gen = check_rng(rng)
    margin = check_positive("margin_steps", margin_steps, "moves")
    if heuristic not in ("relaxed", "slip"):
        raise ValueError(f"heuristic must be 'relaxed' or 'slip', got {heuristic!r}")

    prev = value_init if isinstance(value_init, Solution) else None
    continuing = prev is not None and prev.mdp is mdp and prev.gamma == g
    csr = None
    if continuing:
        assert prev is not None
        h = np.asarray(prev.heuristic)
        values = np.array(prev.values, dtype=np.float64)
    else:
        csr = _predecessors(mdp)
        h = _heuristic(mdp, g, s0, margin, csr, heuristic == "slip")
        old: NDArray[np.float64] | None = None
        if prev is not None:
            old = _map_values(prev, mdp)
        elif value_init is not None:
            old = np.asarray(value_init, dtype=np.float64)
            if old.shape != (mdp.n_states,) or np.isnan(old).any():
                raise ValueError(f"value_init must be a Solution or a ({mdp.n_states},) array "
                                 f"without NaN, got shape {old.shape}")
        values = h.copy()
        if old is not None:
            values = np.minimum(h, old)
            values[mdp.terminal] = 0.0
            _kernels.repair_upper_bound(csr[0], csr[1], *_model_args(mdp), mdp.reward,
                                        mdp.terminal, g, h, values, 1e-12)
    budget = math.inf
    if method == "auto":
        method = choose_method(mdp, h, s0, g)
        if method == "lrtdp":
            budget = AUTO_LRTDP_BACKUPS * mdp.n_states
    ran = method

    rabs = float(np.abs(mdp.reward).max())
    floor = max(1e-14 * rabs / (1.0 - g), 1e-300)
    stats = np.zeros(4)
    model = _model_args(mdp)
    trials_left = math.inf if max_trials is None else int(max_trials)
    solved = np.array(mdp.terminal, dtype=np.bool_)
    if continuing and prev is not None and prev.method == "lrtdp" and method == "lrtdp":
        solved |= np.asarray(prev.solved)
    horizon = math.ceil(math.log(tol_f * (1.0 - g)) / math.log(g)) if tol_f * (1 - g) < 1 else 1
    max_depth = 4 * max(horizon, 1) + 256
    residual = math.inf
    policy = np.full(mdp.n_states, -1, np.int8)
    certified = False

    if method in ("lrtdp", "rtdp"):
        chunk = 8
        resets = 0
        delta = _initial_delta(mdp, h, s0, g, tol_f)
        while True:
            n = int(min(chunk, trials_left))
            tc = time.perf_counter()
            if method == "lrtdp":
                status = _kernels.lrtdp(s0, *model, mdp.reward, mdp.terminal, g, values, solved,
                                        tol_f, floor, delta, n, max_depth, gen, stats)
            else:
                status = _kernels.rtdp(s0, *model, mdp.reward, mdp.terminal, g, values, tol_f,
                                       floor, n, max_depth, 16, gen, stats)
            trials_left -= n
            if status and method == "lrtdp":
                # Residuals relative to each state's own value are not a certificate by
                # themselves: bound the start's error, and tighten and relabel if needed.
                _, _b0, ok = _certify(mdp, s0, g, values, tol_f, floor)
                if not ok:
                    resets += 1
                    delta = 0.0 if resets >= 6 else delta * 0.25
                    solved = np.array(mdp.terminal, dtype=np.bool_)
                    status = 0
            if status or trials_left <= 0 or time.perf_counter() >= deadline:
                break
            if stats[0] > budget:
                # auto: LRTDP has spent what ordered VI would need; VI finishes from here
                # (LRTDP's values are an upper bound, a good start for VI).
                method = "vi"
                ran = "lrtdp+vi"
                break
            if time.perf_counter() - tc < 0.01:
                chunk *= 2
        if method != "vi":
            policy, residual, certified = _certify(mdp, s0, g, values, tol_f, floor)

    if method == "vi":
        order = np.argsort(-h, kind="stable").astype(np.int64)
        sweeps_left = max_sweeps if max_trials is None else trials_left
        chunk = 8
        done = 0.0
        while sweeps_left > 0 and time.perf_counter() < deadline:
            n = int(min(chunk, sweeps_left))
            tc = time.perf_counter()
            before = stats[1]
            done = _kernels.value_iteration(order, s0, *model, mdp.reward, mdp.terminal, g,
                                            values, tol_f, floor, n, stats)
            sweeps_left -= int(stats[1] - before)
            if done:
                break
            if time.perf_counter() - tc < 0.01:
                chunk *= 2
        _kernels.greedy_all(*model, mdp.reward, mdp.terminal, g, values, policy)
        residual = float(stats[2]) if stats[1] > 0 else math.inf
        certified = bool(done)
    if mdp.terminal[s0]:
        residual, certified = 0.0, True
    return Solution(
        values=values, policy=policy, converged=certified,
        residual=residual, n_backups=int(stats[0]), n_trials=int(stats[1]),
        elapsed=time.perf_counter() - t0, start=s0, method=ran, gamma=g, tol=tol_f, mdp=mdp,
        heuristic=np.array(h, dtype=np.float64), solved=solved,
    )
