"""Compile the kernels of the first plan before the first plan needs them.

After a fresh install numba's cache is empty, and the first planning cycle of a
:class:`~semsearch.agent.SearchAgent` compiles every kernel it calls: about 10-15 s of
compilation (LRTDP, the admissible heuristic, the error bound and its sort, the MDP
builder, the ray caster). :func:`warm_up` runs one tiny plan through the same public
functions with the same argument types, so that those kernels are compiled (and written
to numba's cache, or loaded from it when it is warm: then it takes a fraction of a
second) and the modules of a plan (scipy.ndimage, scipy.special, scipy.optimize,
scipy.signal, scikit-image) are imported.

:func:`start_warm_up` runs it in a background thread. ``semsearch.agent`` starts one at
import, so the compilation overlaps with whatever the program does before its first
plan (loading a map, starting a simulator, waiting for the first sensor frame); a plan
that comes earlier waits for the kernel it needs (numba compiles under one lock and
never compiles a signature twice), so it is never slower than without the thread by
more than the thread's share of the CPU. Set the environment variable
``SEMSEARCH_WARMUP=0`` to turn the thread off (it is off under ``NUMBA_DISABLE_JIT=1``).
``os.fork`` (``multiprocessing``'s "fork" start method) waits for a running warm-up to
finish first, so that no child inherits a lock held by the thread.
"""

from __future__ import annotations

import importlib
import os
import threading
import warnings

import numpy as np

__all__ = ["start_warm_up", "warm_up"]

_lock = threading.Lock()
_thread: threading.Thread | None = None


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of a first plan; import its modules.

    Runs a plan on a 12 x 12 map through the calls the agent makes on every planning cycle:
    :func:`~semsearch.mapping.visibility_region`, :func:`~semsearch.mapping.line_of_sight`,
    :func:`~semsearch.mapping.detect_frontiers`, :func:`~semsearch.mapping.segment_rooms`,
    :func:`~semsearch.planning.planning_grid`, :meth:`~semsearch.planning.GridMDP.from_grid`
    and :func:`~semsearch.planning.solve` (LRTDP, cold and warm-started). Deterministic and
    side-effect free apart from numba's cache and ``sys.modules``.
    """
    from semsearch.mapping.frontiers import detect_frontiers
    from semsearch.mapping.grid import OccupancyGrid
    from semsearch.mapping.objects import ObjectMap
    from semsearch.mapping.raycast import line_of_sight
    from semsearch.mapping.rooms import segment_rooms, track_rooms
    from semsearch.mapping.visibility import visibility_region
    from semsearch.planning.mdp import GridMDP, coarsen_mask, coarsen_values, planning_grid
    from semsearch.planning.solvers import solve
    from semsearch.types import Detection

    # The reward images of a plan convolve with scipy.signal, which imports scipy.stats
    # (about 2 s of CPU): import them here, in the background, too.
    importlib.import_module("scipy.signal")

    data = np.full((12, 12), -1, dtype=np.int8)
    data[1:11, 1:9] = 0
    data[0, :] = data[:, 0] = data[11, :] = 1
    grid = OccupancyGrid(data=data, resolution=0.1, origin=(0.0, 0.0, 0.0))
    rooms = track_rooms(segment_rooms(grid), None).labels
    detect_frontiers(grid, rooms, 1)
    line_of_sight(grid, (0.35, 0.35), (0.75, 0.55), block_unknown=True)
    visibility_region(grid, np.array([0.55, 0.55]), 0.1, 0.5)
    objects = ObjectMap(["a", "b"])
    meas_cov = np.diag([1e-3, 1e-3])
    pose, pose_cov = np.array([0.35, 0.35, 0.0]), np.eye(3) * 1e-6
    for k in range(2):  # a new object, then an association (scipy.optimize)
        det = Detection(range=0.4, bearing=0.0, meas_cov=meas_cov, confidences=np.array([0.9, 0.1]))
        objects.update([det], pose, pose_cov, float(k))
    coarse, free = planning_grid(grid, 0.1, 2, rule="center")
    reward = np.zeros(grid.data.shape)
    reward[6:10, 5:8] = 1.0  # inside the free room, away from the start
    term_c = coarsen_mask(reward > 0.0, 2, rule="any") & free
    reward_c = coarsen_values(reward, 2, how="max")[: free.shape[0], : free.shape[1]]
    mdp = GridMDP.from_grid(free, reward_c, term_c, 0.1, grid=coarse)
    rng = np.random.default_rng(0)
    s0 = 0
    sol = solve(mdp, s0, gamma=0.9, method="lrtdp", max_trials=50, time_budget=None,
                value_init=None, rng=rng)
    sol.path(mdp.cells[s0], 10)
    again = GridMDP.from_grid(free, reward_c, term_c, 0.1, grid=coarse)  # the next cycle:
    solve(again, s0, gamma=0.9, method="lrtdp", max_trials=50, time_budget=None,  # warm start
          value_init=sol, rng=rng)


def _run() -> None:
    try:
        warm_up()
    except Exception as exc:  # never let the background thread break the program
        warnings.warn(f"semsearch: kernel warm-up failed ({exc!r}); kernels compile at first use",
                      RuntimeWarning, stacklevel=1)


def start_warm_up() -> threading.Thread | None:
    """Start :func:`warm_up` in a daemon thread (once per process); return it.

    Returns None when ``SEMSEARCH_WARMUP=0`` or a warm-up was already started.
    """
    global _thread
    if os.environ.get("SEMSEARCH_WARMUP", "1").strip() == "0":
        return None
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return None  # nothing to compile
    with _lock:
        if _thread is not None:
            return None
        _thread = threading.Thread(target=_run, name="semsearch-warm-up", daemon=True)
        if hasattr(os, "register_at_fork"):
            os.register_at_fork(before=_finish_before_fork)
        _thread.start()
        return _thread


#: [s] a fork waits at most this long for a running warm-up.
_FORK_WAIT = 600.0


def _finish_before_fork() -> None:
    """Let a running warm-up finish before ``os.fork``: a child forked while the thread
    holds numba's compiler lock or an import lock would inherit the lock with no thread to
    release it, and hang at its first compilation or import."""
    t = _thread
    if t is not None and t.is_alive() and t is not threading.current_thread():
        t.join(_FORK_WAIT)
