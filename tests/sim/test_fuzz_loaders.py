"""The error contract of the world loaders under hostile input (issue 16).

``World.load``, ``load_scenario``, ``load_procthor`` and ``load_r2v`` either give a valid
world or raise a plain ``ValueError``/``TypeError`` naming the file (or house, or record)
and the field, in bounded time and memory. The fixed cases replay what a fuzzing session
found; the Hypothesis tests mutate small valid inputs (truncation, overwritten bytes, type
swaps, deep nesting, huge and non-finite numbers).
"""

from __future__ import annotations

import copy
import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.sim import World, load_procthor, load_r2v, load_scenario, save_scenario
from semsearch.sim.procthor import MAX_CHILD_DEPTH
from semsearch.sim.world import MAX_WORLD_CELLS, Episode
from tests.strategies import check_contract, dump_json, materialize, mutated_bytes, mutated_json

# -- small valid inputs -----------------------------------------------------------------------


def vertex(x, z, y=0.0):
    return {"x": x, "y": y, "z": z}


def house() -> dict:
    """Two 3 m x 3 m rooms side by side, a door between them, a bed with a pillow on it and
    a television on the wall."""
    rooms, walls = [], []
    for k, x0 in enumerate((0.0, 3.0)):
        sq = [vertex(x0, 0), vertex(x0, 3), vertex(x0 + 3, 3), vertex(x0 + 3, 0)]
        rooms.append({"id": f"room|{k + 1}", "roomType": ("Bedroom", "LivingRoom")[k], "floorPolygon": sq})
        for i in range(4):
            p, q = sq[i], sq[(i + 1) % 4]
            walls.append({"id": f"wall|{k + 1}|{p['x']}|{p['z']}|{q['x']}|{q['z']}",
                          "polygon": [p, q, vertex(q["x"], q["z"], 2.5), vertex(p["x"], p["z"], 2.5)]})
    door = {"id": "door|1|2", "room0": "room|1", "room1": "room|2", "wall0": "wall|1|3.0|3|3.0|0",
            "wall1": "wall|2|3.0|0|3.0|3", "holePolygon": [vertex(1.0, 0), vertex(2.0, 0, 2.0)]}
    objects = [
        {"id": "Bed|1|0", "assetId": "Bed_1", "position": vertex(1.5, 1.5, 0.4), "rotation": {"x": 0, "y": 90, "z": 0},
         "children": [{"id": "Pillow|1|1", "assetId": "", "position": vertex(1.5, 1.5, 0.7)}]},
        {"id": "Television|2|0", "assetId": "", "position": vertex(4.5, 2.95, 1.2), "rotation": {"x": 0, "y": 180, "z": 0}},
    ]
    return {"id": "fuzz_house", "rooms": rooms, "walls": walls, "doors": [door], "objects": objects}


def record() -> dict:
    """The two-room plan of ``load_r2v``'s docstring."""
    return {"id": "two_rooms", "meters_per_px_estimate": 0.02,
            "walls": [[0, 0, 400, 0], [400, 0, 400, 200], [400, 200, 0, 200], [0, 200, 0, 0], [200, 0, 200, 200]],
            "doors_segments": [[200, 80, 200, 130]],
            "rooms": [{"id": "room|1", "type": "bedroom", "polygon": [[3, 3], [197, 3], [197, 197], [3, 197]]},
                      {"id": "room|2", "type": "kitchen+living_room",
                       "polygon": [[203, 3], [397, 3], [397, 197], [203, 197]]}],
            "objects": [{"class": "toilet", "bbox": [20, 20, 50, 60], "room": "room|1"},
                        {"class": "washing_basin", "position": [300, 100], "room": "room|2"}]}


def valid_world(w: World, targets_present: bool = True) -> None:
    """What every loaded world satisfies (beyond World's own checks). Scenario files refuse
    an episode whose target is absent; ``World.load`` reads what ``World`` accepts."""
    assert np.isin(w.occupancy.data, (-1, 0, 1)).all()
    assert all(np.isfinite(o.xy).all() and o.height >= 0 for o in w.objects)
    assert not targets_present or {e.target for e in w.episodes} <= {o.cls for o in w.objects}


