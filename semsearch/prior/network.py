"""One Bayesian network per room type, and the queries of the planner.

Structure: a Chow-Liu tree per room type (semantic space) over binary presence variables
(1 = at least one object of the class is in the room). The tree maximises the likelihood of
the room type's rooms among all trees (Chow and Liu, 1968): each class hangs under the class
it shares the most mutual information with. It fits the paper's construction, co-occurrence
of *pairs* assembled into networks, because every CPD of a tree is a pairwise co-occurrence
table; it needs no more data than pair counts (about twenty rooms per type in ProcTHOR; a
node with k parents would need 2^k parent configurations of rooms), and exact inference on a
tree costs time linear in its size. The root is the class present in most rooms of the type.

Parameters: every CPD is smoothed with the Lidstone pseudo-count ``alpha`` of the paper's eq.
"lidstone", applied to the two outcomes of a presence variable:
``P(X = 1 | parent = v) = (N(X = 1, parent = v) + alpha) / (N(parent = v) + 2 alpha)``.

pgmpy is imported only when a pgmpy model is built (:meth:`RoomTypeNetwork.to_pgmpy`),
never at import; the queries run on the tree itself and do not need it.
"""

from __future__ import annotations

import difflib
import json
import math
import os
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any, Protocol

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from semsearch._io import atomic_write
from semsearch._validation import (
    _short,
    as_float_array,
    check_finite_scalar,
    check_positive,
    check_probability,
)
from semsearch.prior.aliases import DEFAULT_ALIASES, normalise_name
from semsearch.prior.cooccurrence import (
    Room,
    check_alpha,
    check_class_name,
    counts_from_presence,
    parse_rooms,
    presence_matrix,
)

if TYPE_CHECKING:
    from pgmpy.models import DiscreteBayesianNetwork

__all__ = [
    "DEFAULT_ROOM_TYPES",
    "FORMAT",
    "RoomTypeNetwork",
    "SemanticPrior",
    "TargetPrior",
    "UniformPrior",
    "chow_liu_tree",
    "evidence_from_objects",
    "learn_network",
]

#: Identifier written into (and required from) knowledge-base files.
FORMAT = "semsearch.prior/1"
#: The room types of the default knowledge base (ProcTHOR's).
DEFAULT_ROOM_TYPES = ("Bathroom", "Bedroom", "Kitchen", "LivingRoom")
_DEFAULT_FILE = "procthor_prior.json"
_CACHE_MAX = 1 << 16


def _import_pgmpy() -> tuple[Any, Any]:
    """pgmpy's model and CPD classes (imported on first use)."""
    with warnings.catch_warnings():
        # pgmpy 1.1 warns about its own deprecated estimators module on import.
        warnings.filterwarnings("ignore", category=FutureWarning, module=r"pgmpy(\.|$)")
        from pgmpy.factors.discrete import TabularCPD
        from pgmpy.models import DiscreteBayesianNetwork
    return DiscreteBayesianNetwork, TabularCPD


# --------------------------------------------------------------------------- structure


def _pair_tables(
    n_pair: NDArray[np.float64], n_single: NDArray[np.float64], n_rooms: float
) -> NDArray[np.float64]:
    """``(2, 2, C, C)`` counts ``T[a, b, i, j]`` of rooms with ``X_i = a`` and ``X_j = b``."""
    ni = n_single[:, None]
    nj = n_single[None, :]
    t = np.empty((2, 2, *n_pair.shape))
    t[1, 1] = n_pair
    t[1, 0] = ni - n_pair
    t[0, 1] = nj - n_pair
    t[0, 0] = n_rooms - ni - nj + n_pair
    return np.clip(t, 0.0, None)


def chow_liu_tree(
    N_pair: Any, N_single: Any, n_rooms: float, alpha: float
) -> tuple[list[int], list[int]]:
    """The Chow-Liu tree of binary presence variables from their counts.

    Parameters
    ----------
    N_pair : (C, C) array_like
        Co-occurrence counts of the room type's rooms (see
        :func:`~semsearch.prior.cooccurrence.cooccurrence_counts`).
    N_single : (C,) array_like
        Occurrence counts.
    n_rooms : float
        Number of rooms counted, > 0.
    alpha : float
        Lidstone pseudo-count added to each cell of every pair's 2 x 2 table before the
        mutual information is computed, > 0.

    Returns
    -------
    order : list of int
        The classes in breadth-first order from the root (a permutation of ``range(C)``).
    parent : list of int
        ``parent[i]`` is the parent of class ``i``, ``-1`` for the root.

    Notes
    -----
    Maximum-weight spanning tree (Kruskal, networkx) of the complete graph weighted by the
    mutual information of the smoothed pair tables (rounded to 12 decimals); the root is
    the most frequent class (the first one on ties); equal weights keep index order and the
    children of a node are visited in index order, so the result is deterministic.

    Examples
    --------
    >>> import numpy as np
    >>> n_single = np.array([4.0, 3.0, 2.0])  # A in 4 of 4 rooms, B in 3, C in 2
    >>> n_pair = np.array([[4.0, 3.0, 2.0], [3.0, 3.0, 2.0], [2.0, 2.0, 2.0]])
    >>> chow_liu_tree(n_pair, n_single, 4.0, alpha=0.5)
    ([0, 1, 2], [-1, 0, 1])
    """
    a = check_alpha(alpha, strict=True)
    n = check_positive("n_rooms", n_rooms)
    n_single = as_float_array("N_single", N_single, (None,))
    c = n_single.size
    n_pair = as_float_array("N_pair", N_pair, (c, c))
    if c == 0:
        raise ValueError("N_single must hold at least one class, got shape (0,)")
    t = _pair_tables(n_pair, n_single, n) + a
    p = t / (n + 4.0 * a)
    pa = p.sum(axis=1, keepdims=True)
    pb = p.sum(axis=0, keepdims=True)
    # Rounded so that last-bit differences of log between platforms cannot reorder edges.
    mi = np.round(np.sum(p * np.log(p / (pa * pb)), axis=(0, 1)), 12)
    graph = nx.Graph()
    graph.add_nodes_from(range(c))
    for i in range(c):
        for j in range(i + 1, c):
            graph.add_edge(i, j, weight=float(mi[i, j]))
    tree = nx.maximum_spanning_tree(graph, algorithm="kruskal")
    root = int(np.argmax(n_single))
    parent = [-1] * c
    order = [root]
    for u, v in nx.bfs_edges(tree, root, sort_neighbors=sorted):
        parent[v] = u
        order.append(v)
    return order, parent


# --------------------------------------------------------------------------- one network


def _family_counts(
    child: int, par: int, n_pair: NDArray[np.float64], n_single: NDArray[np.float64], n: float
) -> NDArray[np.float64]:
    """Counts of a family in pgmpy's CPD layout: rows = child state, columns = parent state."""
    if par < 0:
        out = np.array([n - n_single[child], n_single[child]])
    else:
        both = n_pair[child, par]
        out = np.array(
            [
                [n - n_single[child] - n_single[par] + both, n_single[par] - both],
                [n_single[child] - both, both],
            ]
        )
    return np.clip(out, 0.0, None)


