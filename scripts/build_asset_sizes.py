"""Build the simulator's reduced ProcTHOR asset table (``semsearch/sim/data/procthor_assets.json``).

Usage (from the repository root)::

    python scripts/build_asset_sizes.py [--data-dir ../shared/data/procthor]
                                        [--out semsearch/sim/data/procthor_assets.json]

Reads ``asset-database.json``, ``placement-annotations.json``, ``receptacles.json`` and the
houses of ``houses/*.json`` (Apache-2.0, Allen Institute for AI) and writes one small JSON
file, plus a copy of the data's LICENSE next to it. The output is deterministic.

What the file holds (everything the package needs at run time, nothing more):

- ``assets``: ``assetId -> [objectType, size_x, size_y, size_z]``, the bounding box [m] in
  the asset's own frame (y up), rounded to 1 mm. ``semsearch.sim.procthor`` gives objects
  their type and footprint from it.
- ``types``: per object type, the median bounding box of its assets [m], the placement
  annotation per room type (0 not placed, 1 may be, 2 typically; ``inKitchens`` ... as
  ``Kitchen`` ...), ``onFloor``, ``onWall`` and ``multiplePerRoom``, and how many times the
  shared houses hold the type per room type (``observed``) and on which object types it
  stands there (``on``), and how many of the top-level ones hang more than 0.3 m above the
  floor (``hung``: wall-mounted televisions, paintings). ``semsearch.sim.generate`` places
  objects by it.
- ``receptacles``: ``receptacle type -> {object type: p}``, ProcTHOR's frequencies of small
  objects standing on each receptacle type, rounded to 1e-4.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

from semsearch._io import atomic_write
from semsearch.prior.procthor import ANNOTATION_KEYS, _inside  # the prior's reader's own

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "procthor"
DEFAULT_OUT = ROOT / "semsearch" / "sim" / "data" / "procthor_assets.json"
ROOM_KEYS = ANNOTATION_KEYS


def _r(v: float, step: float = 1e-3) -> float:
    return round(round(float(v) / step) * step, 6)


def build(data_dir: Path) -> dict:
    db = json.loads((data_dir / "asset-database.json").read_text(encoding="utf-8"))
    ann = json.loads((data_dir / "placement-annotations.json").read_text(encoding="utf-8"))
    rec = json.loads((data_dir / "receptacles.json").read_text(encoding="utf-8"))
    assets: dict[str, list] = {}
    sizes: dict[str, list[list[float]]] = {}
    for group, items in sorted(db.items()):
        for a in items:
            t = a.get("objectType", group)
            bb = a["boundingBox"]
            assets[a["assetId"]] = [t, _r(bb["x"]), _r(bb["y"]), _r(bb["z"])]
            sizes.setdefault(t, []).append([bb["x"], bb["y"], bb["z"]])
    observed: dict[str, dict[str, int]] = {}
    on: dict[str, dict[str, int]] = {}
    hung: dict[str, int] = {}
    for path in sorted((data_dir / "houses").glob("*.json")):
        house = json.loads(path.read_text(encoding="utf-8"))
        rooms = house.get("rooms") or []
        for obj in house.get("objects") or []:
            pos = obj["position"]
            room = next(
                (r["roomType"] for r in rooms if _inside(pos["x"], pos["z"], r["floorPolygon"])), None
            )
            if room is None:
                continue
            stack: list[tuple[dict, str | None]] = [(obj, None)]
            while stack:
                o, parent = stack.pop()
                found = assets.get(o.get("assetId", ""))
                t = found[0] if found is not None else None
                if found is not None and t is not None:
                    per = observed.setdefault(t, {})
                    per[room] = per.get(room, 0) + 1
                    if parent is not None:
                        below = on.setdefault(t, {})
                        below[parent] = below.get(parent, 0) + 1
                    elif o["position"]["y"] - 0.5 * found[2] > 0.3:
                        hung[t] = hung.get(t, 0) + 1
                stack.extend((c, t) for c in o.get("children") or [])
    types: dict[str, dict] = {}
    for t in sorted(set(sizes) | set(ann["inKitchens"])):
        if ann.get("isStructure", {}).get(t):
            continue
        s = sizes.get(t)
        size = [_r(statistics.median(v[i] for v in s)) for i in range(3)] if s else None
        row: dict = {"size": size}
        row["rooms"] = {room: int(ann[key].get(t) or 0) for room, key in sorted(ROOM_KEYS.items())}
        for key in ("onFloor", "onWall", "multiplePerRoom"):
            row[key] = bool(ann.get(key, {}).get(t) or False)
        row["observed"] = dict(sorted(observed.get(t, {}).items()))
        row["on"] = dict(sorted(on.get(t, {}).items()))
        row["hung"] = int(hung.get(t, 0))
        types[t] = row
    receptacles = {
        r: {c: _r(v["p"], 1e-4) for c, v in sorted(children.items()) if math.isfinite(v["p"])}
        for r, children in sorted(rec.items())
    }
    return {
        "format": "semsearch.procthor_assets",
        "version": 1,
        "source": "ProcTHOR asset-database.json, placement-annotations.json, receptacles.json "
        "(procthor 0.0.1.dev2, procthor/databases/) and 24 ProcTHOR houses; Apache-2.0, "
        "Allen Institute for AI; see LICENSE-procthor and NOTICE next to this file",
        "built_by": "scripts/build_asset_sizes.py",
        "assets": dict(sorted(assets.items())),
        "types": types,
        "receptacles": receptacles,
    }


def _write_atomic(data: bytes, dst: Path) -> None:
    with atomic_write(dst, "wb") as fh:
        fh.write(data)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    if not args.data_dir.is_dir():
        print(f"error: --data-dir {args.data_dir} is not a directory", file=sys.stderr)
        return 2
    table = build(args.data_dir)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(table, sort_keys=False, separators=(",", ":"), allow_nan=False)
    _write_atomic(text.encode("utf-8") + b"\n", args.out)
    lic = args.out.parent / "LICENSE-procthor"
    _write_atomic((args.data_dir / "LICENSE").read_bytes(), lic)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes, {len(table['assets'])} assets)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
