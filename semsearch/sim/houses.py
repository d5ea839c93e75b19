"""The ProcTHOR houses shipped with the package (``procthor:NAME`` world sources).

The 24 houses of ``semsearch/sim/data/procthor/`` (gzip-compressed house JSON,
Apache-2.0: licence and notice in ``semsearch/sim/data/``) are read with
:mod:`importlib.resources`, so they work from an installed wheel with no checkout and no
data download. Two generator families: ``zg_*`` (zhiyuan-gao/procthor) and ``mq_*``
(michael-quinlan/procthor). They are the shared data set's houses, byte for byte after
parsing.

Examples
--------
>>> "zg_houses20_2" in packaged_houses()
True
>>> world = load_packaged_house("zg_houses20_2")
>>> world.name, len(set(world.room_types.values())) > 1
('zg_houses20_2', True)
"""

from __future__ import annotations

import functools
import gzip
import json
from dataclasses import replace
from importlib import resources
from typing import Any

from semsearch._validation import _short

__all__ = ["PROCTHOR_PREFIX", "load_packaged_house", "packaged_house_doc", "packaged_houses"]

#: World sources naming a packaged house start with this: ``"procthor:zg_houses20_2"``.
PROCTHOR_PREFIX = "procthor:"

_SUFFIX = ".json.gz"


def _folder() -> Any:
    return resources.files("semsearch.sim").joinpath("data").joinpath("procthor")


@functools.lru_cache(maxsize=1)
def packaged_houses() -> tuple[str, ...]:
    """The names of the packaged houses, sorted (natural order: ``zg_houses20_2`` before
    ``zg_houses20_10``)."""
    names = [p.name[: -len(_SUFFIX)] for p in _folder().iterdir() if p.name.endswith(_SUFFIX)]

    def key(name: str) -> tuple[str, int]:
        stem, _, tail = name.rpartition("_")
        return (stem, int(tail)) if tail.isdigit() else (name, -1)

    return tuple(sorted(names, key=key))


def packaged_house_doc(name: str) -> dict[str, Any]:
    """The parsed house JSON of packaged house ``name`` (a fresh dict each call).

    Raises
    ------
    TypeError
        If ``name`` is not a str.
    ValueError
        If no packaged house has that name (the message lists them).
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, got {_short(name)}")
    if name not in packaged_houses():
        raise ValueError(
            f"name must be a packaged ProcTHOR house, got {name!r}; packaged: {', '.join(packaged_houses())}"
        )
    blob = _folder().joinpath(name + _SUFFIX).read_bytes()
    doc: dict[str, Any] = json.loads(gzip.decompress(blob).decode("utf-8"))
    return doc


def load_packaged_house(name: str, resolution: float = 0.05, **kwargs: Any) -> Any:
    """The :class:`~semsearch.sim.World` of packaged house ``name``, named ``name``
    (``resolution`` [m] and ``kwargs`` as :func:`~semsearch.sim.load_procthor`)."""
    from semsearch.sim.procthor import load_procthor

    world = load_procthor(packaged_house_doc(name), resolution, **kwargs)
    return replace(world, name=name)
