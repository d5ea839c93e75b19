"""Localization in a known map: Simulator(known_map=...) and World.with_objects_moved (#17)."""

from __future__ import annotations

import numpy as np
import pytest

from semsearch import Command
from semsearch.mapping import OccupancyGrid
from semsearch.sim import Simulator, generate_house
from semsearch.sim.procthor import _table
from semsearch.sim.simulator import visibility_region
from semsearch.sim.slam import LogOddsMapper, SlamConfig
from tests.sim._worlds import two_room_world


def test_the_first_frame_publishes_the_saved_map():
    world = two_room_world()
    sim = Simulator(world, (0.4, 2.5, 0.0), rng=0, target="Television", known_map=world.occupancy)
    obs = sim.reset()
    np.testing.assert_array_equal(obs.grid.data, world.occupancy.data)
    fresh = Simulator(world, (0.4, 2.5, 0.0), rng=0, target="Television").reset()
    assert (fresh.grid.data == -1).mean() > 0.3  # from scratch most of it is unknown


def test_scans_keep_updating_a_saved_map():
    """A box the saved map shows on the floor, in sight of the robot, is gone: the scans
    clear it (as slam_toolbox's localization mode keeps mapping), while the rest of the
    saved map stays."""
    world = two_room_world()
    stale = world.occupancy.data.copy()
    stale[28:32, 38:42] = 1  # a 0.2 m box at (2.0, 1.5) that is not there
    sim = Simulator(world, (1.0, 1.5, 0.0), rng=0, target="Television",
                    known_map=world.occupancy.with_data(stale))
    obs = sim.reset()
    assert (obs.grid.data[28:32, 38:42] == 1).any()
    for _ in range(40):
        obs, _ = sim.step(Command(v=0.0, omega=0.0))
    assert (obs.grid.data[28:32, 38:42] == 0).all()
    far = world.occupancy.data[:, 70:] != obs.grid.data[:, 70:]  # the other room, out of sight
    assert far.mean() < 0.02


def test_a_saved_map_of_another_extent_is_placed_in_the_same_frame():
    world = two_room_world()
    occ = world.occupancy
    crop = OccupancyGrid(data=occ.data[10:50, 20:100], resolution=occ.resolution,
                         origin=(20 * occ.resolution, 10 * occ.resolution, 0.0))
    m = LogOddsMapper(occ, SlamConfig(), known_map=crop)
    got = m.grid().data
    np.testing.assert_array_equal(got[10:50, 20:100], occ.data[10:50, 20:100])
    outside = np.ones(occ.shape, bool)
    outside[10:50, 20:100] = False
    assert (got[outside] == -1).all()


def test_known_map_must_be_a_grid():
    with pytest.raises(TypeError, match="known_map must be an OccupancyGrid or None"):
        Simulator(two_room_world(), (0.4, 2.5, 0.0), target="Television", known_map=np.zeros((3, 3)))


def _plausible(cls, room_type):
    e = _table()["types"][cls]
    return int(e["rooms"].get(room_type, 0)) >= 1 or int(e["observed"].get(room_type, 0)) >= 3


@pytest.mark.parametrize("seed", range(4))
def test_a_moved_object_is_in_another_plausible_room_and_seen_from_navigable_space(seed):
    world = generate_house(seed)
    moved = world.with_objects_moved(np.random.default_rng(seed), classes=["Television"])
    before = {o.id: o for o in world.objects}
    after = {o.id: o for o in moved.objects}
    assert before.keys() == after.keys()
    tvs = [i for i, o in before.items() if o.cls == "Television"]
    for i in tvs:
        new, old = after[i], before[i]
        assert new.room_id != old.room_id
        rtype = moved.room_types[new.room_id]
        others = {moved.room_types[r] for r in moved.room_types if r != old.room_id}
        assert _plausible("Television", rtype) or not any(_plausible("Television", t) for t in others)
        assert moved.rooms[tuple(moved.occupancy.world_to_cell(new.xy)[0])] in (new.room_id, 0)
        assert (visibility_region(moved, new) & moved.navigable_mask()).any()
        if new.parent:
            host = after[new.parent]
            assert host.obstacle and host.room_id == new.room_id
            assert host.cls in _table()["types"]["Television"]["on"]
    for i in before.keys() - set(tvs):
        assert after[i] == before[i]
    np.testing.assert_array_equal(moved.occupancy.data, world.occupancy.data)
    again = world.with_objects_moved(np.random.default_rng(seed), classes=["Television"])
    assert again.objects == moved.objects


def test_fraction_moves_a_share_of_the_objects():
    world = generate_house(0)
    cls = next(c for c in sorted({o.cls for o in world.objects})
               if len(world.objects_of_class(c)) >= 3 and not world.objects_of_class(c)[0].obstacle)
    n = len(world.objects_of_class(cls))
    moved = world.with_objects_moved(np.random.default_rng(1), classes=[cls], fraction=1.0 / n)
    changed = [o for o, p in zip(world.objects, moved.objects) if not np.array_equal(o.xy, p.xy)]
    assert len(changed) == 1 and changed[0].cls == cls


def test_bad_moves_name_the_field():
    world = two_room_world()
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="name no object"):
        world.with_objects_moved(rng, classes=["Laptop"])
    with pytest.raises(ValueError, match=r"\['Sofa'\] are floor obstacles"):
        world.with_objects_moved(rng, classes=["Sofa"])
    with pytest.raises(ValueError, match="fraction must lie in"):
        world.with_objects_moved(rng, classes=["Television"], fraction=0.0)
    with pytest.raises(TypeError, match="classes must be a sequence"):
        world.with_objects_moved(rng, classes="Television")
