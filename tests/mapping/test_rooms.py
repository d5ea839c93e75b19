"""Room segmentation, its scores, stable room IDs and the room of a cell.

Real-map tests use the ten ground-truth floor plans of Bormann et al. (ICRA 2016) in
``../shared/data/ipa_room_maps`` and skip when the folder is absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image
from scipy import ndimage as ndi
from skimage.graph import MCP_Geometric

from semsearch.mapping.grid import OccupancyGrid
from semsearch.mapping.io import load_image_map
from semsearch.mapping.rooms import (
    ROOM_METHODS,
    RoomTrack,
    gt_labels_from_image,
    room_at,
    room_segmentation_scores,
    segment_rooms,
    track_rooms,
)
from tests.strategies import occupancy_grids

RES = 0.05  # [m/pixel] of the ipa maps
IPA_NAMES = (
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
# Mean (recall, precision) over the ten maps with the default parameters, as printed by
# benchmarks/rooms_ipa.py; the test fails if a mean drops more than TOLERANCE below.
REACHED = {"morphological": (0.978, 0.952), "distance": (0.980, 0.957)}
TOLERANCE = 0.02
CONN4 = ndi.generate_binary_structure(2, 1)


# -- helpers --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ipa(shared_data: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (map (H, W) int8, ground-truth labels (H, W) int32), both read-only."""
    folder = shared_data / "ipa_room_maps"
    if not folder.is_dir():
        pytest.skip(f"ipa_room_maps not found in {shared_data}")
    out = {}
    for name in IPA_NAMES:
        grid = np.array(load_image_map(folder / f"{name}.png", RES, use_alpha=False).data)
        gt = gt_labels_from_image(folder / f"{name}_gt_segmentation.png", RES)
        grid.flags.writeable = False
        gt.flags.writeable = False
        out[name] = (grid, gt)
    return out


def check_label_invariants(grid: np.ndarray, labels: np.ndarray, res: float, min_room_area=1.0):
    """What every segmentation must satisfy, checked with independent scipy calls."""
    assert labels.dtype == np.int32
    assert labels.shape == grid.shape
    free = grid == 0
    assert np.all(labels[~free] == 0), "a room label on a non-free cell"
    assert labels.min() >= 0
    ids = np.unique(labels[labels > 0])
    assert np.array_equal(ids, np.arange(1, ids.size + 1)), f"labels not 1..n: {ids[:10]}"
    comp, n_comp = ndi.label(free, structure=CONN4)
    comp_area = np.bincount(comp.ravel())
    # A room never spans two 4-connected pieces of free space.
    inside = labels > 0
    pairs = np.unique(labels[inside].astype(np.int64) * (n_comp + 1) + comp[inside])
    assert pairs.size == ids.size
    # A free cell without a room lies in a piece of free space that has no room and is
    # smaller than min_room_area.
    orphan = free & ~inside
    if orphan.any():
        pieces = np.unique(comp[orphan])
        has_room = np.zeros(comp_area.size, bool)
        has_room[comp[inside]] = True
        assert not has_room[pieces].any()
        assert np.all(comp_area[pieces] * res * res < min_room_area)