def test_the_small_inputs_load():
    w = load_procthor(house(), 0.1)
    bed = w.objects_of_class("Bed")[0]
    assert bed.obstacle and w.objects_of_class("Pillow")[0].parent == bed.id and len(w.doors) == 1
    r = load_r2v(record(), 0.1)
    assert len(r.doors) == 1 and r.objects_of_class("Toilet")[0].obstacle


@pytest.fixture(scope="module")
def scenario_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scenario")
    w = load_r2v(record(), 0.1)
    start = w.sample_start(np.random.default_rng(0))
    w = World(occupancy=w.occupancy, rooms=w.rooms, room_types=w.room_types, objects=w.objects,
              doors=w.doors, name="fuzz", episodes=(Episode(start=start, target="Toilet"),))
    save_scenario(w, folder / "s.json")
    w.save(folder / "w.npz")
    return folder


# -- World archives -----------------------------------------------------------------------------


def world_meta(folder) -> dict:
    with zipfile.ZipFile(folder / "w.npz") as z:
        return json.loads(np.lib.format.read_array(z.open("meta.npy")).tobytes())


def world_npz(path, meta, arrays) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, meta=np.frombuffer(dump_json(meta).encode(), np.uint8), **arrays)
    path.write_bytes(buf.getvalue())


def world_arrays(folder) -> dict:
    with np.load(folder / "w.npz") as z:
        return {k: z[k] for k in ("occupancy", "rooms", "doors")}


def test_world_archive_cases_of_the_issue(scenario_dir, tmp_path):
    raw = (scenario_dir / "w.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])  # truncated: was zipfile.BadZipFile
    assert isinstance(check_contract(lambda: World.load(tmp_path / "cut.npz"), "cut.npz"), ValueError)
    meta, arrays = world_meta(scenario_dir), world_arrays(scenario_dir)
    # A 1 TB grid claimed by the header of a few bytes.
    with zipfile.ZipFile(tmp_path / "tb.npz", "w") as z:
        head = io.BytesIO()
        np.lib.format.write_array_header_1_0(head, {"descr": "|i1", "fortran_order": False, "shape": (10**6, 10**6)})
        for name in ("occupancy", "rooms"):
            z.writestr(f"{name}.npy", head.getvalue() + b"\x00" * 100)
        for name, arr in (("doors", arrays["doors"]), ("meta", np.frombuffer(json.dumps(meta).encode(), np.uint8))):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, arr)
            z.writestr(f"{name}.npy", buf.getvalue())
    assert "(1000000, 1000000)" in str(check_contract(lambda: World.load(tmp_path / "tb.npz"), "tb.npz"))
    cases = [("origin", [1.0, 2.0], "origin"), ("room_types", ["Kitchen"], "room_types"),
             ("objects", 3, "objects"), ("objects", [3], "objects[0]"), ("objects", [{"id": 1}], "objects[0]"),
             ("episodes", [{"start": [0, 0, 0]}], "episodes[0]"), ("resolution", "0.1", "resolution"),
             ("room_types", {"one": "Kitchen"}, "room_types")]
    for key, value, field in cases:
        world_npz(tmp_path / "bad.npz", {**meta, key: value}, arrays)
        err = check_contract(lambda: World.load(tmp_path / "bad.npz"), "bad.npz")
        assert isinstance(err, (ValueError, TypeError)) and field in str(err), (key, str(err))


@settings(max_examples=30)
@given(st.data())
def test_fuzz_world_archive(scenario_dir, data):
    meta, arrays = world_meta(scenario_dir), world_arrays(scenario_dir)
    path = scenario_dir / "fuzz.npz"
    if data.draw(st.booleans()):
        world_npz(path, data.draw(mutated_json(meta)), arrays)
    else:
        path.write_bytes(data.draw(mutated_bytes((scenario_dir / "w.npz").read_bytes())))
    out = check_contract(lambda: World.load(path), "fuzz.npz")
    if isinstance(out, World):
        valid_world(out, targets_present=False)


