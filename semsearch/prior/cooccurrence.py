"""Co-occurrence counts over rooms and the paper's Lidstone estimate (eq. "lidstone").

A *room* is a pair ``(room_type, classes)``: ``room_type`` a non-empty string (``"Kitchen"``)
and ``classes`` the object classes present in the room, either a set (or any iterable) of
strings, or a mapping ``class -> presence probability`` in [0, 1] for rooms whose content is
only partly known. Counts are over rooms, not objects: two sinks in one bathroom count once.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._validation import _short, check_finite_scalar

__all__ = ["Room", "cooccurrence_counts", "lidstone"]

#: One labelled room: ``(room_type, classes)`` with ``classes`` a set of class names or a
#: mapping class name -> presence probability in [0, 1].
Room = tuple[str, Iterable[str] | Mapping[str, float]]


def check_alpha(alpha: Any, *, strict: bool = False) -> float:
    """``alpha`` as a float, or raise unless it is finite and >= 0 (> 0 with ``strict``)."""
    out = check_finite_scalar("alpha", alpha)
    if out < 0.0 or (strict and out == 0.0):
        want = "> 0" if strict else ">= 0"
        raise ValueError(f"alpha must be {want} (a Lidstone pseudo-count), got {out!r}")
    return out


def check_class_name(name: str, value: Any) -> str:
    """Return ``value`` if it is a non-empty string, else raise naming ``name``."""
    if not isinstance(value, str):
        raise TypeError(
            f"{name} must be a class name (str), got {_short(value)} ({type(value).__name__})"
        )
    if not value:
        raise ValueError(f"{name} must be a non-empty class name, got {value!r}")
    return value


def parse_room(index: int, room: Any) -> tuple[str, dict[str, float]]:
    """Validate one room; return its type and a ``class -> presence probability`` dict."""
    if isinstance(room, (str, bytes)) or not isinstance(room, Sequence) or len(room) != 2:
        raise TypeError(
            f"rooms[{index}] must be a pair (room_type, classes), got {_short(room)}"
        )
    room_type, classes = room
    if not isinstance(room_type, str) or not room_type:
        raise TypeError(
            f"rooms[{index}][0] (room_type) must be a non-empty str, got {_short(room_type)}"
        )
    if isinstance(classes, (str, bytes)):
        raise TypeError(
            f"rooms[{index}][1] must be a set of class names or a mapping class -> "
            f"probability, got the string {classes!r}"
        )
    presence: dict[str, float] = {}
    if isinstance(classes, Mapping):
        for name, p in classes.items():
            check_class_name(f"rooms[{index}][1] key", name)
            prob = check_finite_scalar(f"rooms[{index}][1][{name!r}]", p)
            if not 0.0 <= prob <= 1.0:
                raise ValueError(
                    f"rooms[{index}][1][{name!r}] must be a presence probability in [0, 1], "
                    f"got {prob!r}"
                )
            presence[name] = prob
    else:
        try:
            items = list(classes)
        except TypeError:
            raise TypeError(
                f"rooms[{index}][1] must be a set of class names or a mapping class -> "
                f"probability, got {_short(classes)}"
            ) from None
        for name in items:
            presence[check_class_name(f"rooms[{index}][1] element", name)] = 1.0
    return room_type, presence


def parse_rooms(rooms: Any) -> list[tuple[str, dict[str, float]]]:
    """Validate a room dataset; raise on an empty one."""
    if isinstance(rooms, (str, bytes, Mapping)):
        raise TypeError(
            f"rooms must be an iterable of (room_type, classes) pairs, got {_short(rooms)}"
        )
    try:
        items = list(rooms)
    except TypeError:
        raise TypeError(
            f"rooms must be an iterable of (room_type, classes) pairs, got {_short(rooms)}"
        ) from None
    if not items:
        raise ValueError("rooms must contain at least one (room_type, classes) pair, got 0 rooms")
    return [parse_room(i, room) for i, room in enumerate(items)]


def check_classes(classes: Any) -> tuple[str, ...]:
    """A class vocabulary: a non-empty sequence of distinct non-empty strings."""
    if isinstance(classes, (str, bytes)):
        raise TypeError(f"classes must be a sequence of class names, got the string {classes!r}")
    try:
        out = tuple(classes)
    except TypeError:
        raise TypeError(f"classes must be a sequence of class names, got {_short(classes)}") from None
    if not out:
        raise ValueError("classes must contain at least one class name, got 0")
    for i, name in enumerate(out):
        check_class_name(f"classes[{i}]", name)
    if len(set(out)) != len(out):
        dup = sorted({c for c in out if out.count(c) > 1})
        raise ValueError(f"classes must be distinct, got duplicates {dup}")
    return out


def presence_matrix(
    parsed: Sequence[tuple[str, Mapping[str, float]]], classes: Sequence[str]
) -> NDArray[np.float64]:
    """``(R, C)`` presence probabilities of the classes (columns) in the rooms (rows)."""
    index = {c: i for i, c in enumerate(classes)}
    x = np.zeros((len(parsed), len(classes)), dtype=np.float64)
    for r, (_, presence) in enumerate(parsed):
        for name, p in presence.items():
            j = index.get(name)
            if j is not None:
                x[r, j] = p
    return x


def counts_from_presence(
    x: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Expected pair and single counts of a ``(R, C)`` presence matrix (independent entries)."""
    n_single = x.sum(axis=0)
    n_pair = x.T @ x
    np.fill_diagonal(n_pair, n_single)
    return n_pair, n_single


