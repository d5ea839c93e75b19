"""Planning benchmark: semsearch LRTDP / RTDP / VI against the Python MDP solvers people use.

All solvers run in one process tree on the same MDPs: synthetic worlds of 100x100,
200x200 and 400x400 cells (outer walls, rooms of 20 cells with 3-cell doors, 3% clutter),
each with a near target (about 30 steps from the start) and a far one (over 100 steps),
and two real maps of ``../shared/data/ipa_room_maps`` at planning resolution (0.2 m cells,
obstacles inflated by a 0.2 m robot radius). A target is a 5-cell frontier-like segment of
terminal cells with reward 1; slip 0.2; gamma 0.9.

Every solver is asked for the same relative accuracy at the start state (``--tol``, 1e-4):
semsearch by its own relative test; the peers, which stop on absolute thresholds, get the
absolute threshold ``tol * V*(s0)`` (``V*`` from semsearch VI at 1e-12, checked in the test
suite against independent exact VI). The achieved error is measured and printed (``err``);
a run that misses the target is flagged with ``!``. Each run is a forked child process
(so peak memory is its own, and a run over ``--timeout`` is killed and reported) that
reports the best of up to 3 repetitions within about a second.

Peers and their traps, handled here:

- pymdptoolbox ``ValueIteration``: ``util.check`` and ``_boundIter`` walk the (S, S)
  matrices column by column, O(S^2) (at 31k states this exhausted 24 GB). We build its
  inputs in O(S) (8 CSR matrices from our tensor), patch both out for the construction
  (our model is validated by ``GridMDP``) and give it a large ``max_iter``. Its stopping
  rule is the span of the change, ``< epsilon (1 - gamma) / gamma``.
- QuantEcon ``DiscreteDP`` in sparse state-action form (duplicate actions, those with
  the same outcome distribution, removed): ``max_iter`` defaults to 250 and truncates
  silently, so we pass a large one; its policy iteration keeps flipping exactly tied
  actions (floating noise in equal Q values), so it is capped at 200 iterations and
  reported "n/c" when it hits the cap.
- msdm's LRTDP is optional (it pulls in torch): skipped with a note when absent.
- a plain NumPy (Jacobi) value iteration on the (S, 8, 3) tensor, and a plain-Python
  dictionary RTDP of the kind the authors' code uses (values in a dict, successors from a
  Python function, trials sampled one step at a time; started from our admissible
  heuristic and checked every 16 trials like ours), capped by ``--py-budget`` seconds.

Also printed: JIT compile time and first-plan latency from a cold and a warm numba cache,
one VI sweep against the machine's copy bandwidth, what warm starts buy, and whether
``method="auto"`` picked the faster of LRTDP and ordered VI.

Run from the project root (takes several minutes; ``--quick`` for 100x100 and 200x200)::

    /work/venv/bin/python benchmarks/bench_planning.py [--quick] [--sizes 100 200 400]
        [--maps lab_a_scan office_a] [--tol 1e-4] [--timeout 120] [--py-budget 10]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, sparse

from semsearch.planning import GridMDP, _kernels, planning_grid, solve
from semsearch.planning.solvers import _heuristic, _predecessors

GAMMA = 0.9
SLIP = 0.2
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ipa_room_maps"


# -- problems ----------------------------------------------------------------------------

def synthetic_world(n: int, rng: np.random.Generator) -> NDArray[np.bool_]:
    """Free mask of an n x n world: outer walls, 20-cell rooms with 3-cell doors, clutter."""
    free = np.ones((n, n), bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    for k in range(20, n - 1, 20):
        free[k, 1:-1] = False
        free[1:-1, k] = False
    for k in range(20, n - 1, 20):
        for j in range(10, n - 1, 20):
            free[k, j:j + 3] = True
            free[j:j + 3, k] = True
    free &= ~(rng.random((n, n)) < 0.03)
    return free


def largest_component(free: NDArray[np.bool_]) -> NDArray[np.bool_]:
    lab, _ = ndimage.label(free, structure=np.ones((3, 3)))
    counts = np.bincount(lab.ravel())
    counts[0] = 0
    return np.asarray(lab == np.argmax(counts))


def bfs_steps(mdp: GridMDP, s0: int) -> NDArray[np.int64]:
    """Moves from s0 to every state (-1 if unreachable), on the intended-move graph."""
    dist = np.full(mdp.n_states, -1, np.int64)
    dist[s0] = 0
    front = np.array([s0])
    d = 0
    nbr = np.asarray(mdp.nbr)
    while front.size:
        d += 1
        nxt = np.unique(nbr[front].ravel())
        nxt = nxt[dist[nxt] < 0]
        dist[nxt] = d
        front = nxt
    return dist


def make_problems(free: NDArray[np.bool_], name: str, grid: Any = None,
                  kinds: tuple[str, ...] = ("near", "far")) -> list[dict[str, Any]]:
    """Near (~30 steps) and far (>100 steps) 5-cell target segments in one free mask."""
    free = largest_component(free)
    empty = GridMDP.from_grid(free, np.zeros(free.shape), np.zeros(free.shape, bool), SLIP)
    rr, cc = np.nonzero(free)
    s0 = int(np.argmin(rr + cc))  # the free cell nearest the lower-left corner
    dist = bfs_steps(empty, s0)
    out = []
    for kind in kinds:
        want = 30 if kind == "near" else max(110, min(int(dist.max() * 0.8), 160))
        if kind == "far" and dist.max() <= 100:
            continue
        t = int(np.argmin(np.abs(dist - want)))
        ring = np.nonzero(dist == dist[t])[0]
        # the 5 states at that distance nearest to t: a frontier-like segment
        d2 = (empty.cells[ring, 0] - empty.cells[t, 0]) ** 2 + (
            empty.cells[ring, 1] - empty.cells[t, 1]) ** 2
        seg = ring[np.argsort(d2)[:5]]
        reward = np.zeros(free.shape)
        reward[empty.cells[seg, 0], empty.cells[seg, 1]] = 1.0
        mdp = GridMDP.from_grid(free, reward, reward > 0, SLIP, grid=grid)
        out.append({"name": f"{name} {kind}", "mdp": mdp, "start": s0, "steps": int(dist[t])})
    return out


def real_map_free(name: str) -> tuple[NDArray[np.bool_], Any] | None:
    path = DATA / f"{name}.png"
    if not path.exists():
        return None
    from semsearch.mapping import load_image_map

    coarse, free = planning_grid(load_image_map(path, 0.05), robot_radius=0.2)
    return free, coarse


# -- peers -------------------------------------------------------------------------------

def _absorbing(mdp: GridMDP) -> tuple[int, Any, Any, Any]:
    """``(n, terminal, next_state, prob)`` copies with every terminal state made absorbing."""
    n = mdp.n_states
    term = np.asarray(mdp.terminal)
    ns = np.array(mdp.next_state)
    pr = np.array(mdp.prob)
    ns[term] = np.arange(n)[term, None, None]
    pr[term] = [1.0, 0.0, 0.0]
    return n, term, ns, pr


def _paid(mdp: GridMDP, ns: NDArray[np.int32], src: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
    """The reward each outcome ``ns`` pays: its arrival reward, 0 for a blocked move (an
    outcome equal to the state it leaves, ``src`` per leading row; by default row ``i`` of
    an (S, 8, 3) tensor leaves state ``i``)."""
    src = np.arange(ns.shape[0]) if src is None else np.asarray(src)
    stay = ns == src.reshape(src.shape + (1,) * (ns.ndim - 1))
    return np.where(stay, 0.0, np.asarray(mdp.reward)[ns])


def tensor_to_csr(mdp: GridMDP) -> tuple[list[sparse.csr_matrix], NDArray[np.float64]]:
    """pymdptoolbox inputs in O(S): P[a] (S, S) CSR, R (S, A) expected arrival reward.

    Terminal states become absorbing with reward 0 (their value is 0)."""
    n, term, ns, pr = _absorbing(mdp)
    rows = np.repeat(np.arange(n), 3)
    P = [sparse.csr_matrix((pr[:, a, :].ravel(), (rows, ns[:, a, :].ravel())), shape=(n, n))
         for a in range(8)]
    R = (pr * _paid(mdp, ns)).sum(-1)  # paid on arrival, terminal or not; not for a blocked move
    R[term] = 0.0
    return P, R


def tensor_to_sa(mdp: GridMDP) -> tuple[Any, ...]:
    """QuantEcon's sparse state-action form, duplicate actions of a state removed."""
    n, term, ns, pr = _absorbing(mdp)
    key = np.stack([np.repeat(np.arange(n), 8), ns[:, :, 0].ravel(),
                    np.minimum(ns[:, :, 1], ns[:, :, 2]).ravel(),
                    np.maximum(ns[:, :, 1], ns[:, :, 2]).ravel()], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    keep = np.sort(first)
    s_idx = keep // 8
    a_idx = keep % 8
    nsk = ns.reshape(-1, 3)[keep]
    prk = pr.reshape(-1, 3)[keep]
    L = keep.size
    Q = sparse.csr_matrix((prk.ravel(), (np.repeat(np.arange(L), 3), nsk.ravel())),
                          shape=(L, n))
    R = (prk * _paid(mdp, nsk, s_idx)).sum(-1)
    R[term[s_idx]] = 0.0
    return R, Q, s_idx, a_idx


def numpy_vi(mdp: GridMDP, s0: int, tol: float) -> dict[str, Any]:
    """Plain NumPy Jacobi VI on the (S, 8, 3) tensor, with the same relative stop."""
    ns, pr = np.asarray(mdp.next_state), np.asarray(mdp.prob)
    term = np.asarray(mdp.terminal)
    cont = ~term
    V = np.zeros(mdp.n_states)
    sweeps = 0
    paid = _paid(mdp, ns)
    while True:
        Vn = np.einsum("sak,sak->sa", pr, paid + GAMMA * (V * cont)[ns]).max(axis=1)
        Vn[term] = 0.0
        res = float(np.abs(Vn - V).max())
        V = Vn
        sweeps += 1
        if GAMMA / (1 - GAMMA) * res <= tol * max(abs(V[s0]), 1e-300):
            break
    return {"v0": float(V[s0]), "backups": sweeps * mdp.n_states}


def pymdptoolbox_vi(mdp: GridMDP, s0: int, eps_abs: float) -> dict[str, Any]:
    import mdptoolbox.mdp as mdpm

    P, R = tensor_to_csr(mdp)
    t0 = time.perf_counter()
    check, bound = mdpm._util.check, mdpm.ValueIteration._boundIter
    mdpm._util.check = lambda P, R: None  # O(S^2); our model is validated by GridMDP
    mdpm.ValueIteration._boundIter = lambda self, eps: None  # O(S^2) column walk
    try:
        vi = mdpm.ValueIteration(P, R, GAMMA, epsilon=eps_abs, max_iter=10**6)
    finally:
        mdpm._util.check, mdpm.ValueIteration._boundIter = check, bound
    vi.max_iter = 10**6
    vi.run()
    return {"v0": float(vi.V[s0]), "backups": vi.iter * mdp.n_states,
            "setup": time.perf_counter() - t0}


def quantecon_solve(mdp: GridMDP, s0: int, eps_abs: float, method: str) -> dict[str, Any]:
    from quantecon.markov import DiscreteDP

    R, Q, s_idx, a_idx = tensor_to_sa(mdp)
    ddp = DiscreteDP(R, Q, GAMMA, s_idx, a_idx)
    if method == "value_iteration":
        res = ddp.solve(method="value_iteration", epsilon=eps_abs, max_iter=10**6)
        return {"v0": float(res.v[s0]), "backups": res.num_iter * mdp.n_states}
    res = ddp.solve(method="policy_iteration", max_iter=200)
    return {"v0": float(res.v[s0]), "backups": None, "iters": int(res.num_iter),
            "capped": int(res.num_iter) >= 200}


def msdm_lrtdp(mdp: GridMDP, s0: int, tol: float) -> dict[str, Any]:
    # msdm could not be installed here (torch), so no adapter was written or tested.
    raise NotImplementedError("msdm adapter not written: msdm is not installed here")


def python_rtdp(mdp: GridMDP, s0: int, tol: float, budget: float, seed: int) -> dict[str, Any]:
    """A plain-Python dictionary RTDP: dict values, Python successors, one step at a time."""
    free = np.zeros(mdp.shape, bool)
    free[mdp.cells[:, 0], mdp.cells[:, 1]] = True
    reward = {tuple(c): float(r) for c, r in zip(mdp.cells.tolist(), mdp.reward.tolist())}
    term = {tuple(c) for c, t in zip(mdp.cells.tolist(), mdp.terminal.tolist()) if t}
    h = _heuristic(mdp, GAMMA, s0, 40.0, _predecessors(mdp))
    hdict = {tuple(c): float(v) for c, v in zip(mdp.cells.tolist(), h.tolist())}
    moves = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]
    H, W = free.shape

    def step(cell: tuple[int, int], j: int) -> tuple[int, int]:
        r, c = cell
        dr, dc = moves[j]
        r2, c2 = r + dr, c + dc
        if not (0 <= r2 < H and 0 <= c2 < W) or not free[r2, c2]:
            return cell
        if dr and dc and not (free[r2, c] and free[r, c2]):
            return cell
        return (r2, c2)

    def outcomes(cell: tuple[int, int], a: int) -> list[tuple[float, tuple[int, int]]]:
        return [(1 - SLIP, step(cell, a)), (SLIP / 2, step(cell, (a - 1) % 8)),
                (SLIP / 2, step(cell, (a + 1) % 8))]

    V: dict[tuple[int, int], float] = {}

    def value(cell: tuple[int, int]) -> float:
        return 0.0 if cell in term else V.get(cell, hdict[cell])

    def backup(cell: tuple[int, int]) -> tuple[float, int]:
        best, best_a = -math.inf, 0
        for a in range(8):
            q = sum(p * (reward[n] + GAMMA * value(n)) for p, n in outcomes(cell, a))
            if q > best:
                best, best_a = q, a
        return best, best_a

    rng = np.random.default_rng(seed)
    start = tuple(mdp.cells[s0].tolist())
    backups = trials = 0
    t_end = time.perf_counter() + budget
    converged = False
    while time.perf_counter() < t_end:
        cell = start
        for _ in range(1000):
            if cell in term:
                break
            v, a = backup(cell)
            V[cell] = v
            backups += 1
            x = rng.random()
            acc = 0.0
            for p, n in outcomes(cell, a):
                acc += p
                if x < acc:
                    cell = n
                    break
        trials += 1
        if trials % 16 == 0:  # greedy-closure residual check, as semsearch's RTDP
            stack, seen, res = [start], {start}, 0.0
            while stack:
                c = stack.pop()
                if c in term:
                    continue
                v, a = backup(c)
                res = max(res, abs(v - value(c)))
                for _p, n in outcomes(c, a):
                    if n not in seen:
                        seen.add(n)
                        stack.append(n)
            if res / (1 - GAMMA) <= tol * value(start):
                converged = True
                break
    return {"v0": value(start), "backups": backups, "capped": not converged}


