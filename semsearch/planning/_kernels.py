"""Numba kernels of the planner: transition tensor, heuristic, VI, RTDP, LRTDP.

Pure functions over arrays (STYLE.md section 5): no globals, no closures, no fastmath;
they call only kernels of this file, mutate only the arrays they are given (plus local
scratch) and return counts or status codes. The public wrappers in ``mdp.py`` and
``solvers.py`` validate and allocate.

Every Bellman backup goes through :func:`best_action`, which reads the model in one of
two equivalent forms:

- the general tensor ``next_state (S, 8, 3)`` / ``prob (S, 8, 3)`` (``structured=False``);
- the slip structure (``structured=True``): the three outcomes of action ``a`` are the
  *intended* moves of actions ``a``, ``a - 1`` and ``a + 1`` (mod 8) with the same
  probabilities ``p0, p1, p1`` in every state, so the 8 successors ``nbr[s, :]`` and two
  scalars replace the 24 tensor entries (8 gathers per backup instead of 24).
"""

from __future__ import annotations

import numpy as np

from semsearch._jit import njit


@njit
def build_transitions(free, index, rr, cc, dr, dc, slip, next_state, prob):
    """Fill the grid transition tensor; return the number of blocked moves.

    ``free (H, W) bool``, ``index (H, W) int32`` (state of a cell, -1 if none),
    ``rr, cc (S,)`` the cell of each state, ``dr, dc (8,)`` the moves. Outcome 0 is the
    intended move with ``1 - slip``, outcome 1 the move 45 degrees to the left
    (action ``a - 1``), outcome 2 to the right (``a + 1``), each ``slip / 2``. A move that
    leaves the grid, ends on a non-free cell or cuts a corner stays.
    """
    h, w = free.shape
    n_states = rr.shape[0]
    p_int = 1.0 - slip
    p_side = 0.5 * slip
    dest = np.empty(8, np.int32)
    n_blocked = 0
    for s in range(n_states):
        r = rr[s]
        c = cc[s]
        for j in range(8):
            r2 = r + dr[j]
            c2 = c + dc[j]
            ok = 0 <= r2 < h and 0 <= c2 < w
            if ok:
                ok = free[r2, c2]
            if ok and dr[j] != 0 and dc[j] != 0:
                ok = free[r2, c] and free[r, c2]
            if ok:
                dest[j] = index[r2, c2]
            else:
                dest[j] = s
                n_blocked += 1
        for a in range(8):
            next_state[s, a, 0] = dest[a]
            next_state[s, a, 1] = dest[(a + 7) % 8]
            next_state[s, a, 2] = dest[(a + 1) % 8]
            prob[s, a, 0] = p_int
            prob[s, a, 1] = p_side
            prob[s, a, 2] = p_side
    return n_blocked


@njit
def predecessor_csr(next_state, prob, nbr, structured, terminal, indptr, indices):
    """Reverse graph in CSR form: ``indices[indptr[u]:indptr[u+1]]`` are the distinct
    non-terminal states ``p`` with a positive-probability transition ``p -> u``.

    ``indptr (S + 1,)`` and ``indices (S * A * K,)`` are filled; returns the entry count.
    """
    n_states, n_act, n_out = next_state.shape
    indptr[:] = 0
    seen = np.full(n_states, -1, np.int64)
    fill = np.zeros(n_states, np.int64)
    for sweep in range(2):
        if sweep == 1:
            for u in range(n_states):
                indptr[u + 1] += indptr[u]
            fill[:] = indptr[:-1]
            seen[:] = -1
        for p in range(n_states):
            if terminal[p]:
                continue
            if structured:
                # the successors of p are its 8 intended moves (every action's outcome 0,
                # or, with p0 == 0, its slips, which are the same 8 moves)
                for j in range(8):
                    u = nbr[p, j]
                    if seen[u] != p:
                        seen[u] = p
                        if sweep == 0:
                            indptr[u + 1] += 1
                        else:
                            indices[fill[u]] = p
                            fill[u] += 1
                continue
            for a in range(n_act):
                for k in range(n_out):
                    if prob[p, a, k] > 0.0:
                        u = next_state[p, a, k]
                        if seen[u] != p:
                            seen[u] = p
                            if sweep == 0:
                                indptr[u + 1] += 1
                            else:
                                indices[fill[u]] = p
                                fill[u] += 1
    return indptr[n_states]


