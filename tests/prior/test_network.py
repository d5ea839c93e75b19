"""Per-room-type networks, exact inference, the prior's queries, files and aliases."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import warnings

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semsearch.prior import (
    RoomTypeNetwork,
    SemanticPrior,
    UniformPrior,
    chow_liu_tree,
    cooccurrence_counts,
    evidence_from_objects,
    learn_network,
)

from .strategies import CLASSES, room_datasets

ROOMS = [
    ("Bathroom", {"Toilet", "Sink", "Towel"}),
    ("Bathroom", {"Toilet", "Sink"}),
    ("Bathroom", {"Toilet", "Towel"}),
    ("Bathroom", {"Sink"}),
    ("Bedroom", {"Bed", "Tv"}),
    ("Bedroom", {"Bed"}),
    ("Bedroom", {"Bed", "Towel"}),
]


# ------------------------------------------------------------------ brute force


def joint(net: RoomTypeNetwork) -> dict[tuple[int, ...], float]:
    """The joint distribution of a network by enumeration of all 2^n states."""
    index = {c: i for i, c in enumerate(net.classes)}
    out = {}
    for state in itertools.product((0, 1), repeat=len(net)):
        p = 1.0
        for c, par in zip(net.classes, net.parents):
            cpd = net.cpd(c)
            x = state[index[c]]
            p *= cpd[x] if par is None else cpd[x, state[index[par]]]
        out[state] = p
    return out


def brute_conditional(net, target, evidence):
    index = {c: i for i, c in enumerate(net.classes)}
    num = den = 0.0
    for state, p in joint(net).items():
        if all(state[index[e]] == 1 for e in evidence):
            den += p
            num += p * state[index[target]]
    return num / den


def brute_evidence(net, evidence):
    index = {c: i for i, c in enumerate(net.classes)}
    inside = [e for e in evidence if e in net]
    p = sum(q for s, q in joint(net).items() if all(s[index[e]] == 1 for e in inside))
    return p * net.unseen_probability ** (len(evidence) - len(inside))


def brute_target(prior, target, evidence):
    ev = set(evidence)
    if target in ev:
        return 1.0
    vals = [
        brute_conditional(net, target, [e for e in ev if e in net])
        for net in prior
        if target in net and any(e in net for e in ev)
    ]
    if vals:
        return max(vals)
    w = prior.room_prior
    total = 0.0
    for net in prior:
        if target in net:
            m = brute_conditional(net, target, [])
        else:
            m = net.unseen_probability
        total += w[net.room_type] * m
    return total


# ------------------------------------------------------------------ structure and CPDs


def test_cpds_are_lidstone_of_room_counts():
    net = learn_network("Bathroom", ROOMS, alpha=0.5)
    assert net.n_rooms == 4.0
    assert set(net.classes) == {"Toilet", "Sink", "Towel"}
    rooms = [s for rt, s in ROOMS if rt == "Bathroom"]
    for c, par in zip(net.classes, net.parents):
        cpd = net.cpd(c)
        if par is None:
            n_c = sum(c in s for s in rooms)
            assert cpd[1] == pytest.approx((n_c + 0.5) / (4 + 1.0))
            continue
        for v in (0, 1):
            with_v = [s for s in rooms if (par in s) == bool(v)]
            n_both = sum(c in s for s in with_v)
            assert cpd[1, v] == pytest.approx((n_both + 0.5) / (len(with_v) + 1.0))
            assert cpd[0, v] + cpd[1, v] == pytest.approx(1.0)


def test_root_is_the_most_frequent_class():
    net = learn_network("Bathroom", ROOMS)
    assert net.classes[0] in ("Sink", "Toilet")  # both in 3 of 4 rooms; first by name
    assert net.classes[0] == "Sink"
    assert net.parents[0] is None and all(p is not None for p in net.parents[1:])


def _mi(n_pair, n_single, n, alpha, i, j):
    t = np.array(
        [
            [n - n_single[i] - n_single[j] + n_pair[i, j], n_single[j] - n_pair[i, j]],
            [n_single[i] - n_pair[i, j], n_pair[i, j]],
        ]
    )
    p = (t + alpha) / (n + 4 * alpha)
    return float(np.sum(p * np.log(p / (p.sum(1, keepdims=True) * p.sum(0, keepdims=True)))))


@settings(max_examples=25)
@given(room_datasets(min_rooms=2, max_rooms=14), st.sampled_from([0.1, 0.5, 2.0]))
def test_chow_liu_maximises_total_mutual_information(rooms, alpha):
    n_pair, n_single, _ = cooccurrence_counts(rooms, CLASSES[:4])
    n = float(len(rooms))
    order, parent = chow_liu_tree(n_pair, n_single, n, alpha)
    assert sorted(order) == list(range(4)) and parent[order[0]] == -1
    edges = [(parent[v], v) for v in order[1:]]
    assert all(order.index(u) < order.index(v) for u, v in edges)
    found = sum(_mi(n_pair, n_single, n, alpha, u, v) for u, v in edges)
    # Every spanning tree of K4 (16 of them), by brute force.
    best = -math.inf
    pairs = list(itertools.combinations(range(4), 2))
    for sub in itertools.combinations(pairs, 3):
        g = nx.Graph(sub)
        if g.number_of_nodes() == 4 and nx.is_tree(g):
            best = max(best, sum(_mi(n_pair, n_single, n, alpha, u, v) for u, v in sub))
    assert found == pytest.approx(best, abs=1e-12)


@settings(max_examples=30)
@given(room_datasets(min_rooms=2, max_rooms=14), st.floats(0.05, 5.0))
def test_cpd_columns_sum_to_one_and_queries_are_probabilities(rooms, alpha):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prior = SemanticPrior.from_rooms(rooms, alpha=alpha)
    for net in prior:
        for c in net.classes:
            cpd = net.cpd(c)
            np.testing.assert_allclose(cpd.sum(axis=0), 1.0)
            assert np.all((cpd > 0.0) & (cpd < 1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # classes absent from the drawn rooms
        post = prior.room_type_posterior({"Towel", "Bed"})
        assert sum(post.values()) == pytest.approx(1.0)
        for c in prior.classes:
            p = prior.target_probability(c, {"Toilet"})
            assert 0.0 <= p <= 1.0


# ------------------------------------------------------------------ inference vs brute force


@settings(max_examples=15)
@given(
    room_datasets(min_rooms=2, max_rooms=14),
    st.sampled_from([0.3, 1.0]),
    st.frozensets(st.sampled_from(CLASSES)),
)
def test_inference_matches_enumeration(rooms, alpha, evidence):
    prior = SemanticPrior.from_rooms(rooms, alpha=alpha, combine="max")
    for net in prior:
        marg = net.marginals()
        for c in net.classes:
            assert marg[c] == pytest.approx(brute_conditional(net, c, []), rel=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # evidence classes absent from the drawn rooms
        for target in prior.classes:
            expected = brute_target(prior, target, evidence & set(prior.classes))
            assert prior.target_probability(target, evidence) == pytest.approx(expected, rel=1e-9)
    known = evidence & set(prior.classes)
    w = prior.room_prior
    un = {net.room_type: w[net.room_type] * brute_evidence(net, known) for net in prior}
    z = sum(un.values())
    post = prior.room_type_posterior(known)
    for rt, p in post.items():
        assert p == pytest.approx(un[rt] / z, rel=1e-9)
    assert list(post.values()) == sorted(post.values(), reverse=True)


def test_max_over_networks_and_fallback_by_hand():
    prior = SemanticPrior.from_rooms(ROOMS, alpha=1.0, combine="max")
    bath, bed = prior.room_network("Bathroom"), prior.room_network("Bedroom")
    # Towel is in both networks; evidence Toilet only in Bathroom, Bed only in Bedroom.
    p_bath = brute_conditional(bath, "Towel", ["Toilet"])
    p_bed = brute_conditional(bed, "Towel", ["Bed"])
    both = prior.target_probability("Towel", {"Toilet", "Bed"})
    assert both == pytest.approx(max(p_bath, p_bed))
    assert prior.target_probability("Towel", {"Toilet"}) == pytest.approx(p_bath)
    # Tv with Toilet: no network holds both, the mixture of marginals.
    tv_bed = brute_conditional(bed, "Tv", [])
    expected = 0.5 * tv_bed + 0.5 * bath.unseen_probability
    assert bath.unseen_probability == pytest.approx(1.0 / (4 + 2))
    assert prior.target_probability("Tv", {"Toilet"}) == pytest.approx(expected)
    assert prior.presence_probability("Tv") == pytest.approx(expected)
    assert prior.target_probability("Toilet", {"Toilet", "Bed"}) == 1.0


def test_pgmpy_model_matches_the_network():
    from pgmpy.inference import VariableElimination
    from pgmpy.models import DiscreteBayesianNetwork

    prior = SemanticPrior.from_rooms(ROOMS, combine="max")
    model = prior.network("Bathroom")
    assert isinstance(model, DiscreteBayesianNetwork)
    assert model is prior.network("Bathroom")  # built once
    net = prior.room_network("Bathroom")
    assert set(model.edges()) == set(net.edges)
    assert nx.is_tree(nx.Graph(model.edges()))
    for c in net.classes:
        np.testing.assert_allclose(model.get_cpds(c).get_values(), net.cpd(c).reshape(2, -1))
    q = VariableElimination(model).query(["Towel"], evidence={"Toilet": 1}, show_progress=False)
    assert q.values[1] == pytest.approx(prior.target_probability("Towel", ["Toilet"]))


# ------------------------------------------------------------------ cache, names, warnings


def test_cache_and_input_forms():
    prior = SemanticPrior.from_rooms(ROOMS)
    p = prior.target_probability("Towel", {"Toilet", "Sink"})
    assert prior.cache_size() == 1
    assert prior.target_probability("Towel", frozenset({"Sink", "Toilet"})) == p
    assert prior.target_probability("Towel", ["Sink", "Toilet", "Sink"]) == p
    assert prior.target_probability("Towel", (c for c in ("Sink", "Toilet"))) == p
    assert prior.cache_size() == 1
    prior.clear_cache()
    assert prior.cache_size() == 0
    assert prior.target_probability("Towel", {"Toilet", "Sink"}) == p


def test_unknown_evidence_warns_once_and_is_ignored():
    prior = SemanticPrior.from_rooms(ROOMS)
    p = prior.target_probability("Towel", {"Toilet"})
    with pytest.warns(UserWarning, match="'Spaceship' is not in the prior's vocabulary") as rec:
        q = prior.target_probability("Towel", {"Toilet", "Spaceship"})
    assert q == p
    assert rec[0].filename == __file__  # stacklevel points at the caller
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prior.target_probability("Sink", {"Toilet", "Spaceship"})
        prior.room_type_posterior({"Spaceship"})


def test_unknown_target_lists_close_matches():
    prior = SemanticPrior.from_rooms(ROOMS)
    with pytest.raises(ValueError, match=r"unknown class 'Towl'; close matches: \['Towel', "):
        prior.target_probability("Towl", {"Toilet"})
    with pytest.raises(ValueError, match="no close match"):
        prior.target_probability("Zebra")


def test_aliases_map_detector_names():
    rooms = [("LivingRoom", {"Television", "Sofa"}), ("Bathroom", {"Toilet", "Sink"})]
    prior = SemanticPrior.from_rooms(rooms)
    for name in ("tv", "TV", "tv_monitor", "Television", "television"):
        assert prior.canonical_class(name) == "Television"
    assert prior.canonical_class("couch") == "Sofa"
    assert prior.canonical_class("toilet") == "Toilet"  # by normalised name
    assert prior.target_probability("tv", {"couch"}) == prior.target_probability(
        "Television", {"Sofa"}
    )
    own = SemanticPrior.from_rooms(rooms, aliases={"Fernseher": "Television"})
    assert own.canonical_class("fernseher") == "Television"
    with pytest.raises(ValueError, match="unknown class 'tv'"):
        own.canonical_class("tv")


def test_json_round_trip(tmp_path):
    prior = SemanticPrior.from_rooms(ROOMS, alpha=0.7, room_prior="empirical")
    path = tmp_path / "prior.json"
    prior.to_json(path)
    assert not list(tmp_path.glob(".*.tmp"))
    again = SemanticPrior.from_json(path)
    assert again.room_types == prior.room_types and again.classes == prior.classes
    assert again.room_prior == pytest.approx(prior.room_prior)
    assert prior.room_prior["Bathroom"] == pytest.approx(4 / 7)
    for target in prior.classes:
        assert again.target_probability(target, {"Toilet"}) == pytest.approx(
            prior.target_probability(target, {"Toilet"}), rel=1e-9
        )
    data = json.loads(path.read_text())
    data["format"] = "something-else"
    with pytest.raises(ValueError, match="format"):
        SemanticPrior.from_dict(data)


def test_evidence_from_objects_threshold_rule():
    probs = np.array([[0.6, 0.3, 0.1], [0.2, 0.5, 0.3], [0.1, 0.1, 0.8]])
    names = ["toilet", "sink", "towel"]
    assert evidence_from_objects(probs, names) == {"toilet", "towel"}  # 0.5 is not > 0.5
    assert evidence_from_objects(probs, names, lambda_=0.25) == {"toilet", "sink", "towel"}
    assert evidence_from_objects(np.empty((0, 3)), names) == set()
    assert SemanticPrior.evidence_from_objects(probs[:1], names) == {"toilet"}
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        evidence_from_objects(probs[:, :2], names)
    with pytest.raises(ValueError, match="lambda_ must lie in"):
        evidence_from_objects(probs, names, lambda_=1.5)
    with pytest.raises(ValueError, match=r"probabilities in \[0, 1\]"):
        evidence_from_objects(probs * 2, names)


def test_uniform_prior():
    u = SemanticPrior.uniform()
    assert isinstance(u, UniformPrior)
    assert u.target_probability("Towel", {"Toilet"}) == u.target_probability("Tv", ()) == 0.5
    post = u.room_type_posterior({"Toilet"})
    assert post == {rt: 0.25 for rt in ("Bathroom", "Bedroom", "Kitchen", "LivingRoom")}
    assert UniformPrior(value=1.0, room_types=("A",)).target_probability("x") == 1.0
    with pytest.raises(TypeError, match="target must be a class name"):
        u.target_probability(3)
    with pytest.raises(ValueError, match="no networks"):
        u.network("Kitchen")
    with pytest.raises(ValueError, match="value must lie in"):
        UniformPrior(value=2.0)


# ------------------------------------------------------------------ bad input


def test_bad_input_errors():
    with pytest.raises(ValueError, match="at least one"):
        SemanticPrior.from_rooms([])
    with pytest.raises(ValueError, match="alpha must be > 0.*got -0.5"):
        SemanticPrior.from_rooms(ROOMS, alpha=-0.5)
    with pytest.raises(ValueError, match="alpha must be > 0.*got 0.0"):
        SemanticPrior.from_rooms(ROOMS, alpha=0.0)
    with pytest.raises(TypeError, match="element must be a class name"):
        SemanticPrior.from_rooms([("Bathroom", {"Toilet", 7})])
    with pytest.raises(ValueError, match="min_count must be >= 0"):
        SemanticPrior.from_rooms(ROOMS, min_count=-1)
    with pytest.raises(ValueError, match="room_prior must be"):
        SemanticPrior.from_rooms(ROOMS, room_prior="flat")
    with pytest.warns(UserWarning, match="room type 'Bedroom' dropped"):
        # Toilet and Sink in 4 of 5 bathrooms, Bed in 3 of 3 bedrooms.
        prior = SemanticPrior.from_rooms([*ROOMS, ("Bathroom", {"Toilet", "Sink"})], min_count=3.5)
    assert prior.room_types == ("Bathroom",)
    with pytest.raises(ValueError, match="no room type"), pytest.warns(UserWarning):
        SemanticPrior.from_rooms(ROOMS, min_count=10)
    prior = SemanticPrior.from_rooms(ROOMS)
    with pytest.raises(TypeError, match="target must be a class name"):
        prior.target_probability(None, {"Toilet"})
    with pytest.raises(TypeError, match="got the string 'Toilet'"):
        prior.target_probability("Towel", "Toilet")
    with pytest.raises(TypeError, match="evidence element must be a class name"):
        prior.target_probability("Towel", {"Toilet", 3})
    with pytest.raises(TypeError, match="evidence must be an iterable"):
        prior.room_type_posterior(5)
    with pytest.raises(ValueError, match="room_type must be one of"):
        prior.network("Garage")


def test_network_record_validation():
    ok = {
        "room_type": "K", "n_rooms": 2.0, "alpha": 1.0,
        "classes": ("A", "B"), "parents": (None, "A"), "counts": ([0, 2], [[0, 1], [0, 1]]),
    }
    RoomTypeNetwork(**ok)
    with pytest.raises(ValueError, match="must sum to n_rooms"):
        RoomTypeNetwork(**{**ok, "counts": ([0, 2], [[0, 1], [0, 2]])})
    with pytest.raises(ValueError, match="a class listed before it"):
        RoomTypeNetwork(**{**ok, "parents": ("B", None)})
    with pytest.raises(ValueError, match="alpha must be > 0"):
        RoomTypeNetwork(**{**ok, "alpha": 0.0})


def test_import_semsearch_does_not_import_pgmpy():
    code = (
        "import sys, semsearch, semsearch.prior; "
        "p = semsearch.prior.SemanticPrior.from_rooms([('K', {'a', 'b'})]); "
        "p.room_network('K'); "
        "print('pgmpy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