def semsearch_run(mdp: GridMDP, s0: int, tol: float, method: str,
                  timeout: float) -> dict[str, Any]:
    sol = solve(mdp, s0, GAMMA, method=method, tol=tol, rng=0, time_budget=timeout)
    return {"v0": float(sol.values[s0]), "backups": sol.n_backups,
            "capped": not sol.converged, "chose": sol.method}


# -- runner ------------------------------------------------------------------------------

def _rss_now() -> int:
    with open("/proc/self/statm", encoding="ascii") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _child(fn: Callable[[], dict[str, Any]], conn: Any) -> None:
    try:
        rss0 = _rss_now()
        best = math.inf
        spent = 0.0
        for _ in range(3):  # best of up to 3 runs within about a second (a shared machine)
            t0 = time.perf_counter()
            out = fn()
            dt = time.perf_counter() - t0
            best = min(best, dt)
            spent += dt
            if spent > 1.0:
                break
        out["time"] = best
        out["peak_mb"] = max(0.0, (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
                                   - rss0) / 2**20)
        conn.send(out)
    except Exception as exc:  # report, don't hang the parent
        conn.send({"error": f"{type(exc).__name__}: {exc}"})


def run_isolated(fn: Callable[[], dict[str, Any]], timeout: float) -> dict[str, Any]:
    """Run fn in a forked child; kill it after timeout [s]."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(fn, child))
    proc.start()
    if parent.poll(timeout):
        out = parent.recv()
    else:
        out = {"error": "timeout"}
        proc.kill()
    proc.join()
    return dict(out)


def fmt_time(r: dict[str, Any], tol: float, v_ref: float) -> str:
    if "error" in r:
        return "timeout" if r["error"] == "timeout" else "error"
    err = abs(r["v0"] - v_ref) / v_ref if v_ref > 0 else abs(r["v0"])
    flag = "!" if err > tol * 1.0001 or r.get("capped") else ""
    return f"{r['time'] * 1e3:.0f}{flag}"


def bench_problems(problems: list[dict[str, Any]], tol: float, timeout: float,
                   py_budget: float) -> None:
    try:
        import msdm  # noqa: F401

        have_msdm = True
    except ImportError:
        have_msdm = False
    names = ["lrtdp", "rtdp", "vi", "auto", "numpy-vi", "mdptb-vi", "qe-vi", "qe-pi",
             "py-rtdp"] + (["msdm-lrtdp"] if have_msdm else [])
    header = f"{'problem':22s} {'S':>7s} {'steps':>5s} " + " ".join(f"{n:>10s}" for n in names)
    print(f"\nWall time to relative accuracy {tol:.0e} at the start [ms] "
          "('!': missed it or capped)")
    print(header)
    rows = []
    for p in problems:
        mdp, s0 = p["mdp"], p["start"]
        ref = solve(mdp, s0, GAMMA, method="vi", tol=1e-12)
        v_ref = float(ref.values[s0])
        eps_abs = tol * v_ref
        runs: dict[str, Callable[[], dict[str, Any]]] = {
            "lrtdp": partial(semsearch_run, mdp, s0, tol, "lrtdp", timeout),
            "rtdp": partial(semsearch_run, mdp, s0, tol, "rtdp", min(timeout, py_budget)),
            "vi": partial(semsearch_run, mdp, s0, tol, "vi", timeout),
            "auto": partial(semsearch_run, mdp, s0, tol, "auto", timeout),
            "numpy-vi": partial(numpy_vi, mdp, s0, tol),
            "mdptb-vi": partial(pymdptoolbox_vi, mdp, s0, eps_abs),
            "qe-vi": partial(quantecon_solve, mdp, s0, eps_abs, "value_iteration"),
            "qe-pi": partial(quantecon_solve, mdp, s0, eps_abs, "policy_iteration"),
            "py-rtdp": partial(python_rtdp, mdp, s0, tol, py_budget, 0),
        }
        if have_msdm:
            runs["msdm-lrtdp"] = partial(msdm_lrtdp, mdp, s0, tol)
        res = {}
        for n in names:
            if n == "qe-pi" and mdp.n_states > 50_000:
                res[n] = {"error": "skipped"}
                continue
            res[n] = run_isolated(runs[n], timeout + 5)
        rows.append((p, res, v_ref))
        cells = []
        for n in names:
            r = res[n]
            cells.append("skip" if r.get("error") == "skipped" else fmt_time(r, tol, v_ref))
        print(f"{p['name']:22s} {mdp.n_states:7d} {p['steps']:5d} "
              + " ".join(f"{c:>10s}" for c in cells), flush=True)

    print("\nRatios: wall time / semsearch auto (lower is better; >1 means slower than auto)")
    print(f"{'problem':22s} " + " ".join(f"{n:>10s}" for n in names))
    for p, res, _v in rows:
        base = res["auto"].get("time")
        cells = []
        for n in names:
            t = res[n].get("time")
            cells.append("-" if t is None or not base else f"{t / base:.2f}")
        print(f"{p['name']:22s} " + " ".join(f"{c:>10s}" for c in cells))

    print("\nBellman backups [thousands] / achieved relative error at the start / peak MB")
    print(f"{'problem':22s} " + " ".join(f"{n:>16s}" for n in names))
    for p, res, v_ref in rows:
        cells = []
        for n in names:
            r = res[n]
            if "error" in r:
                cells.append(r["error"][:16])
                continue
            b = r.get("backups")
            bs = f"{b / 1e3:.0f}k" if b is not None else f"{r.get('iters', '?')}it"
            err = abs(r["v0"] - v_ref) / v_ref if v_ref > 0 else abs(r["v0"])
            cells.append(f"{bs}/{err:.0e}/{r['peak_mb']:.0f}")
        print(f"{p['name']:22s} " + " ".join(f"{c:>16s}" for c in cells))

    print("\nmethod='auto': its choice against the faster of LRTDP and ordered VI")
    n_right = 0
    for p, res, _v in rows:
        tl, tv = res["lrtdp"].get("time", math.inf), res["vi"].get("time", math.inf)
        ta = res["auto"].get("time", math.inf)
        chose = res["auto"].get("chose", "?")
        best = "lrtdp" if tl <= tv else "vi"
        ok = chose == best or ta <= 1.1 * min(tl, tv) or min(tl, tv) > 0.9 * max(tl, tv)
        n_right += ok
        print(f"  {p['name']:22s} lrtdp {tl * 1e3:8.1f} ms  vi {tv * 1e3:8.1f} ms  "
              f"auto {ta * 1e3:8.1f} ms ({chose:8s}) {'right' if ok else 'WRONG'}")
    print(f"  auto right (picked the faster, or within 10% of it) on {n_right}/{len(rows)}")
    if not have_msdm:
        print("\nmsdm not installed (it pulls in torch): its LRTDP was skipped.")


def bench_reuse(problems: list[dict[str, Any]], tol: float) -> None:
    """What warm starts buy (method="auto"): the robot moves; the frontier grows; the
    frontier's predicted value drops."""
    print("\nReuse across replans (method='auto'; Bellman backups and wall time, cold -> warm)")
    for p in problems:
        mdp, s0 = p["mdp"], p["start"]
        first = solve(mdp, s0, GAMMA, method="auto", tol=tol, rng=0)
        path = first.path(mdp.cells[s0], 10)
        s1 = mdp.state_of(path[min(3, len(path) - 1)])
        cases = [("robot moved 3 cells", mdp)]
        reward = np.zeros(mdp.shape)
        reward[mdp.cells[:, 0], mdp.cells[:, 1]] = mdp.reward
        free = mdp.index >= 0
        grown = reward.copy()
        tcell = mdp.cells[np.asarray(mdp.terminal)][0]
        for dc in range(1, 4):  # three more frontier cells next to the old ones
            if tcell[1] + dc < free.shape[1] and free[tcell[0], tcell[1] + dc]:
                grown[tcell[0], tcell[1] + dc] = 1.0
        cases.append(("frontier grew", GridMDP.from_grid(free, grown, grown > 0, SLIP,
                                                         grid=mdp.grid)))
        cases.append(("frontier value x0.9", GridMDP.from_grid(free, 0.9 * reward, reward > 0,
                                                               SLIP, grid=mdp.grid)))
        for label, model in cases:
            cold = solve(model, s1, GAMMA, method="auto", tol=tol, rng=1)
            warm = solve(model, s1, GAMMA, method="auto", tol=tol, rng=1, value_init=first)
            ok = abs(warm.values[warm.start] - cold.values[cold.start]) <= 2 * tol * abs(
                cold.values[cold.start])
            print(f"  {p['name']:22s} {label:20s} {cold.n_backups:9d} -> {warm.n_backups:9d}"
                  f" backups, {cold.elapsed * 1e3:7.1f} -> {warm.elapsed * 1e3:7.1f} ms"
                  f"{'' if ok else '  (values disagree!)'}")


