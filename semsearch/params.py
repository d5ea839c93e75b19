"""Mission parameters, with the paper's defaults (its Table "Parameters")."""

from __future__ import annotations

from dataclasses import dataclass

from semsearch._validation import check_positive, check_probability

__all__ = ["SearchParams"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchParams:
    """Thresholds and constants of the search.

    Parameters
    ----------
    epsilon : float
        Mission complete when the best object's target probability exceeds ``1 - epsilon``.
    tau : float
        Explore while the best object's target probability is at most ``tau``.
    lambda_ : float
        An object is evidence of its class in its room when that class's probability
        exceeds ``lambda_``.
    gamma : float
        Discount factor of the MDP, in (0, 1).
    delta : int
        Frontier edges with fewer cells than this are dropped [cells].
    slip : float
        Probability that a move slips to one of its two 45-degree neighbours (split evenly).
    use_semantic_prior : bool
        False gives the paper's Method-S ablation (uniform prior).
    use_uncertainty_reduction : bool
        False gives the paper's Method-UR ablation (no visibility-region goals).

    Notes
    -----
    Defaults from Qian, Fu, Xiao, Table "Parameters": epsilon = 0.01, tau = 0.5,
    lambda = 0.5, gamma = 0.9, delta = 15 cells; slip 0.2 from the authors' code
    (0.8 / 0.1 / 0.1).

    Examples
    --------
    >>> SearchParams().tau
    0.5
    >>> SearchParams(gamma=1.5)
    Traceback (most recent call last):
    ...
    ValueError: gamma must lie in (0, 1), got 1.5
    """

    epsilon: float = 0.01
    tau: float = 0.5
    lambda_: float = 0.5
    gamma: float = 0.9
    delta: int = 15
    slip: float = 0.2
    use_semantic_prior: bool = True
    use_uncertainty_reduction: bool = True

    def __post_init__(self) -> None:
        check_probability("epsilon", self.epsilon, open_low=True, open_high=True)
        check_probability("tau", self.tau)
        check_probability("lambda_", self.lambda_)
        check_probability("gamma", self.gamma, open_low=True, open_high=True)
        check_probability("slip", self.slip)
        if isinstance(self.delta, bool) or not isinstance(self.delta, int) or self.delta < 1:
            raise ValueError(f"delta must be an int >= 1 [cells], got {self.delta!r}")
        if self.tau > 1.0 - self.epsilon:
            raise ValueError(
                f"tau must be <= 1 - epsilon, got tau={self.tau!r}, epsilon={self.epsilon!r}"
            )
        check_positive("gamma", self.gamma)
