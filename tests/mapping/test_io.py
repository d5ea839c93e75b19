"""map_server map files: thresholds and channels as map_server, exact round trips, clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from semsearch.mapping import OccupancyGrid, load_image_map, load_map, save_map
from tests.strategies import occupancy_grids


def reference_cell(pixel, has_alpha, mode, negate, occ_t, free_t):
    """nav2_map_server map_io.cpp, transcribed for one pixel (channels as Magick reports them)."""
    if len(pixel) in (1, 2):  # grey (+ alpha): Magick reports R = G = B = grey
        channels = [pixel[0]] * 3
    else:
        channels = list(pixel[:3])
    alpha = pixel[-1] if has_alpha else 255
    if mode == "trinary" and has_alpha:
        channels.append(alpha)
    shade = sum(channels) / len(channels) / 255.0
    occ = shade if negate else 1.0 - shade
    if mode == "trinary":
        return 1 if occ > occ_t else (0 if occ < free_t else -1)
    if mode == "scale":
        if alpha != 255:
            return -1
        return 1 if occ > occ_t else (0 if occ < free_t else -1)
    percent = round(shade * 255)
    if percent > 100:
        return -1
    return 1 if percent / 100 > occ_t else (0 if percent / 100 < free_t else -1)


def write_yaml(path: Path, **doc):
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def ipa_maps(shared_data):
    files = sorted((shared_data / "ipa_room_maps").glob("*.png"))
    assert files, "no ipa_room_maps found"
    return files


def test_real_maps_all_modes_match_map_server_rule(ipa_maps, tmp_path):
    rng = np.random.default_rng(7)
    seen_modes = set()
    names = ("lab_c_scan.png", "Freiburg52_scan.png", "NLB_furnitures.png", "office_a.png",
             "office_e_furnitures.png", "lab_intel_gt_segmentation.png")
    for f in [p for p in ipa_maps if p.name in names]:
        img = Image.open(f)
        seen_modes.add(img.mode)
        arr = np.asarray(img)
        has_alpha = img.mode in ("LA", "RGBA")
        arr3 = arr.reshape(arr.shape[0], arr.shape[1], -1)
        for mode, negate, free_t in (("trinary", 0, 0.196), ("scale", 0, 0.196), ("raw", 0, 0.196),
                                     ("trinary", 1, 0.196)):
            y = write_yaml(tmp_path / "m.yaml", image=str(f), resolution=0.05, origin=[0, 0, 0],
                           negate=negate, occupied_thresh=0.65, free_thresh=free_t, mode=mode)
            g = load_map(y)
            assert g.shape == arr.shape[:2]
            rows = rng.integers(0, arr.shape[0], 400)
            cols = rng.integers(0, arr.shape[1], 400)
            for r, c in zip(rows, cols):
                want = reference_cell(arr3[r, c].tolist(), has_alpha, mode, negate, 0.65, free_t)
                # image row r (top first) is grid row H - 1 - r
                assert g.data[arr.shape[0] - 1 - r, c] == want, (f.name, mode, r, c, arr3[r, c])
    assert {"L", "LA", "RGB", "RGBA"} <= seen_modes


def test_trinary_pgm_known_counts(ipa_maps):
    f = next(p for p in ipa_maps if p.name == "lab_c_scan.png")  # mode L: 0, 205, 254 only
    arr = np.asarray(Image.open(f))
    g = load_image_map(f, 0.05)
    assert (g.data == 1).sum() == (arr == 0).sum()
    assert (g.data == -1).sum() == (arr == 205).sum()
    assert (g.data == 0).sum() == (arr == 254).sum()
    # top image row is the last grid row
    np.testing.assert_array_equal(g.data[-1] == 0, arr[0] == 254)


def test_alpha_averaging_and_opt_out(ipa_maps):
    f = next(p for p in ipa_maps if p.name == "Freiburg52_scan.png")  # LA, walls at grey 53
    strict = load_image_map(f, 0.05)
    plain = load_image_map(f, 0.05, use_alpha=False)
    grey = np.flipud(np.asarray(Image.open(f))[:, :, 0])
    walls = grey == 53
    assert walls.sum() > 500
    assert (strict.data[walls] == -1).all()  # (3*53 + 255) / 1020 -> occ 0.594: unknown
    assert (plain.data[walls] == 1).all()  # 1 - 53/255 = 0.79: occupied


def test_unknown_grey_trap_warns(ipa_maps, tmp_path):
    f = next(p for p in ipa_maps if p.name == "lab_c_scan.png")
    y = write_yaml(tmp_path / "m.yaml", image=str(f), resolution=0.05, origin=[0, 0, 0],
                   negate=0, occupied_thresh=0.65, free_thresh=0.25)
    with pytest.warns(UserWarning, match="grey .205. pixels"):
        g = load_map(y)
    assert (g.data == -1).sum() == 0  # the trap: unknown became free
    y2 = write_yaml(tmp_path / "m2.yaml", image=str(f), resolution=0.05, origin=[0, 0, 0],
                    negate=0, occupied_thresh=0.65, free_thresh=0.196)
    assert (load_map(y2).data == -1).sum() > 0


@settings(max_examples=25)
@given(occupancy_grids(max_side=30), st.sampled_from(["pgm", "png"]))
def test_save_load_round_trip_is_exact(tmp_path_factory, grid, fmt):
    d = tmp_path_factory.mktemp("rt")
    save_map(grid, d / "map.yaml", image_format=fmt)
    back = load_map(d / "map.yaml")
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution
    assert back.origin == grid.origin
    assert sorted(p.name for p in d.iterdir()) == sorted(["map.yaml", f"map.{fmt}"])


def test_round_trip_real_map(ipa_maps, tmp_path):
    for f in ipa_maps[:4]:
        g = load_image_map(f, 0.05, origin=(-3.5, 2.25, 0.3))
        save_map(g, tmp_path / "r.yaml")
        h = load_map(tmp_path / "r.yaml")
        np.testing.assert_array_equal(h.data, g.data)
        assert h.origin == g.origin and h.resolution == 0.05


def test_saved_yaml_is_map_server_format(tmp_path):
    g = OccupancyGrid(data=np.array([[0, 1, -1]], np.int8), resolution=0.05, origin=(1.0, 2.0, 0.0))
    save_map(g, tmp_path / "x.yaml")
    doc = yaml.safe_load((tmp_path / "x.yaml").read_text())
    assert doc == {"image": "x.pgm", "mode": "trinary", "resolution": 0.05, "origin": [1.0, 2.0, 0.0],
                   "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
    img = Image.open(tmp_path / "x.pgm")
    assert img.format == "PPM" and img.mode == "L"
    assert np.asarray(img).tolist() == [[254, 0, 205]]


def test_16bit_and_palette_images(tmp_path):
    vals = np.array([[0, 65535], [32768, 65535]], np.uint16)
    Image.fromarray(vals).save(tmp_path / "a.png")
    g = load_image_map(tmp_path / "a.png", 0.1)
    assert g.data.tolist() == [[-1, 0], [1, 0]]  # flipped rows; 0.5 occupancy is unknown
    pal = Image.fromarray(np.array([[0, 1]], np.uint8), mode="P")
    pal.putpalette([0, 0, 0, 255, 255, 255] + [0] * 762)
    pal.save(tmp_path / "p.png")
    assert load_image_map(tmp_path / "p.png", 0.1).data.tolist() == [[1, 0]]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"resolution": -1.0}, r"resolution must be > 0 \[m\], got -1.0"),
        ({"resolution": 0}, r"resolution must be > 0 \[m\], got 0.0"),
        ({"resolution": float("nan")}, "resolution must be finite, got nan"),
        ({"resolution": "fine"}, "key 'resolution' must be a number"),
        ({"mode": "fuzzy"}, "key 'mode' must be one of .*got 'fuzzy'"),
        ({"negate": 2}, "key 'negate' must be 0 or 1, got 2"),
        ({"origin": [0, "a", 0]}, r"origin must be three finite numbers"),
        ({"origin": [0.0, float("inf"), 0.0]}, r"origin must be three finite numbers"),
        ({"free_thresh": 0.9}, "free_thresh must be <= occupied_thresh"),
        ({"occupied_thresh": 1.5}, r"occupied_thresh must lie in \[0, 1\], got 1.5"),
        ({"image": "nope.pgm"}, "image file not found: .*nope.pgm"),
    ],
)
def test_bad_yaml_values(tmp_path, change, message):
    Image.fromarray(np.full((2, 2), 254, np.uint8)).save(tmp_path / "m.pgm")
    doc = dict(image="m.pgm", resolution=0.05, origin=[0, 0, 0], negate=0,
               occupied_thresh=0.65, free_thresh=0.196)
    doc.update(change)
    with pytest.raises(ValueError, match=message):
        load_map(write_yaml(tmp_path / "m.yaml", **doc))


def test_missing_keys_and_files(tmp_path):
    with pytest.raises(ValueError, match="yaml_path not found"):
        load_map(tmp_path / "absent.yaml")
    with pytest.raises(ValueError, match=r"lacks the key\(s\) \['resolution', 'negate'\]"):
        load_map(write_yaml(tmp_path / "a.yaml", image="m.pgm", origin=[0, 0, 0],
                            occupied_thresh=0.65, free_thresh=0.2))
    (tmp_path / "b.yaml").write_text("- just\n- a list\n")
    with pytest.raises(ValueError, match="must hold a mapping"):
        load_map(tmp_path / "b.yaml")
    (tmp_path / "c.yaml").write_text("image: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(ValueError, match="not valid YAML"):  # safe_load refuses python tags
        load_map(tmp_path / "c.yaml")
    (tmp_path / "bad.png").write_bytes(b"not an image")
    with pytest.raises(ValueError, match="not a readable PGM/PNG image"):
        load_image_map(tmp_path / "bad.png", 0.05)


def test_failed_save_leaves_old_file(tmp_path):
    g = OccupancyGrid(data=np.zeros((2, 2), np.int8), resolution=0.05)
    save_map(g, tmp_path / "m.yaml")
    before = (tmp_path / "m.yaml").read_text()
    with pytest.raises(ValueError, match="image_format"):
        save_map(g, tmp_path / "m.yaml", image_format="jpg")
    assert (tmp_path / "m.yaml").read_text() == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert math.isclose(load_map(tmp_path / "m.yaml").resolution, 0.05)
