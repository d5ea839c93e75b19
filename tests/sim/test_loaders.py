"""The world loaders on the shared ProcTHOR houses and R2V floor plans: walls block, doors
pass, objects lie where they may, every room is reachable, rooms carry their types."""

from __future__ import annotations

import functools
import json
import math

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
    world = World.from_procthor(path)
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
    """The top view is not mirrored: points inside a room's (x, z) polygon carry its label."""
    from skimage.measure import points_in_poly

    checked = 0
    for name in ("zg_houses20_0.json", "zg_houses20_6.json", "mq_hallway_1.json"):
        path = shared_data / "procthor" / "houses" / name
        house = json.loads(path.read_text())
        world = load_procthor(path)
        for k, room in enumerate(house["rooms"]):
            poly = np.array([[v["x"], v["z"]] for v in room["floorPolygon"]])
            xs = np.arange(poly[:, 0].min(), poly[:, 0].max(), 0.37)
            ys = np.arange(poly[:, 1].min(), poly[:, 1].max(), 0.41)
            pts = np.array([(x, y) for x in xs for y in ys])
            inside = points_in_poly(pts, poly)
            # Away from the edges (walls) by 0.2 m: test the four offset points too.
            for d in ((0.2, 0), (-0.2, 0), (0, 0.2), (0, -0.2)):
                inside &= points_in_poly(pts + d, poly)
            rc = world.occupancy.world_to_cell(pts[inside])
            labels = world.rooms[rc[:, 0], rc[:, 1]]
            occupied = world.occupancy.data[rc[:, 0], rc[:, 1]] == 1
            # Furniture keeps its room's label; only footprints may be occupied here.
            assert np.all(labels == k + 1), (name, k, np.unique(labels))
            assert not np.any(occupied & (world.footprint_labels()[rc[:, 0], rc[:, 1]] == 0))
            checked += int(inside.sum())
    assert checked > 300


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
    doors_seen = doors_joining = 0
    for rec in r2v_records:
        world = World.from_r2v(rec)
        full = load_r2v(rec, robot_radius=None)
        assert world.name == rec["id"]
        assert set(np.unique(world.occupancy.data).tolist()) <= {0, 1}
        # Types: each kept label k is rooms[k - 1] of the record, typed by the table.
        for k, t in world.room_types.items():
            assert t == room_type(rec["rooms"][k - 1]["type"])
            assert full.room_types[k] == t
        kept.append((world.rooms > 0).sum() / max((full.rooms > 0).sum(), 1))
        s_px = rec["meters_per_px_estimate"]
        walls = np.array(rec["walls"], float).reshape(-1, 2, 2)
        px_min, py_max = walls[..., 0].min(), walls[..., 1].max()
        to_w = functools.partial(_to_world, px_min=px_min, py_max=py_max, s=s_px)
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
    # ... and most doors join two different labelled rooms.
    assert doors_seen > 500 and doors_joining / doors_seen > 0.8


def _to_world(a, px_min, py_max, s):
    return np.stack([(a[..., 0] - px_min) * s, (py_max - a[..., 1]) * s], axis=-1)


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


# -- scenario files ------------------------------------------------------------------------


def test_scenario_round_trip_generated(tmp_path):
    from semsearch.sim import Episode, load_scenario, save_scenario

    w = generate_house_with_episodes()
    save_scenario(w, tmp_path / "flat.json")
    v = World.from_scenario(tmp_path / "flat.json")
    assert_same_world(v, w)
    # And again: a loaded scenario saves to the same content.
    save_scenario(v, tmp_path / "again.json")
    assert_same_world(load_scenario(tmp_path / "again.json"), w)
    assert isinstance(v.episodes[0], Episode)


def test_scenario_round_trip_procthor(shared_data, tmp_path):
    from semsearch.sim import load_scenario, save_scenario

    w = load_procthor(shared_data / "procthor" / "houses" / "zg_houses20_3.json")
    save_scenario(w, tmp_path / "house.json")
    assert_same_world(load_scenario(tmp_path / "house.json"), w)