@njit
def _heap_push(hv, hi, n, value, item):
    """Push onto a binary max-heap stored in ``hv`` (values) / ``hi`` (items); new size."""
    j = n
    hv[j] = value
    hi[j] = item
    while j > 0:
        parent = (j - 1) // 2
        if hv[parent] >= hv[j]:
            break
        tv = hv[parent]
        ti = hi[parent]
        hv[parent] = hv[j]
        hi[parent] = hi[j]
        hv[j] = tv
        hi[j] = ti
        j = parent
    return n + 1


@njit
def _heap_pop(hv, hi, n):
    """Remove the top of the max-heap (read ``hv[0], hi[0]`` before); return the new size."""
    n -= 1
    hv[0] = hv[n]
    hi[0] = hi[n]
    j = 0
    while True:
        left = 2 * j + 1
        if left >= n:
            break
        big = left
        if left + 1 < n and hv[left + 1] > hv[left]:
            big = left + 1
        if hv[j] >= hv[big]:
            break
        tv = hv[big]
        ti = hi[big]
        hv[big] = hv[j]
        hi[big] = hi[j]
        hv[j] = tv
        hi[j] = ti
        j = big
    return n


@njit
def relaxation_bound(indptr, indices, terminal, src, gamma, start, margin, out):
    """Value of the deterministic relaxation, by a max-product Dijkstra; return pops.

    ``indptr, indices``: the predecessors of each state in CSR form (a superset is fine:
    terminal predecessors are skipped, duplicates are harmless).

    ``out[s] = max over successors s' of phi(s')`` with
    ``phi(s') = max(src[s'], gamma * out[s'] if s' is not terminal)``: the best a robot
    could collect if it could pick the outcome of every move (``src`` is what arriving at
    ``s'`` is worth). ``out`` is 0 on terminal states. Values shrink by ``gamma`` per hop,
    so states settle in decreasing order of ``phi``. With ``start >= 0`` the search stops
    once the heap's top falls below ``margin * out[start]``; every unsettled non-terminal
    state then gets ``max(out, top)``, still an upper bound (all unsettled ``phi`` are
    at most ``top``) and still consistent.
    """
    n_states = src.shape[0]
    nnz = indptr[n_states]
    phi = np.zeros(n_states)
    done = np.zeros(n_states, np.bool_)
    cap = n_states + nnz + 1
    hv = np.empty(cap)
    hi = np.empty(cap, np.int64)
    n = 0
    out[:] = 0.0
    for u in range(n_states):
        if src[u] > 0.0:
            phi[u] = src[u]
            n = _heap_push(hv, hi, n, src[u], u)
    pops = 0
    top = 0.0
    stopped = False
    while n > 0:
        v = hv[0]
        u = hi[0]
        if done[u] or v < phi[u]:
            n = _heap_pop(hv, hi, n)
            continue
        if start >= 0 and out[start] > 0.0 and v < margin * out[start]:
            top = v
            stopped = True
            break
        n = _heap_pop(hv, hi, n)
        done[u] = True
        pops += 1
        for j in range(indptr[u], indptr[u + 1]):
            p = indices[j]
            if terminal[p]:
                continue
            if v > out[p]:
                out[p] = v
                cand = gamma * v
                if not done[p] and cand > phi[p]:
                    phi[p] = cand
                    n = _heap_push(hv, hi, n, cand, p)
    if stopped:
        for s in range(n_states):
            if not terminal[s] and out[s] < top:
                out[s] = top
    for s in range(n_states):
        if terminal[s]:
            out[s] = 0.0
    return pops


@njit
def _outcome(s, a, k, next_state, prob, nbr, p0, p1, structured):
    """Successor and probability of outcome ``k`` (0 intended, 1 and 2 the slips) of
    ``(s, a)``, from ``nbr``/``p0``/``p1`` if ``structured`` else from the tensors."""
    if structured:
        if k == 0:
            return nbr[s, a], p0
        if k == 1:
            return nbr[s, (a + 7) % 8], p1
        return nbr[s, (a + 1) % 8], p1
    return next_state[s, a, k], prob[s, a, k]


