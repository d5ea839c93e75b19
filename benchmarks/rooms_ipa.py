"""Room segmentation on the ipa_room_segmentation ground-truth maps.

Prints, for each method of :func:`semsearch.mapping.rooms.segment_rooms`, a per-map table
(map, ground-truth rooms, segments, recall, precision, runtime) and the averages over the
maps. Same parameters (the defaults) for every map.

With ``--partial`` it also segments each map as a robot would see it while exploring: from
the free cell farthest from any wall, the free cells within 25, 50 and 75 % of the largest
geodesic distance (through free space) and the walls within 3 cells of them, the rest
unknown; scored against the ground-truth rooms with at least 2 m² seen.

Run from the project root::

    python benchmarks/rooms_ipa.py [--data ../shared/data/ipa_room_maps]
                                   [--method morphological] [--partial]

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


def explored(grid: NDArray[np.int8], fractions: tuple[float, ...]) -> list[NDArray[np.int8]]:
    """The map seen after exploring each fraction of its geodesic extent (module docstring)."""
    from scipy import ndimage as ndi
    from skimage.graph import MCP_Geometric

    free = grid == 0
    comp, _ = ndi.label(free)
    biggest = comp == np.argmax(np.bincount(comp.ravel())[1:]) + 1
    start = np.unravel_index(np.argmax(ndi.distance_transform_edt(biggest)), grid.shape)
    dist, _ = MCP_Geometric(np.where(free, 1.0, np.inf)).find_costs([start])
    extent = dist[np.isfinite(dist)].max()
    out = []
    for frac in fractions:
        seen = dist <= frac * extent
        seen |= ndi.binary_dilation(seen, iterations=3) & ~free
        out.append(np.where(seen, grid, -1).astype(np.int8))
    return out


def run_partial(folder: Path, methods: list[str]) -> None:
    """Print mean recall and precision on partially explored maps."""
    fractions = (0.25, 0.5, 0.75)
    scores: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for name in MAP_NAMES:
        grid, gt = load_ipa_map(folder, name)
        for frac, part in zip(fractions, explored(grid, fractions)):
            seen = np.bincount(gt[part == 0], minlength=int(gt.max()) + 1) * RESOLUTION**2
            keep = seen >= 2.0
            keep[0] = False
            gt_seen = np.where(keep[gt], gt, 0).astype(np.int32)
            for method in methods:
                labels = segment_rooms(part, resolution=RESOLUTION, method=method)
                scores.setdefault((method, frac), []).append(
                    room_segmentation_scores(labels, gt_seen, free=part == 0)
                )
    print("\npartially explored maps: mean recall / precision over the ten maps")
    print(f"{'method':<15}" + "".join(f"{f'{int(100 * f)} %':>16}" for f in fractions))
    for method in methods:
        cells = [np.mean(scores[(method, f)], axis=0) for f in fractions]
        print(f"{method:<15}" + "".join(f"{r:>9.3f} / {p:.3f}" for r, p in cells))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="ipa_room_maps folder")
    parser.add_argument(
        "--method", action="append", choices=sorted(ROOM_METHODS), help="default: all methods"
    )
    parser.add_argument("--partial", action="store_true", help="also score partial maps")
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"data folder not found: {args.data}", file=sys.stderr)
        return 1
    methods = args.method or list(ROOM_METHODS)
    run(args.data, methods)
    if args.partial:
        run_partial(args.data, methods)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