def cooccurrence_counts(
    rooms: Iterable[Room],
    classes: Sequence[str] | None = None,
    *,
    room_type: str | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[str, ...]]:
    """Count, over rooms, how often classes occur and co-occur.

    Parameters
    ----------
    rooms : iterable of (str, set of str or mapping str -> float)
        The labelled rooms ``(room_type, classes)``. A mapping gives each class's presence
        probability in the room; it contributes expected counts (entries independent).
    classes : sequence of str, optional
        The vocabulary, in the order of the output. Default: every class of ``rooms``,
        sorted. Classes of ``rooms`` that are not in ``classes`` are not counted.
    room_type : str, optional
        Count only the rooms of this type (default: all rooms).

    Returns
    -------
    N_pair : (C, C) ndarray of float64
        ``N_pair[i, j] = N(c_i, c_j)``, the number of rooms holding both ``c_i`` and ``c_j``;
        symmetric, with ``N_pair[i, i] = N_single[i]``.
    N_single : (C,) ndarray of float64
        ``N_single[j] = N(c_j)``, the number of rooms holding ``c_j``.
    classes : tuple of str
        The class of each row and column.

    Raises
    ------
    ValueError
        If ``rooms`` is empty (or has no room of ``room_type``), or a probability is
        outside [0, 1].
    TypeError
        If a room is not a ``(str, classes)`` pair or a class name is not a string.

    Notes
    -----
    These are the counts ``N(c_i, c_j)`` and ``N(c_j)`` of the paper's eq. "lidstone"
    (Qian, Fu, Xiao, Section "Semantic Prior Knowledge"). With presence probabilities
    ``x[r, c]``, ``N_pair = x' x`` off the diagonal and ``N_single = sum_r x[r]``.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet", "Sink"}), ("Bathroom", {"Toilet"}),
    ...          ("Kitchen", {"Sink", "Fridge"})]
    >>> n_pair, n_single, classes = cooccurrence_counts(rooms)
    >>> classes
    ('Fridge', 'Sink', 'Toilet')
    >>> n_single.tolist()
    [1.0, 2.0, 2.0]
    >>> n_pair[2].tolist()  # Toilet with Fridge, Sink, Toilet
    [0.0, 1.0, 2.0]
    """
    parsed = parse_rooms(rooms)
    if room_type is not None:
        if not isinstance(room_type, str):
            raise TypeError(f"room_type must be a str or None, got {_short(room_type)}")
        parsed = [room for room in parsed if room[0] == room_type]
        if not parsed:
            raise ValueError(f"rooms has no room of room_type {room_type!r}")
    if classes is None:
        vocab = tuple(sorted({c for _, presence in parsed for c in presence}))
        if not vocab:
            raise ValueError("rooms hold no class at all: every room is empty")
    else:
        vocab = check_classes(classes)
    n_pair, n_single = counts_from_presence(presence_matrix(parsed, vocab))
    return n_pair, n_single, vocab


