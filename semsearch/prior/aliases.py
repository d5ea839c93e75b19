"""Detector class names -> knowledge-base class names.

The default knowledge base uses ProcTHOR's object types (``"Television"``, ``"Toilet"``,
``"GarbageCan"``). Detectors use other vocabularies: COCO / YOLO (``"tv"``, ``"couch"``,
``"potted plant"``), mpcat40 of Matterport3D / Habitat (``"tv_monitor"``, ``"cushion"``).
A prior resolves a class name in this order:

1. the name itself, if it is a class of the knowledge base;
2. the alias table, looked up by the *normalised* name (case-folded, with everything but
   letters and digits removed, so ``"TV Monitor"``, ``"tv_monitor"`` and ``"tvmonitor"``
   are one key);
3. a knowledge-base class with the same normalised name (``"dining table"`` and
   ``"dining_table"`` find ``"DiningTable"``, ``"cell phone"`` finds ``"CellPhone"``).

Ambiguous names are left out on purpose (``"monitor"``: a TV or a computer screen;
``"lamp"``: ``FloorLamp`` or ``DeskLamp``; ``"table"``). Names that resolve to nothing are
unknown classes. Pass your own table to the prior's
constructors (``aliases=``); to extend the default one, pass
``{**DEFAULT_ALIASES, "my name": "Television"}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["DEFAULT_ALIASES", "normalise_name"]


def normalise_name(name: str) -> str:
    """The lookup key of a class name: case-folded letters and digits only.

    Examples
    --------
    >>> normalise_name("TV_Monitor"), normalise_name("dining table")
    ('tvmonitor', 'diningtable')
    """
    return "".join(ch for ch in name.casefold() if ch.isalnum())


_ALIASES = {
    # COCO / YOLO names that differ from ProcTHOR's (same-name classes such as "toilet",
    # "sink", "bed", "chair", "laptop", "book", "vase", "microwave", "toaster", "cup",
    # "bowl", "knife", "spoon", "fork", "apple", "bottle", "dining table", "teddy bear",
    # "baseball bat", "tennis racket", "cell phone" resolve by normalised name).
    "tv": "Television",
    "tvmonitor": "Television",
    "couch": "Sofa",
    "pottedplant": "HousePlant",
    "refrigerator": "Fridge",
    "remote": "RemoteControl",
    "clock": "AlarmClock",
    "winebottle": "WineBottle",
    # mpcat40 (Matterport3D / Habitat ObjectNav).
    "sofa": "Sofa",
    "cushion": "Pillow",
    "plant": "HousePlant",
    "picture": "Painting",
    "counter": "CounterTop",
    "chestofdrawers": "Dresser",
    "clothes": "Cloth",
    "shower": "ShowerHead",
    "towel": "Towel",
    "stool": "Stool",
    # Common detector / everyday names.
    "television": "Television",
    "trashcan": "GarbageCan",
    "trashbin": "GarbageCan",
    "wastebin": "GarbageCan",
    "bin": "GarbageCan",
    "garbagebin": "GarbageCan",
    "fridge": "Fridge",
    "nightstand": "SideTable",
    "endtable": "SideTable",
    "armchair": "ArmChair",
    "handtowel": "HandTowel",
    "toiletpaper": "ToiletPaper",
    "coffeemaker": "CoffeeMachine",
    "kettle": "Kettle",
    "washer": "WashingMachine",
    "dryer": "ClothesDryer",
    "phone": "CellPhone",
    "mobilephone": "CellPhone",
    "smartphone": "CellPhone",
    "tvstand": "TVStand",
}

#: The default alias table: normalised detector name -> knowledge-base class name.
#: Read-only; copy it into a dict to extend it.
DEFAULT_ALIASES: Mapping[str, str] = MappingProxyType(_ALIASES)