@njit
def _bound_backup(p, next_state, prob, nbr, p0, p1, structured, gamma, arrive, settled, tau):
    """``max_a`` of the bound of action ``a`` at ``p``: ``sum_k prob * X(s')`` with
    ``X = arrive`` on settled states and ``tau`` elsewhere, except that outcomes staying in
    ``p`` are solved exactly: ``h_a = (sum_{s' != p} prob * X) / (1 - gamma * P(stay))``."""
    best = 0.0
    for a in range(8):
        q = 0.0
        stay = 0.0
        for k in range(3):
            n, pk = _outcome(p, a, k, next_state, prob, nbr, p0, p1, structured)
            if n == p:
                stay += pk
            else:
                q += pk * (arrive[n] if settled[n] else tau)
        q = q / (1.0 - gamma * stay)
        if q > best:
            best = q
    return best


@njit
def slip_bound(indptr, indices, next_state, prob, nbr, p0, p1, structured, terminal, src,
               gamma, start, margin, out):
    """Slip-aware upper bound for rewards on terminal states; return the states settled.

    A Dijkstra-like label-setting search over arrival values ``A(s) = gamma * out[s]``
    (``A = src`` on terminal states), in decreasing order of ``A``. When a state settles
    at heap top ``tau``, each unsettled predecessor ``p`` gets
    ``out[p] = min(out[p], max_a sum_k prob * X(s'))`` with ``X = A`` on settled states
    and ``tau`` on the others (a move that stays is solved exactly, see
    :func:`_bound_backup`). New keys are at most ``gamma * tau``, so ``tau`` never
    increases and every unsettled state's final ``A`` is at most the ``tau`` it was
    bounded by: ``out >= T out`` (consistent), hence ``out >= V*`` (admissible), and the
    slips are charged at their neighbours' real (lower) values where those are settled.
    ``start`` / ``margin`` stop the search early as in :func:`relaxation_bound`; the states
    left unsettled are then bounded with ``X = tau`` for the unsettled.
    """
    n_states = src.shape[0]
    nnz = indptr[n_states]
    arrive = np.zeros(n_states)
    settled = np.zeros(n_states, np.bool_)
    touched = np.zeros(n_states, np.bool_)
    cap = n_states + nnz + 1
    hv = np.empty(cap)
    hi = np.empty(cap, np.int64)
    n = 0
    out[:] = 0.0
    for u in range(n_states):
        if terminal[u]:
            arrive[u] = src[u] if src[u] > 0.0 else 0.0
            if src[u] > 0.0:
                touched[u] = True
                n = _heap_push(hv, hi, n, src[u], u)
            else:
                settled[u] = True
    pops = 0
    tau = 0.0
    stopped = False
    while n > 0:
        v = hv[0]
        u = hi[0]
        if settled[u] or v != arrive[u]:
            n = _heap_pop(hv, hi, n)
            continue
        if start >= 0 and settled[start] and v < margin * out[start]:
            tau = v
            stopped = True
            break
        n = _heap_pop(hv, hi, n)
        tau = v
        settled[u] = True
        pops += 1
        for j in range(indptr[u], indptr[u + 1]):
            p = indices[j]
            if settled[p] or terminal[p]:
                continue
            hp = _bound_backup(p, next_state, prob, nbr, p0, p1, structured, gamma, arrive,
                               settled, tau)
            if touched[p] and hp >= out[p]:
                continue
            touched[p] = True
            out[p] = hp
            arrive[p] = gamma * hp
            n = _heap_push(hv, hi, n, arrive[p], p)
    if stopped:
        for s in range(n_states):
            if terminal[s] or settled[s]:
                continue
            if touched[s]:
                hp = _bound_backup(s, next_state, prob, nbr, p0, p1, structured, gamma,
                                   arrive, settled, tau)
                if hp < out[s]:
                    out[s] = hp
            else:
                out[s] = tau
    for s in range(n_states):
        if terminal[s]:
            out[s] = 0.0
    return pops


@njit
def _arrival(n, reward, terminal, gamma, values):
    """What arriving in state ``n`` is worth: ``reward[n] + gamma * values[n]`` unless
    ``n`` is terminal."""
    if terminal[n]:
        return reward[n]
    return reward[n] + gamma * values[n]


