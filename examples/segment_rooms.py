"""Load a real building map, segment it into rooms and print them.

    python examples/segment_rooms.py [MAP.png] [--method NAME]

Defaults to ``lab_a_scan.png`` of ``../shared/data/ipa_room_maps`` (0.05 m per pixel).
When ``MAP_gt_segmentation.png`` lies beside the map, the segmentation is also scored
against that ground truth (per-room recall and precision).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

from semsearch.mapping import load_image_map, room_segmentation_scores, segment_rooms
from semsearch.mapping.rooms import gt_labels_from_image

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ipa_room_maps" / "lab_a_scan.png"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("map", nargs="?", default=str(DEFAULT), help="map image (PNG/PGM)")
    parser.add_argument("--resolution", type=float, default=0.05, help="[m/pixel]")
    parser.add_argument("--method", default=None, help="segmentation method (default: the library's)")
    args = parser.parse_args(argv)

    path = Path(args.map)
    if not path.is_file():
        print(f"map not found: {path}", file=sys.stderr)
        return 2
    grid = load_image_map(path, args.resolution, use_alpha=False)
    kwargs = {} if args.method is None else {"method": args.method}
    t0 = time.perf_counter()
    labels = segment_rooms(grid, **kwargs)
    elapsed = time.perf_counter() - t0

    ids = np.unique(labels[labels > 0])
    h, w = grid.shape
    print(f"{path.name}: {w} x {h} cells at {grid.resolution} m, "
          f"{int(grid.free_mask().sum())} free; {len(ids)} rooms in {elapsed:.2f} s")
    print(f"{'room':>5} {'area [m^2]':>11} {'centre x [m]':>13} {'centre y [m]':>13}")
    centres = ndimage.center_of_mass(np.ones_like(labels), labels, ids)
    for rid, (r, c) in zip(ids, centres):
        area = float((labels == rid).sum()) * grid.resolution**2
        x, y = grid.cell_to_world(np.array([[round(r), round(c)]]))[0]
        print(f"{rid:>5} {area:>11.1f} {x:>13.2f} {y:>13.2f}")

    gt_path = path.with_name(path.stem + "_gt_segmentation.png")
    if gt_path.is_file():
        recall, precision = room_segmentation_scores(labels, gt_labels_from_image(gt_path))
        print(f"against {gt_path.name}: recall {recall:.3f}, precision {precision:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
