"""The error contract of the mapping loaders under hostile input (issue 16).

Map files (``load_map``, ``load_image_map``) and FusedMap archives (``FusedMap.load``)
either load or raise a plain ``ValueError``/``TypeError`` naming the file, in bounded time
and memory: the fixed cases replay what a fuzzing session found; the Hypothesis tests
mutate valid files (truncation, overwritten bytes, type swaps, deep nesting, huge and
non-finite numbers). ``ObjectMap``'s memory of objects seen together and
``visibility_region``'s ``d_max`` are checked to stay bounded without changing a result.
"""

from __future__ import annotations

import io
import itertools
import json
import struct
import zipfile
import zlib

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.mapping import (
    FusedMap,
    MapObject,
    ObjectMap,
    OccupancyGrid,
    load_image_map,
    load_map,
    save_map,
)
from semsearch.mapping import io as map_io
from semsearch.mapping.objects import _CoSeen
from semsearch.mapping.visibility import MAX_DEFAULT_RAYS, visibility_region
from semsearch.types import Detection
from tests.strategies import check_contract, dump_json, mutated_bytes, mutated_json

# -- helpers ---------------------------------------------------------------------------------


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def png_bytes(width: int, height: int, rows: int | None = None) -> bytes:
    """An 8-bit grey PNG whose header says ``width`` x ``height``; ``rows`` zero rows of data
    (default all of them: a zlib bomb when large, since zeros compress ~1000:1)."""
    comp = zlib.compressobj(6)
    n = height if rows is None else rows
    block = b"\x00" * ((width + 1) * min(n, 64))
    parts = [comp.compress(block) for _ in range(n // 64)]
    parts.append(comp.compress(b"\x00" * ((width + 1) * (n % 64))))
    idat = b"".join(parts) + comp.flush()
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


def small_grid() -> OccupancyGrid:
    data = np.zeros((12, 10), np.int8)
    data[0, :] = data[-1, :] = 1
    data[4:6, 3:7] = -1
    return OccupancyGrid(data=data, resolution=0.05, origin=(1.0, -2.0, 0.0))


def write_yaml(folder, doc, name="map.yaml"):
    path = folder / name
    path.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return path


def small_fused() -> FusedMap:
    grid = small_grid()
    rooms = np.zeros(grid.shape, np.int32)
    rooms[1:6, :] = 1
    rooms[6:11, :] = 2
    objs = [
        MapObject(id=0, mean=[1.2, -1.7], cov=np.eye(2) * 0.01, class_probs=[0.7, 0.3], room_id=1),
        MapObject(id=4, mean=[1.4, -1.5], cov=[[0.02, 0.001], [0.001, 0.03]], class_probs=[0.1, 0.9],
                  n_observations=3, last_seen=2.5),
    ]
    return FusedMap(grid=grid, classes=("Television", "Sofa"), objects=objs, rooms=rooms, stamp=4.0)


def npz_with(path, meta: dict, **arrays) -> None:
    """An archive as ``write_npz_json`` writes it, with ``meta`` and the arrays as given."""
    buf = io.BytesIO()
    np.savez_compressed(buf, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)
    path.write_bytes(buf.getvalue())


def fused_meta(fused: FusedMap, path) -> dict:
    fused.save(path)
    with zipfile.ZipFile(path) as z:
        return json.loads(np.lib.format.read_array(z.open("meta.npy")).tobytes())


# -- map files: the cases of the issue ------------------------------------------------------


def test_png_header_of_1e10_pixels_is_refused_before_decoding(tmp_path):
    img = tmp_path / "huge.png"
    img.write_bytes(png_bytes(100_000, 100_000, rows=1))
    err = check_contract(lambda: load_image_map(img, 0.05), "huge.png")
    assert isinstance(err, ValueError) and "max_pixels=" in str(err) and "100000 x 100000" in str(err)
    path = write_yaml(tmp_path, {"image": "huge.png", "resolution": 0.05, "origin": [0, 0, 0],
                                 "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196})
    assert "max_pixels=" in str(check_contract(lambda: load_map(path), "huge.png"))


def test_zlib_bomb_is_refused_and_a_raised_limit_is_honoured(tmp_path):
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(png_bytes(12_000, 12_000))
    assert bomb.stat().st_size < 200_000  # 144 Mpixel in ~150 KB
    err = check_contract(lambda: load_image_map(bomb, 0.05), "bomb.png")
    assert isinstance(err, ValueError) and f"max_pixels={map_io.MAX_IMAGE_PIXELS}" in str(err)
    # A smaller image over a lowered limit, then loaded once the limit is raised: all black
    # pixels are occupied.
    small = tmp_path / "small.png"
    small.write_bytes(png_bytes(300, 200))
    assert "max_pixels=1000" in str(check_contract(lambda: load_image_map(small, 0.05, max_pixels=1000)))
    grid = load_image_map(small, 0.05, max_pixels=60_000)
    assert grid.shape == (200, 300) and bool(np.all(grid.data == 1))


def test_yaml_alias_bomb_in_the_image_field_fails_fast(tmp_path):
    def bomb(field):
        lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
        for i in range(1, 10):
            lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")  # 9**10 strings
        doc = {"image": "map.pgm", "resolution": "0.05", "origin": "[0, 0, 0]", "negate": "0",
               "occupied_thresh": "0.65", "free_thresh": "0.196", field: "*a9"}
        return write_yaml(tmp_path, "\n".join(lines + [f"{k}: {v}" for k, v in doc.items()]) + "\n")

    for field in ("image", "origin", "resolution", "mode", "negate"):
        path = bomb(field)
        err = check_contract(lambda: load_map(path), "map.yaml")  # noqa: B023
        assert isinstance(err, ValueError) and field in str(err)


def test_png_given_to_load_map_and_deep_yaml(tmp_path):
    img = tmp_path / "map.png"
    img.write_bytes(png_bytes(20, 10))
    err = check_contract(lambda: load_map(img), "map.png")
    assert isinstance(err, ValueError) and "load_image_map" in str(err)
    for n in (100_000, 30_000):  # refused before parsing (PyYAML takes seconds for 1000 levels)
        deep = write_yaml(tmp_path, "image: " + "[" * n + "]" * n + "\n")
        assert isinstance(check_contract(lambda: load_map(deep), "map.yaml"), ValueError)  # noqa: B023


def test_missing_files_are_oserrors_and_still_valueerrors(tmp_path):
    from semsearch._io import MissingFileError

    for call in (lambda: load_map(tmp_path / "none.yaml"), lambda: load_image_map(tmp_path / "n.png", 1.0),
                 lambda: FusedMap.load(tmp_path / "none.npz")):
        with pytest.raises(FileNotFoundError) as info:
            call()
        assert isinstance(info.value, MissingFileError)
        assert isinstance(info.value, OSError) and isinstance(info.value, ValueError)  # old callers


# -- map files: fuzzing ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def saved_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("map")
    save_map(small_grid(), folder / "map.yaml", image_format="png")
    save_map(small_grid(), folder / "pgm.yaml")
    return folder


@settings(max_examples=40)
@given(st.data())
def test_fuzz_map_yaml_fields(saved_map, data):
    doc = yaml.safe_load((saved_map / "map.yaml").read_text())
    bad = data.draw(mutated_json(doc))
    path = saved_map / "fuzz.yaml"
    path.write_text(dump_json(bad))  # JSON is YAML
    out = check_contract(lambda: load_map(path), "fuzz.yaml", "map.png")
    if isinstance(out, OccupancyGrid):
        assert out.shape == (12, 10)


@settings(max_examples=40)
@given(data=st.data(), which=st.sampled_from(["map.png", "pgm.pgm"]))
def test_fuzz_map_image_bytes(saved_map, data, which):
    raw = (saved_map / which).read_bytes()
    path = saved_map / f"fuzz{which[-4:]}"
    path.write_bytes(data.draw(mutated_bytes(raw)))
    out = check_contract(lambda: load_image_map(path, 0.05), path.name)
    if isinstance(out, OccupancyGrid):
        assert out.data.dtype == np.int8 and set(np.unique(out.data)) <= {-1, 0, 1}


# -- FusedMap archives ------------------------------------------------------------------------


def test_fused_map_cases_of_the_issue(tmp_path):
    fused = small_fused()
    path = tmp_path / "m.npz"
    meta = fused_meta(fused, path)
    raw = path.read_bytes()
    for cut in (len(raw) // 2, len(raw) - 30, 100):  # truncated archives
        (tmp_path / "cut.npz").write_bytes(raw[:cut])
        assert isinstance(check_contract(lambda: FusedMap.load(tmp_path / "cut.npz"), "cut.npz"), ValueError)

    # A header claiming a 1 TB grid, with a few bytes of data.
    big = tmp_path / "big.npz"
    with zipfile.ZipFile(big, "w") as z:
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(header, {"descr": "|i1", "fortran_order": False,
                                                      "shape": (1_000_000, 1_000_000)})
        z.writestr("grid.npy", header.getvalue() + b"\x00" * 64)
        z.writestr("rooms.npy", header.getvalue() + b"\x00" * 64)
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.frombuffer(json.dumps(meta).encode(), np.uint8))
        z.writestr("meta.npy", buf.getvalue())
    err = check_contract(lambda: FusedMap.load(big), "big.npz")
    assert isinstance(err, ValueError) and "(1000000, 1000000)" in str(err)
    # ... and one whose claim fits its member but exceeds max_cells.
    npz_with(tmp_path / "wide.npz", meta, grid=np.zeros((3000, 3000), np.int8), rooms=np.zeros((3000, 3000), np.int32))
    err = check_contract(lambda: FusedMap.load(tmp_path / "wide.npz", max_cells=10**6), "wide.npz")
    assert "max_cells=1000000" in str(err)
    assert FusedMap.load(tmp_path / "wide.npz").grid.shape == (3000, 3000)

    arrays = {"grid": np.asarray(fused.grid.data), "rooms": np.asarray(fused.rooms)}
    for key, value, field in [("classes", 5, "classes"), ("objects", 5, "objects"), ("origin", [1.0, 2.0], "origin"),
                              ("origin", [1.0, "x", 0.0], "origin[1]"), ("resolution", 10**400, "resolution"),
                              ("stamp", None, "stamp"), ("objects", [5], "objects[0]"),
                              ("objects", [{"id": 1}], "objects[0]")]:
        npz_with(tmp_path / "bad.npz", {**meta, key: value}, **arrays)
        err = check_contract(lambda: FusedMap.load(tmp_path / "bad.npz"), "bad.npz")
        assert isinstance(err, (ValueError, TypeError)) and field in str(err), (key, value, str(err))
    # a round trip still works
    assert FusedMap.load(path) == fused


@settings(max_examples=40)
@given(st.data())
def test_fuzz_fused_map_meta(workdir, data):
    folder = workdir
    fused = small_fused()
    meta = fused_meta(fused, folder / "ok.npz")
    bad = data.draw(mutated_json(meta))
    blob = np.frombuffer(dump_json(bad).encode(), np.uint8)
    buf = io.BytesIO()
    np.savez_compressed(buf, meta=blob, grid=np.asarray(fused.grid.data), rooms=np.asarray(fused.rooms))
    (folder / "fuzz.npz").write_bytes(buf.getvalue())
    out = check_contract(lambda: FusedMap.load(folder / "fuzz.npz"), "fuzz.npz")
    if isinstance(out, FusedMap):
        assert out.grid.shape == fused.grid.shape


@settings(max_examples=40)
@given(st.data())
def test_fuzz_fused_map_bytes(workdir, data):
    folder = workdir
    fused = small_fused()
    fused.save(folder / "ok.npz")
    (folder / "fuzz.npz").write_bytes(data.draw(mutated_bytes((folder / "ok.npz").read_bytes())))
    out = check_contract(lambda: FusedMap.load(folder / "fuzz.npz"), "fuzz.npz")
    if isinstance(out, FusedMap):  # a change the CRC did not catch (the zip directory's slack)
        assert out.grid.shape == fused.grid.shape


# -- ObjectMap: the memory of objects seen together -----------------------------------------


class PairSet:
    """The old bookkeeping, every pair stored: the reference for ``_CoSeen``."""

    def __init__(self):
        self.pairs = set()

    def add_frame(self, carriers):
        c = sorted(set(carriers))
        self.pairs.update((a, b) for k, a in enumerate(c) for b in c[k + 1:])

    def together(self, a, b):
        return (min(a, b), max(a, b)) in self.pairs

    def relabel(self, removed, kept):
        self.pairs = {(min(p, q), max(p, q)) for p, q in
                      ((kept if p == removed else p, kept if q == removed else q) for p, q in self.pairs) if p != q}


@given(st.lists(st.tuples(st.sets(st.integers(0, 11), max_size=6), st.integers(0, 11), st.integers(0, 11)),
                min_size=1, max_size=25), st.sampled_from([0, 2, 3, 32]))
def test_coseen_answers_as_the_set_of_pairs(ops, small_frame):
    """Pairs for small frames, groups for large ones (all of them with small_frame=0)."""
    new, ref = _CoSeen(small_frame), PairSet()
    gone = set()
    for frame, a, b in ops:
        frame = frame - gone
        new.add_frame(sorted(frame))
        ref.add_frame(frame)
        if a != b and a not in gone and b not in gone and not ref.together(a, b):
            kept, removed = min(a, b), max(a, b)  # as ObjectMap merges: never a pair seen together
            new.relabel(removed, kept)
            ref.relabel(removed, kept)
            gone.add(removed)
        alive = [i for i in range(12) if i not in gone]
        for p, q in itertools.combinations(alive, 2):
            assert new.together(p, q) == ref.together(p, q) == new.together(q, p)


def _cluster(seed: int, n_frames: int):
    """Six objects within 0.15 m of each other (duplicates, as the gates leave them) and
    frames of one to three detections among them, so that objects merge, chains of merges
    happen, and pairs seen in one frame stay apart."""
    rng = np.random.default_rng(seed)
    objects = [MapObject(id=i, mean=np.array([4.0, 0.0]) + rng.uniform(-0.15, 0.15, 2), cov=np.eye(2) * rng.uniform(0.002, 0.02),
                         class_probs=rng.dirichlet([2.0, 2.0, 2.0]), n_observations=int(rng.integers(1, 20)))
               for i in range(6)]
    frames = []
    for t in range(n_frames):
        dets = [Detection(range=4.0 + rng.uniform(-0.15, 0.15), bearing=rng.uniform(-0.04, 0.04),
                          meas_cov=np.diag([0.0025, 0.0001]), confidences=rng.dirichlet([2.0, 2.0, 2.0]))
                for _ in range(int(rng.integers(1, 4)))]
        frames.append((dets, np.zeros(3), np.zeros((3, 3)), float(t)))
    return objects, frames


@settings(max_examples=25)
@given(st.integers(0, 2**32 - 1))
def test_object_map_updates_as_with_the_set_of_pairs(seed):
    objects, frames = _cluster(seed, 12)
    new = ObjectMap.from_objects(("a", "b", "c"), objects)
    ref = ObjectMap.from_objects(("a", "b", "c"), objects)
    ref._seen_together = PairSet()
    for frame in frames:
        assert new.update(*frame) == ref.update(*frame)
    assert new.objects == ref.objects


def test_the_cluster_frames_merge_and_block_merges():
    """The frames of the property test above do exercise merging and its blocking."""
    merged = blocked = 0
    for seed in range(5):
        objects, frames = _cluster(seed, 12)
        om, free = ObjectMap.from_objects(("a", "b", "c"), objects), ObjectMap.from_objects(("a", "b", "c"), objects)
        for frame in frames:
            merged += len(om.update(*frame).merged)
            free._seen_together = _CoSeen()  # no memory: merges whatever is indistinguishable
            free.update(*frame)
        blocked += len(om) > len(free)  # a merge the memory of one frame prevented
    assert merged > 0 and blocked > 0


def test_ten_thousand_detections_in_one_frame_store_ten_thousand_entries():
    om = ObjectMap(("a", "b"))
    rng = np.random.default_rng(0)
    n = 10_000
    xy = np.column_stack([np.repeat(np.arange(100), 100) * 0.7, np.tile(np.arange(100), 100) * 0.7]) + 1.0
    dets = [Detection(range=float(np.hypot(*p)), bearing=float(np.arctan2(p[1], p[0])),
                      meas_cov=np.diag([1e-4, 1e-6]), confidences=[0.9, 0.1]) for p in xy]
    res = om.update(dets, [0.0, 0.0, 0.0], np.zeros((3, 3)), time=0.0)
    assert len(res.created) == n
    assert len(om._seen_together) == n  # one entry per carrier, not n (n - 1) / 2 = 5e7 pairs
    # The same frame again adds nothing; every pair is known to be seen together.
    om._seen_together.add_frame(list(res.created))
    assert len(om._seen_together) == n
    a, b = rng.choice(n, 2, replace=False)
    assert om._seen_together.together(int(a), int(b))


# -- visibility_region: d_max beyond the grid -------------------------------------------------


def test_huge_d_max_is_clamped_to_the_grid():
    data = np.zeros((30, 40), np.int8)
    data[10:20, 22] = 1
    grid = OccupancyGrid(data=data, resolution=0.1, origin=(-1.0, 0.5, 0.0))
    p = [0.9, 2.0]
    far = visibility_region(grid, p, 0.0, 1e6)
    diag = visibility_region(grid, p, 0.0, 2 * np.hypot(3.0, 4.0))
    np.testing.assert_array_equal(far, diag)
    # with the same explicit rays, any d_max beyond the farthest cell gives the same region
    np.testing.assert_array_equal(visibility_region(grid, p, 0.0, 1e6, n_rays=800),
                                  visibility_region(grid, p, 0.0, 5.1, n_rays=800))
    # a brute-force check: the cells behind the wall (seen from p) are not visible, the free
    # cells on p's side of it are, out to the grid's edge
    assert far[15, 30] == 0 and far[15, 10] == 1 and far[0, 0] == 1 and far[29, 21] == 1
    # A point far off the grid would need more rays than the limit: a clear error.
    with pytest.raises(ValueError, match=f"MAX_DEFAULT_RAYS={MAX_DEFAULT_RAYS}"):
        visibility_region(OccupancyGrid(data=data, resolution=0.01), [1e5, 0.0], 0.0, 2e5)
