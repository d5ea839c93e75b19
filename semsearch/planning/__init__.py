"""Planning: grid MDP, RTDP / LRTDP / value iteration, rewards and goal forming."""
