"""Build the default knowledge base of semsearch from the ProcTHOR data.

Usage (from the repository root)::

    python scripts/build_default_prior.py [--data-dir ../shared/data/procthor]
                                          [--out semsearch/prior/data/procthor_prior.json]

Reads the ProcTHOR houses (``houses/*.json``), ``asset-database.json`` and
``placement-annotations.json`` (Apache-2.0, Allen Institute for AI), and writes the learned
networks (structure and Lidstone counts) as JSON, plus a copy of the data's LICENSE next to
it. The output is deterministic: rerunning on the same data gives the same bytes.

How the data enter:

1. Rooms: every room of every house, with the object types present in it (nested children
   included; an object's room is the room whose floor polygon holds it).
2. Placement annotations (0 = not placed, 1 = may be placed, 2 = typically placed), only
   where the houses lack a class: a class that occurs in no house at all (towels, shower
   curtains, light switches...) is added to every room of a type annotated a >= 1 with
   presence probability q(a), the mean frequency, over the houses' room types, of the
   classes the houses do hold that carry the same annotation (q(1) ~ 0.27, q(2) ~ 0.44).
   These soft presences enter the counts as expected counts, independent of the room's
   other classes. Classes the houses hold keep their observed counts; annotations of 0 add
   nothing.
3. One Chow-Liu network per room type, alpha = 0.5, classes present in >= 1 room (expected)
   of the type; room-type prior uniform.
4. The vocabulary of the field's detectors beyond ProcTHOR's object types (COCO's indoor
   classes, mpcat40, R2V's fixtures), as *independent* classes: presence variables outside
   the trees, independent of the other classes given the room type, with
   P_k(c) = (count_k + alpha) / (n_k + 2 alpha) from an expected count of the n_k rooms of
   type k. They extend the vocabulary without changing any answer that does not name them
   (the trees are learned from the same rooms as before). The counts come from:
   - OPENINGS, the houses' doors and windows: Entrance (the room the house's exterior door
     opens into) and Window (rooms with a window);
   - GROUPS, mpcat40 categories over ProcTHOR types: the rooms holding any member, imputed
     members with their soft presence, 1 - prod(1 - p);
   - LIKE, types ProcTHOR has no asset of (neither the houses, the asset database nor the
     placement annotations know a bathtub): the placement-annotation row of the ProcTHOR
     type named, calibrated as in step 2 (count n_k q(a)).
   Names that carry no room-type evidence (walls, doors, stairs, mpcat40's catch-alls) are
   semsearch.prior.aliases.NO_EVIDENCE_CLASSES, not classes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from semsearch._io import atomic_write
from semsearch.prior import SemanticPrior
from semsearch.prior.procthor import (
    ENTRANCE,
    WINDOW,
    annotation_counts,
    annotation_frequencies,
    group_counts,
    house_openings,
    impute_annotated_classes,
    read_asset_types,
    read_houses,
    read_placement_annotations,
)

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "procthor"
DEFAULT_OUT = ROOT / "semsearch" / "prior" / "data" / "procthor_prior.json"
ALPHA = 0.5
MIN_COUNT = 1.0

#: Classes learned from the houses' doors and windows (semsearch.prior.procthor.house_openings).
OPENINGS = (ENTRANCE, WINDOW)

#: mpcat40 categories -> the ProcTHOR types they cover (a room holds the category if it
#: holds any of them).
GROUPS = {
    "Appliance": (
        "ClothesDryer", "CoffeeMachine", "Fridge", "Kettle", "Microwave", "Toaster",
        "VacuumCleaner", "WashingMachine",
    ),
    # ProcTHOR builds its kitchen cabinets into the counter tops.
    "Cabinet": ("CounterTop", "Dresser", "TVStand"),
    "Curtain": ("Blinds", "ShowerCurtain"),
    "GymEquipment": ("Dumbbell",),
    "Seating": ("ArmChair", "Chair", "Footstool", "Ottoman", "Sofa", "Stool"),
    "Table": ("CoffeeTable", "Desk", "DiningTable", "SideTable"),
}

#: Classes ProcTHOR has no asset of -> the ProcTHOR type whose placement-annotation row
#: they take (the type placed where the class stands).
LIKE = {
    "Bathtub": "ShowerCurtain",  # the curtain hangs at the bath: bathrooms only
    "Fireplace": "FloorLamp",  # living-room furniture
    "HairDrier": "Cloth",  # bathrooms, and bedrooms
    "Keyboard": "Desktop",  # parts of a desktop computer
    "Mouse": "Desktop",
    "Oven": "Microwave",  # kitchen appliance
    "Scissors": "Pen",  # desk and kitchen-drawer item
    "Toothbrush": "SoapBar",  # bathroom toiletry
    "WineGlass": "WineBottle",
}


def build(data_dir: Path, alpha: float = ALPHA, min_count: float = MIN_COUNT) -> SemanticPrior:
    """The default prior learned from the ProcTHOR data in ``data_dir``."""
    asset_types = read_asset_types(data_dir / "asset-database.json")
    houses = read_houses(data_dir / "houses", asset_types)
    annotations = read_placement_annotations(data_dir / "placement-annotations.json")
    rooms = [room for name in sorted(houses) for room in houses[name]]
    freq = annotation_frequencies(rooms, annotations)
    soft, imputed = impute_annotated_classes(rooms, annotations, freq)
    trees = SemanticPrior.from_rooms(soft, alpha=alpha, min_count=min_count)
    openings = [
        room for name in sorted(houses) for room in house_openings(data_dir / "houses" / f"{name}.json")
    ]
    if [rt for rt, _ in openings] != [rt for rt, _ in rooms]:
        raise ValueError("house_openings and house_rooms disagree on the houses' rooms")
    independent = {
        **group_counts(openings, {c: (c,) for c in OPENINGS}),
        **group_counts(soft, GROUPS),
        **annotation_counts(rooms, annotations, freq, LIKE),
    }
    sources = {ENTRANCE: "houses' exterior doors", WINDOW: "houses' windows"}
    sources.update({c: "any of " + ", ".join(m) + " (houses)" for c, m in GROUPS.items()})
    sources.update({c: f"placement annotations of {ref}" for c, ref in LIKE.items()})
    prior = SemanticPrior(
        list(trees),
        room_prior=trees.room_prior,
        metadata=trees.metadata,
        independent={c: independent[c] for c in sorted(independent)},
    )
    counts: dict[str, int] = {}
    for room_type, _ in rooms:
        counts[room_type] = counts.get(room_type, 0) + 1
    prior.metadata.update(
        {
            "source": "ProcTHOR houses and placement annotations (Apache-2.0, Allen Institute "
            "for AI); see LICENSE-procthor and NOTICE next to this file",
            "built_by": "scripts/build_default_prior.py",
            "houses": sorted(houses),
            "rooms_per_type": dict(sorted(counts.items())),
            "alpha": alpha,
            "min_count": min_count,
            "structure": "Chow-Liu tree per room type over binary presence variables",
            "annotation_frequencies": {str(k): round(v, 9) for k, v in freq.items()},
            "imputed_classes": imputed,
            "independent_sources": dict(sorted(sources.items())),
        }
    )
    return prior


def _copy_atomic(src: Path, dst: Path) -> None:
    with atomic_write(dst, "wb") as fh:
        fh.write(src.read_bytes())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--alpha", type=float, default=ALPHA)
    args = parser.parse_args(argv)
    if not args.data_dir.is_dir():
        print(f"error: --data-dir {args.data_dir} is not a directory", file=sys.stderr)
        return 2
    prior = build(args.data_dir, alpha=args.alpha)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    prior.to_json(args.out)
    _copy_atomic(args.data_dir / "LICENSE", args.out.parent / "LICENSE-procthor")
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes): {prior!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