@njit
def _best_structured(s, nbr, p0, p1, reward, terminal, gamma, values):
    """:func:`best_action` on the slip structure (8 gathers)."""
    best = -np.inf
    worst = np.inf
    best_a = 0
    for a in range(8):
        q = p0 * _arrival(nbr[s, a], reward, terminal, gamma, values) + p1 * (
            _arrival(nbr[s, (a + 7) % 8], reward, terminal, gamma, values)
            + _arrival(nbr[s, (a + 1) % 8], reward, terminal, gamma, values))
        if q > best:
            best = q
            best_a = a
        if q < worst:
            worst = q
    return best, best_a, worst


@njit(inline="always")
def _outcome_value(s, n, reward, terminal, gamma, values):
    """What outcome ``n`` of a move from ``s`` is worth: :func:`_arrival` at ``n``, or
    ``gamma * values[s]`` for a move that leaves the robot in ``s`` (it arrives nowhere)."""
    if n == s:
        return gamma * values[s]
    return _arrival(n, reward, terminal, gamma, values)


@njit
def _best_structured_paid(s, nbr, p0, p1, reward, terminal, gamma, values):
    """:func:`_best_structured` at a state with a reward, whose blocked moves pay nothing
    (at a state without one they pay nothing as it is). A copy of its loop on purpose:
    with the blocked-move test in the one loop every backup was 1.8x as slow (47 against
    26 ns on a 300 x 300 maze)."""
    best = -np.inf
    worst = np.inf
    best_a = 0
    for a in range(8):
        q = p0 * _outcome_value(s, nbr[s, a], reward, terminal, gamma, values) + p1 * (
            _outcome_value(s, nbr[s, (a + 7) % 8], reward, terminal, gamma, values)
            + _outcome_value(s, nbr[s, (a + 1) % 8], reward, terminal, gamma, values))
        if q > best:
            best = q
            best_a = a
        if q < worst:
            worst = q
    return best, best_a, worst


@njit
def _best_tensor(s, next_state, prob, reward, terminal, gamma, values):
    """:func:`best_action` on the general ``(S, 8, 3)`` tensor (24 gathers)."""
    best = -np.inf
    worst = np.inf
    best_a = 0
    for a in range(8):
        q = 0.0
        for k in range(3):
            # next_state is always a valid state (the model checks it), so a zero
            # probability costs a multiply, not a branch
            q += prob[s, a, k] * _arrival(next_state[s, a, k], reward, terminal, gamma, values)
        if q > best:
            best = q
            best_a = a
        if q < worst:
            worst = q
    return best, best_a, worst


@njit
def _best_tensor_paid(s, next_state, prob, reward, terminal, gamma, values):
    """:func:`_best_tensor` at a state with a reward, whose blocked moves pay nothing (a
    copy of its loop, as :func:`_best_structured_paid` is of its own)."""
    best = -np.inf
    worst = np.inf
    best_a = 0
    for a in range(8):
        q = 0.0
        for k in range(3):
            q += prob[s, a, k] * _outcome_value(s, next_state[s, a, k], reward, terminal, gamma, values)
        if q > best:
            best = q
            best_a = a
        if q < worst:
            worst = q
    return best, best_a, worst


@njit(inline="always")
def best_action(s, next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma, values):
    """Bellman backup of state ``s``: ``(max_a Q, argmax_a Q, min_a Q)``.

    ``Q(s, a) = sum_k prob * (reward[s'] [s' != s] + gamma * values[s'] * (not terminal[s']))``
    (a blocked move, ``s' = s``, pays no reward: paid on every blocked move, a state's
    reward made pressing against a wall worth ``reward / (1 - gamma)``, more than any
    frontier it was a blurred share of, and the robot stood in such corners); ties go to
    the lowest action index.
    """
    # One return: a return per branch of this inlined dispatch made every backup 2.2x slower.
    if structured:
        if reward[s] != 0.0:  # its blocked moves must not pay it (kept off the common path)
            out = _best_structured_paid(s, nbr, p0, p1, reward, terminal, gamma, values)
        else:
            out = _best_structured(s, nbr, p0, p1, reward, terminal, gamma, values)
    elif reward[s] != 0.0:
        out = _best_tensor_paid(s, next_state, prob, reward, terminal, gamma, values)
    else:
        out = _best_tensor(s, next_state, prob, reward, terminal, gamma, values)
    return out


