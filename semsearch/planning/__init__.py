"""Planning: goal forming, rewards, the grid MDP of the robot and its solvers.

See :mod:`semsearch.planning.goals` for the mission status and goal forming (METHOD.md
section 6), :mod:`semsearch.planning.rewards` for the reward images,
:mod:`semsearch.planning.mdp` for the model and :mod:`semsearch.planning.solvers` for
RTDP / LRTDP / value iteration and the admissible heuristic (METHOD.md section 7).
"""

from __future__ import annotations

from semsearch.planning.goals import (
    DEFAULT_VISIBILITY_RANGE,
    UNIFORM_ROOM_PROBABILITY,
    Goal,
    MissionStatus,
    object_target_probabilities,
    room_target_probabilities,
    select_goal,
)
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
from semsearch.planning.rewards import (
    DEFAULT_N_SIGMA,
    expected_reward,
    frontier_reward,
    frontier_weights,
    gaussian_reward,
    position_kernel,
    uniform_frontier_reward,
    visibility_reward,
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
    "DEFAULT_N_SIGMA",
    "DEFAULT_VISIBILITY_RANGE",
    "METHODS",
    "UNIFORM_ROOM_PROBABILITY",
    "Goal",
    "GridMDP",
    "MissionStatus",
    "Solution",
    "admissible_heuristic",
    "choose_method",
    "coarsen_mask",
    "coarsen_values",
    "expected_reward",
    "frontier_reward",
    "frontier_weights",
    "gaussian_reward",
    "inflate",
    "object_target_probabilities",
    "planning_grid",
    "position_kernel",
    "room_target_probabilities",
    "select_goal",
    "solve",
    "uniform_frontier_reward",
    "visibility_reward",
]