def geodesic(grid: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Shortest-path length [cells] from ``start`` through free cells (inf elsewhere)."""
    dist, _ = MCP_Geometric(np.where(grid == 0, 1.0, np.inf)).find_costs([start])
    return dist


def revealed(grid: np.ndarray, dist: np.ndarray, radius: float) -> np.ndarray:
    """The map as a robot sees it after exploring up to ``radius`` cells of ``dist``.

    Free cells within that geodesic distance, and the non-free cells within 3 cells of
    them; the rest unknown.
    """
    seen = dist <= radius
    seen |= ndi.binary_dilation(seen, iterations=3) & (grid != 0)
    return np.where(seen, grid, -1).astype(np.int8)


def central_free_cell(grid: np.ndarray) -> tuple[int, int]:
    """The free cell farthest from any non-free cell, in the largest piece of free space."""
    comp, _ = ndi.label(grid == 0, structure=CONN4)
    biggest = np.argmax(np.bincount(comp.ravel())[1:]) + 1
    dist = ndi.distance_transform_edt(comp == biggest)
    r, c = np.unravel_index(np.argmax(dist), grid.shape)
    return int(r), int(c)


def gt_seen(gt: np.ndarray, part: np.ndarray, min_area: float = 2.0) -> np.ndarray:
    """Ground truth restricted to rooms with at least ``min_area`` [m²] of seen free space."""
    seen = np.bincount(gt[part == 0], minlength=int(gt.max()) + 1) * RES * RES
    keep = seen >= min_area
    keep[0] = False
    return np.where(keep[gt], gt, 0).astype(np.int32)


def walled(h: int, w: int) -> np.ndarray:
    """An (h, w) grid of free cells inside a one-cell wall."""
    g = np.ones((h, w), np.int8)
    g[1:-1, 1:-1] = 0
    return g


def two_rooms(room: float, door: float, res: float) -> tuple[np.ndarray, tuple, tuple]:
    """Two square rooms of side ``room`` [m] side by side, a ``door`` [m] in the wall."""
    n = round(room / res)
    g = np.ones((n + 2, 2 * n + 3), np.int8)
    g[1 : n + 1, 1 : n + 1] = 0
    g[1 : n + 1, n + 2 : 2 * n + 2] = 0
    d = round(door / res)
    g[(n + 2 - d) // 2 : (n + 2 - d) // 2 + d, n + 1] = 0
    left = (slice(1, n + 1), slice(1, n + 1))
    right = (slice(1, n + 1), slice(n + 2, 2 * n + 2))
    return g, left, right


def corridor_with_rooms(res: float) -> tuple[np.ndarray, list[tuple[slice, slice]]]:
    """A 2 m x 20 m corridor with four 4 m x 4 m rooms on one side, 0.9 m doors."""
    k = round(1 / res)  # cells per metre
    g = np.ones((7 * k + 3, 20 * k + 2), np.int8)
    g[1 : 2 * k + 1, 1 : 20 * k + 1] = 0  # corridor: rows 0..2 m
    parts = [(slice(1, 2 * k + 1), slice(1, 20 * k + 1))]
    for i in range(4):
        c0 = 1 + i * 5 * k
        rows, cols = slice(2 * k + 2, 6 * k + 2), slice(c0, c0 + 4 * k)
        g[rows, cols] = 0
        door = round(0.9 / res)
        g[2 * k + 1, c0 + k : c0 + k + door] = 0
        parts.append((rows, cols))
    return g, parts


def majority(labels: np.ndarray, part: tuple[slice, slice]) -> tuple[int, float]:
    """The most common label of a block and the fraction of the block it covers."""
    ids, counts = np.unique(labels[part], return_counts=True)
    return int(ids[np.argmax(counts)]), float(counts.max() / counts.sum())


# -- real maps ------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("method", sorted(ROOM_METHODS))
def test_ipa_scores_do_not_regress(ipa, method):
    recalls, precisions = [], []
    for grid, gt in ipa.values():
        labels = segment_rooms(grid, resolution=RES, method=method)
        check_label_invariants(grid, labels, RES)
        r, p = room_segmentation_scores(labels, gt, free=grid == 0)
        recalls.append(r)
        precisions.append(p)
    want_r, want_p = REACHED[method]
    got = (float(np.mean(recalls)), float(np.mean(precisions)))
    assert got[0] >= want_r - TOLERANCE and got[1] >= want_p - TOLERANCE, (
        f"{method}: mean recall, precision {got} fell below {REACHED[method]} - {TOLERANCE}; "
        f"per map {dict(zip(ipa, zip(np.round(recalls, 3), np.round(precisions, 3))))}"
    )


def test_ipa_default_is_morphological_and_matches_an_occupancy_grid(ipa):
    grid, _ = ipa["lab_c_scan"]
    default = segment_rooms(grid, resolution=RES)
    np.testing.assert_array_equal(
        default, segment_rooms(grid, resolution=RES, method="morphological")
    )
    occ = OccupancyGrid(data=grid, resolution=RES, origin=(3.0, -2.0, 0.0))
    np.testing.assert_array_equal(default, segment_rooms(occ))
    np.testing.assert_array_equal(default, segment_rooms(occ, resolution=RES))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["Freiburg52_scan", "lab_intel", "office_a"])
def test_partial_real_maps(ipa, name):
    grid, gt = ipa[name]
    h, w = grid.shape
    centre = central_free_cell(grid)
    rr, cc = np.ogrid[:h, :w]
    disk = (rr - centre[0]) ** 2 + (cc - centre[1]) ** 2 <= (8.0 / RES) ** 2
    dist = geodesic(grid, centre)
    cases = {
        "disk 8 m": (np.where(disk, grid, -1).astype(np.int8), gt),
        "explored 40%": (revealed(grid, dist, 0.4 * dist[np.isfinite(dist)].max()), gt),
        "lower-left quarter": (grid[: h // 2, : w // 2], gt[: h // 2, : w // 2]),
        "upper two thirds": (grid[h // 3 :], gt[h // 3 :]),
    }
    for case, (part, truth) in cases.items():
        for method in ROOM_METHODS:
            labels = segment_rooms(part, resolution=RES, method=method)
            check_label_invariants(part, labels, RES)
            assert labels.max() >= 1, (case, method)
            r, p = room_segmentation_scores(labels, gt_seen(truth, part), free=part == 0)
            assert r >= 0.8 and p >= 0.7, f"{name}, {case}, {method}: recall {r}, precision {p}"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lab_intel", "office_e", "NLB"])
def test_tracker_keeps_room_ids_on_a_growing_real_map(ipa, name):
    """Explore a real map in six steps; a room that is seen whole and segmented as a room
    of its own keeps its ID from step to step; new rooms get IDs never used before."""
    grid, gt = ipa[name]
    dist = geodesic(grid, central_free_cell(grid))
    extent = dist[np.isfinite(dist)].max()
    n_gt = int(gt.max()) + 1
    gt_area = np.bincount(gt[grid == 0], minlength=n_gt)
    track = None
    previous_resolved: dict[int, int] = {}
    ever_seen: set[int] = set()
    checked = relabelled = 0
    for frac in np.linspace(0.2, 1.0, 6):
        part = revealed(grid, dist, frac * extent)
        raw = segment_rooms(part, resolution=RES)
        new = track_rooms(raw, track)
        ids = set(np.unique(new.labels).tolist()) - {0}
        if track is not None:
            old_ids = set(np.unique(track.labels).tolist()) - {0}
            fresh = ids - old_ids
            assert all(i >= track.next_id for i in fresh), (fresh, track.next_id)
            assert not (fresh & ever_seen), "a retired ID came back"
            assert new.next_id == track.next_id + len(fresh)
        ever_seen |= ids
        # The tracked labels are the raw segmentation, renamed one-to-one.
        pairs = np.unique(raw.astype(np.int64) * (new.next_id + 1) + new.labels)
        raw_ids, new_ids = np.divmod(pairs, new.next_id + 1)
        assert np.unique(raw_ids).size == np.unique(new_ids).size == pairs.size
        relabelled += int(np.any(raw_ids != new_ids))
        # Rooms seen (90% of their free space) and segmented (a segment covers 80% of the
        # room and lies 80% inside it) are "resolved"; they must keep their ID.
        seen = (part == 0) & (gt > 0)
        seen_area = np.bincount(gt[seen], minlength=n_gt)
        seg_area = np.bincount(new.labels.ravel())
        key, overlap = np.unique(
            gt[seen].astype(np.int64) * new.next_id + new.labels[seen], return_counts=True
        )
        rooms, segs = np.divmod(key, new.next_id)
        resolved = {}
        for room, seg, cells in zip(rooms, segs, overlap):
            if (
                seg > 0
                and seen_area[room] >= 0.9 * gt_area[room]
                and cells >= 0.8 * seen_area[room]
                and cells >= 0.8 * seg_area[seg]
            ):
                resolved[int(room)] = int(seg)
        for room, rid in previous_resolved.items():
            if room in resolved:
                checked += 1
                assert resolved[room] == rid, f"room {room} changed ID {rid} -> {resolved[room]}"
        previous_resolved = resolved
        track = new
    assert checked >= 10, f"only {checked} room-step pairs checked"
    assert relabelled >= 1, "raw room numbers never changed: the tracker was not exercised"


# -- hand-built maps with known answers -----------------------------------------------------


@pytest.mark.parametrize("method", sorted(ROOM_METHODS))
@pytest.mark.parametrize("res", [0.05, 0.1])
def test_one_empty_room_is_one_room(method, res):
    n = round(4.0 / res)
    g = walled(n, n + 10)
    labels = segment_rooms(g, resolution=res, method=method)
    assert labels.max() == 1
    np.testing.assert_array_equal(labels == 1, g == 0)


@pytest.mark.parametrize("method", sorted(ROOM_METHODS))
@pytest.mark.parametrize(("room", "door", "res"), [(3.0, 0.8, 0.1), (3.0, 0.9, 0.05), (8.0, 1.0, 0.1)])
def test_two_rooms_joined_by_a_door(method, room, door, res):
    g, left, right = two_rooms(room, door, res)
    labels = segment_rooms(g, resolution=res, method=method)
    assert labels.max() == 2
    a, fa = majority(labels, left)
    b, fb = majority(labels, right)
    assert {a, b} == {1, 2}
    assert fa > 0.97 and fb > 0.97, (fa, fb)
    check_label_invariants(g, labels, res)


def test_ipa_rule_merges_two_small_rooms_and_splitting_separates_them():
    g, _, _ = two_rooms(3.0, 0.8, 0.1)  # joint core ~15 m² < 47 m²
    assert segment_rooms(g, resolution=0.1, split_cores=False).max() == 1
    assert segment_rooms(g, resolution=0.1, split_cores=True).max() == 2
    # A tighter upper bound separates them under ipa's rule too.
    assert segment_rooms(g, resolution=0.1, split_cores=False, max_core_area=8.0).max() == 2


@pytest.mark.parametrize("method", sorted(ROOM_METHODS))
def test_corridor_with_four_rooms(method):
    g, parts = corridor_with_rooms(0.1)
    labels = segment_rooms(g, resolution=0.1, method=method)
    assert labels.max() == 5
    found = [majority(labels, p) for p in parts]
    assert sorted(i for i, _ in found) == [1, 2, 3, 4, 5]
    assert all(f > 0.95 for _, f in found), found


def test_parameters_are_in_metres_not_cells():
    coarse, parts = corridor_with_rooms(0.1)
    fine = np.kron(coarse, np.ones((2, 2), np.int8))  # the same building at 0.05 m/cell
    a = segment_rooms(coarse, resolution=0.1)
    b = segment_rooms(fine, resolution=0.05)
    assert a.max() == b.max() == 5
    # The same partition: each room of one is a room of the other on almost every cell.
    sub = b[::2, ::2]
    matched = [majority(sub, p)[0] for p in parts]
    assert sorted(matched) == [1, 2, 3, 4, 5]
    for part, rid in zip(parts, matched):
        assert np.mean(sub[part] == rid) > 0.97
    # Read at 0.4 m/cell the same cells make an 81 m x 29 m building with 3.6 m doors:
    # the answer must change, so the resolution is not ignored.
    assert not np.array_equal(segment_rooms(coarse, resolution=0.4), a)


def test_room_inside_unknown_space_and_degenerate_grids():
    g = np.full((60, 80), -1, np.int8)
    g[10:50, 20:60] = 0  # 4 m x 4 m seen, no walls seen
    labels = segment_rooms(g, resolution=0.1)
    assert labels.max() == 1 and np.array_equal(labels > 0, g == 0)
    for data in (np.full((5, 7), -1, np.int8), np.ones((3, 3), np.int8), np.zeros((1, 1), np.int8)):
        out = segment_rooms(data, resolution=0.1)
        assert out.dtype == np.int32 and out.shape == data.shape and out.max() == 0


def test_min_room_area_for_free_space_without_a_core():
    g = np.ones((5, 700), np.int8)
    g[1, 1:501] = 0  # a 1-cell strip of 500 cells = 1.25 m²: no core fits
    g[3, 1:101] = 0  # 100 cells = 0.25 m²
    labels = segment_rooms(g, resolution=0.05)
    assert labels.max() == 1
    np.testing.assert_array_equal(labels[1, 1:501], 1)
    np.testing.assert_array_equal(labels[3], 0)
    assert segment_rooms(g, resolution=0.05, min_room_area=2.0).max() == 0
    assert segment_rooms(g, resolution=0.05, min_room_area=0.2).max() == 2


# -- properties -----------------------------------------------------------------------------


@st.composite
def room_grids(draw, max_side: int = 48):
    """(grid, resolution): free rectangles carved out of walls or unknown, plus noise."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    g = np.full((h, w), draw(st.sampled_from([1, -1])), np.int8)
    for _ in range(draw(st.integers(0, 6))):
        r0, c0 = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        r1, c1 = draw(st.integers(r0, h)), draw(st.integers(c0, w))
        g[r0:r1, c0:c1] = 0
    n_noise = draw(st.integers(0, 20))
    cells = draw(st.lists(st.tuples(st.integers(0, h - 1), st.integers(0, w - 1)), max_size=n_noise))
    for r, c in cells:
        g[r, c] = draw(st.sampled_from([-1, 1]))
    return g, draw(st.sampled_from([0.05, 0.1, 0.2]))


@given(room_grids(), st.sampled_from(sorted(ROOM_METHODS)), st.booleans())
def test_property_labels_are_valid(case, method, split):
    g, res = case
    labels = segment_rooms(g, resolution=res, method=method, split_cores=split)
    check_label_invariants(g, labels, res)


@given(room_grids(max_side=30), st.sampled_from(sorted(ROOM_METHODS)), st.integers(0, 3))
def test_property_unknown_border_changes_nothing(case, method, pad):
    g, res = case
    labels = segment_rooms(g, resolution=res, method=method)
    padded = np.pad(g, ((pad, 2), (1, pad)), constant_values=-1)
    out = segment_rooms(padded, resolution=res, method=method)
    np.testing.assert_array_equal(out[pad : pad + g.shape[0], 1 : 1 + g.shape[1]], labels)


@given(occupancy_grids(max_side=30))
def test_property_random_occupancy_grids(grid):
    labels = segment_rooms(grid)
    check_label_invariants(np.asarray(grid.data), labels, grid.resolution)


def brute_room_at(labels: np.ndarray, rc: np.ndarray) -> list[set[int]]:
    """For each cell, the set of labels at the least distance (its own if labelled)."""
    rooms = np.argwhere(labels > 0)
    out = []
    for r, c in rc:
        if labels[r, c] > 0:
            out.append({int(labels[r, c])})
            continue
        d2 = (rooms[:, 0] - r) ** 2 + (rooms[:, 1] - c) ** 2
        near = rooms[d2 == d2.min()]
        out.append({int(labels[a, b]) for a, b in near})
    return out


@st.composite
def labels_and_cells(draw):
    """Sparse (H, W) int32 labels (mostly 0) and up to 12 cells of the grid."""
    h, w = draw(st.integers(1, 15)), draw(st.integers(1, 15))
    values = draw(st.lists(st.sampled_from([0, 0, 0, 0, 1, 2, 3]), min_size=h * w, max_size=h * w))
    cells = draw(st.lists(st.tuples(st.integers(0, h - 1), st.integers(0, w - 1)), max_size=12))
    return np.array(values, np.int32).reshape(h, w), cells


@given(labels_and_cells())
def test_property_room_at_is_the_nearest_room(case):
    labels, cells = case
    rc = np.array(cells, dtype=np.intp).reshape(-1, 2)
    got = room_at(labels, rc)
    assert got.dtype == np.int32 and got.shape == (rc.shape[0],)
    if not labels.any():
        np.testing.assert_array_equal(got, 0)
        return
    for g, allowed in zip(got.tolist(), brute_room_at(labels, rc)):
        assert g in allowed


def brute_scores(labels, gt, free):
    domain = (gt > 0) & free
    rec = []
    for g in np.unique(gt[domain]):
        room = domain & (gt == g)
        best = max([int((room & (labels == s)).sum()) for s in np.unique(labels[room]) if s > 0] or [0])
        rec.append(best / room.sum())
    prec = []
    for s in np.unique(labels[domain]):
        if s == 0:
            continue
        seg = domain & (labels == s)
        prec.append(max(int((seg & (gt == g)).sum()) for g in np.unique(gt[seg])) / seg.sum())
    return float(np.mean(rec)), (float(np.mean(prec)) if prec else 0.0)


small_labels = st.integers(1, 12).flatmap(
    lambda n: st.tuples(
        *[st.lists(st.integers(0, 4), min_size=n * 9, max_size=n * 9) for _ in range(2)],
        st.lists(st.booleans(), min_size=n * 9, max_size=n * 9),
    ).map(lambda t, n=n: tuple(np.array(v).reshape(n, 9) for v in t))
)


@given(small_labels)
def test_property_scores_match_a_direct_count(case):
    labels, gt, free = case
    free = free.astype(bool)
    if not ((gt > 0) & free).any():
        with pytest.raises(ValueError, match="nothing to score"):
            room_segmentation_scores(labels, gt, free=free)
        return
    got = room_segmentation_scores(labels, gt, free=free)
    assert got == pytest.approx(brute_scores(labels, gt, free))
    # Renaming rooms changes nothing.
    perm = np.array([0, 7, 3, 9, 2])
    assert room_segmentation_scores(perm[labels], perm[gt], free=free) == pytest.approx(got)


@given(small_labels, st.integers(0, 2**32 - 1))
def test_property_tracker_undoes_a_renaming(case, seed):
    labels = case[0].astype(np.int32)
    first = track_rooms(labels)
    # A new track numbers the rooms 1..n in label order.
    ids = np.unique(labels[labels > 0])
    np.testing.assert_array_equal(first.labels, np.where(labels > 0, np.searchsorted(ids, labels) + 1, 0))
    assert first.next_id == ids.size + 1
    rng = np.random.default_rng(seed)
    perm = np.concatenate([[0], rng.permutation(np.arange(1, 5)) + 10])
    again = track_rooms(perm[labels], first)
    np.testing.assert_array_equal(again.labels, first.labels)
    assert again.next_id == first.next_id


# -- stable IDs: known answers ----------------------------------------------------------


def test_tracker_split_merge_and_retired_ids():
    old = track_rooms(np.array([[1, 1, 1, 1, 0, 2, 2, 0, 3, 3]]))
    assert old.labels.tolist() == [[1, 1, 1, 1, 0, 2, 2, 0, 3, 3]] and old.next_id == 4
    # Room 1 splits (the part with the larger overlap keeps its ID), rooms 2 and 3 merge
    # (equal overlaps: the lower old ID wins, 3 is retired), and a new room appears.
    new = track_rooms(np.array([[5, 5, 5, 6, 0, 7, 7, 7, 7, 7, 8, 8]]), old)
    assert new.labels.tolist() == [[1, 1, 1, 4, 0, 2, 2, 2, 2, 2, 5, 5]]
    assert new.next_id == 6
    # Room 3 was retired: when something reappears there it gets a fresh ID, not 3.
    later = track_rooms(np.array([[1, 1, 1, 2, 0, 3, 3, 0, 4, 4, 5, 5]]), new)
    assert later.labels.tolist() == [[1, 1, 1, 4, 0, 2, 2, 0, 6, 6, 5, 5]]
    assert later.next_id == 7


def test_tracker_min_overlap_and_offset():
    old = track_rooms(np.array([[1, 1, 1, 1, 1, 1, 1, 1, 1, 1]]))
    # Overlap 2 of the smaller room's 2 cells: a match whatever min_overlap.
    assert track_rooms(np.array([[0, 0, 0, 0, 0, 0, 0, 0, 4, 4]]), old).labels.max() == 1
    # A 10-cell segment sharing 3 cells with a 10-cell room: 0.3 of the smaller.
    shifted = np.zeros((1, 17), np.int32)
    shifted[0, 7:17] = 9
    assert track_rooms(shifted, old, min_overlap=0.3).labels.max() == 1
    assert track_rooms(shifted, old, min_overlap=0.31).labels.max() == 2
    # The grid grew by 7 columns at the low side: the same room.
    assert track_rooms(shifted, old, offset=(0, 7), min_overlap=1.0).labels.max() == 1
    # Old row 0 is new row 3, outside the new 3-row grid: nothing overlaps, a new room.
    assert track_rooms(np.full((3, 10), 2), old, offset=(3, 0)).labels.max() == 2


def test_room_track_is_read_only_and_checked():
    labels = np.array([[0, 1], [2, 2]], np.int32)
    track = RoomTrack(labels=labels, next_id=3)
    assert labels.flags.writeable and not track.labels.flags.writeable
    with pytest.raises(ValueError, match="next_id must be >= 1 and > labels.max\\(\\) = 2, got 2"):
        RoomTrack(labels=labels, next_id=2)
    with pytest.raises(TypeError, match="next_id must be an int, got 3.0"):
        RoomTrack(labels=labels, next_id=3.0)


# -- room_at and scores: known answers --------------------------------------------------


def test_room_at_known_answers():
    labels = np.zeros((5, 7), np.int32)
    labels[0:2, 0:2] = 1
    labels[3:5, 5:7] = 2
    rc = np.array([[0, 0], [4, 6], [2, 2], [3, 4], [0, 6], [4, 0]])
    np.testing.assert_array_equal(room_at(labels, rc), [1, 2, 1, 2, 2, 1])
    assert room_at(labels, np.zeros((0, 2), np.intp)).shape == (0,)
    np.testing.assert_array_equal(room_at(np.zeros((3, 3), np.int32), [[1, 1], [0, 2]]), [0, 0])


def test_scores_known_answers():
    gt = np.array([[1, 1, 1, 1, 2, 2, 0, 3]])
    # Perfect, with a different numbering.
    assert room_segmentation_scores(np.array([[4, 4, 4, 4, 1, 1, 0, 2]]), gt) == (1.0, 1.0)
    # Room 3 unlabelled; a segment outside every GT room is ignored.
    r, p = room_segmentation_scores(np.array([[1, 1, 1, 1, 2, 2, 5, 0]]), gt)
    assert r == pytest.approx(2 / 3) and p == 1.0
    # Restricted to free cells: the unlabelled cell of room 3 is not free.
    free = np.array([[True] * 7 + [False]])
    r, p = room_segmentation_scores(np.array([[1, 1, 2, 2, 2, 2, 0, 0]]), gt, free=free)
    assert r == pytest.approx((0.5 + 1.0) / 2) and p == pytest.approx((1.0 + 0.5) / 2)
    assert room_segmentation_scores(np.zeros((1, 8), np.int32), gt) == (0.0, 0.0)


def test_gt_labels_from_image(tmp_path):
    img = np.full((20, 30), 255, np.uint8)  # top row first, as stored
    img[:, 14] = 0  # a black line splits the plan in two
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0
    img[2:4, 20:22] = 0
    img[10, 20] = 0
    img[9:12, 5] = 128  # grey: not white, still inside the left room's outline
    img[16:19, 25:28] = 0
    img[17, 26] = 255  # a 1-pixel speck inside a black box: dropped
    path = tmp_path / "plan_gt_segmentation.png"
    Image.fromarray(np.dstack([img, img, img])).save(path)
    gt = gt_labels_from_image(path, 0.1, min_room_area=0.05)
    assert gt.dtype == np.int32 and gt.shape == (20, 30)
    assert gt.max() == 2
    flipped = np.flipud(img)
    assert np.all((gt > 0) == ((flipped == 255) & (gt > 0)))
    assert gt[1, 1] != gt[1, 20] and gt[1, 1] > 0 and gt[1, 20] > 0
    assert gt[20 - 1 - 17, 26] == 0  # the speck, bottom row first
    assert gt_labels_from_image(path, 0.1, min_room_area=0.01).max() == 3
    assert gt_labels_from_image(path, 0.1, min_room_area=10.0).max() == 0


# -- bad input ------------------------------------------------------------------------------


GOOD = walled(8, 8)
GOOD.flags.writeable = False  # shared by the parametrisation below: nobody may change it


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"grid": GOOD.astype(float)}, TypeError, "grid must have an integer dtype.*float64"),
        ({"grid": GOOD.astype(bool)}, TypeError, "grid must have an integer dtype.*bool"),
        ({"grid": GOOD.tolist()}, TypeError, "grid must be an OccupancyGrid.*list"),
        ({"grid": GOOD * 2}, ValueError, r"grid values must be .*got \[2\]"),
        ({"grid": GOOD - 3}, ValueError, r"grid values must be .*got \[-3, -2\]"),
        ({"grid": GOOD[0]}, ValueError, r"grid must be a non-empty 2-D .*got shape \(8,\)"),
        ({"grid": np.zeros((0, 4), np.int8)}, ValueError, r"got shape \(0, 4\)"),
        ({"resolution": None}, TypeError, "resolution .* is required.*got resolution=None"),
        ({"resolution": 0.0}, ValueError, r"resolution must be > 0 \[m\], got 0.0"),
        ({"resolution": -0.05}, ValueError, r"resolution must be > 0 \[m\], got -0.05"),
        ({"resolution": float("nan")}, ValueError, "resolution must be finite, got nan"),
        ({"resolution": "0.1"}, TypeError, "resolution must be a real number, got '0.1'"),
        ({"method": "voronoi"}, ValueError, "method must be one of .*got 'voronoi'"),
        ({"min_core_area": 0.0}, ValueError, r"min_core_area must be > 0 \[m²\], got 0.0"),
        ({"max_core_area": -1}, ValueError, r"max_core_area must be > 0 \[m²\], got -1.0"),
        ({"min_core_area": 5.0, "max_core_area": 2.0}, ValueError, "min_core_area=5.0, max_core_area=2.0"),
        ({"min_room_area": 0}, ValueError, r"min_room_area must be > 0 \[m²\], got 0.0"),
        ({"split_cores": "yes"}, TypeError, "split_cores must be a bool, got 'yes'"),
    ],
)
def test_segment_rooms_bad_input(kwargs, error, match):
    args = {"grid": GOOD, "resolution": 0.1, **kwargs}
    grid = args.pop("grid")
    with pytest.raises(error, match=match):
        segment_rooms(grid, **args)