@njit
def _sample(s, a, next_state, prob, nbr, p0, p1, structured, rng):
    """Draw the successor of ``(s, a)`` with one uniform from ``rng``."""
    x = rng.random()
    if structured:
        if x < p0:
            return nbr[s, a]
        if x < p0 + p1:
            return nbr[s, (a + 7) % 8]
        return nbr[s, (a + 1) % 8]
    n_out = next_state.shape[2]
    acc = 0.0
    last = s
    for k in range(n_out):
        p = prob[s, a, k]
        if p > 0.0:
            last = next_state[s, a, k]
            acc += p
            if x < acc:
                return last
    return last


@njit
def value_iteration(order, start, next_state, prob, nbr, p0, p1, structured, reward, terminal,
                    gamma, values, tol_rel, floor, max_sweeps, stats):
    """Gauss-Seidel value iteration in the given state order; 1 if converged else 0.

    Stops when the error bound ``gamma / (1 - gamma) * residual`` is at most
    ``tol_rel * max(|values[start]|, floor)``.
    ``stats`` (float64): ``[0]`` += backups, ``[1]`` += sweeps, ``[2]`` = error bound.
    """
    n_order = order.shape[0]
    factor = gamma / (1.0 - gamma)
    for _sweep in range(max_sweeps):
        res = 0.0
        for i in range(n_order):
            s = order[i]
            if terminal[s]:
                values[s] = 0.0
                continue
            v, _a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward,
                                    terminal, gamma, values)
            d = abs(v - values[s])
            if d > res:
                res = d
            values[s] = v
        stats[0] += n_order
        stats[1] += 1
        stats[2] = factor * res
        scale = abs(values[start])
        if scale < floor:
            scale = floor
        if factor * res <= tol_rel * scale:
            return 1
    return 0


@njit
def _check_solved(s0, next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma,
                  values, solved, eps, delta, open_, closed, mark, stats):
    """Bonet and Geffner's checkSolved: label the greedy closure of ``s0`` if every
    residual in it is at most ``max(eps, delta * |V(s)|)``, else back up the closure in
    reverse order."""
    rv = True
    n_open = 0
    n_closed = 0
    if not solved[s0]:
        open_[0] = s0
        n_open = 1
        mark[s0] = True
    n_out = next_state.shape[2]
    while n_open > 0:
        n_open -= 1
        s = open_[n_open]
        closed[n_closed] = s
        n_closed += 1
        if terminal[s]:
            continue
        v, a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward, terminal,
                               gamma, values)
        stats[0] += 1
        if abs(v - values[s]) > max(eps, delta * abs(values[s])):
            rv = False
            continue
        if structured:
            for k in range(3):
                n, p = _outcome(s, a, k, next_state, prob, nbr, p0, p1, structured)
                if p > 0.0 and not solved[n] and not mark[n]:
                    mark[n] = True
                    open_[n_open] = n
                    n_open += 1
        else:
            for k in range(n_out):
                if prob[s, a, k] > 0.0:
                    n = next_state[s, a, k]
                    if not solved[n] and not mark[n]:
                        mark[n] = True
                        open_[n_open] = n
                        n_open += 1
    if rv:
        for i in range(n_closed):
            solved[closed[i]] = True
            mark[closed[i]] = False
    else:
        while n_closed > 0:
            n_closed -= 1
            s = closed[n_closed]
            mark[s] = False
            if not terminal[s]:
                v, _a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward,
                                        terminal, gamma, values)
                values[s] = v
                stats[0] += 1
    return rv


