"""Co-occurrence counts and the paper's Lidstone estimate."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from semsearch.prior import cooccurrence_counts, lidstone

from .strategies import CLASSES, room_datasets

ROOMS = [
    ("Bathroom", {"Toilet", "Sink", "Towel"}),
    ("Bathroom", {"Toilet", "Sink"}),
    ("Bathroom", ["Toilet", "Toilet"]),  # duplicates count once per room
    ("Kitchen", {"Sink", "Fridge"}),
]


def test_counts_by_hand():
    n_pair, n_single, classes = cooccurrence_counts(ROOMS)
    assert classes == ("Fridge", "Sink", "Toilet", "Towel")
    np.testing.assert_array_equal(n_single, [1, 3, 3, 1])
    expected = np.array(
        [
            [1, 1, 0, 0],  # Fridge
            [1, 3, 2, 1],  # Sink
            [0, 2, 3, 1],  # Toilet
            [0, 1, 1, 1],  # Towel
        ],
        dtype=float,
    )
    np.testing.assert_array_equal(n_pair, expected)


def test_counts_vocabulary_and_room_type_filter():
    n_pair, n_single, classes = cooccurrence_counts(ROOMS, ["Towel", "Toilet", "Bed"])
    assert classes == ("Towel", "Toilet", "Bed")
    np.testing.assert_array_equal(n_single, [1, 3, 0])
    np.testing.assert_array_equal(n_pair[0], [1, 1, 0])
    _, n_single, classes = cooccurrence_counts(ROOMS, room_type="Kitchen")
    assert classes == ("Fridge", "Sink")
    np.testing.assert_array_equal(n_single, [1, 1])


def test_soft_rooms_give_expected_counts():
    rooms = [("Bathroom", {"Toilet": 1.0, "Towel": 0.5}), ("Bathroom", {"Towel": 0.25})]
    n_pair, n_single, classes = cooccurrence_counts(rooms)
    assert classes == ("Toilet", "Towel")
    np.testing.assert_allclose(n_single, [1.0, 0.75])
    np.testing.assert_allclose(n_pair, [[1.0, 0.5], [0.5, 0.75]])


def test_lidstone_by_hand():
    n_pair, n_single, _ = cooccurrence_counts(ROOMS)
    p = lidstone(n_pair, n_single, alpha=0.5)
    # |C| = 4: p(Towel | Toilet) = (1 + 0.5) / (3 + 0.5 * 4) = 0.3
    assert p[3, 2] == pytest.approx(0.3)
    # p(Fridge | Toilet) = (0 + 0.5) / (3 + 2) = 0.1
    assert p[0, 2] == pytest.approx(0.1)
    # p(Toilet | Toilet) = (3 + 0.5) / (3 + 2) = 0.7
    assert p[2, 2] == pytest.approx(0.7)
    # alpha = 0 is the plain frequency N(c_i, c_j) / N(c_j).
    np.testing.assert_allclose(lidstone(n_pair, n_single, 0.0), n_pair / n_single[None, :])


def test_lidstone_column_sums_follow_the_documented_normalisation():
    n_pair, n_single, _ = cooccurrence_counts(ROOMS)
    c = len(n_single)
    p = lidstone(n_pair, n_single, alpha=1.0)
    sums = (n_pair.sum(axis=0) + c) / (n_single + c)
    np.testing.assert_allclose(p.sum(axis=0), sums)
    assert np.all(p.sum(axis=0) >= 1.0)
    # One class per room: the categorical reading holds and columns sum to one.
    n_pair, n_single, _ = cooccurrence_counts([("A", {"x"}), ("A", {"y"}), ("B", {"x"})])
    np.testing.assert_allclose(lidstone(n_pair, n_single, alpha=1.0).sum(axis=0), [1.0, 1.0])


@given(room_datasets(), st.floats(0.01, 10.0))
def test_lidstone_in_unit_interval(rooms, alpha):
    n_pair, n_single, classes = cooccurrence_counts(rooms, CLASSES)
    assert np.array_equal(n_pair, n_pair.T)
    np.testing.assert_array_equal(np.diag(n_pair), n_single)
    assert np.all(n_pair <= n_single[None, :])
    # Independent count: rooms holding both classes.
    for i, a in enumerate(classes):
        for j, b in enumerate(classes):
            assert n_pair[i, j] == sum(a in s and b in s for _, s in rooms)
    p = lidstone(n_pair, n_single, alpha)
    assert np.all((p >= 0.0) & (p <= 1.0))


def test_empty_dataset_is_an_error():
    with pytest.raises(ValueError, match="at least one"):
        cooccurrence_counts([])
    with pytest.raises(ValueError, match="no room of room_type 'Garage'"):
        cooccurrence_counts(ROOMS, room_type="Garage")
    with pytest.raises(ValueError, match="every room is empty"):
        cooccurrence_counts([("A", set())])


@pytest.mark.parametrize(
    ("rooms", "error", "match"),
    [
        ([("A", {"x", 3})], TypeError, r"rooms\[0\]\[1\] element must be a class name \(str\), got 3"),
        ([("A", "Toilet")], TypeError, "got the string 'Toilet'"),
        ([(3, {"x"})], TypeError, r"rooms\[0\]\[0\] \(room_type\)"),
        ([("A", {"x"}, 1)], TypeError, r"rooms\[0\] must be a pair"),
        ([("A", {"x": 1.5})], ValueError, r"presence probability in \[0, 1\], got 1.5"),
        ("Toilet", TypeError, "rooms must be an iterable"),
        ([("A", {""})], ValueError, "non-empty class name"),
    ],
)
def test_bad_rooms(rooms, error, match):
    with pytest.raises(error, match=match):
        cooccurrence_counts(rooms)


def test_bad_classes():
    with pytest.raises(ValueError, match="duplicates"):
        cooccurrence_counts(ROOMS, ["Sink", "Sink"])
    with pytest.raises(TypeError, match=r"classes\[1\]"):
        cooccurrence_counts(ROOMS, ["Sink", 1])


def test_lidstone_bad_input():
    n_pair, n_single, _ = cooccurrence_counts(ROOMS)
    with pytest.raises(ValueError, match="alpha must be >= 0.*got -1.0"):
        lidstone(n_pair, n_single, -1.0)
    with pytest.raises(TypeError, match="alpha must be a real number"):
        lidstone(n_pair, n_single, "1")
    with pytest.raises(ValueError, match="N_pair must have shape"):
        lidstone(n_pair[:2], n_single, 1.0)
    with pytest.raises(ValueError, match="exceeds N_single"):
        lidstone(n_pair + np.eye(4), n_single, 1.0)
    with pytest.raises(ValueError, match="counts >= 0"):
        lidstone(-n_pair, n_single, 1.0)
    with pytest.raises(ValueError, match="0/0"):
        lidstone(np.zeros((2, 2)), np.zeros(2), 0.0)
