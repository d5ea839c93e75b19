"""Semantic prior knowledge: co-occurrence, Lidstone smoothing, per-room-type Bayesian networks.

Qian, Fu, Xiao, Section "Semantic Prior Knowledge" and METHOD.md section 5:

- :func:`cooccurrence_counts` and :func:`lidstone` (the paper's eq. "lidstone");
- one Chow-Liu Bayesian network per room type (:class:`RoomTypeNetwork`,
  :func:`learn_network`), smoothed with the same pseudo-count;
- :class:`SemanticPrior`: ``target_probability(target, evidence)`` (max over the networks
  that hold the target and some evidence), ``room_type_posterior(evidence)``,
  :func:`evidence_from_objects` (the lambda threshold), :meth:`SemanticPrior.default` (a
  knowledge base learned from ProcTHOR houses, shipped in ``data/``),
  :meth:`SemanticPrior.uniform` (the Method-S ablation, :class:`UniformPrior`);
- :data:`DEFAULT_ALIASES`: detector names (COCO, mpcat40, R2V) -> knowledge-base names;
  :data:`~semsearch.prior.aliases.NO_EVIDENCE_CLASSES`: names that carry no room-type
  evidence on purpose (walls, doors, stairs, catch-alls).

pgmpy is imported only when a pgmpy model is built (queries do not need it); matplotlib only by
:mod:`semsearch.prior.viz`.
"""

from __future__ import annotations

from semsearch.prior.aliases import DEFAULT_ALIASES, normalise_name
from semsearch.prior.cooccurrence import Room, cooccurrence_counts, lidstone
from semsearch.prior.network import (
    DEFAULT_ROOM_TYPES,
    RoomTypeNetwork,
    SemanticPrior,
    TargetPrior,
    UniformPrior,
    chow_liu_tree,
    evidence_from_objects,
    learn_network,
)

__all__ = [
    "DEFAULT_ALIASES",
    "DEFAULT_ROOM_TYPES",
    "Room",
    "RoomTypeNetwork",
    "SemanticPrior",
    "TargetPrior",
    "UniformPrior",
    "chow_liu_tree",
    "cooccurrence_counts",
    "evidence_from_objects",
    "learn_network",
    "lidstone",
    "normalise_name",
]