def test_segment_rooms_grid_resolution_conflict():
    occ = OccupancyGrid(data=GOOD, resolution=0.1)
    with pytest.raises(ValueError, match="resolution=0.05 .* contradicts grid.resolution=0.1"):
        segment_rooms(occ, resolution=0.05)


@pytest.mark.parametrize(
    ("labels", "rc", "error", "match"),
    [
        (np.zeros((3, 3), np.int32), [[3, 0]], ValueError, r"rc must lie inside the grid of shape \(3, 3\), got cells \[\[3, 0\]\]"),
        (np.zeros((3, 3), np.int32), [[0, -1]], ValueError, r"got cells \[\[0, -1\]\]"),
        (np.zeros((3, 3), np.int32), [[0.5, 1.0]], TypeError, "rc must hold integer cell indices, got dtype float64"),
        (np.zeros((3, 3), np.int32), [1, 2, 3], ValueError, r"rc must have shape \(N, 2\).*got shape \(3,\)"),
        (-np.ones((3, 3), np.int32), [[0, 0]], ValueError, "labels must be >= 0 .*got minimum -1"),
        (np.zeros((3, 3)), [[0, 0]], TypeError, "labels must have an integer dtype .*got dtype float64"),
        (np.zeros(3, np.int32), [[0, 0]], ValueError, r"labels must be a non-empty 2-D .*got shape \(3,\)"),
    ],
)
def test_room_at_bad_input(labels, rc, error, match):
    with pytest.raises(error, match=match):
        room_at(labels, rc)


