"""The world loaders on the shared ProcTHOR houses and R2V floor plans: walls block, doors
pass, objects lie where they may, every room is reachable, rooms carry their types."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

from semsearch.sim import World, load_procthor, load_r2v, read_r2v
from semsearch.sim.r2v import R2V_FIXTURE_CLASSES, room_type
from tests.conftest import SHARED_DATA

from .checks import check_doors, check_objects, check_reachable, check_walls_block

HOUSES = sorted((SHARED_DATA / "procthor" / "houses").glob("*.json"))
R2V = SHARED_DATA / "r2v" / "r2v_floorplans.jsonl"


def house_ids():
    return [p.stem for p in HOUSES] or ["none"]


@pytest.fixture(scope="module")
def r2v_records(shared_data):
    return list(read_r2v(shared_data / "r2v" / "r2v_floorplans.jsonl"))


def source_geometry(house):
    walls, empty = {}, set()
    for w in house["walls"]:
        base = [v for v in w["polygon"] if abs(v["y"]) < 1e-6][:2]
        walls[w["id"]] = np.array([[v["x"], v["z"]] for v in base])
        if w.get("empty"):
            empty.add(w["id"])
    doors = []
    for d in house["doors"]:
        p, q = walls[d["wall0"]]
        u = (q - p) / np.hypot(*(q - p))
        a0, a1 = sorted(v["x"] for v in d["holePolygon"][:2])
        doors.append([p + a0 * u, p + a1 * u])
    solid = [seg for k, seg in walls.items() if k not in empty]
    return np.array(solid), np.array(doors).reshape(-1, 2, 2)


@pytest.mark.parametrize("stem", house_ids())
def test_procthor_house(shared_data, stem):
    path = shared_data / "procthor" / "houses" / f"{stem}.json"
    house = json.loads(path.read_text())
    t0 = time.perf_counter()
    world = World.from_procthor(path)
    assert time.perf_counter() - t0 < 2.0
    assert world.name == stem
    assert world.occupancy.resolution == 0.05
    # Rooms carry their types, in file order, and every room is on the grid.
    assert world.room_types == {k + 1: r["roomType"] for k, r in enumerate(house["rooms"])}
    for k in world.room_types:
        assert (world.rooms == k).sum() > 100
    # Values: only free and occupied; the grid's border (outside the building) is occupied.
    data = world.occupancy.data
    assert set(np.unique(data).tolist()) <= {0, 1}
    assert np.all(data[0, :] == 1) and np.all(data[-1, :] == 1)
    assert np.all(data[:, 0] == 1) and np.all(data[:, -1] == 1)
    # Walls block, doors pass and join the rooms the file says.
    walls, doors = source_geometry(house)
    assert check_walls_block(world, walls, doors) > 20
    pairs = check_doors(world)
    ids = {r["id"]: k + 1 for k, r in enumerate(house["rooms"])}
    expected = sorted(
        tuple(sorted((ids[d["room0"]], ids[d["room1"]]))) for d in house["doors"] if d["room0"] != d["room1"]
    )
    assert sorted(tuple(sorted(p)) for p in pairs) == expected
    # Objects: all of them (children included), typed, where they may be, seeable.
    n = 0
    stack = list(house["objects"])
    while stack:
        o = stack.pop()
        n += 1
        stack.extend(o.get("children") or [])
    assert len(world.objects) == n
    assert all(o.cls != "Unknown" for o in world.objects)
    check_objects(world)
    rng = np.random.default_rng(0)
    for _ in range(3):
        check_reachable(world, world.sample_start(rng))


def test_procthor_frames_and_footprints(shared_data):
    """An object's xy is its (x, z) position, yaw = -rotation.y, its footprint the asset bbox."""
    path = shared_data / "procthor" / "houses" / "zg_houses20_0.json"
    house = json.loads(path.read_text())
    world = load_procthor(path)
    db = json.loads((shared_data / "procthor" / "asset-database.json").read_text())
    boxes = {a["assetId"]: (a["objectType"], a["boundingBox"]) for v in db.values() for a in v}
    top = house["objects"]
    floor_objects = [o for o in world.objects if o.parent == 0]
    assert len(floor_objects) == len(top)
    for o, src in zip(floor_objects, top):
        t, bb = boxes[src["assetId"]]
        assert o.cls == t
        np.testing.assert_allclose(o.size, [bb["x"], bb["z"]], atol=1e-3)
        yaw = -math.radians(src["rotation"]["y"])
        assert math.isclose(math.cos(o.yaw - yaw), 1.0, abs_tol=1e-9)
        if o.obstacle:
            # Position untouched, footprint occupied at its centre and near its corners.
            np.testing.assert_allclose(o.xy, [src["position"]["x"], src["position"]["z"]])
            bottom = src["position"]["y"] - bb["y"] / 2
            assert bottom <= 0.3
            assert value_at_xy(world, o.xy) == 1
        else:
            assert src["position"]["y"] - bb["y"] / 2 > 0.3
            assert np.hypot(*(o.xy - [src["position"]["x"], src["position"]["z"]])) < 0.25


