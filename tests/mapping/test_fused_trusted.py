"""The agent's per-frame fuse without validation builds the map the checked one builds."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from semsearch.mapping import FusedMap, MapObject, OccupancyGrid


@given(st.integers(0, 2**32 - 1), st.integers(0, 6), st.booleans())
def test_trusted_fuse_equals_fuse(seed, n_objects, with_rooms):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(1, 30, size=2)
    grid = OccupancyGrid(data=rng.integers(-1, 2, (h, w)).astype(np.int8), resolution=0.1, origin=(0.5, -1.0, 0.0))
    rooms = rng.integers(0, 4, (h, w)).astype(np.int32) if with_rooms else np.zeros((h, w), np.int32)
    classes = ("a", "b", "c")
    objs = tuple(
        MapObject(id=int(i), mean=rng.uniform(-1.0, 4.0, 2), cov=np.eye(2) * 0.01,
                  class_probs=rng.dirichlet(np.ones(3)))
        for i in rng.permutation(20)[:n_objects]
    )
    a = FusedMap.fuse(grid, objs, rooms, classes=classes, stamp=2.5)
    b = FusedMap._fuse_trusted(grid, objs, rooms, classes, 2.5)
    assert a == b
    assert [o.room_id for o in a.objects] == [o.room_id for o in b.objects]
    assert not b.rooms.flags.writeable and b.stamp == 2.5 and b.classes == classes