def bench_bandwidth() -> None:
    """One VI sweep against memory copy bandwidth."""
    n = 32 * 2**20  # 256 MB of float64
    a = np.ones(n)
    b = np.empty_like(a)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t0)
    bw = 2 * a.nbytes / best  # read + write
    del a, b
    side = 400
    free = np.ones((side, side), bool)
    reward = np.zeros(free.shape)
    reward[-1, -1] = 1.0
    mdp = GridMDP.from_grid(free, reward, reward > 0)
    S = mdp.n_states
    order = np.arange(S)
    print(f"\nOne VI sweep against copy bandwidth ({bw / 1e9:.1f} GB/s measured, read + write)")
    # bytes streamed per state per sweep (neighbours' values/rewards mostly hit cache):
    # structured: nbr 32 + value r/w 16 + order 8 + reward 8 + terminal 1
    # tensor: next_state 96 + prob 192 + value r/w 16 + order 8 + reward 8 + terminal 1
    for structured, nbytes in ((True, 65), (False, 321)):
        V = np.zeros(S)
        st = np.zeros(4)
        args = (order, 0, mdp.next_state, mdp.prob, mdp.nbr, mdp.p0, mdp.p1, structured,
                mdp.reward, mdp.terminal, GAMMA, V, 1e-300, 1e-300)
        _kernels.value_iteration(*args, 1, st)
        t = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            _kernels.value_iteration(*args, 5, st)
            t = min(t, (time.perf_counter() - t0) / 5)
        per = t / S
        limit = nbytes / bw
        print(f"  {'fast path (8 successors)' if structured else 'general (S, 8, 3) tensor':26s}"
              f" {per * 1e9:6.1f} ns/state, {nbytes} B/state -> bandwidth limit "
              f"{limit * 1e9:5.1f} ns/state: at {limit / per:.0%} of the hardware limit")