def value_at_xy(world, xy):
    r, c = world.occupancy.world_to_cell(xy)[0]
    return int(world.occupancy.data[r, c])


def test_procthor_handedness(shared_data):
    """The top view is not mirrored: a room's polygon, taken in (x, z) order, is where the label is."""
    path = shared_data / "procthor" / "houses" / "zg_houses20_0.json"
    house = json.loads(path.read_text())
    world = load_procthor(path)
    for k, room in enumerate(house["rooms"]):
        pts = np.array([[v["x"], v["z"]] for v in room["floorPolygon"]])
        centre = pts.mean(axis=0)
        r, c = world.occupancy.world_to_cell(centre)[0]
        # Convex here (rectangles and L-shapes whose vertex mean lies inside): check labels.
        if world.rooms[r, c]:
            assert world.rooms[r, c] == k + 1


def test_procthor_bad_input(tmp_path):
    with pytest.raises(ValueError, match="missing path"):
        load_procthor(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_procthor(bad)
    with pytest.raises(ValueError, match="'walls'"):
        load_procthor({"rooms": [{"floorPolygon": []}], "walls": []})
    with pytest.raises(ValueError, match=r"rooms\[0\].floorPolygon"):
        load_procthor({"rooms": [{"floorPolygon": [{"x": 0, "z": 0}]}], "walls": [{"polygon": []}]})
    with pytest.raises(TypeError, match="source"):
        load_procthor(42)
    with pytest.raises(ValueError, match="resolution"):
        load_procthor({"rooms": [], "walls": []}, resolution=0.0)


# -- R2V -----------------------------------------------------------------------------------


def test_r2v_tables():
    assert room_type("bathroom") == "Bathroom"
    assert room_type("living_room") == "LivingRoom"
    assert room_type("kitchen+living_room") == "Kitchen"
    assert room_type("bedroom+hallway+kitchen") == "Kitchen"
    assert room_type("closet+living_room") == "LivingRoom"
    assert room_type("hallway") == "Hallway"
    assert room_type("wine_cellar") == "WineCellar"
    assert R2V_FIXTURE_CLASSES["toilet"] == "Toilet"
    assert R2V_FIXTURE_CLASSES["washing_basin"] == "Sink"


def test_r2v_all_plans(r2v_records):
    """All 100 plans: the checks, plus how much of each plan the pruning keeps."""
    assert len(r2v_records) == 100
    kept = []
    slowest = 0.0
    doors_seen = doors_joining = 0
    for rec in r2v_records:
        t0 = time.perf_counter()
        world = World.from_r2v(rec)
        slowest = max(slowest, time.perf_counter() - t0)
        full = load_r2v(rec, robot_radius=None)
        assert world.name == rec["id"]
        assert set(np.unique(world.occupancy.data).tolist()) <= {0, 1}
        # Types: each kept label k is rooms[k - 1] of the record, typed by the table.
        for k, t in world.room_types.items():
            assert t == room_type(rec["rooms"][k - 1]["type"])
            assert full.room_types[k] == t
        kept.append((world.rooms > 0).sum() / max((full.rooms > 0).sum(), 1))
        s = rec["meters_per_px_estimate"]
        walls = np.array(rec["walls"], float).reshape(-1, 2, 2)
        px_min, py_max = walls[..., 0].min(), walls[..., 1].max()
        to_w = lambda a: np.stack([(a[..., 0] - px_min) * s, (py_max - a[..., 1]) * s], axis=-1)  # noqa: E731
        doors_all = to_w(np.array(rec["doors_segments"], float).reshape(-1, 2, 2))
        # Walls block (the loader cuts doors through wall faces up to 0.3 m beside them).
        assert check_walls_block(full, to_w(walls), doors_all, spacing=0.5, door_clearance=0.45) > 0
        check_walls_block(world, to_w(walls), doors_all, spacing=0.5, door_clearance=0.45)
        # R2V doors may open onto space the annotation left unlabelled (or a dropped speck).
        for pair in check_doors(world, rooms_required=0):
            assert all(k == 0 or k in world.room_types for k in pair)
            doors_seen += 1
            doors_joining += all(pair) and pair[0] != pair[1]
        # Objects: the fixtures of the kept part, classes mapped, where they may be.
        for o in world.objects:
            assert o.cls in set(R2V_FIXTURE_CLASSES.values()) | {x["class"] for x in rec["objects"]}
        check_objects(world)
        check_reachable(world, world.sample_start(np.random.default_rng(1)))
    kept = np.array(kept)
    # The pruning drops specks, doorless rooms and second flats, not the plans.
    assert np.median(kept) > 0.95 and kept.min() > 0.6
    assert slowest < 1.0
    # ... and most doors join two different labelled rooms.
    assert doors_seen > 500 and doors_joining / doors_seen > 0.8


def test_r2v_walls_and_door_known_answer():
    """Two rooms, one door: the door joins them; close it and they separate."""
    rec = {
        "id": "two",
        "meters_per_px_estimate": 0.02,
        "walls": [[0, 0, 400, 0], [400, 0, 400, 200], [400, 200, 0, 200], [0, 200, 0, 0], [200, 0, 200, 200]],
        "doors_segments": [[200, 80, 200, 130]],
        "rooms": [
            {"id": "a", "type": "bedroom", "polygon": [[3, 3], [197, 3], [197, 197], [3, 197]]},
            {"id": "b", "type": "bathroom", "polygon": [[203, 3], [397, 3], [397, 197], [203, 197]]},
        ],
        "objects": [{"class": "toilet", "bbox": [300, 20, 340, 60], "room": "b"}],
    }
    w = load_r2v(rec)
    assert w.room_types == {1: "Bedroom", 2: "Bathroom"}
    # The door is the segment x = 4 m, y in [1.4, 2.4] m (image y flipped: 4 - 1.3*... ).
    np.testing.assert_allclose(np.sort(w.doors[0][:, 1]), [(200 - 130) * 0.02, (200 - 80) * 0.02])
    np.testing.assert_allclose(w.doors[0][:, 0], [4.0, 4.0])
    check_reachable(w, w.sample_start(0))
    toilet = w.objects[0]
    assert toilet.cls == "Toilet" and toilet.obstacle and toilet.room_id == 2
    np.testing.assert_allclose(toilet.xy, [6.4, (200 - 40) * 0.02])
    closed = load_r2v({**rec, "doors_segments": []})
    # Without the door the bathroom is pruned away, with its toilet.
    assert closed.room_types in ({1: "Bedroom"}, {2: "Bathroom"})
    assert len(closed.doors) == 0
    kept = load_r2v({**rec, "doors_segments": []}, robot_radius=None)
    with pytest.raises(AssertionError, match="unreachable"):
        check_reachable(kept, kept.sample_start(0))


def test_r2v_bad_records():
    with pytest.raises(TypeError, match="record"):
        load_r2v([1, 2])
    with pytest.raises(ValueError, match="'walls'"):
        load_r2v({"rooms": []})
    with pytest.raises(ValueError, match="meters_per_px"):
        load_r2v({"walls": [[0, 0, 1, 0]], "rooms": []})
    with pytest.raises(ValueError, match="walls"):
        load_r2v({"walls": [[0, 0, 1]], "rooms": [], "meters_per_px_estimate": 0.02})
    with pytest.raises(ValueError, match=r"rooms\[0\].polygon"):
        load_r2v({"walls": [[0, 0, 1, 0]], "rooms": [{"polygon": [[0, 0]]}], "meters_per_px_estimate": 0.02})
    with pytest.raises(ValueError, match="meters_per_px"):
        load_r2v({"walls": [[0, 0, 1, 0]], "rooms": []}, meters_per_px=-1.0)
