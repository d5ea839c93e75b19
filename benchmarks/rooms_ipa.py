"""Room segmentation on the ipa_room_segmentation ground-truth maps.

Prints, for each method of :func:`semsearch.mapping.rooms.segment_rooms`, a per-map table
(map, ground-truth rooms, segments, recall, precision, runtime) and the averages over the
maps. Same parameters (the defaults) for every map.

Run from the project root::

    /work/venv/bin/python benchmarks/rooms_ipa.py [--data ../shared/data/ipa_room_maps]
                                                  [--method morphological]

Data (Bormann et al., ICRA 2016; ``../shared/data/README.md``): ``NAME.png`` is read as
map_server does in trinary mode on the colour channels' mean (the luminance; the alpha
channel is left out), 0.05 m/pixel. The ground truth ``NAME_gt_segmentation.png`` is read
by :func:`semsearch.mapping.rooms.gt_labels_from_image`: thresholded the same way, its free
(white) pixels labelled as 4-connected regions, regions below :data:`MIN_GT_ROOM_AREA`
(specks between double wall lines, anti-aliased line ends) dropped. Scores: :func:`semsearch.mapping.rooms.room_segmentation_scores` on the cells that
are free in the map and inside a ground-truth room.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from semsearch.mapping.io import load_image_map
from semsearch.mapping.rooms import (
    ROOM_METHODS,
    gt_labels_from_image,
    room_segmentation_scores,
    segment_rooms,
)

MAP_NAMES = (
    "Freiburg52_scan",
    "NLB",
    "lab_a_scan",
    "lab_c_scan",
    "lab_f_scan",
    "lab_intel",
    "office_a",
    "office_c",
    "office_e",
    "office_g",
)
RESOLUTION = 0.05  # [m/pixel]
MIN_GT_ROOM_AREA = 1.0  # [m²]
DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ipa_room_maps"


def load_ipa_map(folder: Path, name: str) -> tuple[NDArray[np.int8], NDArray[np.int32]]:
    """The map ((H, W) int8, bottom row first) and its ground-truth room labels."""
    grid = load_image_map(folder / f"{name}.png", RESOLUTION, use_alpha=False)
    gt = gt_labels_from_image(
        folder / f"{name}_gt_segmentation.png", RESOLUTION, min_room_area=MIN_GT_ROOM_AREA
    )
    return np.array(grid.data), gt


def run(folder: Path, methods: list[str]) -> dict[str, tuple[float, float]]:
    """Print the tables; return ``{method: (mean recall, mean precision)}``."""
    maps = {name: load_ipa_map(folder, name) for name in MAP_NAMES}
    averages = {}
    for method in methods:
        print(f"\nmethod={method!r} (defaults: core area {ROOM_METHODS[method]} m²)")
        print(f"{'map':<18}{'GT rooms':>9}{'segments':>9}{'recall':>8}{'precision':>10}{'time':>8}")
        rec, prec, times = [], [], []
        for name, (grid, gt) in maps.items():
            t0 = time.perf_counter()
            labels = segment_rooms(grid, resolution=RESOLUTION, method=method)
            dt = time.perf_counter() - t0
            r, p = room_segmentation_scores(labels, gt, free=grid == 0)
            rec.append(r)
            prec.append(p)
            times.append(dt)
            print(f"{name:<18}{gt.max():>9}{labels.max():>9}{r:>8.3f}{p:>10.3f}{dt:>7.2f}s")
        print(
            f"{'average':<18}{'':>9}{'':>9}{np.mean(rec):>8.3f}{np.mean(prec):>10.3f}"
            f"{np.mean(times):>7.2f}s"
        )
        averages[method] = (float(np.mean(rec)), float(np.mean(prec)))
    return averages


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="ipa_room_maps folder")
    parser.add_argument(
        "--method", action="append", choices=sorted(ROOM_METHODS), help="default: all methods"
    )
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"data folder not found: {args.data}", file=sys.stderr)
        return 1
    run(args.data, args.method or list(ROOM_METHODS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
