"""Worlds from an occupancy image and a ground-truth room image (semsearch.sim.ipa)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage as ndi

from semsearch.mapping.grid import FREE
from semsearch.sim.ipa import office_room_types, read_room_image, room_map_world

RES = 0.05


def _floor(tmp_path: Path) -> tuple[Path, Path]:
    """A 10 m x 6 m floor: a corridor along the bottom (y < 1.5 m) and three rooms above it
    (x in [0, 3], [3, 6], [6, 10] m), one 0.9 m door each; the room image closes the doors
    with a black line. Images are written top row first."""
    h, w = 120, 200
    occ = np.full((h, w), 255, np.uint8)  # grid convention: row 0 at y = 0
    occ[:2, :] = occ[-2:, :] = 0
    occ[:, :2] = occ[:, -2:] = 0
    occ[29:31, :] = 0  # corridor wall at y = 1.5 m
    for x in (60, 120):
        occ[30:, x - 1 : x + 1] = 0  # walls between rooms
    gt = occ.copy()
    for c0 in (20, 80, 150):  # doors of 0.9 m
        occ[29:31, c0 : c0 + 18] = 255
    mp, rp = tmp_path / "floor.png", tmp_path / "floor_gt.png"
    Image.fromarray(np.flipud(occ)).save(mp)
    Image.fromarray(np.flipud(gt)).convert("RGB").save(rp)
    return mp, rp


def _furnish(room_type, rng):
    return {"Bathroom": ["Toilet"], "Kitchen": ["Fridge"], "LivingRoom": ["Chair", "HousePlant"]}.get(
        room_type, []
    )


def test_rooms_types_and_objects_of_a_small_office_floor(tmp_path):
    mp, rp = _floor(tmp_path)
    w = room_map_world(mp, rp, resolution=RES, furnish=_furnish, rng=0)
    assert w.occupancy.shape == (120, 200) and w.name == "floor"
    assert sorted(w.room_types.values()) == ["Bathroom", "Hallway", "Kitchen", "LivingRoom"]
    hall = next(k for k, t in w.room_types.items() if t == "Hallway")
    ys = w.occupancy.cell_to_world(np.argwhere(w.rooms == hall))[:, 1]
    assert ys.max() < 1.6  # the corridor is the strip along the bottom
    areas = {k: (w.rooms == k).sum() * RES * RES for k in w.room_types}
    bath = next(k for k, t in w.room_types.items() if t == "Bathroom")
    assert areas[bath] == pytest.approx(min(a for k, a in areas.items() if k != hall))
    # The door cells (free, black in the room image) take a neighbouring room's label.
    door = w.occupancy.world_to_cell(np.array([[1.45, 1.5]]))[0]
    assert w.rooms[door[0], door[1]] > 0
    assert Counter(o.cls for o in w.objects) == Counter(
        {"Toilet": 1, "Fridge": 1, "Chair": 1, "HousePlant": 1}
    )
    free = w.occupancy.data == FREE
    wall_dist = ndi.distance_transform_edt(free) * RES
    nav = w.navigable_mask()
    nav_dist = ndi.distance_transform_edt(~nav) * RES
    for o in w.objects:
        rc = w.occupancy.world_to_cell(o.xy[None])[0]
        assert free[rc[0], rc[1]] and w.rooms[rc[0], rc[1]] == o.room_id
        assert {"Toilet": "Bathroom", "Fridge": "Kitchen"}.get(o.cls, "LivingRoom") == w.room_types[o.room_id]
        assert wall_dist[rc[0], rc[1]] <= 0.3 + 1e-9 and nav_dist[rc[0], rc[1]] <= 1.0 + 1e-9
        assert not o.obstacle
    again = room_map_world(mp, rp, resolution=RES, furnish=_furnish, rng=0)
    assert again.objects == w.objects and again.room_types == w.room_types


def test_ensure_places_a_missing_class_once_and_bad_input_is_named(tmp_path):
    mp, rp = _floor(tmp_path)
    w = room_map_world(mp, rp, resolution=RES, furnish=lambda t, g: [], ensure={"Toilet": "Bathroom"}, rng=1)
    (toilet,) = w.objects
    assert toilet.cls == "Toilet" and w.room_types[toilet.room_id] == "Bathroom"
    bare = room_map_world(mp, rp, resolution=RES, rng=1)
    assert bare.objects == ()
    small = tmp_path / "small.png"
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(small)
    with pytest.raises(ValueError, match="shape"):
        room_map_world(mp, small, resolution=RES)
    with pytest.raises(OSError, match="cannot be read"):
        read_room_image(tmp_path / "missing.png")
    with pytest.raises(ValueError, match="resolution"):
        office_room_types(np.zeros((4, 4), np.int32), 0.0)


def test_a_real_building(shared_data):
    from semsearch.eval.triage import distance_to_region

    root = shared_data / "ipa_room_maps"
    mp, rp = root / "Freiburg52_scan_furnitures.png", root / "Freiburg52_scan_gt_segmentation.png"
    if not (mp.is_file() and rp.is_file()):
        pytest.skip("Freiburg52_scan is not in the shared data")
    w = room_map_world(mp, rp, furnish=_furnish, ensure={"Toilet": "Bathroom"}, rng=0)
    # Independent count: the white regions of the room image of at least 0.5 m^2 of free map.
    rgb = np.asarray(Image.open(rp).convert("RGB"))
    lab, n = ndi.label(np.flipud(np.all(rgb > 200, axis=2)))
    sizes = ndi.sum((w.occupancy.data == FREE), lab, index=np.arange(1, n + 1)) * RES * RES
    assert len(w.room_types) == int(np.sum(sizes >= 0.5))
    assert "Hallway" in w.room_types.values() and "Bathroom" in w.room_types.values()
    start = w.sample_start(np.random.default_rng(0))
    rc = w.occupancy.world_to_cell(start[None, :2])[0]
    assert np.isfinite(distance_to_region(w, "Toilet")[rc[0], rc[1]])  # the target can be found