def lidstone(N_pair: Any, N_single: Any, alpha: float) -> NDArray[np.float64]:
    """The paper's Lidstone estimate ``P[i, j] = p(c_i | c_j)`` of co-occurrence.

    Parameters
    ----------
    N_pair : (C, C) array_like
        Co-occurrence counts ``N(c_i, c_j)`` >= 0, with ``N_pair[i, j] <= N_single[j]``.
    N_single : (C,) array_like
        Occurrence counts ``N(c_j)`` >= 0.
    alpha : float
        Smoothing pseudo-count, >= 0 (the paper's ``alpha in [0, inf)``). ``alpha = 0``
        needs every ``N_single[j] > 0``.

    Returns
    -------
    P : (C, C) ndarray of float64
        ``P[i, j] = (N(c_i, c_j) + alpha) / (N(c_j) + alpha |C|)``, each entry in [0, 1].

    Raises
    ------
    ValueError
        On bad shapes, negative or non-finite counts, ``N_pair[i, j] > N_single[j]``,
        ``alpha < 0``, or ``alpha = 0`` with a zero count ``N(c_j)`` (0 / 0).

    Notes
    -----
    Exactly eq. "lidstone" of Qian, Fu, Xiao. Its normalisation ``N(c_j) + alpha |C|`` is
    Lidstone's law for a *categorical* variable with ``|C|`` outcomes observed ``N(c_j)``
    times: "which class is the co-occurring object". A column sums to one only if
    ``sum_i N(c_i, c_j) = N(c_j)``, that is, when every room holding ``c_j`` contributed
    one count in total. Counted over rooms, a room with ``c_j`` and ``k`` other classes
    contributes ``k + 1`` (the diagonal counts ``c_j`` itself), so the columns sum to more
    than one and ``P`` is *not* a distribution over ``i``. Read each entry on its own as a
    smoothed probability that a room holding ``c_j`` also holds ``c_i``: it lies in
    [0, 1], tends to the frequency ``N(c_i, c_j) / N(c_j)`` as ``alpha -> 0``, and an unseen
    pair shrinks to ``alpha / (N(c_j) + alpha |C|)``, towards ``1 / |C|`` rather than 1/2.
    The networks of :mod:`semsearch.prior.network` use the same law for the two outcomes
    of a presence variable (``|C|`` replaced by 2), which makes every CPD column sum to one.

    Examples
    --------
    >>> import numpy as np
    >>> n_pair = np.array([[2.0, 1.0], [1.0, 3.0]])
    >>> n_single = np.array([2.0, 3.0])
    >>> lidstone(n_pair, n_single, alpha=1.0)  # (1 + 1) / (3 + 2) = 0.4 at [0, 1]
    array([[0.75, 0.4 ],
           [0.5 , 0.8 ]])
    """
    a = check_alpha(alpha)
    n_single = np.asarray(N_single, dtype=np.float64) if not isinstance(N_single, str) else None
    if n_single is None or n_single.ndim != 1 or n_single.size == 0:
        got = None if n_single is None else n_single.shape
        raise ValueError(f"N_single must be a non-empty (C,) array, got shape {got}")
    c = n_single.size
    n_pair = np.asarray(N_pair, dtype=np.float64)
    if n_pair.shape != (c, c):
        raise ValueError(f"N_pair must have shape ({c}, {c}) to match N_single, got {n_pair.shape}")
    for name, arr in (("N_pair", n_pair), ("N_single", n_single)):
        if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
            raise ValueError(f"{name} must hold finite counts >= 0, got {_short(arr.tolist())}")
    excess = n_pair - n_single[None, :]
    if np.any(excess > 1e-9 * max(1.0, float(n_single.max()))):
        i, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        raise ValueError(
            f"N_pair[{i}, {j}] = {n_pair[i, j]!r} exceeds N_single[{j}] = {n_single[j]!r}: "
            "a pair cannot co-occur in more rooms than either class occurs"
        )
    denom = n_single + a * c
    if np.any(denom <= 0.0):
        k = int(np.argmin(denom))
        raise ValueError(f"alpha=0 with N_single[{k}] = 0 gives 0/0; use alpha > 0")
    return (n_pair + a) / denom[None, :]
