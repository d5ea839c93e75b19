"""Issue 14: clean starts, the absent category, the failure classes, the stuck detector and
path overlap, each against an independent truth (brute force, hand-computed cases)."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from semsearch.eval.benchmark import BenchmarkResults, paired_spl, start_pose, world_family
from semsearch.eval.triage import (
    EPISODE_CLASSES,
    category_of,
    classify_episode,
    distance_to_region,
    path_overlap,
    stuck_intervals,
)
from semsearch.mapping import OccupancyGrid
from semsearch.sim import World, WorldObject
from semsearch.sim.simulator import traversable_mask, visibility_region


def _brute_geodesic(trav, start_rc, goal, res):
    """Textbook Dijkstra on the 8-connected grid (no corner cutting), pure Python."""
    h, w = trav.shape
    dist = {tuple(start_rc): 0.0}
    heap = [(0.0, tuple(start_rc))]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[(r, c)]:
            continue
        if goal[r, c] and trav[r, c]:
            return d * res
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w) or not trav[rr, cc]:
                    continue
                if dr and dc and not (trav[r + dr, c] and trav[r, c + dc]):
                    continue
                nd = d + (math.sqrt(2.0) if dr and dc else 1.0)
                if nd < dist.get((rr, cc), math.inf):
                    dist[(rr, cc)] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
    return math.inf


def _wall_world() -> World:
    """A 10 m x 4 m box, 0.1 m cells, split by a wall at x = 5 m open above y = 3 m; a
    television at (8, 1) m on the right: the geodesic to its view goes round the wall."""
    occ = np.zeros((40, 100), np.int8)
    occ[0, :] = occ[-1, :] = 1
    occ[:, 0] = occ[:, -1] = 1
    occ[:30, 49:51] = 1
    tv = WorldObject(id=1, cls="Television", xy=(8.0, 1.0), room_id=1)
    return World(occupancy=OccupancyGrid(data=occ, resolution=0.1), rooms=np.where(occ == 0, 1, 0),
                 room_types={1: "LivingRoom"}, objects=(tv,), doors=np.zeros((0, 2, 2)), name="wall")


def test_clean_starts_keep_a_metre_of_geodesic_distance_checked_by_brute_force():
    world = _wall_world()
    tv = world.objects_of_class("Television")[0]
    trav = traversable_mask(world.occupancy, 0.18)
    region = visibility_region(world, tv)
    field = distance_to_region(world, "Television")
    res = world.occupancy.resolution
    close = 0
    for k in range(40):
        p = start_pose(world, "wall", k, "Television", rule="clean")
        q = start_pose(world, "wall", k, "Television")  # the paper rule: outside the region only
        rp = tuple(world.occupancy.world_to_cell(p[None, :2])[0])
        rq = tuple(world.occupancy.world_to_cell(q[None, :2])[0])
        assert field[rp] >= 1.0 and field[rq] > 0.0
        near = field[rq] < 1.0
        close += near
        if k < 4 or near:  # the field against brute force, on both rules' starts
            brute = _brute_geodesic(trav, rp, region, res)
            assert brute >= 1.0 - 1e-9 and field[rp] == pytest.approx(brute, abs=1e-9)
            assert field[rq] == pytest.approx(_brute_geodesic(trav, rq, region, res), abs=1e-9)
        if near:
            assert not np.array_equal(p, q)
    assert close > 0  # some paper-rule starts lie within a metre: the clean rule matters
    with pytest.raises(ValueError, match="rule"):
        start_pose(world, "wall", 0, "Television", rule="tidy")


def _walled_off_world() -> World:
    """A 3.4 m and a 2.4 m wide room, 3 m deep, with no door between them; a toilet in the
    smaller (right) one, so that starts (drawn in the largest component) cannot reach it."""
    res = 0.1
    occ = np.zeros((30, 62), np.int8)
    occ[0, :] = occ[-1, :] = 1
    occ[:, 0] = occ[:, -1] = 1
    occ[:, 35:37] = 1
    rooms = np.zeros(occ.shape, np.int32)
    rooms[1:-1, 1:35] = 1
    rooms[1:-1, 37:-1] = 2
    toilet = WorldObject(id=1, cls="Toilet", xy=(4.6, 1.5), room_id=2)
    return World(occupancy=OccupancyGrid(data=occ, resolution=res), rooms=rooms,
                 room_types={1: "LivingRoom", 2: "Bathroom"}, objects=(toilet,),
                 doors=np.zeros((0, 2, 2)), name="walled")


def test_a_walled_off_target_is_absent_and_the_oracle_fails_it_correctly(tmp_path):
    from semsearch.eval.benchmark import EpisodeSpec, run_spec
    from semsearch.sim import save_scenario

    world = _walled_off_world()
    path = tmp_path / "walled.json"
    save_scenario(world, path)
    field = distance_to_region(world, "Toilet")
    # Every cell of the left room is cut off; the right room's cells reach the toilet.
    assert np.isinf(field[5:25, 3:33]).all() and np.isfinite(field[5:25, 40:58]).all()
    rows = [
        run_spec(EpisodeSpec(str(path), "Toilet", "oracle", k, 0, 30.0, "clean"), record_trace=False)
        for k in range(3)
    ]
    for r in rows:
        assert r["start"][0] < 3.5  # the left room
        assert r["shortest_path_length"] is None and r["category"] == "absent"
        assert r["status"] == "FAILED" and r["declared"] is None and r["failure"] == "correct_failed"
    (s,) = BenchmarkResults(rows=rows).family_summary()
    assert (s["absent"], s["reachable"], s["correct_failed"]) == (3, 0, 1.0)
    assert math.isnan(s["success_reachable"])
    # A start placed in the toilet's room is reachable: the category follows the truth.
    assert category_of(field[15, 45]) == "reachable"


def _row(**kw):
    base = {"success": False, "declared": None, "shortest_path_length": 4.0, "status": "EXPLORE",
            "reason": "time budget exhausted", "stuck_intervals": []}
    base.update(kw)
    return base


@pytest.mark.parametrize(
    ("row", "cls"),
    [
        (_row(success=True, declared={"class_name": "TV"}, reason=""), "success"),
        (_row(declared={"class_name": "Sofa"}, status="DONE", reason="declared class 'Sofa'"), "wrong_declaration"),
        (_row(shortest_path_length=None, status="FAILED", reason="ended with status 'FAILED'"), "correct_failed"),
        (_row(shortest_path_length=None), "absent_not_failed"),
        (_row(status="FAILED", reason="ended with status 'FAILED' without a declaration"), "false_failed"),
        (_row(), "timeout_exploring"),
        (_row(stuck_intervals=[[10.0, 45.0]]), "stuck"),
        (_row(stuck_intervals=[[10.0, 45.0]], status="FAILED", reason="ended"), "stuck"),
        (_row(status="DONE", reason="ended with status 'DONE' without a declaration"), "other"),
        ({"success": False, "declared": None, "shortest_path_length": 3.0, "status": "EXPLORE",
          "reason": "time budget exhausted"}, "timeout_exploring"),  # a row from before the fields
    ],
)
def test_failure_classes_of_synthetic_rows(row, cls):
    assert cls in EPISODE_CLASSES
    assert classify_episode(row) == cls


def test_category_of():
    assert category_of(2.0) == "reachable" and category_of(0.0) == "reachable"
    assert category_of(None) == "absent" and category_of(math.inf) == "absent"


def _track(xs, dt=0.1):
    t = np.arange(len(xs)) * dt
    return t, np.column_stack([xs, np.zeros(len(xs))])


def test_stuck_intervals_of_a_robot_that_stops_for_forty_seconds():
    t = np.round(np.arange(0, 700) * 0.1, 9)
    x = np.where(t < 10, t, np.where(t <= 50, 10.0, 10.0 + (t - 50)))
    xy = np.column_stack([x, np.zeros_like(x)])
    plan = np.ones(t.size, bool)
    (iv,) = stuck_intervals(t, xy, plan)
    # Windows [t, t + 30] s within 0.2 m of their first point: from just under 10 s (the
    # last 0.2 m of the approach) to just after 50 s (the first 0.2 m of leaving).
    assert 9.8 <= iv[0] <= 10.0 and 50.0 <= iv[1] <= 50.2
    # Moving without a plan is no stuck: a planless stretch in the middle leaves no 30 s window.
    plan[(t >= 20) & (t <= 25)] = False
    assert stuck_intervals(t, xy, plan) == []
    # Turning in place with a plan the whole minute is stuck the whole minute.
    still = np.zeros((601, 2))
    ts = np.arange(601) * 0.1
    assert stuck_intervals(ts, still, np.ones(601, bool)) == [(0.0, pytest.approx(60.0))]
    # A robot creeping at 0.01 m/s moves 0.3 m in 30 s: never stuck.
    assert stuck_intervals(ts, np.column_stack([0.01 * ts, 0 * ts]), np.ones(601, bool)) == []
    with pytest.raises(ValueError, match="agree"):
        stuck_intervals(ts, still[:-1], np.ones(601, bool))


def test_path_overlap_of_an_out_and_back_drive_is_hand_computed():
    out = np.linspace(0.0, 5.0, 501)
    xs = np.concatenate([out, out[::-1][1:]])
    xy = np.column_stack([xs, np.zeros_like(xs)])
    # (L - r / 2) / (2 L) for L = 5 m, r = 0.5 m (triage module docstring), to one sample.
    assert path_overlap(xy, radius=0.5, step=0.01) == pytest.approx((5 - 0.25) / 10, abs=0.002)
    assert path_overlap(xy[:501], radius=0.5) == 0.0  # one way: nothing re-driven
    theta = np.linspace(0, 1.5 * np.pi, 400)  # an arc of radius 3 m: gentle, never re-driven
    assert path_overlap(np.column_stack([3 * np.cos(theta), 3 * np.sin(theta)])) == 0.0
    assert path_overlap(np.zeros((1, 2))) == 0.0


def test_world_families():
    assert world_family("procedural:3") == "generated"
    assert world_family("r2v:/x/plans.jsonl:4") == "r2v"
    assert world_family("/a/zg_houses20_1.json") == "procthor_zg"
    assert world_family("/a/mq_hallway_0.json") == "procthor_mq"
    assert world_family("procthor:zg_houses20_0") == "procthor_zg"
    assert world_family("/cache/ipa_NLB.json") == "ipa"
    assert world_family("/home/me/flat.yaml") == "other"


def _srow(source, method, ok, spl, start=0, l_i=5.0, **kw):
    r = {"source": source, "target": "TV", "method": method, "start_index": start, "seed": 0,
         "success": ok, "spl": spl, "path_length": 8.0, "sim_time": 50.0, "planning_time": 1.0,
         "wall_time": 10.0, "shortest_path_length": l_i, "declared": {"x": 1} if ok else None,
         "status": "DONE" if ok else "EXPLORE", "reason": "" if ok else "time budget exhausted"}
    r.update(kw)
    return r


def test_family_tables_and_paired_spl_against_hand_computed_values():
    rows = [
        _srow("procedural:1", "full", True, 0.6, 0),
        _srow("procedural:1", "full", True, 0.4, 1),
        _srow("procedural:1", "full", False, 0.0, 2, l_i=None, status="FAILED", reason="ended"),
        _srow("procedural:1", "frontier", True, 0.3, 0),
        _srow("procedural:1", "frontier", False, 0.0, 1, stuck_intervals=[[1.0, 40.0]], path_overlap=0.5),
        _srow("procedural:1", "frontier", False, 0.0, 2, l_i=None),
        _srow("r2v:/p.jsonl:0", "full", False, 0.0, 0, declared={"x": 2}, status="DONE", reason="wrong"),
    ]
    res = BenchmarkResults(rows=rows)
    fam = {(r["family"], r["method"]): r for r in res.family_summary()}
    g = fam[("generated", "full")]
    assert (g["reachable"], g["absent"]) == (2, 1)
    assert g["success_reachable"] == 1.0 and g["spl_reachable"] == pytest.approx(0.5)
    assert g["correct_failed"] == 1.0 and g["wrong_declarations"] == 0.0
    f = fam[("generated", "frontier")]
    assert f["success_reachable"] == 0.5 and f["spl_reachable"] == pytest.approx(0.15)
    assert f["correct_failed"] == 0.0 and (f["n_stuck"], f["n_absent_not_failed"]) == (1, 1)
    assert f["stuck_episodes"] == 1.0 and f["path_overlap"] == 0.5  # the rows that have them
    assert fam[("r2v", "full")]["wrong_declarations"] == 1.0
    (p,) = paired_spl(rows)
    assert (p["family"], p["other"], p["pairs"]) == ("generated", "frontier", 2)
    assert p["difference"] == pytest.approx(((0.6 - 0.3) + (0.4 - 0.0)) / 2)
    md = res.to_markdown()
    assert "| generated | TV | frontier | 3 | 1 | 0 | 1 | 0 | 0 | 0 | 1 | 0 | 100% |" in md
    assert "| generated | frontier | 2 |" in md
    lines = res.to_csv().splitlines()
    assert len(lines) == 1 + 2 + 3  # header, the "all" rows, the per-family rows


@given(
    steps=hnp.arrays(np.float64, st.tuples(st.integers(2, 120), st.just(2)),
                     elements=st.floats(-0.3, 0.3, allow_nan=False)),
    plan=st.lists(st.booleans(), min_size=121, max_size=121),
)
def test_triage_invariants(steps, plan):
    xy = np.cumsum(steps, axis=0)
    t = np.arange(len(xy)) * 0.5
    ov = path_overlap(xy, radius=0.4, step=0.05)
    assert 0.0 <= ov <= 1.0
    ivs = stuck_intervals(t, xy, np.array(plan[: len(xy)]), window=5.0, min_motion=0.2)
    for (a, b), nxt in zip(ivs, [*ivs[1:], None]):
        assert t[0] <= a and b - a >= 5.0 - 1e-9 and b <= t[-1]
        if nxt is not None:
            assert b < nxt[0]  # sorted and disjoint
    # A robot that never has a plan is never stuck.
    assert stuck_intervals(t, xy, np.zeros(len(xy), bool), window=5.0) == []