def generate_house_with_episodes():
    from semsearch.sim import Episode, generate_house

    w = generate_house(4)
    eps = (
        Episode(start=w.sample_start(1), target="Television"),
        Episode(start=w.sample_start(2), target="Toilet"),
    )
    return World(
        occupancy=w.occupancy,
        rooms=w.rooms,
        room_types=w.room_types,
        objects=w.objects,
        doors=w.doors,
        name="flat",
        episodes=eps,
    )


def assert_same_world(v, w):
    np.testing.assert_array_equal(v.occupancy.data, w.occupancy.data)
    np.testing.assert_allclose(v.occupancy.origin, w.occupancy.origin)
    assert v.occupancy.resolution == w.occupancy.resolution
    np.testing.assert_array_equal(v.rooms, w.rooms)
    np.testing.assert_allclose(v.doors, w.doors)
    assert v.room_types == w.room_types
    assert v.objects == w.objects
    assert v.episodes == w.episodes
    assert v.name == w.name


def hand_scenario(folder):
    """A 4 x 3 m room drawn as an image (white free, black border), typed by a polygon."""
    from PIL import Image

    img = np.full((60, 80), 255, np.uint8)
    img[:2, :] = img[-2:, :] = 0
    img[:, :2] = img[:, -2:] = 0
    (folder / "maps").mkdir()
    Image.fromarray(img).save(folder / "maps" / "room.png")
    return {
        "format": "semsearch.scenario",
        "version": 1,
        "name": "hand",
        "map": {"image": "maps/room.png", "resolution": 0.05, "origin": [1.0, 2.0, 0.0]},
        "rooms": {"polygons": [{"type": "Kitchen", "polygon": [[1, 2], [5, 2], [5, 5], [1, 5]]}]},
        "objects": [
            {"class": "Fridge", "x": 1.5, "y": 2.5, "size": [0.6, 0.6], "obstacle": True},
            {"class": "Apple", "x": 3.0, "y": 3.5},
        ],
        "doors": [],
        "episodes": [{"start": [3.0, 3.0, 0.0], "target": "Apple"}],
    }


def write(folder, doc, name="s.json"):
    path = folder / name
    path.write_text(json.dumps(doc))
    return path


def test_scenario_hand_written(tmp_path):
    from semsearch.sim import load_scenario

    w = load_scenario(write(tmp_path, hand_scenario(tmp_path)))
    assert w.name == "hand" and w.occupancy.shape == (60, 80) and w.occupancy.origin == (1.0, 2.0, 0.0)
    assert w.room_types == {1: "Kitchen"}
    fridge, apple = w.objects
    assert (fridge.id, apple.id) == (1, 2) and fridge.obstacle and fridge.room_id == 1 == apple.room_id
    np.testing.assert_allclose(apple.size, [0.3, 0.3])
    # The fridge's footprint is now occupied; the apple's cell is free.
    assert value_at_xy(w, fridge.xy) == 1 and value_at_xy(w, apple.xy) == 0
    assert w.episodes[0].target == "Apple"
    np.testing.assert_allclose(w.episodes[0].start, [3.0, 3.0, 0.0])
    # The map: the image's top row is the grid's last row.
    assert np.all(w.occupancy.data[:2] == 1) and w.occupancy.data[30, 40] == 0


