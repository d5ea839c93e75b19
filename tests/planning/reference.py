"""Independent truth for the planning tests: a plain-Python model builder and exact numpy VI.

Nothing here imports semsearch: the moves and the dynamics are written again from the
spec (METHOD.md section 7), so a shared bug cannot hide.
"""

from __future__ import annotations

import numpy as np

# N, NE, E, SE, S, SW, W, NW as (d_row, d_col), row growing with +y.
MOVES = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]


def move(free: np.ndarray, r: int, c: int, j: int) -> tuple[int, int]:
    """Cell reached from (r, c) by move j, or (r, c) when blocked."""
    h, w = free.shape
    dr, dc = MOVES[j]
    r2, c2 = r + dr, c + dc
    if not (0 <= r2 < h and 0 <= c2 < w) or not free[r2, c2]:
        return r, c
    if dr != 0 and dc != 0 and not (free[r2, c] and free[r, c2]):
        return r, c
    return r2, c2


def dense_model(free: np.ndarray, slip: float) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """P (8, S, S) and the cell of each state (row-major free cells)."""
    cells = [(int(r), int(c)) for r, c in zip(*np.nonzero(free))]
    index = {cell: i for i, cell in enumerate(cells)}
    n = len(cells)
    P = np.zeros((8, n, n))
    for i, (r, c) in enumerate(cells):
        for a in range(8):
            for j, p in ((a, 1 - slip), ((a - 1) % 8, slip / 2), ((a + 1) % 8, slip / 2)):
                P[a, i, index[move(free, r, c, j)]] += p
    return P, cells


def _stay(P: np.ndarray) -> np.ndarray:
    """(8, S): the probability that action a leaves the robot in state s (blocked)."""
    return np.diagonal(P, axis1=1, axis2=2)


def exact_values(P: np.ndarray, reward: np.ndarray, terminal: np.ndarray, gamma: float,
                 tol: float = 1e-14) -> np.ndarray:
    """V* by plain Jacobi value iteration to an absolute change below ``tol``. A blocked
    move (the robot stays) pays no reward: only arriving in another state does."""
    V = np.zeros(P.shape[1])
    cont = ~terminal
    stay = _stay(P)
    while True:
        Q = P @ (reward + gamma * V * cont) - stay * reward
        Vn = Q.max(axis=0)
        Vn[terminal] = 0.0
        if np.max(np.abs(Vn - V)) < tol:
            return Vn
        V = Vn


def q_values(P: np.ndarray, reward: np.ndarray, terminal: np.ndarray, gamma: float,
             V: np.ndarray) -> np.ndarray:
    """Q (8, S) of the values V."""
    return P @ (reward + gamma * V * ~terminal) - _stay(P) * reward


def policy_value(P: np.ndarray, reward: np.ndarray, terminal: np.ndarray, gamma: float,
                 policy: np.ndarray) -> np.ndarray:
    """Exact value of a deterministic policy (action 0 where policy is -1)."""
    n = P.shape[1]
    a = np.where(policy < 0, 0, policy)
    Pp = P[a, np.arange(n), :]
    Pp[terminal] = 0.0
    A = np.eye(n) - gamma * Pp * (~terminal)[None, :]
    b = Pp @ reward - np.diagonal(Pp) * reward
    return np.linalg.solve(A, b)


def sparse_model(free: np.ndarray, slip: float) -> list:
    """The same model as :func:`dense_model` as 8 scipy CSR matrices (S, S)."""
    from scipy import sparse

    cells = [(int(r), int(c)) for r, c in zip(*np.nonzero(free))]
    index = {cell: i for i, cell in enumerate(cells)}
    n = len(cells)
    mats = []
    for a in range(8):
        rows, cols, vals = [], [], []
        for i, (r, c) in enumerate(cells):
            for j, p in ((a, 1 - slip), ((a - 1) % 8, slip / 2), ((a + 1) % 8, slip / 2)):
                rows.append(i)
                cols.append(index[move(free, r, c, j)])
                vals.append(p)
        mats.append(sparse.csr_matrix((vals, (rows, cols)), shape=(n, n)))
    return mats


def exact_values_sparse(mats: list, reward: np.ndarray, terminal: np.ndarray, gamma: float,
                        rtol: float = 1e-13) -> np.ndarray:
    """V* by Jacobi value iteration on sparse matrices, to a change below rtol * max|V|."""
    V = np.zeros(mats[0].shape[0])
    cont = ~terminal
    stays = [m.diagonal() * reward for m in mats]  # a blocked move pays no reward
    while True:
        x = reward + gamma * V * cont
        Vn = np.max(np.stack([m @ x - st for m, st in zip(mats, stays)]), axis=0)
        Vn[terminal] = 0.0
        if np.max(np.abs(Vn - V)) <= rtol * max(np.max(np.abs(Vn)), 1e-300):
            return Vn
        V = Vn
