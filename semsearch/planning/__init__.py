"""Planning: the grid MDP of the robot and its solvers (RTDP / LRTDP / value iteration).

See :mod:`semsearch.planning.mdp` for the model and :mod:`semsearch.planning.solvers` for
the solvers and the admissible heuristic (METHOD.md section 7).
"""

from __future__ import annotations

from semsearch.planning.mdp import (
    ACTION_NAMES,
    ACTIONS,
    BYTES_PER_STATE,
    GridMDP,
    coarsen_mask,
    coarsen_values,
    inflate,
    planning_grid,
)
from semsearch.planning.solvers import (
    METHODS,
    Solution,
    admissible_heuristic,
    choose_method,
    solve,
)

__all__ = [
    "ACTIONS",
    "ACTION_NAMES",
    "BYTES_PER_STATE",
    "METHODS",
    "GridMDP",
    "Solution",
    "admissible_heuristic",
    "choose_method",
    "coarsen_mask",
    "coarsen_values",
    "inflate",
    "planning_grid",
    "solve",
]
