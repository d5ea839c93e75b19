"""Semantic prior knowledge: co-occurrence, Lidstone smoothing, per-room-type Bayesian networks."""