# -- scenario files -----------------------------------------------------------------------------


def test_scenario_cases_of_the_issue(scenario_dir):
    path = scenario_dir / "bad.json"
    path.write_text("[" * 100_000 + "]" * 100_000)  # was RecursionError
    err = check_contract(lambda: load_scenario(path), "bad.json")
    assert isinstance(err, ValueError) and "nested deeper" in str(err)
    doc = json.loads((scenario_dir / "s.json").read_text())
    doc["objects"][0]["class"] = "Television"
    doc["episodes"][0]["target"] = "Televison"  # was accepted: the episode could never succeed
    path.write_text(json.dumps(doc))
    err = check_contract(lambda: load_scenario(path), "episodes[0].target")
    assert "did you mean 'Television'" in str(err)
    for field, value in (("x", 10**400), ("x", float("nan")), ("size", [1e308, "a"]), ("id", 2**40)):
        bad = copy.deepcopy(doc)
        bad["episodes"] = []
        bad["objects"][0][field] = value
        path.write_text(json.dumps(bad))
        assert f"objects[0].{field}" in str(check_contract(lambda: load_scenario(path)))


@settings(max_examples=40)
@given(st.data())
def test_fuzz_scenario(scenario_dir, data):
    doc = json.loads((scenario_dir / "s.json").read_text())
    path = scenario_dir / "fuzz.json"
    path.write_text(dump_json(data.draw(mutated_json(doc))))
    out = check_contract(lambda: load_scenario(path), "fuzz.json", "names a missing file")
    if isinstance(out, World):
        valid_world(out)


# -- ProcTHOR houses ----------------------------------------------------------------------------


def test_procthor_cases_of_the_issue(tmp_path):
    def bad(edit, field, exc=(ValueError, TypeError)):
        h = house()
        edit(h)
        err = check_contract(lambda: load_procthor(h, 0.1), "fuzz_house")
        assert isinstance(err, exc) and field in str(err), str(err)

    bad(lambda h: h["rooms"].__setitem__(1, 7), "rooms[1]", TypeError)
    bad(lambda h: h["walls"].__setitem__(0, 7), "walls[0]", TypeError)
    bad(lambda h: h["objects"][0].__setitem__("rotation", 7), "objects[0].rotation", TypeError)
    bad(lambda h: h["doors"][0]["holePolygon"][1].pop("x"), "doors[0].holePolygon[1]")
    bad(lambda h: h["rooms"][0]["floorPolygon"][2].__setitem__("x", "3.0"), "rooms[0].floorPolygon[2].x", TypeError)
    bad(lambda h: h["objects"][0]["children"][0]["position"].__setitem__("z", 10**400),
        "objects[0].children[0].position.z")
    # An object height of NaN made the bed no obstacle.
    bad(lambda h: h["objects"][0]["position"].__setitem__("y", float("nan")), "objects[0].position.y")

    # children nested 3000 deep: was RecursionError (as a mapping, and as a file)
    h = house()
    node = h["objects"][0]
    for _ in range(3000):
        child = {"id": "Pillow|x", "position": vertex(1.5, 1.5, 0.7)}
        node["children"] = [child]
        node = child
    err = check_contract(lambda: load_procthor(h, 0.1), "fuzz_house")
    assert f"MAX_CHILD_DEPTH={MAX_CHILD_DEPTH}" in str(err)
    path = tmp_path / "deep.json"
    opening = '{"id": "Pillow|x", "position": {"x": 1.5, "y": 0.7, "z": 1.5}, "children": ['
    h = house()
    h["objects"] = ["DEEP"]
    path.write_text(json.dumps(h).replace('"DEEP"', opening * 3000 + "]}" * 3000))
    err = check_contract(lambda: load_procthor(path, 0.1), "deep.json")
    assert isinstance(err, ValueError) and "nested deeper" in str(err)
    # A house 10 km long is beyond MAX_WORLD_EXTENT; one of 800 m x 800 m beyond
    # MAX_WORLD_CELLS at 5 cm (and within both at 5 m).
    h = house()
    h["rooms"][1]["floorPolygon"][2]["x"] = 10_000.0
    assert "max_extent=1000.0 m" in str(check_contract(lambda: load_procthor(h, 0.5), "fuzz_house"))
    h = house()
    h["rooms"][1]["floorPolygon"] = [vertex(3, 0), vertex(3, 800), vertex(800, 800), vertex(800, 0)]
    assert f"max_cells={MAX_WORLD_CELLS}" in str(check_contract(lambda: load_procthor(h, 0.05), "fuzz_house"))
    assert load_procthor(h, 5.0).occupancy.shape == (162, 162)  # ceil((800.25 + 5) / 5)


