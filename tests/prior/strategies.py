"""Hypothesis strategies shared by the prior's tests."""

from __future__ import annotations

from hypothesis import strategies as st

CLASSES = ("Bed", "Sink", "Toilet", "Towel", "Tv")


@st.composite
def room_datasets(draw, min_rooms=1, max_rooms=15):
    """Lists of (room_type, non-empty set of classes) over a small vocabulary."""
    n = draw(st.integers(min_rooms, max_rooms))
    return [
        (
            draw(st.sampled_from(["Bathroom", "Bedroom"])),
            draw(st.frozensets(st.sampled_from(CLASSES), min_size=1)),
        )
        for _ in range(n)
    ]