def _mutations():
    def drop(key):
        return lambda d: {k: v for k, v in d.items() if k != key}

    def set_(path, value):
        def f(d):
            d = json.loads(json.dumps(d))
            node = d
            for p in path[:-1]:
                node = node[p]
            node[path[-1]] = value
            return d

        return f

    return [
        ("lacks the field 'map'", drop("map")),
        (r"unknown field\(s\) \['maps'\]", lambda d: {**d, "maps": 1}),
        ("'format' must be 'semsearch.scenario', got 'x'", set_(["format"], "x")),
        ("'version' must be 1, got 2", set_(["version"], 2)),
        ("map' must have 'yaml' or 'image'", set_(["map"], {"png": "a"})),
        ("map.image names a missing file", set_(["map", "image"], "nope.png")),
        ("map.resolution must be > 0", set_(["map", "resolution"], 0)),
        ("map.resolution must be a finite number, got 'a'", set_(["map", "resolution"], "a")),
        (r"map.origin must be a list of 3 numbers", set_(["map", "origin"], [0, 0])),
        ("map.yaml names a missing file", set_(["map"], {"yaml": "none.yaml"})),
        (r"rooms.polygons\[0\] needs a 'type'", set_(["rooms", "polygons", 0, "type"], "")),
        (r"rooms.polygons\[0\].polygon must list >= 3", set_(["rooms", "polygons", 0, "polygon"], [[0, 0]])),
        ("'rooms' must have 'image' or 'polygons'", set_(["rooms"], {"labels": 1})),
        (r"objects\[1\].x must be a finite number, got 'a'", set_(["objects", 1, "x"], "a")),
        (r"objects\[1\] lacks 'class'", set_(["objects", 1], {"x": 1, "y": 2})),
        (r"objects\[1\] has unknown key\(s\) \['colour'\]", set_(["objects", 1, "colour"], "red")),
        (r"objects\[1\].size must be >= 0", set_(["objects", 1, "size"], [-1, 1])),
        (r"objects\[1\].room must be 0 or a room id", set_(["objects", 1, "room"], 7)),
        (r"objects\[1\] \(x, y\) = \(100.0, 3.5\) lies off the map", set_(["objects", 1, "x"], 100.0)),
        (r"objects\[0\].obstacle must be true or false, got 1", set_(["objects", 0, "obstacle"], 1)),
        (r"doors\[0\] must be a list of 4 numbers", set_(["doors"], [[1, 2, 3]])),
        (
            r"episodes\[0\].start \[1.0, 2.0, 0.0\] must lie on a free cell",
            set_(["episodes", 0, "start"], [1.0, 2.0, 0.0]),
        ),
        (
            r"episodes\[0\] must be an object with 'start' and 'target'",
            set_(["episodes", 0], {"start": [3, 3, 0]}),
        ),
        (r"episodes\[0\].target must be a class name", set_(["episodes", 0, "target"], 5)),
        ("'objects' must be a list", set_(["objects"], {"a": 1})),
    ]


@pytest.mark.parametrize("message, mutate", _mutations(), ids=[m[0][:40] for m in _mutations()])
def test_scenario_schema_errors(tmp_path, message, mutate):
    from semsearch.sim import load_scenario

    doc = mutate(hand_scenario(tmp_path))
    with pytest.raises(ValueError, match=message):
        load_scenario(write(tmp_path, doc))


def test_scenario_label_image_errors(tmp_path):
    from PIL import Image

    from semsearch.sim import load_scenario

    doc = hand_scenario(tmp_path)
    Image.fromarray(np.ones((10, 10), np.uint8)).save(tmp_path / "small.png")
    doc["rooms"] = {"image": "small.png", "types": {"1": "Kitchen"}}
    with pytest.raises(ValueError, match=r"rooms.image must have the map's size \(80, 60\)"):
        load_scenario(write(tmp_path, doc))
    labels = np.zeros((60, 80), np.uint8)
    labels[10:50, 10:40] = 1
    labels[10:50, 40:70] = 2
    Image.fromarray(labels).save(tmp_path / "labels.png")
    doc["rooms"] = {"image": "labels.png", "types": {"1": "Kitchen"}}
    with pytest.raises(ValueError, match=r"rooms.types lacks the room id\(s\) \[2\]"):
        load_scenario(write(tmp_path, doc))
    doc["rooms"]["types"]["2"] = "Bathroom"
    w = load_scenario(write(tmp_path, doc))
    # Top row first in the image: image row 10 is grid row 49.
    assert w.rooms[49, 15] == 1 and w.rooms[49, 45] == 2 and w.rooms[50, 15] == 0
    with pytest.raises(ValueError, match="path not found"):
        load_scenario(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("[1, 2")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_scenario(tmp_path / "bad.json")