@settings(max_examples=40)
@given(st.data())
def test_fuzz_procthor_mapping(data):
    h = materialize(data.draw(mutated_json(house())))
    out = check_contract(lambda: load_procthor(h, 0.1), "fuzz_house", "procthor_house", "house ")
    if isinstance(out, World):
        valid_world(out)


@settings(max_examples=20)
@given(st.data())
def test_fuzz_procthor_file(scenario_dir, data):
    path = scenario_dir / "house_fuzz.json"
    text = json.dumps(house())
    if data.draw(st.booleans()):
        path.write_text(dump_json(data.draw(mutated_json(house()))))
    else:
        path.write_bytes(data.draw(mutated_bytes(text.encode())))
    out = check_contract(lambda: load_procthor(path, 0.1), "house_fuzz.json")
    if isinstance(out, World):
        valid_world(out)


# -- R2V plans ------------------------------------------------------------------------------------


def test_r2v_cases_of_the_issue():
    def bad(edit, field, exc=(ValueError, TypeError)):
        r = record()
        edit(r)
        err = check_contract(lambda: load_r2v(r, 0.1), "two_rooms")
        assert isinstance(err, exc) and field in str(err), str(err)

    bad(lambda r: r["walls"].__setitem__(0, [-1e308, 0, 1e308, 0]), "walls")  # overflows in metres
    bad(lambda r: r["walls"].__setitem__(0, [0, 0, 1e308, 0]), "max_extent=")
    bad(lambda r: r["walls"].__setitem__(0, [0, 0, 10**400, 0]), "walls")
    bad(lambda r: r["rooms"][0].__setitem__("polygon", [[1e308, 0], [-1e308, 3], [0, 1e308]]), "max_extent=")
    bad(lambda r: r.update(meters_per_px_estimate=10.0, rooms=[{"polygon": [[1e308, 0], [0, 3], [0, 1]]}]),
        "rooms[0].polygon")
    bad(lambda r: r.__setitem__("rooms", 5), "rooms", TypeError)
    bad(lambda r: r.__setitem__("objects", 5), "objects", TypeError)
    bad(lambda r: r["rooms"][0].__setitem__("polygon", ["ab", "cd", "ef"]), "rooms[0].polygon", TypeError)
    bad(lambda r: r["objects"][1].__setitem__("position", "here"), "objects[1].position", TypeError)
    # A plan whose walls all have zero length loaded as a world with no walls.
    bad(lambda r: r.__setitem__("walls", [[5, 5, 5, 5], [9, 1, 9, 1]]), "zero length")
    # A 300 m square under the old cell limit took 3.7 GB and 28 s; now refused up front.
    big = record()
    big["meters_per_px_estimate"] = 300 / 400
    err = check_contract(lambda: load_r2v(big, 0.05), "two_rooms")
    assert f"max_cells={MAX_WORLD_CELLS}" in str(err) and "pass max_cells=" in str(err)
    # the same plan at a coarser resolution loads
    valid_world(load_r2v(big, 1.0))


@settings(max_examples=40)
@given(st.data())
def test_fuzz_r2v(data):
    r = materialize(data.draw(mutated_json(record())))
    out = check_contract(lambda: load_r2v(r, 0.1), "two_rooms", "R2V record")
    if isinstance(out, World):
        valid_world(out)