JIT_SCRIPT = r"""
import time, json
t0 = time.perf_counter()
import numpy as np
from semsearch.planning import GridMDP, solve
t1 = time.perf_counter()
free = np.ones((200, 200), bool); reward = np.zeros(free.shape); reward[30, 30] = 1.0
mdp = GridMDP.from_grid(free, reward, reward > 0)
t2 = time.perf_counter()
solve(mdp, (0, 0), rng=0); solve(mdp, (0, 0), method="vi"); solve(mdp, (0, 0), method="rtdp",
                                                                  max_trials=16)
t3 = time.perf_counter()
solve(mdp, (0, 0), rng=0); solve(mdp, (0, 0), method="vi"); solve(mdp, (0, 0), method="rtdp",
                                                                  max_trials=16)
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "build": t2 - t1, "first": t3 - t2, "steady": t4 - t3}))
"""


def bench_jit() -> None:
    print("\nJIT: first plan (LRTDP + VI + RTDP, 200x200, near target) [s]")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold cache", "warm cache"):
            out = subprocess.run([sys.executable, "-c", JIT_SCRIPT], env=env, check=True,
                                 capture_output=True, text=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"  {label}: import {r['import']:.2f}, build MDP {r['build']:.2f}, "
                  f"first plan {r['first']:.2f}, same plan again {r['steady']:.3f} -> "
                  f"compile/load {r['first'] - r['steady']:.2f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 200, 400])
    ap.add_argument("--maps", nargs="*", default=["lab_a_scan", "office_a"])
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--py-budget", type=float, default=10.0)
    ap.add_argument("--quick", action="store_true", help="sizes 100 200, one map, short caps")
    ap.add_argument("--skip", nargs="*", default=[], choices=["jit", "bandwidth", "reuse"])
    args = ap.parse_args(argv)
    if args.quick:
        args.sizes, args.maps, args.timeout, args.py_budget = [100, 200], ["lab_a_scan"], 30.0, 5.0
    # warm the kernels once in the parent so that forked children measure steady state
    warm = make_problems(synthetic_world(40, np.random.default_rng(0)), "warm-up", None)
    wm = warm[0]["mdp"]
    other = GridMDP(next_state=wm.next_state, prob=wm.prob, reward=0.5 * wm.reward,
                    terminal=wm.terminal, cells=wm.cells, shape=wm.shape)
    for m in ("lrtdp", "rtdp", "vi", "auto"):
        sol = solve(wm, warm[0]["start"], GAMMA, method=m, max_trials=4)
        solve(other, warm[0]["start"], GAMMA, method=m, max_trials=4, value_init=sol)
    problems: list[dict[str, Any]] = []
    for n in args.sizes:
        problems += make_problems(synthetic_world(n, np.random.default_rng(n)), f"grid {n}")
    for name in args.maps:
        got = real_map_free(name)
        if got is None:
            print(f"map {name} not found under {DATA}: skipped")
            continue
        problems += make_problems(got[0], name, got[1])
    print(f"gamma {GAMMA}, slip {SLIP}, tol {args.tol:g}, timeout {args.timeout:g} s per run, "
          f"Python RTDP budget {args.py_budget:g} s; {os.cpu_count()} CPUs")
    bench_problems(problems, args.tol, args.timeout, args.py_budget)
    if "reuse" not in args.skip:
        bench_reuse(problems, args.tol)
    if "bandwidth" not in args.skip:
        bench_bandwidth()
    if "jit" not in args.skip:
        bench_jit()


if __name__ == "__main__":
    main()
