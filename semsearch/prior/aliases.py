"""Detector class names -> knowledge-base class names, and the names that carry no evidence.

The default knowledge base uses ProcTHOR's object types (``"Television"``, ``"Toilet"``,
``"GarbageCan"``) plus a few classes ProcTHOR's houses lack, learned outside the networks
(``"Bathtub"``, ``"Entrance"``, ``"Window"``, ``"Table"``: see ``independent_classes`` of
:class:`~semsearch.prior.SemanticPrior` and ``scripts/build_default_prior.py``). Detectors
use other vocabularies: COCO / YOLO (``"tv"``, ``"couch"``, ``"potted plant"``), mpcat40 of
Matterport3D / Habitat (``"tv_monitor"``, ``"cushion"``, ``"chest_of_drawers"``) and R2V's
floor-plan fixtures (``"washing_basin"``, ``"cooking_counter"``). A prior resolves a class
name in this order:

1. the name itself, if it is a class of the knowledge base;
2. the alias table, looked up by the *normalised* name (case-folded, with everything but
   letters and digits removed, so ``"TV Monitor"``, ``"tv_monitor"`` and ``"tvmonitor"``
   are one key);
3. a knowledge-base class with the same normalised name (``"dining table"`` and
   ``"dining_table"`` find ``"DiningTable"``, ``"cell phone"`` finds ``"CellPhone"``).

An alias says that two names are the same kind of object (``"couch"`` is a ``Sofa``): the
planner treats a map object of either name as the target. Categories that span several
ProcTHOR types (mpcat40's ``"table"``, ``"seating"``, ``"appliances"``) are classes of their
own, not aliases, so that searching a ``DiningTable`` never stops at a ``SideTable``. Names
that stay ambiguous (``"monitor"``: a TV or a computer screen; ``"lamp"``: ``FloorLamp`` or
``DeskLamp``) are left out on purpose.

A name that resolves to nothing is either *no evidence* (:data:`NO_EVIDENCE_CLASSES`:
structure such as walls, doors and stairs, catch-alls such as mpcat40's ``"misc"``, R2V's
undocumented ``"special_1"`` symbols; the room-type networks have nothing to say about them,
so as evidence they are ignored silently, as a class equally likely in every room type
would be, and as a target they are refused with the reason) or unknown (ignored with a
warning as evidence, refused as a target). Pass your own tables to the prior's constructors
(``aliases=``, ``no_evidence=``); to extend the default ones, pass
``{**DEFAULT_ALIASES, "my name": "Television"}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

__all__ = ["DEFAULT_ALIASES", "NO_EVIDENCE_CLASSES", "normalise_name"]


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
    # COCO-80 indoor classes the lines above do not cover ("oven", "mouse", "keyboard",
    # "scissors", "toothbrush" resolve by normalised name to classes learned outside the
    # networks).
    "sportsball": "BasketBall",
    "hairdrier": "HairDrier",
    "hairdryer": "HairDrier",
    "wineglass": "WineGlass",
    # mpcat40 categories ("table", "cabinet", "curtain", "seating", "window", "bathtub",
    # "fireplace", "gym_equipment" resolve by normalised name).
    "shelving": "ShelvingUnit",
    "appliances": "Appliance",
    "curtains": "Curtain",
    # R2V floor-plan fixtures (r2v_floorplans.jsonl; "toilet", "bathtub" and "entrance"
    # resolve by normalised name). semsearch.sim.r2v maps the first two the same way.
    "washingbasin": "Sink",
    "washbasin": "Sink",
    "cookingcounter": "CounterTop",
    "bath": "Bathtub",
    "frontdoor": "Entrance",
}

#: The default alias table: normalised detector name -> knowledge-base class name.
#: Read-only; copy it into a dict to extend it.
DEFAULT_ALIASES: Mapping[str, str] = MappingProxyType(_ALIASES)


_NO_EVIDENCE = {
    # Structure: every room type has it (or, for stairs, ProcTHOR's one-floor houses have
    # none), so it says nothing about the room type.
    "void": "structure",
    "unlabeled": "structure",
    "wall": "structure",
    "floor": "structure",
    "ceiling": "structure",
    "door": "structure (every room has one; a house's front door is the class Entrance)",
    "doorway": "structure (every room has one; a house's front door is the class Entrance)",
    "doorframe": "structure (every room has one; a house's front door is the class Entrance)",
    "stairs": "structure (ProcTHOR's houses have one floor)",
    "column": "structure",
    "beam": "structure",
    "railing": "structure",
    # mpcat40 catch-alls and objects ProcTHOR has no data on.
    "furniture": "catch-all category (mpcat40)",
    "objects": "catch-all category (mpcat40)",
    "misc": "catch-all category (mpcat40)",
    "boardpanel": "no ProcTHOR counterpart (mpcat40 board_panel: boards and panels on walls)",
    "lighting": "lights hang in every room type (mpcat40 lighting)",
    "mirror": "no ProcTHOR counterpart; mirrors hang in bathrooms, bedrooms and halls alike",
    # R2V's "special" symbols: their meaning is not documented by the annotation.
    "special1": "undocumented R2V floor-plan symbol",
    "special2": "undocumented R2V floor-plan symbol",
    "special3": "undocumented R2V floor-plan symbol",
    "special4": "undocumented R2V floor-plan symbol",
    # People move between rooms: a person says nothing about the room type.
    "person": "people move between rooms",
}

#: Names that resolve to no class on purpose: normalised name -> why it carries no
#: room-type evidence. As evidence they are ignored without a warning (a class equally likely
#: in every room type changes no posterior); as a target they raise ``ValueError`` with the
#: reason. Only consulted for names that resolve to no class of the prior. Read-only.
NO_EVIDENCE_CLASSES: Mapping[str, str] = MappingProxyType(_NO_EVIDENCE)