@njit
def lrtdp(start, next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma, values,
          solved, tol_rel, floor, delta, max_trials, max_depth, rng, stats):
    """Labelled RTDP (Bonet and Geffner 2003) from ``start``; 1 if ``start`` is solved.

    Runs at most ``max_trials`` trials (the wrapper calls again to continue: labels and
    values persist in ``solved`` and ``values``). A state is labelled when the residuals of
    its greedy closure are at most ``max(eps, delta * |V(s)|)`` with
    ``eps = tol_rel * (1 - gamma) / 2 * max(|values[start]|, floor)``: with ``delta = 0``
    that alone guarantees ``values[start] - V*(start) <= tol_rel * values[start] / 2``; a
    positive ``delta`` (a residual relative to the state's own value, which matters when
    the start is far from the targets and its value tiny) is checked afterwards by the
    wrapper with :func:`error_bound`.
    ``stats``: ``[0]`` += backups, ``[1]`` += trials.
    """
    n_states = values.shape[0]
    visited = np.empty(max_depth + 1, np.int64)
    open_ = np.empty(n_states, np.int64)
    closed = np.empty(n_states, np.int64)
    mark = np.zeros(n_states, np.bool_)
    for _t in range(max_trials):
        if solved[start]:
            return 1
        scale = abs(values[start])
        if scale < floor:
            scale = floor
        eps = 0.5 * tol_rel * (1.0 - gamma) * scale
        s = start
        depth = 0
        while not solved[s] and depth < max_depth:
            visited[depth] = s
            depth += 1
            if terminal[s]:
                break
            v, a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward,
                                   terminal, gamma, values)
            values[s] = v
            stats[0] += 1
            s = _sample(s, a, next_state, prob, nbr, p0, p1, structured, rng)
        stats[1] += 1
        while depth > 0:
            depth -= 1
            if not _check_solved(visited[depth], next_state, prob, nbr, p0, p1, structured,
                                 reward, terminal, gamma, values, solved, eps, delta, open_,
                                 closed, mark, stats):
                break
    if solved[start]:
        return 1
    return 0


@njit
def greedy_closure(start, next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma,
                   values, policy, closure, rho):
    """Greedy policy on the states reachable from ``start`` under it; return their count.

    ``policy`` (int8, pre-filled with -1) gets the greedy action, or -1 where every action
    has the same Q (nothing to choose; the closure then follows action 0). ``closure``
    (S,) receives the states reached, ``rho`` (S,) their residual ``|V - T V|``.
    """
    n_states = values.shape[0]
    mark = np.zeros(n_states, np.bool_)
    n_stack = 1
    closure[0] = start
    mark[start] = True
    count = 0
    while count < n_stack:
        s = closure[count]
        count += 1
        if terminal[s]:
            rho[s] = 0.0
            continue
        v, a, w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward, terminal,
                              gamma, values)
        rho[s] = abs(v - values[s])
        if v != w:
            policy[s] = a
        for k in range(3):
            n, p = _outcome(s, a, k, next_state, prob, nbr, p0, p1, structured)
            if p > 0.0 and not mark[n]:
                mark[n] = True
                closure[n_stack] = n
                n_stack += 1
    return count


@njit
def error_bound(start, next_state, prob, nbr, p0, p1, structured, terminal, gamma, values,
                policy, closure, n_closure, rho, tol_rel, floor, max_sweeps):
    """Bound the greedy policy's loss on the closure of ``start``: ``(B[start], worst)``.

    ``B = (I - gamma P_pi)^-1 rho`` on the closure (``rho`` the residuals from
    :func:`greedy_closure`; action 0 where ``policy`` is -1) bounds
    ``values - V^pi`` there, hence ``values - V*`` when ``values >= V*``. It is iterated
    Gauss-Seidel from the constant ``max rho / (1 - gamma)``, a super-solution, so every
    iterate is an upper bound and only decreases. ``worst`` is the largest
    ``B[s] / (tol_rel * max(|values[s]|, |values[start]|, floor))`` over the closure: at
    most 1 means every state the policy reaches is within ``tol_rel`` of its own value (or
    of the start's). Stops when ``worst <= 1``, when it stalls, or after ``max_sweeps``.
    """
    n_states = values.shape[0]
    big = 0.0
    for i in range(n_closure):
        if rho[closure[i]] > big:
            big = rho[closure[i]]
    if big == 0.0:
        return 0.0, 0.0
    base = abs(values[start])
    if base < floor:
        base = floor
    bound = np.zeros(n_states)
    keys = np.empty(n_closure)
    for i in range(n_closure):
        keys[i] = -values[closure[i]]
    order = np.argsort(keys)  # highest values first: the targets' side feeds the start
    for i in range(n_closure):
        s = closure[i]
        bound[s] = 0.0 if terminal[s] else big / (1.0 - gamma)
    worst = np.inf
    for _sweep in range(max_sweeps):
        change = 0.0
        worst = 0.0
        for i in range(n_closure):
            s = closure[order[i]]
            if terminal[s]:
                continue
            a = policy[s]
            if a < 0:
                a = 0
            if structured:
                acc = p0 * bound[nbr[s, a]] + p1 * (bound[nbr[s, (a + 7) % 8]]
                                                    + bound[nbr[s, (a + 1) % 8]])
            else:
                acc = 0.0
                for k in range(3):
                    acc += prob[s, a, k] * bound[next_state[s, a, k]]
            b = rho[s] + gamma * acc
            if b < bound[s]:
                if bound[s] - b > change:
                    change = bound[s] - b
                bound[s] = b
        for i in range(n_closure):
            s = closure[i]
            ratio = bound[s] / (tol_rel * max(abs(values[s]), base))
            if ratio > worst:
                worst = ratio
        if worst <= 1.0 or change <= 1e-6 * big:
            break
    return bound[start], worst


