"""The procedural house generator: determinism, validity, speed, parameters."""

from __future__ import annotations

import numpy as np
import pytest

from semsearch.sim import DEFAULT_ROOM_TYPES, generate_house
from semsearch.sim.procthor import _table

from .checks import check_doors, check_objects, check_reachable, check_walls_block

SEEDS = list(range(12))


def same_world(a, b) -> bool:
    return (
        np.array_equal(a.occupancy.data, b.occupancy.data)
        and np.array_equal(a.rooms, b.rooms)
        and np.array_equal(a.doors, b.doors)
        and a.room_types == b.room_types
        and a.objects == b.objects
    )


def test_same_seed_same_world_different_seeds_differ():
    a = generate_house(np.random.default_rng(42))
    b = generate_house(np.random.default_rng(42))
    assert same_world(a, b)
    assert same_world(generate_house(42), a)  # an int seeds default_rng
    c = generate_house(np.random.default_rng(43))
    assert not same_world(a, c)
    assert not np.array_equal(a.occupancy.data.shape, c.occupancy.data.shape) or not np.array_equal(
        a.occupancy.data, c.occupancy.data
    )
    # The Generator state, not just the seed: advancing it changes the house.
    g = np.random.default_rng(42)
    g.random()
    assert not same_world(generate_house(g), a)


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_houses_are_valid(seed):
    w = generate_house(seed)
    # Rooms: the default types and a hallway joining them, one door per room onto it.
    assert sorted(w.room_types.values()) == sorted([*DEFAULT_ROOM_TYPES, "Hallway"])
    hall = next(k for k, v in w.room_types.items() if v == "Hallway")
    pairs = check_doors(w)
    assert len(pairs) == 4
    assert all(hall in p and p[0] != p[1] for p in pairs)
    assert {p[0] if p[1] == hall else p[1] for p in pairs} == set(w.room_types) - {hall}
    # Walls block away from the doors: every room rectangle's edges, as the labels give them.
    walls = []
    for k in w.room_types:
        rc = np.argwhere(w.rooms == k)
        lo = w.occupancy.cell_to_world(rc.min(axis=0)[None])[0] - 0.5 * w.occupancy.resolution
        hi = w.occupancy.cell_to_world(rc.max(axis=0)[None])[0] + 0.5 * w.occupancy.resolution
        # The label stops at the wall band: the wall line is ~half a band beyond.
        lo, hi = lo - 0.05, hi + 0.05
        walls += [[lo, (hi[0], lo[1])], [(hi[0], lo[1]), hi], [hi, (lo[0], hi[1])], [(lo[0], hi[1]), lo]]
    assert check_walls_block(w, np.array(walls, float), w.doors) > 40
    # Objects: where they may be, seeable; everything reachable.
    check_objects(w)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        check_reachable(w, w.sample_start(rng))
    # The ensured television stands in the living room.
    living = next(k for k, v in w.room_types.items() if v == "LivingRoom")
    assert any(o.room_id == living for o in w.objects_of_class("Television"))
    # Objects belong where ProcTHOR's annotations (or houses) put them.
    table = _table()["types"]
    for o in w.objects:
        rt = w.room_types[o.room_id]
        e = table[o.cls]
        assert e["rooms"].get(rt, 0) >= 1 or e["observed"].get(rt, 0) > 0 or o.cls == "Television", (
            o.cls,
            rt,
        )


@pytest.mark.parametrize("n_rooms", [1, 2, 6])
def test_room_counts(n_rooms):
    w = generate_house(3, n_rooms=n_rooms)
    expected = n_rooms + (1 if n_rooms > 1 else 0)
    assert len(w.room_types) == expected
    assert len(w.doors) == (n_rooms if n_rooms > 1 else 0)
    check_reachable(w, w.sample_start(0))
    check_objects(w)


def test_room_types_ensure_density():
    w = generate_house(1, n_rooms=2, room_types=["Bathroom", "Bedroom"], ensure=("Toilet", "Television"))
    assert sorted(w.room_types.values()) == ["Bathroom", "Bedroom", "Hallway"]
    assert w.objects_of_class("Toilet") and w.objects_of_class("Television")
    bare = generate_house(1, density=0.0)
    # Only the ensured television and the stand it needs.
    assert sorted(o.cls for o in bare.objects) == ["TVStand", "Television"]
    none = generate_house(1, density=0.0, ensure=())
    assert none.objects == ()


def test_bad_parameters():
    with pytest.raises(ValueError, match="n_rooms must be an int >= 1, got 0"):
        generate_house(0, n_rooms=0)
    with pytest.raises(ValueError, match="room_types must list n_rooms=2"):
        generate_house(0, n_rooms=2, room_types=["Kitchen"])
    with pytest.raises(ValueError, match="ensure names the class 'Unicorn'"):
        generate_house(0, ensure=("Unicorn",))
    with pytest.raises(TypeError, match="ensure must be a sequence"):
        generate_house(0, ensure="Television")
    with pytest.raises(ValueError, match="density must be >= 0"):
        generate_house(0, density=-1.0)
    with pytest.raises(TypeError, match="rng must be"):
        generate_house("seed")
