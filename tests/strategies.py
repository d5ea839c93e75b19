"""Hypothesis strategies shared by the test suite (STYLE.md section 9)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
yaws = st.floats(min_value=-np.pi, max_value=np.pi, allow_nan=False)


@st.composite
def grid_specs(draw, max_side: int = 40):
    """(shape, resolution [m], origin (x, y, yaw))."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    res = draw(st.sampled_from([0.01, 0.05, 0.1, 0.25, 1.0]))
    origin = (draw(finite), draw(finite), draw(st.one_of(st.just(0.0), yaws)))
    return (h, w), res, origin


@st.composite
def occupancy_grids(draw, max_side: int = 40, yaw: bool = True):
    """An :class:`OccupancyGrid` with random tri-state cells."""
    from semsearch.mapping import OccupancyGrid

    (h, w), res, origin = draw(grid_specs(max_side))
    if not yaw:
        origin = (origin[0], origin[1], 0.0)
    data = draw(hnp.arrays(np.int8, (h, w), elements=st.sampled_from([-1, 0, 1])))
    return OccupancyGrid(data=data, resolution=res, origin=origin)


@st.composite
def poses(draw, extent: float = 50.0):
    """A robot pose (x, y, yaw) [m, m, rad]."""
    xy = st.floats(-extent, extent, allow_nan=False)
    return np.array([draw(xy), draw(xy), draw(yaws)])


@st.composite
def covariances(draw, dim: int = 2, min_std: float = 1e-3, max_std: float = 1.0):
    """An SPD (dim, dim) covariance, principal standard deviations in [min_std, max_std]."""
    entries = st.floats(-1.0, 1.0, allow_nan=False)
    a = np.array([[draw(entries) for _ in range(dim)] for _ in range(dim)]) + 3.0 * np.eye(dim)
    q, _ = np.linalg.qr(a)
    log_std = st.floats(np.log(min_std), np.log(max_std), allow_nan=False)
    std = np.exp([draw(log_std) for _ in range(dim)])
    cov = (q * std**2) @ q.T
    return 0.5 * (cov + cov.T)


@st.composite
def pose_covariances(draw, min_std: float = 1e-3, max_std: float = 0.3):
    """A (3, 3) pose covariance [m^2, rad^2]; sometimes singular (zero yaw variance or all zero)."""
    kind = draw(st.sampled_from(["full", "zero_yaw", "zero"]))
    if kind == "zero":
        return np.zeros((3, 3))
    cov = draw(covariances(3, min_std, max_std))
    if kind == "zero_yaw":
        cov[2, :] = 0.0
        cov[:, 2] = 0.0
    return cov


# -- hostile inputs for the loader fuzz tests (tests/mapping/test_fuzz_loaders.py,
# -- tests/sim/test_fuzz_loaders.py): mutations of a valid document or file.

#: Stands for a list nested far deeper than any parser or loader allows; :func:`dump_json`
#: and :func:`materialize` write it out.
DEEP = "__semsearch_deep_nesting__"
DEEP_LEVELS = 100_000

hostile_values = st.sampled_from(
    [
        None, True, False, 0, -1, 7, 2**31, 2**63, 10**400, -(10**400),
        0.0, -0.5, 1e308, -1e308, 5e-324, float("nan"), float("inf"), float("-inf"),
        "", "x", "1.5", "Televison", "\x00",
        [], [1], ["a"], [1, 2], [None], [[1, 2]], [1e308, 1e308, -1e308, -1e308],
        {}, {"x": 1}, {"x": "a", "z": 1}, {"x": float("nan"), "y": 0, "z": 0},
        DEEP,
    ]
)


def _locations(doc, limit: int = 2000):
    """(container, key) of every value inside ``doc``, breadth first, at most ``limit``."""
    out = []
    queue = [doc]
    while queue and len(out) < limit:
        node = queue.pop(0)
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for k, v in items:
            out.append((node, k))
            if isinstance(v, (dict, list)):
                queue.append(v)
    return out


@st.composite
def mutated_json(draw, doc, max_mutations: int = 3):
    """A deep copy of the JSON-like ``doc`` with 1..max_mutations hostile edits.

    Each edit picks a value anywhere in the document and deletes it, truncates it (lists,
    strings), wraps it in a list, scales it by a huge factor (numbers), or swaps in a
    value of another type, a huge or non-finite number, or :data:`DEEP`.
    """
    import copy

    out = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, max_mutations))):
        locs = _locations(out)
        if not locs:
            break
        parent, key = draw(st.sampled_from(locs))
        value = parent[key]
        op = draw(st.sampled_from(["replace", "replace", "delete", "truncate", "wrap", "scale"]))
        if op == "delete":
            del parent[key]
        elif op == "truncate" and isinstance(value, (list, str)) and value:
            parent[key] = value[: draw(st.integers(0, len(value) - 1))]
        elif op == "wrap":
            parent[key] = [value]
        elif op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
            factor = draw(st.sampled_from([1e300, -1e300, 1e9, 10**400]))
            try:
                parent[key] = value * factor
            except OverflowError:  # a float times 10**400, or 10**400 times 1e300
                parent[key] = float("inf")
        else:
            parent[key] = copy.deepcopy(draw(hostile_values))
    return out


def dump_json(doc, levels: int = DEEP_LEVELS) -> str:
    """JSON text of a :func:`mutated_json` document (NaN and Infinity as Python writes
    them; :data:`DEEP` as ``levels`` nested lists)."""
    import json

    text = json.dumps(doc, allow_nan=True)
    return text.replace(f'"{DEEP}"', "[" * levels + "]" * levels)


def materialize(doc, levels: int = 5000):
    """``doc`` with every :data:`DEEP` replaced by ``levels`` nested lists (built without
    recursion), for loaders that take parsed documents."""
    deep: list = []
    for _ in range(levels):
        deep = [deep]

    def walk(node):
        if isinstance(node, dict):
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v) for v in node]
        return deep if node == DEEP else node

    return walk(doc)


@st.composite
def mutated_bytes(draw, data: bytes):
    """``data`` truncated, with bytes overwritten, or with junk inserted."""
    op = draw(st.sampled_from(["truncate", "flip", "insert"]))
    n = len(data)
    if op == "truncate":
        return data[: draw(st.integers(0, n - 1))]
    if op == "flip":
        buf = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            buf[draw(st.integers(0, n - 1))] = draw(st.integers(0, 255))
        return bytes(buf)
    at = draw(st.integers(0, n))
    return data[:at] + draw(st.binary(min_size=1, max_size=64)) + data[at:]


def check_contract(call, *names: str):
    """``call()``'s result, or the error it raised once checked against the loaders' error
    contract (docs/conventions.md): a plain ``ValueError`` or ``TypeError`` (or
    ``MissingFileError``) whose bounded message names one of ``names`` (the file, the
    house, the record). Any other exception propagates and fails the test."""
    from semsearch._io import MissingFileError

    try:
        return call()
    except (ValueError, TypeError) as exc:
        assert type(exc) in (ValueError, TypeError, MissingFileError), f"{type(exc).__name__}: {exc}"
        msg = str(exc)
        assert 0 < len(msg) < 3000, msg[:3000]
        assert not names or any(n in msg for n in names), f"message names none of {names}: {msg}"
        return exc