@dataclass(frozen=True, slots=True, kw_only=True)
class RoomTypeNetwork:
    """The Bayesian network of one room type, as plain data (counts and structure).

    Parameters
    ----------
    room_type : str
        The room type (semantic space), e.g. ``"Kitchen"``.
    n_rooms : float
        Number of rooms the counts come from, > 0.
    alpha : float
        Lidstone pseudo-count of every CPD, > 0.
    classes : tuple of str
        The presence variables, parents before children (the root first).
    parents : tuple of (str or None)
        ``parents[i]`` is the parent of ``classes[i]``, ``None`` for roots.
    counts : tuple of ndarray
        Family counts of each class in pgmpy's CPD layout: ``(2,)`` rooms without / with the
        class for a root; ``(2, 2)`` with rows the class's state (0 absent, 1 present) and
        columns the parent's state for the others. Each family sums to ``n_rooms``.

    Notes
    -----
    ``cpd(c) = (counts + alpha) / (column sums + 2 alpha)`` is eq. "lidstone" of Qian, Fu,
    Xiao for the two outcomes of a presence variable. :meth:`to_pgmpy` builds the pgmpy
    model; :func:`learn_network` learns one from rooms.

    Examples
    --------
    >>> net = RoomTypeNetwork(room_type="Bathroom", n_rooms=4.0, alpha=1.0,
    ...                       classes=("Toilet", "Towel"), parents=(None, "Toilet"),
    ...                       counts=([0.0, 4.0], [[0.0, 1.0], [0.0, 3.0]]))
    >>> net.cpd("Towel")[:, 1].tolist()  # P(Towel | Toilet) = (3 + 1) / (4 + 2)
    [0.3333333333333333, 0.6666666666666666]
    """

    room_type: str
    n_rooms: float
    alpha: float
    classes: tuple[str, ...]
    parents: tuple[str | None, ...]
    counts: tuple[NDArray[np.float64], ...] = field(compare=False, repr=False)
    _index: dict[str, int] = field(init=False, repr=False, compare=False)
    _marginals: dict[str, float] = field(
        init=False, repr=False, compare=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        if not isinstance(self.room_type, str) or not self.room_type:
            raise TypeError(f"room_type must be a non-empty str, got {_short(self.room_type)}")
        n = check_positive("n_rooms", self.n_rooms)
        a = check_alpha(self.alpha, strict=True)
        classes = tuple(self.classes)
        if not classes:
            raise ValueError(f"classes of room type {self.room_type!r} must not be empty")
        for i, c in enumerate(classes):
            check_class_name(f"classes[{i}]", c)
        if len(set(classes)) != len(classes):
            raise ValueError(f"classes must be distinct, got {list(classes)}")
        parents = tuple(self.parents)
        if len(parents) != len(classes):
            raise ValueError(
                f"parents must have one entry per class ({len(classes)}), got {len(parents)}"
            )
        index = {c: i for i, c in enumerate(classes)}
        for i, p in enumerate(parents):
            if p is not None and (p not in index or index[p] >= i):
                raise ValueError(
                    f"parents[{i}] of {classes[i]!r} must be None or a class listed before it, "
                    f"got {p!r}"
                )
        if len(self.counts) != len(classes):
            raise ValueError(
                f"counts must have one table per class ({len(classes)}), got {len(self.counts)}"
            )
        tables = []
        for c, p, table in zip(classes, parents, self.counts):
            shape = (2,) if p is None else (2, 2)
            arr = as_float_array(f"counts of {c!r}", table, shape)
            if np.any(arr < 0.0):
                raise ValueError(f"counts of {c!r} must be >= 0, got {arr.tolist()}")
            if not math.isclose(float(arr.sum()), n, rel_tol=1e-6, abs_tol=1e-6):
                raise ValueError(
                    f"counts of {c!r} must sum to n_rooms={n!r}, got {float(arr.sum())!r}"
                )
            view = arr.copy().view()
            view.flags.writeable = False
            tables.append(view)
        object.__setattr__(self, "n_rooms", n)
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "classes", classes)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "counts", tuple(tables))
        object.__setattr__(self, "_index", index)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.classes)

    @property
    def edges(self) -> list[tuple[str, str]]:
        """Directed edges ``(parent, child)`` of the network."""
        return [(p, c) for c, p in zip(self.classes, self.parents) if p is not None]

    @property
    def unseen_probability(self) -> float:
        """Presence probability of a class outside the network: ``alpha / (n + 2 alpha)``."""
        return self.alpha / (self.n_rooms + 2.0 * self.alpha)

    def cpd(self, name: str) -> NDArray[np.float64]:
        """The smoothed CPD of class ``name``, ``(2,)`` or ``(2, 2)``; columns sum to one."""
        i = self._index.get(name)
        if i is None:
            raise ValueError(
                f"name must be a class of the {self.room_type!r} network, got {name!r}"
            )
        table = self.counts[i]
        return (table + self.alpha) / (table.sum(axis=0) + 2.0 * self.alpha)

    def marginals(self) -> dict[str, float]:
        """``P(class present)`` for every class of the network (exact: one pass down the tree)."""
        if not self._marginals:
            out: dict[str, float] = {}
            for c, p in zip(self.classes, self.parents):
                cpd = self.cpd(c)
                if p is None:
                    out[c] = float(cpd[1])
                else:
                    q = out[p]
                    out[c] = float(cpd[1, 0] * (1.0 - q) + cpd[1, 1] * q)
            self._marginals.update(out)
        return dict(self._marginals)

    def conditional(self, target: str, evidence: Iterable[str]) -> float:
        """``P(target present | every class of evidence present)``, exactly.

        Sum-product on the tree (one pass from the leaves to the root), in a fixed order,
        so the result is bit-identical in every process. pgmpy's ``VariableElimination``
        gives the same value up to rounding (tested), but its factor sets iterate in
        memory-address order, so its last bits change from run to run.
        """
        idx = self._index
        lam = np.ones((len(self.classes), 2))
        for c in evidence:
            lam[idx[c], 0] = 0.0
        t = idx[target]
        lam_t = lam[t].copy()
        out = []
        for clamp in (np.array([0.0, 1.0]), np.array([1.0, 1.0])):
            lam[t] = lam_t * clamp
            up = lam.copy()
            for i in range(len(self.classes) - 1, -1, -1):  # children come after parents
                par = self.parents[i]
                if par is None:
                    continue
                cpd = self.cpd(self.classes[i])  # cpd[x_child, x_parent]
                up[idx[par]] *= up[i] @ cpd
            roots = [i for i, par in enumerate(self.parents) if par is None]
            z = 1.0
            for r in roots:
                z *= float(up[r] @ self.cpd(self.classes[r]))
            out.append(z)
        return out[0] / out[1] if out[1] > 0.0 else 0.0

    def to_pgmpy(self) -> DiscreteBayesianNetwork:
        """A new pgmpy ``DiscreteBayesianNetwork`` with ``TabularCPD``\\ s (states 0, 1)."""
        bn_cls, cpd_cls = _import_pgmpy()
        model = bn_cls()
        model.add_nodes_from(self.classes)
        model.add_edges_from(self.edges)
        cpds = []
        for c, p in zip(self.classes, self.parents):
            values = self.cpd(c)
            if p is None:
                cpds.append(cpd_cls(c, 2, values.reshape(2, 1), state_names={c: [0, 1]}))
            else:
                cpds.append(
                    cpd_cls(
                        c, 2, values, evidence=[p], evidence_card=[2],
                        state_names={c: [0, 1], p: [0, 1]},
                    )
                )
        model.add_cpds(*cpds)
        model.check_model()
        return model

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (counts rounded to 9 decimals)."""
        return {
            "room_type": self.room_type,
            "n_rooms": round(self.n_rooms, 9),
            "alpha": self.alpha,
            "nodes": [
                {
                    "class": c,
                    "parent": p,
                    "counts": np.round(t, 9).tolist(),
                }
                for c, p, t in zip(self.classes, self.parents, self.counts)
            ],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RoomTypeNetwork:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise TypeError(f"a network record must be a mapping, got {_short(data)}")
        try:
            nodes = data["nodes"]
            return cls(
                room_type=data["room_type"],
                n_rooms=data["n_rooms"],
                alpha=data["alpha"],
                classes=tuple(node["class"] for node in nodes),
                parents=tuple(node["parent"] for node in nodes),
                counts=tuple(np.asarray(node["counts"], dtype=np.float64) for node in nodes),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed network record {_short(dict(data))}: {exc}") from exc


def learn_network(
    room_type: str,
    rooms: Iterable[Room],
    *,
    alpha: float = 0.5,
    min_count: float = 1.0,
) -> RoomTypeNetwork:
    """Learn the Chow-Liu network of one room type from its rooms.

    Parameters
    ----------
    room_type : str
        The room type; rooms of other types in ``rooms`` are ignored.
    rooms : iterable of (str, set of str or mapping str -> float)
        Labelled rooms (see :mod:`semsearch.prior.cooccurrence`).
    alpha : float
        Lidstone pseudo-count, > 0.
    min_count : float
        A class enters the network if it is present in at least this many rooms of the
        type (expected count for soft rooms), >= 0; every class present at all by default.

    Returns
    -------
    RoomTypeNetwork

    Raises
    ------
    ValueError
        If there is no room of ``room_type`` or no class reaches ``min_count``.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet", "Sink"}), ("Bathroom", {"Toilet", "Towel"}),
    ...          ("Kitchen", {"Fridge"})]
    >>> net = learn_network("Bathroom", rooms)
    >>> net.classes[0], net.n_rooms, len(net)
    ('Toilet', 2.0, 3)
    """
    a = check_alpha(alpha, strict=True)
    m = _check_min_count(min_count)
    if not isinstance(room_type, str) or not room_type:
        raise TypeError(f"room_type must be a non-empty str, got {_short(room_type)}")
    parsed = [r for r in parse_rooms(rooms) if r[0] == room_type]
    if not parsed:
        raise ValueError(f"rooms has no room of room_type {room_type!r}")
    net = _learn(room_type, parsed, a, m)
    if net is None:
        raise ValueError(
            f"no class is present in at least min_count={m!r} rooms of type {room_type!r}"
        )
    return net


def _check_min_count(min_count: Any) -> float:
    m = check_finite_scalar("min_count", min_count)
    if m < 0.0:
        raise ValueError(f"min_count must be >= 0 [rooms], got {m!r}")
    return m


def _learn(
    room_type: str, parsed: Sequence[tuple[str, Mapping[str, float]]], a: float, m: float
) -> RoomTypeNetwork | None:
    """The network of ``parsed`` (all of ``room_type``); ``None`` if no class reaches ``m``."""
    vocab = sorted({c for _, presence in parsed for c, p in presence.items() if p > 0.0})
    x = presence_matrix(parsed, vocab)
    n_pair, n_single = counts_from_presence(x)
    # The precision of the files, so that a rebuild on another machine gives the same tree.
    n_pair, n_single = np.round(n_pair, 9), np.round(n_single, 9)
    keep = np.flatnonzero((n_single >= m) & (n_single > 0.0))
    if keep.size == 0:
        return None
    classes = [vocab[k] for k in keep]
    n_pair = n_pair[np.ix_(keep, keep)]
    n_single = n_single[keep]
    n = float(len(parsed))
    order, parent = chow_liu_tree(n_pair, n_single, n, a)
    return RoomTypeNetwork(
        room_type=room_type,
        n_rooms=n,
        alpha=a,
        classes=tuple(classes[i] for i in order),
        parents=tuple(None if parent[i] < 0 else classes[parent[i]] for i in order),
        counts=tuple(_family_counts(i, parent[i], n_pair, n_single, n) for i in order),
    )


# --------------------------------------------------------------------------- evidence


def evidence_from_objects(
    class_probs_of_objects_in_room: Any, classes: Sequence[str], lambda_: float = 0.5
) -> set[str]:
    """The evidence set of a room: the classes some object of the room has with p > lambda.

    Parameters
    ----------
    class_probs_of_objects_in_room : (N, C) array_like
        Row j is the class distribution ``p_j`` of the j-th map object of the room;
        ``N = 0`` (no object yet) gives the empty set.
    classes : sequence of str
        The class name of each of the ``C`` columns (the detector's vocabulary).
    lambda_ : float
        Threshold in [0, 1] (the paper's lambda, 0.5).

    Returns
    -------
    set of str
        ``{classes[k] : p_j(c_k) > lambda_ for some j}``.

    Notes
    -----
    Qian, Fu, Xiao, Section "Semantic Prior Knowledge": ``c_k in E_i <=> exists j,
    p_j(c_k) > lambda``. The names are returned as given; the prior maps them onto its
    own through its alias table.

    Examples
    --------
    >>> probs = [[0.7, 0.2, 0.1], [0.4, 0.5, 0.1]]
    >>> sorted(evidence_from_objects(probs, ["toilet", "sink", "tv"]))
    ['toilet']
    >>> sorted(evidence_from_objects(probs, ["toilet", "sink", "tv"], lambda_=0.3))
    ['sink', 'toilet']
    """
    lam = check_probability("lambda_", lambda_)
    if isinstance(classes, (str, bytes)):
        raise TypeError(f"classes must be a sequence of class names, got the string {classes!r}")
    names = list(classes)
    for i, c in enumerate(names):
        check_class_name(f"classes[{i}]", c)
    raw = class_probs_of_objects_in_room
    if isinstance(raw, (str, bytes)):
        raise TypeError(f"class_probs_of_objects_in_room must be an array, got {raw!r}")
    if np.size(raw) == 0:
        return set()
    probs = as_float_array("class_probs_of_objects_in_room", raw, (None, len(names)))
    if np.any(probs < 0.0) or np.any(probs > 1.0):
        raise ValueError(
            "class_probs_of_objects_in_room must hold probabilities in [0, 1], got "
            f"{_short(probs.tolist())}"
        )
    hit = np.any(probs > lam, axis=0)
    return {names[k] for k in np.flatnonzero(hit)}


# --------------------------------------------------------------------------- priors


class TargetPrior(Protocol):
    """What the planner needs from a prior: P(c_T | E_i, r_i) and the room-type posterior."""

    def target_probability(self, target: str, evidence: Iterable[str] = ()) -> float: ...

    def room_type_posterior(self, evidence: Iterable[str] = ()) -> dict[str, float]: ...


_FAST_EVIDENCE = (frozenset, set, tuple, list)


def _check_evidence(evidence: Any) -> list[str]:
    if isinstance(evidence, (str, bytes)):
        raise TypeError(
            f"evidence must be an iterable of class names (a set), got the string {evidence!r}"
        )
    try:
        items = list(evidence)
    except TypeError:
        raise TypeError(
            f"evidence must be an iterable of class names, got {_short(evidence)}"
        ) from None
    for name in items:
        check_class_name("evidence element", name)
    return items


def _room_prior(
    spec: Any, networks: Mapping[str, RoomTypeNetwork]
) -> dict[str, float]:
    if isinstance(spec, str):
        if spec == "uniform":
            weights = {rt: 1.0 for rt in networks}
        elif spec == "empirical":
            weights = {rt: net.n_rooms for rt, net in networks.items()}
        else:
            raise ValueError(
                f"room_prior must be 'uniform', 'empirical' or a mapping, got {spec!r}"
            )
    elif isinstance(spec, Mapping):
        if set(spec) != set(networks):
            raise ValueError(
                f"room_prior must have one weight per room type {sorted(networks)}, "
                f"got keys {sorted(map(str, spec))}"
            )
        weights = {}
        for rt in networks:
            w = check_finite_scalar(f"room_prior[{rt!r}]", spec[rt])
            if w < 0.0:
                raise ValueError(f"room_prior[{rt!r}] must be >= 0, got {w!r}")
            weights[rt] = w
    else:
        raise TypeError(
            f"room_prior must be 'uniform', 'empirical' or a mapping, got {_short(spec)}"
        )
    total = sum(weights.values())
    if total <= 0.0:
        raise ValueError(f"room_prior weights must not all be zero, got {weights}")
    return {rt: w / total for rt, w in weights.items()}


def _check_independent(
    spec: Any, networks: Mapping[str, RoomTypeNetwork], tree_vocab: frozenset[str]
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """Validate ``independent``; return its counts and its presence probabilities per type."""
    counts: dict[str, dict[str, float]] = {}
    probs: dict[str, dict[str, float]] = {}
    if spec is None:
        return counts, probs
    if not isinstance(spec, Mapping):
        raise TypeError(
            f"independent must be a mapping class -> {{room type: count}}, got {_short(spec)}"
        )
    tree_norm = {normalise_name(c): c for c in tree_vocab}
    for name in sorted(spec, key=str):
        check_class_name("independent key", name)
        if name in tree_vocab or normalise_name(name) in tree_norm:
            other = name if name in tree_vocab else tree_norm[normalise_name(name)]
            raise ValueError(
                f"independent class {name!r} must not be (or normalise like) a class of the "
                f"networks, got it next to the network class {other!r}"
            )
        per_type = spec[name]
        if not isinstance(per_type, Mapping):
            raise TypeError(
                f"independent[{name!r}] must be a mapping room type -> count, got {_short(per_type)}"
            )
        for rt in per_type:
            if rt not in networks:
                raise ValueError(
                    f"independent[{name!r}] has room type {rt!r}, which must be one of "
                    f"{list(networks)}"
                )
        counts[name] = {}
        probs[name] = {}
        for rt, net in networks.items():
            c = check_finite_scalar(f"independent[{name!r}][{rt!r}]", per_type.get(rt, 0.0))
            if c < 0.0 or c > net.n_rooms * (1.0 + 1e-9):
                raise ValueError(
                    f"independent[{name!r}][{rt!r}] must be a count of rooms in "
                    f"[0, {net.n_rooms!r}], got {c!r}"
                )
            counts[name][rt] = c
            probs[name][rt] = (c + net.alpha) / (net.n_rooms + 2.0 * net.alpha)
    return counts, probs


def _check_no_evidence(spec: Any) -> dict[str, str]:
    """``no_evidence`` as a dict normalised name -> reason."""
    if spec is None:
        from semsearch.prior.aliases import NO_EVIDENCE_CLASSES

        return dict(NO_EVIDENCE_CLASSES)
    if isinstance(spec, (str, bytes)):
        raise TypeError(
            f"no_evidence must be a mapping name -> reason or an iterable of names, got the "
            f"string {spec!r}"
        )
    if isinstance(spec, Mapping):
        items = [(k, spec[k]) for k in spec]
    else:
        try:
            items = [(k, "no evidence") for k in spec]
        except TypeError:
            raise TypeError(
                f"no_evidence must be a mapping name -> reason or an iterable of names, got "
                f"{_short(spec)}"
            ) from None
    out = {}
    for key, reason in items:
        check_class_name("no_evidence key", key)
        if not isinstance(reason, str):
            raise TypeError(f"no_evidence[{key!r}] must be a reason (str), got {_short(reason)}")
        out[normalise_name(key)] = reason
    return out


#: How :meth:`SemanticPrior.target_probability` combines the room-type networks.
COMBINE_MODES = ("max", "mixture")


class SemanticPrior:
    """Semantic prior knowledge: one Bayesian network per room type and their queries.

    Build one with :meth:`from_rooms` (your own labelled scenes), :meth:`default` (the
    knowledge base shipped with semsearch, learned from ProcTHOR houses) or
    :meth:`from_json`; :meth:`uniform` gives the Method-S ablation.

    Parameters
    ----------
    networks : sequence of RoomTypeNetwork
        One network per room type (distinct room types).
    room_prior : {'uniform', 'empirical'} or mapping str -> float
        Prior over room types: equal weights (the paper's figure "semantic room labels"
        starts from equal weights), the rooms' frequencies, or given weights.
    aliases : mapping str -> str, optional
        Detector name -> knowledge-base class (see :mod:`semsearch.prior.aliases`);
        default :data:`~semsearch.prior.aliases.DEFAULT_ALIASES`.
    metadata : mapping, optional
        Free-form provenance, kept in files.
    independent : mapping str -> (mapping str -> float), optional
        Classes outside the networks' trees: class -> {room type: expected number of that
        type's rooms holding it}, each in [0, ``n_rooms`` of the type's network] (a missing
        room type counts 0). Such a class is a presence variable independent of every other
        class given the room type, with
        ``P_k(c) = (count_k + alpha_k) / (n_rooms_k + 2 alpha_k)``, the same Lidstone law as
        the networks' CPDs (so a class never seen in type k has that network's
        :attr:`~RoomTypeNetwork.unseen_probability`). It extends the vocabulary without
        touching the trees: a query that names no such class gives exactly the answer it
        gives without them. The default knowledge base uses them for the classes ProcTHOR's
        houses lack (:attr:`independent_classes`). Names must not be classes of a network.
    no_evidence : mapping str -> str or iterable of str, optional
        Names that resolve to no class on purpose (name -> reason); default
        :data:`~semsearch.prior.aliases.NO_EVIDENCE_CLASSES`. Looked up by normalised name,
        and only for names that resolve to no class: as evidence they are ignored without a
        warning, as a target they raise ``ValueError`` with the reason.
    combine : {'mixture', 'max'}
        How :meth:`target_probability` combines the room-type networks. ``'mixture'``
        (the default): Bayesian model averaging over room types,
        ``sum_k P(k | E) P_k(c_T | E)``, with :meth:`room_type_posterior` as weights.
        ``'max'`` (the paper's rule, literally): the most optimistic network that holds
        the target and some evidence class. The max lets one ubiquitous class decide: a
        painting, which bathrooms also hold, makes any room look like a bathroom
        (P(Toilet | {Painting}) = 0.96 with the shipped knowledge base, against 0.24 under
        the mixture, where a bed gives 0.05 and a sink 0.90), and frontier rewards for a
        single-room-type target go flat. Measured with the full agent on the 5 ProcTHOR
        houses of the ``paper`` benchmark suite x 5 starts (paired, same seeds;
        docs/method.md): Toilet found in 25 of 25 searches with the mixture against 16 of
        25 with the max, Television in 25 of 25 with both. A query-time choice, not stored
        in files.

    Notes
    -----
    Queries are cached by ``(target, frozenset(evidence))``: the planner asks for every
    room at every planning cycle, and a cached query is a dict look-up. The pgmpy models
    are built on first use. The cache assumes the networks are not modified: treat the
    models returned by :meth:`network` as read-only.

    Examples
    --------
    >>> rooms = [("Bathroom", {"Toilet", "Sink", "Towel"}), ("Bathroom", {"Toilet", "Sink"}),
    ...          ("Kitchen", {"Sink", "Fridge"}), ("Kitchen", {"Fridge", "Microwave"})]
    >>> prior = SemanticPrior.from_rooms(rooms, alpha=1.0)
    >>> prior.room_types
    ('Bathroom', 'Kitchen')
    >>> round(prior.target_probability("Towel", {"Toilet"}), 3)
    0.4
    >>> next(iter(prior.room_type_posterior({"Toilet"})))
    'Bathroom'
    """

    __slots__ = (
        "_aliases",
        "_cache",
        "_independent",
        "_independent_counts",
        "_infer_cache",
        "_lookup",
        "_models",
        "_networks",
        "_no_evidence",
        "_norm_vocab",
        "_post_cache",
        "_room_prior",
        "_vocab",
        "_warned",
        "combine",
        "metadata",
    )

    def __init__(
        self,
        networks: Sequence[RoomTypeNetwork],
        *,
        room_prior: str | Mapping[str, float] = "uniform",
        aliases: Mapping[str, str] | None = None,
        metadata: Mapping[str, Any] | None = None,
        combine: str = "mixture",
        independent: Mapping[str, Mapping[str, float]] | None = None,
        no_evidence: Mapping[str, str] | Iterable[str] | None = None,
    ) -> None:
        if combine not in COMBINE_MODES:
            raise ValueError(f"combine must be one of {COMBINE_MODES}, got {_short(combine)}")
        self.combine = combine
        nets = list(networks)
        if not nets:
            raise ValueError("networks must hold at least one RoomTypeNetwork, got 0")
        by_type: dict[str, RoomTypeNetwork] = {}
        for i, net in enumerate(nets):
            if not isinstance(net, RoomTypeNetwork):
                raise TypeError(f"networks[{i}] must be a RoomTypeNetwork, got {_short(net)}")
            if net.room_type in by_type:
                raise ValueError(f"networks has two networks of room type {net.room_type!r}")
            by_type[net.room_type] = net
        self._networks = dict(sorted(by_type.items()))
        self._room_prior = _room_prior(room_prior, self._networks)
        tree_vocab = frozenset(c for net in nets for c in net.classes)
        self._independent_counts, self._independent = _check_independent(
            independent, self._networks, tree_vocab
        )
        self._vocab = tree_vocab | frozenset(self._independent)
        self._norm_vocab: dict[str, str] = {}
        for c in sorted(tree_vocab):
            self._norm_vocab.setdefault(normalise_name(c), c)
        for c in sorted(self._independent):  # after the trees' names: they never shadow one
            self._norm_vocab.setdefault(normalise_name(c), c)
        self._no_evidence = _check_no_evidence(no_evidence)
        table = DEFAULT_ALIASES if aliases is None else aliases
        if not isinstance(table, Mapping):
            raise TypeError(f"aliases must be a mapping str -> str, got {_short(table)}")
        self._aliases: dict[str, str] = {}
        for key, value in table.items():
            check_class_name("aliases key", key)
            check_class_name(f"aliases[{key!r}]", value)
            self._aliases[normalise_name(key)] = value
        self._lookup: dict[str, str | None] = {}
        self._models: dict[str, Any] = {}
        self._cache: dict[tuple[Any, frozenset[Any]], float] = {}
        self._post_cache: dict[frozenset[Any], dict[str, float]] = {}
        self._infer_cache: dict[tuple[str, str, frozenset[str]], float] = {}
        self._warned: set[str] = set()
        self.metadata: dict[str, Any] = dict(metadata or {})

    # ----------------------------------------------------------------- constructors

    @classmethod
    def from_rooms(
        cls,
        rooms: Iterable[Room],
        *,
        alpha: float = 0.5,
        min_count: float = 1.0,
        room_prior: str | Mapping[str, float] = "uniform",
        aliases: Mapping[str, str] | None = None,
        combine: str = "mixture",
        no_evidence: Mapping[str, str] | Iterable[str] | None = None,
    ) -> SemanticPrior:
        """Learn a prior from labelled rooms ``(room_type, classes)``.

        Parameters
        ----------
        rooms : iterable of (str, set of str or mapping str -> float)
            Your labelled scenes, one entry per room; a mapping gives presence
            probabilities (see :func:`~semsearch.prior.cooccurrence.cooccurrence_counts`).
        alpha : float
            Lidstone pseudo-count of every CPD, > 0 (a zero count with ``alpha = 0`` would
            make evidence impossible).
        min_count : float
            A class enters a room type's network if present in at least this many of its
            rooms.
        room_prior, aliases, combine, no_evidence
            As in the constructor.

        Returns
        -------
        SemanticPrior

        Raises
        ------
        ValueError
            Empty dataset, ``alpha <= 0``, negative ``min_count``, or no class reaching
            ``min_count`` in any room type.
        TypeError
            Malformed rooms or non-string class names.

        Examples
        --------
        >>> prior = SemanticPrior.from_rooms([("Kitchen", {"Fridge", "Sink"})])
        >>> prior.classes
        ('Fridge', 'Sink')
        >>> SemanticPrior.from_rooms([])
        Traceback (most recent call last):
        ...
        ValueError: rooms must contain at least one (room_type, classes) pair, got 0 rooms
        """
        a = check_alpha(alpha, strict=True)
        m = _check_min_count(min_count)
        parsed = parse_rooms(rooms)
        networks = []
        for rt in sorted({r[0] for r in parsed}):
            net = _learn(rt, [r for r in parsed if r[0] == rt], a, m)
            if net is None:
                warnings.warn(
                    f"room type {rt!r} dropped: no class is present in at least "
                    f"min_count={m!r} of its rooms",
                    UserWarning,
                    stacklevel=2,
                )
            else:
                networks.append(net)
        if not networks:
            raise ValueError(
                f"no room type has a class present in at least min_count={min_count!r} rooms"
            )
        meta = {"source": "from_rooms", "n_rooms": len(parsed), "min_count": min_count}
        return cls(
            networks, room_prior=room_prior, aliases=aliases, metadata=meta, combine=combine,
            no_evidence=no_evidence,
        )

    @classmethod
    def default(
        cls,
        *,
        aliases: Mapping[str, str] | None = None,
        combine: str = "mixture",
        no_evidence: Mapping[str, str] | Iterable[str] | None = None,
    ) -> SemanticPrior:
        """The knowledge base shipped with semsearch, learned from ProcTHOR houses.

        Four room types (Bathroom, Bedroom, Kitchen, LivingRoom), learned by
        ``scripts/build_default_prior.py`` from the 24 ProcTHOR houses and ProcTHOR's
        placement annotations (Apache-2.0, notice in ``semsearch/prior/data/``). Its
        :attr:`independent_classes` cover what detectors of the field output and the houses
        lack: R2V's bathtubs and entrances, windows, mpcat40's categories (``"table"``,
        ``"seating"``...), COCO's ovens and keyboards; see ``docs/method.md``, section 5.

        Examples
        --------
        >>> prior = SemanticPrior.default()
        >>> prior.room_types
        ('Bathroom', 'Bedroom', 'Kitchen', 'LivingRoom')
        >>> prior.target_probability("tv", {"couch"}) > prior.target_probability("tv", {"toilet"})
        True
        """
        ref = resources.files("semsearch.prior").joinpath("data").joinpath(_DEFAULT_FILE)
        data = json.loads(ref.read_text(encoding="utf-8"))
        return cls.from_dict(data, aliases=aliases, combine=combine, no_evidence=no_evidence)

    @classmethod
    def uniform(
        cls, value: float = 0.5, room_types: Sequence[str] = DEFAULT_ROOM_TYPES
    ) -> UniformPrior:
        """The Method-S ablation: the same queries, answered by a constant.

        Examples
        --------
        >>> SemanticPrior.uniform().target_probability("Towel", {"Toilet"})
        0.5
        """
        return UniformPrior(value=value, room_types=tuple(room_types))

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        *,
        aliases: Mapping[str, str] | None = None,
        combine: str = "mixture",
        no_evidence: Mapping[str, str] | Iterable[str] | None = None,
    ) -> SemanticPrior:
        """A prior from the JSON-ready dict of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a mapping, got {_short(data)}")
        if data.get("format") != FORMAT:
            raise ValueError(f"data['format'] must be {FORMAT!r}, got {data.get('format')!r}")
        records = data.get("networks")
        if not isinstance(records, Sequence) or isinstance(records, str):
            raise ValueError(f"data['networks'] must be a list of networks, got {_short(records)}")
        networks = [RoomTypeNetwork.from_dict(d) for d in records]
        return cls(
            networks,
            room_prior=data.get("room_prior", "uniform"),
            aliases=aliases,
            metadata=data.get("metadata"),
            combine=combine,
            independent=data.get("independent_classes"),
            no_evidence=no_evidence,
        )

    @classmethod
    def from_json(
        cls,
        path: str | os.PathLike[str],
        *,
        aliases: Mapping[str, str] | None = None,
        combine: str = "mixture",
        no_evidence: Mapping[str, str] | Iterable[str] | None = None,
    ) -> SemanticPrior:
        """Load a prior written by :meth:`to_json`."""
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        return cls.from_dict(data, aliases=aliases, combine=combine, no_evidence=no_evidence)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready representation (networks as counts and structure)."""
        out = {
            "format": FORMAT,
            "metadata": self.metadata,
            "room_prior": self._room_prior,
            "networks": [net.to_dict() for net in self._networks.values()],
        }
        if self._independent_counts:
            out["independent_classes"] = {
                c: {rt: round(v, 9) for rt, v in per_type.items()}
                for c, per_type in self._independent_counts.items()
            }
        return out

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_dict` as JSON, atomically (temporary file, then ``os.replace``)."""
        text = json.dumps(self.to_dict(), indent=1, sort_keys=True, ensure_ascii=False) + "\n"
        with atomic_write(path, "w") as fh:
            fh.write(text)

    # ----------------------------------------------------------------- inspection

    @property
    def room_types(self) -> tuple[str, ...]:
        """The room types (semantic spaces), sorted."""
        return tuple(self._networks)

    @property
    def classes(self) -> tuple[str, ...]:
        """The knowledge base's class vocabulary, sorted.

        The union of the networks' classes and the :attr:`independent_classes`.
        """
        return tuple(sorted(self._vocab))

    @property
    def independent_classes(self) -> dict[str, dict[str, float]]:
        """Classes outside the trees: class -> {room type: ``P_k(class present)``}.

        ``P_k = (count_k + alpha_k) / (n_rooms_k + 2 alpha_k)`` from the ``independent``
        counts (see the class); empty for a prior learned by :meth:`from_rooms`.
        """
        return {c: dict(per_type) for c, per_type in self._independent.items()}

    @property
    def no_evidence(self) -> dict[str, str]:
        """Names that carry no evidence on purpose: normalised name -> reason."""
        return dict(self._no_evidence)

    @property
    def room_prior(self) -> dict[str, float]:
        """The prior over room types (sums to one)."""
        return dict(self._room_prior)

    @property
    def aliases(self) -> dict[str, str]:
        """The alias table in use, keyed by normalised name."""
        return dict(self._aliases)

    def room_network(self, room_type: str) -> RoomTypeNetwork:
        """The network of ``room_type`` as plain data (structure and counts)."""
        if not isinstance(room_type, str):
            raise TypeError(f"room_type must be a str, got {_short(room_type)}")
        net = self._networks.get(room_type)
        if net is None:
            raise ValueError(f"room_type must be one of {list(self._networks)}, got {room_type!r}")
        return net

    def network(self, room_type: str) -> DiscreteBayesianNetwork:
        """The pgmpy ``DiscreteBayesianNetwork`` of ``room_type`` (built once; read-only).

        Examples
        --------
        >>> prior = SemanticPrior.from_rooms([("Kitchen", {"Fridge", "Sink"})])
        >>> sorted(prior.network("Kitchen").nodes())
        ['Fridge', 'Sink']
        """
        rt = self.room_network(room_type).room_type
        model = self._models.get(rt)
        if model is None:
            model = self._models[rt] = self._networks[rt].to_pgmpy()
        return model

    def canonical_class(self, name: str) -> str:
        """The knowledge-base class that ``name`` stands for.

        Raises
        ------
        ValueError
            If ``name`` resolves to no class; the message lists close matches, or says why
            the name carries no evidence (:attr:`no_evidence`).

        Examples
        --------
        >>> prior = SemanticPrior.from_rooms([("LivingRoom", {"Television", "Sofa"})])
        >>> prior.canonical_class("tv_monitor"), prior.canonical_class("couch")
        ('Television', 'Sofa')
        """
        check_class_name("name", name)
        out = self._resolve(name)
        if out is None:
            raise ValueError(self._unknown_message("name", name))
        return out

    def _resolve(self, name: str) -> str | None:
        try:
            return self._lookup[name]
        except KeyError:
            pass
        out: str | None = None
        if name in self._vocab:
            out = name
        else:
            key = normalise_name(name)
            alias = self._aliases.get(key)
            if alias is not None and alias in self._vocab:
                out = alias
            else:
                out = self._norm_vocab.get(key)
        self._lookup[name] = out
        return out

    def _unknown_message(self, arg: str, name: str) -> str:
        reason = self._no_evidence.get(normalise_name(name))
        if reason is not None:
            return (
                f"{arg} must be a class of the prior, got {name!r}, which carries no room-type "
                f"evidence on purpose ({reason}): the prior has nothing to say about it"
            )
        pool = {c: c for c in self._vocab}
        pool.update({k: v for k, v in self._aliases.items() if v in self._vocab})
        close = difflib.get_close_matches(name, list(pool), n=5, cutoff=0.6)
        close += difflib.get_close_matches(normalise_name(name), list(pool), n=5, cutoff=0.6)
        hints = list(dict.fromkeys(pool[c] for c in close))  # best first, no repeats
        hint = f"; close matches: {hints}" if hints else "; no close match"
        return f"{arg} must be a class of the prior, got unknown class {name!r}{hint}"

    def _resolve_evidence(self, evidence: Any, stacklevel: int) -> frozenset[str]:
        out = set()
        for name in _check_evidence(evidence):
            c = self._resolve(name)
            if c is None:
                if normalise_name(name) in self._no_evidence:
                    continue  # documented: no room-type evidence, ignored without a warning
                if name not in self._warned:
                    self._warned.add(name)
                    warnings.warn(
                        f"evidence class {name!r} is not in the prior's vocabulary and is "
                        "ignored (warned once per name)",
                        UserWarning,
                        stacklevel=stacklevel + 1,
                    )
            else:
                out.add(c)
        return frozenset(out)

    # ----------------------------------------------------------------- queries

    def _infer(self, room_type: str, target: str, evidence: Iterable[str]) -> float:
        """``P(target present | evidence present)`` in one network, by the tree sum-product.

        Cached per network: rooms whose evidence differs only outside a network share it.
        """
        key = (room_type, target, frozenset(evidence))
        p = self._infer_cache.get(key)
        if p is None:
            p = self._networks[room_type].conditional(target, key[2])
            if len(self._infer_cache) >= _CACHE_MAX:
                self._infer_cache.clear()
            self._infer_cache[key] = p
        return p

    def presence_probability(self, target: str) -> float:
        """The target's prior presence probability: the room-type mixture of its marginals.

        ``sum_k pi_k P_k(target)``, with ``P_k`` the marginal of network k, or its
        :attr:`RoomTypeNetwork.unseen_probability` if the target is not in network k.
        """
        return self.target_probability(target, ())

    def _presence(self, target: str) -> float:
        ind = self._independent.get(target)
        total = 0.0
        for rt, net in self._networks.items():
            if ind is not None:
                p = ind[rt]
            else:
                p = net.marginals()[target] if target in net else net.unseen_probability
            total += self._room_prior[rt] * p
        return total

    def _holds_independent(self, room_type: str, classes: Iterable[str]) -> bool:
        """Whether some class of ``classes`` is an independent class seen in ``room_type``."""
        for c in classes:
            counts = self._independent_counts.get(c)
            if counts is not None and counts[room_type] > 0.0:
                return True
        return False

    def target_probability(self, target: str, evidence: Iterable[str] = ()) -> float:
        """``P(c_T | E_i, r_i)``: probability that a room with evidence ``E_i`` holds the target.

        Parameters
        ----------
        target : str
            The target class (a knowledge-base name or an alias).
        evidence : iterable of str
            The room's evidence set ``E_i`` (classes present, e.g. from
            :func:`evidence_from_objects`). Unknown names are ignored with a warning
            (once per name).

        Returns
        -------
        float
            In [0, 1]; 1 if the target is itself in ``E_i``. With ``combine='max'``: the
            max over the networks ``B_i`` that contain the target and at least one
            evidence class of ``P(target | E_i restricted to the network)``, by exact
            inference (sum-product on the tree, equal to pgmpy variable elimination); if
            ``B_i`` is empty, the target's :meth:`presence_probability`. With
            ``combine='mixture'``: ``sum_k P(k | E_i) P_k(target | E_i restricted to
            network k)``, ``P_k`` the network's marginal when no evidence class is in it
            and its ``unseen_probability`` when the target is not. An independent target
            (:attr:`independent_classes`) has ``P_k(target)`` in network k whatever the
            evidence; under the max, ``B_i`` are then the types that saw the target. An
            independent evidence class counts as in network k if type k saw it. Names of
            :attr:`no_evidence` are ignored without a warning.

        Raises
        ------
        TypeError
            If ``target`` or an evidence element is not a string, or ``evidence`` is a
            string.
        ValueError
            If ``target`` is unknown (the message lists close matches) or carries no
            evidence (:attr:`no_evidence`; the message gives the reason).

        Notes
        -----
        Qian, Fu, Xiao, Section "Semantic Prior Knowledge", the max over ``B_i``
        (``combine="max"``; the default is the mixture, see the class); the empty case is
        METHOD.md section 5. Cached by ``(target, frozenset(evidence))``.

        Examples
        --------
        >>> rooms = [("Bathroom", {"Toilet", "Towel"}), ("Bathroom", {"Toilet"}),
        ...          ("Bedroom", {"Bed"})]
        >>> prior = SemanticPrior.from_rooms(rooms, alpha=1.0, combine="max")
        >>> prior.target_probability("Towel", {"Toilet"})  # (1 + 1) / (2 + 2)
        0.5
        >>> # No network holds Towel and Bed: the mixture (1/2 + 1/3) / 2 of the marginals.
        >>> round(prior.target_probability("Towel", {"Bed"}), 4)
        0.4167
        """
        if not isinstance(evidence, _FAST_EVIDENCE):
            evidence = _check_evidence(evidence)
        try:
            key = (target, evidence if isinstance(evidence, frozenset) else frozenset(evidence))
            return self._cache[key]
        except (KeyError, TypeError):
            pass
        check_class_name("target", target)
        t = self._resolve(target)
        if t is None:
            raise ValueError(self._unknown_message("target", target))
        ev = self._resolve_evidence(evidence, stacklevel=2)
        if t in ev:
            p = 1.0
        elif self.combine == "mixture":
            post = self.room_type_posterior(frozenset(ev))
            ind_t = self._independent.get(t)
            p = 0.0
            for rt, w in post.items():
                net = self._networks[rt]
                if ind_t is not None:
                    p += w * ind_t[rt]  # independent of the evidence given the room type
                elif t not in net:
                    p += w * net.unseen_probability
                else:
                    inside = [c for c in ev if c in net]
                    p += w * (self._infer(rt, t, inside) if inside else net.marginals()[t])
            p = min(1.0, max(0.0, p))
        else:
            best = -1.0
            ind_t = self._independent.get(t)
            for rt, net in self._networks.items():
                if ind_t is not None:
                    # B_i: the type has seen the target and holds some evidence class.
                    if self._independent_counts[t][rt] > 0.0 and (
                        any(c in net for c in ev) or self._holds_independent(rt, ev)
                    ):
                        best = max(best, ind_t[rt])
                elif t in net:
                    inside = [c for c in ev if c in net]
                    if inside:
                        best = max(best, self._infer(rt, t, inside))
                    elif self._holds_independent(rt, ev):
                        best = max(best, net.marginals()[t])
            p = best if best >= 0.0 else self._presence(t)
        if len(self._cache) >= _CACHE_MAX:
            self._cache.clear()
        self._cache[key] = p
        return p

    def _log_evidence(self, room_type: str, evidence: frozenset[str]) -> float:
        """``log P_k(E)`` by the chain rule, one variable-elimination query per factor."""
        net = self._networks[room_type]
        inside = sorted(c for c in evidence if c in net)
        ind = sorted(c for c in evidence if c in self._independent)
        outside = len(evidence) - len(inside) - len(ind)
        logp = outside * math.log(net.unseen_probability)
        if inside:
            marg = net.marginals()
            logp += math.log(marg[inside[0]])
            for i in range(1, len(inside)):
                logp += math.log(self._infer(room_type, inside[i], inside[:i]))
        for c in ind:  # independent of the rest given the room type
            logp += math.log(self._independent[c][room_type])
        return logp

    def room_type_posterior(self, evidence: Iterable[str] = ()) -> dict[str, float]:
        """``P(room type | E)``, the paper's "semantic room labels", most probable first.

        Parameters
        ----------
        evidence : iterable of str
            Classes present in the room; unknown names are ignored with a warning.

        Returns
        -------
        dict str -> float
            Sums to one; ordered by decreasing probability (ties by name).

        Notes
        -----
        ``P(k | E) ~ pi_k P_k(E)``, with ``P_k(E)`` the probability that every class of
        ``E`` in network k is present (exact, by the chain rule over variable-elimination
        queries) times ``P_k(c)`` for each independent class ``c`` of ``E``
        (:attr:`independent_classes`) and ``unseen_probability`` of network k for each
        other class outside it. Names of :attr:`no_evidence` are left out, as are unknown
        names (with a warning).

        Examples
        --------
        >>> rooms = [("Bathroom", {"Toilet", "Sink"}), ("Kitchen", {"Sink", "Fridge"})]
        >>> post = SemanticPrior.from_rooms(rooms).room_type_posterior({"Toilet"})
        >>> list(post), round(sum(post.values()), 9)
        (['Bathroom', 'Kitchen'], 1.0)
        """
        if not isinstance(evidence, _FAST_EVIDENCE):
            evidence = _check_evidence(evidence)
        try:
            key = evidence if isinstance(evidence, frozenset) else frozenset(evidence)
            return dict(self._post_cache[key])
        except (KeyError, TypeError):
            pass
        ev = self._resolve_evidence(evidence, stacklevel=2)
        logs = {}
        for rt in self._networks:
            w = self._room_prior[rt]
            logs[rt] = -math.inf if w == 0.0 else math.log(w) + self._log_evidence(rt, ev)
        top = max(logs.values())
        un = {rt: math.exp(v - top) for rt, v in logs.items()}
        z = sum(un.values())
        post = {rt: un[rt] / z for rt in sorted(un, key=lambda r: (-un[r], r))}
        if len(self._post_cache) >= _CACHE_MAX:
            self._post_cache.clear()
        self._post_cache[key] = post
        return dict(post)

    evidence_from_objects = staticmethod(evidence_from_objects)

    def clear_cache(self) -> None:
        """Forget cached query results (the pgmpy models are kept)."""
        self._cache.clear()
        self._post_cache.clear()
        self._infer_cache.clear()

    def cache_size(self) -> int:
        """Number of cached ``target_probability`` results."""
        return len(self._cache)

    def __repr__(self) -> str:
        sizes = ", ".join(f"{rt}: {len(net)}" for rt, net in self._networks.items())
        if self._independent:
            sizes += f"; {len(self._independent)} independent"
        return f"SemanticPrior({len(self._vocab)} classes; {sizes})"

    def __iter__(self) -> Iterator[RoomTypeNetwork]:
        return iter(self._networks.values())


@dataclass(frozen=True, slots=True, kw_only=True)
class UniformPrior:
    """The Method-S ablation prior: every query answers the same constant.

    Parameters
    ----------
    value : float
        ``P(c_T | E_i, r_i)`` for every room, in [0, 1]. The explore reward is linear in
        it, so any positive constant gives the same policy.
    room_types : tuple of str
        Room types of :meth:`room_type_posterior` (uniform over them).

    Examples
    --------
    >>> prior = UniformPrior()
    >>> prior.target_probability("anything", {"Toilet"}), prior.room_type_posterior()["Kitchen"]
    (0.5, 0.25)
    """

    value: float = 0.5
    room_types: tuple[str, ...] = DEFAULT_ROOM_TYPES

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", check_probability("value", self.value))
        types = tuple(self.room_types)
        if not types:
            raise ValueError("room_types must not be empty, got ()")
        for i, rt in enumerate(types):
            check_class_name(f"room_types[{i}]", rt)
        object.__setattr__(self, "room_types", tuple(sorted(set(types))))

    def target_probability(self, target: str, evidence: Iterable[str] = ()) -> float:
        """The constant :attr:`value` (arguments are only type-checked)."""
        check_class_name("target", target)
        _check_evidence(evidence)
        return self.value

    def presence_probability(self, target: str) -> float:
        """The constant :attr:`value`."""
        check_class_name("target", target)
        return self.value

    def room_type_posterior(self, evidence: Iterable[str] = ()) -> dict[str, float]:
        """Uniform over :attr:`room_types`."""
        _check_evidence(evidence)
        return {rt: 1.0 / len(self.room_types) for rt in self.room_types}

    evidence_from_objects = staticmethod(evidence_from_objects)

    def network(self, room_type: str) -> DiscreteBayesianNetwork:
        """Not available: the uniform prior has no networks."""
        raise ValueError(
            f"the uniform prior (Method-S ablation) has no networks, got room_type {room_type!r}"
        )
