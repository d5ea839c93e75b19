"""semsearch: autonomous search of semantic objects in unknown environments.

An implementation of Qian, Fu, Xiao, *Autonomous Search of Semantic Objects in Unknown
Environments*: object-level semantic SLAM, room segmentation, a semantic prior from
co-occurrence statistics, goal forming and RTDP planning on a grid MDP.

``import semsearch`` is cheap: subpackages load on first attribute access, and pgmpy and
matplotlib load only when a prior is built or a plot is drawn.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

__all__ = [
    "Command",
    "Declaration",
    "Detection",
    "Observation",
    "SearchParams",
    "__version__",
    "mapping",
    "planning",
    "prior",
    "sim",
]

_SUBMODULES = {"mapping", "planning", "prior", "sim"}
_ATTRS = {
    "Command": "semsearch.types",
    "Declaration": "semsearch.types",
    "Detection": "semsearch.types",
    "Observation": "semsearch.types",
    "SearchParams": "semsearch.params",
}


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"semsearch.{name}")
    if name in _ATTRS:
        return getattr(importlib.import_module(_ATTRS[name]), name)
    raise AttributeError(f"module 'semsearch' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