def test_scores_and_tracker_bad_input():
    a = np.ones((2, 2), np.int32)
    with pytest.raises(ValueError, match=r"same shape, got \(2, 2\) and \(2, 3\)"):
        room_segmentation_scores(a, np.ones((2, 3), np.int32))
    with pytest.raises(ValueError, match="nothing to score"):
        room_segmentation_scores(a, np.zeros((2, 2), np.int32))
    with pytest.raises(TypeError, match="free must be a boolean numpy array"):
        room_segmentation_scores(a, a, free=np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"free must have shape \(2, 2\), got shape \(1, 2\)"):
        room_segmentation_scores(a, a, free=np.ones((1, 2), bool))
    with pytest.raises(TypeError, match="gt_labels must have an integer dtype"):
        room_segmentation_scores(a, a.astype(float))
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match=f"min_overlap must lie in \\(0, 1\\], got {bad}"):
            track_rooms(a, min_overlap=bad)
    for offset in ((1,), (0.5, 0), "ab", (True, 0)):
        with pytest.raises(ValueError, match="offset must be a pair of ints"):
            track_rooms(a, offset=offset)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="previous must be a RoomTrack or None, got ndarray"):
        track_rooms(a, a)  # type: ignore[arg-type]


@given(labels_and_cells(), st.data())
def test_property_room_at_follows_labels_changed_in_place(case, data):
    """room_at keeps the last distance transform; labels edited in place must not reuse it."""
    labels, cells = case
    rc = np.array(cells, dtype=np.intp).reshape(-1, 2)
    room_at(labels, rc)
    flat = labels.reshape(-1)
    for i in data.draw(st.lists(st.integers(0, flat.size - 1), min_size=1, max_size=5)):
        flat[i] = data.draw(st.sampled_from([0, 1, 4]))
    got = room_at(labels, rc)
    if not labels.any():
        np.testing.assert_array_equal(got, 0)
        return
    for g, allowed in zip(got.tolist(), brute_room_at(labels, rc)):
        assert g in allowed