@njit
def rtdp(start, next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma, values,
         tol_rel, floor, max_trials, max_depth, check_every, rng, stats):
    """Plain RTDP (Barto, Bradtke and Singh 1995) from ``start``; 1 if converged.

    Trials end at a terminal state or after ``max_depth`` steps. Every ``check_every``
    trials the greedy policy's error bound (:func:`error_bound`) is computed: converged
    when it certifies every state of the closure (``worst <= 1``).
    ``stats``: ``[0]`` += backups, ``[1]`` += trials, ``[3]`` = last error bound.
    """
    n_states = values.shape[0]
    policy = np.full(n_states, -1, np.int8)
    closure = np.empty(n_states, np.int64)
    rho = np.zeros(n_states)
    for t in range(max_trials):
        s = start
        depth = 0
        while depth < max_depth and not terminal[s]:
            v, a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward,
                                   terminal, gamma, values)
            values[s] = v
            stats[0] += 1
            depth += 1
            s = _sample(s, a, next_state, prob, nbr, p0, p1, structured, rng)
        stats[1] += 1
        if (t + 1) % check_every == 0 or t == max_trials - 1:
            n = greedy_closure(start, next_state, prob, nbr, p0, p1, structured, reward,
                               terminal, gamma, values, policy, closure, rho)
            b0, worst = error_bound(start, next_state, prob, nbr, p0, p1, structured, terminal,
                                    gamma, values, policy, closure, n, rho, tol_rel, floor,
                                    1000)
            stats[3] = b0
            if worst <= 1.0:
                return 1
    return 0


@njit
def greedy_all(next_state, prob, nbr, p0, p1, structured, reward, terminal, gamma, values,
               policy):
    """Greedy action of every non-terminal state (-1 where all actions tie); max residual."""
    res = 0.0
    for s in range(values.shape[0]):
        if terminal[s]:
            policy[s] = -1
            continue
        v, a, w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward, terminal,
                              gamma, values)
        d = abs(v - values[s])
        if d > res:
            res = d
        policy[s] = -1 if v == w else a
    return res


@njit
def repair_upper_bound(indptr, indices, next_state, prob, nbr, p0, p1, structured, reward,
                       terminal, gamma, h, values, rtol):
    """Make ``values`` (already ``<= h``) consistent: ``values >= T values`` everywhere.

    Any state whose backup exceeds its value (beyond ``rtol`` relative) is raised to
    ``h``; its predecessors are then rechecked. Since ``h`` is consistent and the minimum
    of consistent functions is consistent, the result is an upper bound on ``V*``
    (``U >= T U`` implies ``U >= T^n U -> V*``). Returns the number of states raised.
    """
    n_states = values.shape[0]
    queue = np.empty(n_states, np.int64)
    inq = np.zeros(n_states, np.bool_)
    head = 0
    size = 0
    for s in range(n_states):
        if not terminal[s] and values[s] < h[s]:
            queue[size] = s
            size += 1
            inq[s] = True
    raised = 0
    while size > 0:
        s = queue[head]
        head = (head + 1) % n_states
        size -= 1
        inq[s] = False
        v, _a, _w = best_action(s, next_state, prob, nbr, p0, p1, structured, reward, terminal,
                                gamma, values)
        if v > values[s] + rtol * abs(values[s]) + 1e-300:
            values[s] = h[s]
            raised += 1
            for j in range(indptr[s], indptr[s + 1]):
                p = indices[j]
                if not inq[p] and values[p] < h[p]:
                    queue[(head + size) % n_states] = p
                    size += 1
                    inq[p] = True
    return raised
