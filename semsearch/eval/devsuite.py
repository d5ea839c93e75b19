"""The worlds of the ``dev`` benchmark suite that are built, not read: the ipa buildings.

The ipa room-segmentation maps (``../shared/data/ipa_room_maps``, Bormann et al., ICRA 2016)
may not be redistributed, so their worlds are built when the suite is built, from the shared
files, into a cache folder outside the repository (``$SEMSEARCH_CACHE``, else
``$XDG_CACHE_HOME/semsearch``, else ``~/.cache/semsearch``), as scenario files
(``docs/scenario.md``) under ``ipa/<digest>/ipa_<NAME>.json``. The digest covers the input
images, the shipped knowledge base and :data:`IPA_BUILD_VERSION`, so a changed input
builds anew and a cached world is never stale.

A world: the ``_furnitures`` map (furniture in the occupancy) and the ground-truth rooms of
:func:`semsearch.sim.ipa.room_map_world`, rooms typed by
:func:`semsearch.sim.ipa.office_room_types`, and objects drawn per room by
:func:`kb_furnisher` from the shipped knowledge base, with a toilet and a fridge ensured
(in the first restroom and the first kitchenette). The generator is seeded with
``crc32(name)``: the same inputs give the same world.
"""

from __future__ import annotations

import hashlib
import os
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "IPA_BUILDINGS",
    "IPA_BUILD_VERSION",
    "IPA_TARGETS",
    "cache_folder",
    "ipa_scenarios",
    "kb_furnisher",
]

#: The ten shared ipa buildings.
IPA_BUILDINGS = (
    "Freiburg52_scan", "NLB", "lab_a_scan", "lab_c_scan", "lab_f_scan", "lab_intel",
    "office_a", "office_c", "office_e", "office_g",
)
#: Targets searched for in them: a toilet (restrooms) and a fridge (kitchenettes).
IPA_TARGETS = ("Toilet", "Fridge")
#: Bump when the way the worlds are built changes (part of the cache digest).
IPA_BUILD_VERSION = "1"
#: Classes placed: those a room type's network holds in at least this share of its rooms
#: (the typical furnishing, not the long tail of single sightings).
KB_MIN_MARGINAL = 0.25


def kb_furnisher(
    prior: Any = None, min_marginal: float = KB_MIN_MARGINAL
) -> Callable[[str, np.random.Generator], list[str]]:
    """``furnish(room_type, rng) -> classes`` drawn from the knowledge base's network of that
    room type by ancestral sampling (parents first, each class present with its CPD's
    probability given its parent's draw), keeping the classes of marginal presence
    >= ``min_marginal``; room types the knowledge base lacks get nothing.
    ``prior``: a :class:`~semsearch.prior.SemanticPrior`, default the shipped one."""
    if prior is None:
        from semsearch.prior import SemanticPrior

        prior = SemanticPrior.default()
    known = set(prior.room_types)

    def furnish(room_type: str, rng: np.random.Generator) -> list[str]:
        if room_type not in known:
            return []
        net = prior.room_network(room_type)
        marg = net.marginals()
        state: dict[str, int] = {}
        out: list[str] = []
        for cls, parent in zip(net.classes, net.parents):
            cpd = net.cpd(cls)
            p = float(cpd[1]) if parent is None else float(cpd[1, state[parent]])
            state[cls] = int(rng.random() < p)
            if state[cls] and marg[cls] >= min_marginal:
                out.append(cls)
        return out

    return furnish


def cache_folder() -> Path:
    """The cache root (module docstring); created on use, never inside the package."""
    env = os.environ.get("SEMSEARCH_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "semsearch"


def _digest(files: Sequence[Path]) -> str:
    from semsearch.prior import network

    h = hashlib.sha256(IPA_BUILD_VERSION.encode())
    kb = Path(network.__file__).parent / "data" / "procthor_prior.json"
    for p in [*files, kb]:
        h.update(p.name.encode() + b"\0" + hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()[:12]


def ipa_scenarios(
    folder: str | os.PathLike[str], cache: str | os.PathLike[str] | None = None,
    names: Sequence[str] = IPA_BUILDINGS,
) -> list[Path]:
    """Scenario files of the ipa buildings of ``folder`` (built into the cache when missing).

    Buildings whose images are missing are left out. Returns the paths in ``names`` order.
    """
    from semsearch.sim import save_scenario
    from semsearch.sim.ipa import room_map_world

    root = Path(folder)
    if not root.is_dir():
        raise ValueError(f"folder {str(folder)!r} is not a directory")
    base = Path(cache) if cache is not None else cache_folder()
    furnish = None
    out: list[Path] = []
    for name in names:
        occ = root / f"{name}_furnitures.png"
        if not occ.is_file():
            occ = root / f"{name}.png"
        gt = root / f"{name}_gt_segmentation.png"
        if not (occ.is_file() and gt.is_file()):
            continue
        target = base / "ipa" / _digest([occ, gt]) / f"ipa_{name}.json"
        if not target.is_file():
            if furnish is None:
                furnish = kb_furnisher()
            world = room_map_world(
                occ, gt, furnish=furnish, ensure={"Toilet": "Bathroom", "Fridge": "Kitchen"},
                rng=np.random.default_rng(zlib.crc32(name.encode("utf-8"))), name=f"ipa_{name}",
            )
            target.parent.mkdir(parents=True, exist_ok=True)
            save_scenario(world, target)
        out.append(target)
    return out
