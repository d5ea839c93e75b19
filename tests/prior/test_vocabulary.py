"""The default knowledge base's vocabulary: COCO's indoor classes, mpcat40, R2V's fixtures.

Issue 14, item 6. The class lists are written here from their public definitions (COCO-80's
category list, Matterport3D's mpcat40.tsv); R2V's names are read from the shared data. The
answers the knowledge base gave before its vocabulary grew are pinned (computed before the
change, repr-exact floats).
"""

from __future__ import annotations

import json
import math
import warnings
from collections import Counter
from pathlib import Path

import pytest

from semsearch.prior import SemanticPrior, normalise_name
from semsearch.prior.aliases import NO_EVIDENCE_CLASSES
from semsearch.prior.procthor import (
    annotation_counts,
    group_counts,
    read_asset_types,
    read_houses,
)

# COCO-80 (Lin et al. 2014), the classes of its indoor supercategories furniture,
# electronic, appliance, indoor and kitchen, plus the food and sports classes ProcTHOR has.
COCO_INDOOR = (
    "chair", "couch", "potted plant", "bed", "dining table", "toilet",
    "tv", "laptop", "mouse", "remote", "keyboard", "cell phone",
    "microwave", "oven", "toaster", "sink", "refrigerator",
    "book", "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush",
    "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl",
    "apple", "sports ball", "baseball bat", "tennis racket",
)

# mpcat40 (Matterport3D, mpcat40.tsv), indices 0-40, split into the objects the prior speaks
# of and the structure / catch-alls / classes without ProcTHOR data that carry no evidence.
MPCAT40 = (
    "void", "wall", "floor", "chair", "door", "table", "picture", "cabinet", "cushion",
    "window", "sofa", "bed", "curtain", "chest_of_drawers", "plant", "sink", "stairs",
    "ceiling", "toilet", "stool", "towel", "mirror", "tv_monitor", "shower", "column",
    "bathtub", "counter", "fireplace", "lighting", "beam", "railing", "shelving", "blinds",
    "gym_equipment", "seating", "board_panel", "furniture", "appliances", "clothes",
    "objects", "misc",
)
MPCAT40_NO_EVIDENCE = frozenset(
    {"void", "wall", "floor", "door", "stairs", "ceiling", "column", "beam", "railing",
     "lighting", "mirror", "board_panel", "furniture", "objects", "misc"}
)
MPCAT40_OBJECTS = tuple(c for c in MPCAT40 if c not in MPCAT40_NO_EVIDENCE)

# The fixtures of issue 14: they must give evidence, not just resolve.
R2V_EVIDENCE = ("bathtub", "washing_basin", "cooking_counter", "entrance", "toilet")

# Before the vocabulary grew (recorded with the knowledge base of commit 74e6eba):
# (combine, target, evidence) -> P(target in room | evidence).
PINNED = {
    ("mixture", "Television", ()): 0.4768184238348844,
    ("mixture", "Television", ("Sofa",)): 0.8310091101453208,
    ("mixture", "Television", ("Toilet",)): 0.06674814741577455,
    ("mixture", "Television", ("Bed",)): 0.6205277380964523,
    ("mixture", "Television", ("Fridge",)): 0.33043813094009084,
    ("mixture", "Television", ("Painting",)): 0.486102466727798,
    ("mixture", "Television", ("Sofa", "TVStand")): 0.9179218398550228,
    ("mixture", "Television", ("Toilet", "Sink")): 0.03029041198001566,
    ("mixture", "Television", ("Bed", "Toilet")): 0.2843730452906481,
    ("mixture", "Toilet", ()): 0.255038300486435,
    ("mixture", "Toilet", ("Sofa",)): 0.05020371370756141,
    ("mixture", "Toilet", ("Sink",)): 0.9047935189070193,
    ("mixture", "Toilet", ("Bed",)): 0.04836973033553052,
    ("mixture", "Toilet", ("Fridge",)): 0.048432596042502725,
    ("mixture", "Toilet", ("Painting",)): 0.23946393204647376,
    ("mixture", "Toilet", ("Sofa", "TVStand")): 0.02353032429483542,
    ("mixture", "Towel", ()): 0.12705091627449727,
    ("mixture", "Towel", ("Sofa",)): 0.03452490729004381,
    ("mixture", "Towel", ("Toilet",)): 0.41771746348615135,
    ("mixture", "Towel", ("Bed",)): 0.03331795483215223,
    ("mixture", "Towel", ("Painting",)): 0.11991636708613482,
    ("mixture", "Towel", ("Toilet", "Sink")): 0.44296525710972057,
    ("mixture", "Towel", ("Bed", "Toilet")): 0.26693272042569793,
    ("max", "Television", ("Sofa",)): 0.918034858719935,
    ("max", "Television", ("Bed",)): 0.6390337106712923,
    ("max", "Television", ("Fridge",)): 0.31924294439620404,
    ("max", "Television", ("Painting",)): 0.9188067612986272,
    ("max", "Television", ("Sofa", "TVStand")): 0.9374999999999999,
    ("max", "Television", ("Toilet",)): 0.4768184238348844,
    ("max", "Toilet", ("Sink",)): 0.9633549622380597,
    ("max", "Toilet", ("Painting",)): 0.9573544004183557,
    ("max", "Toilet", ("Sofa",)): 0.255038300486435,
    ("max", "Towel", ("Toilet",)): 0.4439992838084247,
    ("max", "Towel", ("Painting",)): 0.4447245069890121,
    ("max", "Towel", ("Toilet", "Sink")): 0.4435788069463889,
    ("max", "Towel", ("Bed",)): 0.12705091627449727,
}
PINNED_POSTERIOR = {
    ("Toilet", "Sink"): {
        "Bathroom": 0.9985475572357996, "Bedroom": 0.00047022167825091555,
        "Kitchen": 0.00047022167825091555, "LivingRoom": 0.0005119994076985391,
    },
    ("Sofa", "TVStand"): {
        "Bathroom": 0.0020308630332554227, "Bedroom": 0.11785963045717239,
        "Kitchen": 0.0010189573205048917, "LivingRoom": 0.8790905491890674,
    },
}


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


@pytest.fixture(scope="module")
def procthor(shared_data):
    folder = shared_data / "procthor"
    if not folder.is_dir():
        pytest.skip(f"ProcTHOR data not found at {folder}")
    return folder


def _resolves_or_no_evidence(prior, name):
    """The class ``name`` resolves to, or None if it is a documented no-evidence name."""
    try:
        return prior.canonical_class(name)
    except ValueError as exc:
        assert normalise_name(name) in NO_EVIDENCE_CLASSES, str(exc)
        assert "no room-type evidence" in str(exc)
        return None


# ------------------------------------------------------------------ every name resolves


@pytest.mark.parametrize("name", COCO_INDOOR)
def test_every_coco_indoor_class_resolves(prior, name):
    assert prior.canonical_class(name) in prior.classes


@pytest.mark.parametrize("name", MPCAT40_OBJECTS)
def test_every_mpcat40_object_class_resolves(prior, name):
    assert prior.canonical_class(name) in prior.classes


@pytest.mark.parametrize("name", sorted(MPCAT40_NO_EVIDENCE))
def test_mpcat40_structure_is_no_evidence(prior, name):
    """Refused as a target with the reason; ignored without a warning as evidence."""
    with pytest.raises(ValueError, match="no room-type evidence on purpose"):
        prior.target_probability(name, {"Sofa"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert prior.target_probability("Toilet", {name, "Sink"}) == prior.target_probability(
            "Toilet", {"Sink"}
        )
        assert prior.room_type_posterior({name}) == prior.room_type_posterior(set())


def test_r2v_fixture_names_of_the_shared_file_resolve(prior, shared_data):
    path = shared_data / "r2v" / "r2v_floorplans.jsonl"
    if not path.is_file():
        pytest.skip(f"R2V data not found at {path}")
    names = Counter()
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            if line.strip():
                names.update(o["class"] for o in json.loads(line)["objects"])
    assert set(R2V_EVIDENCE) <= set(names), sorted(names)
    resolved = {name: _resolves_or_no_evidence(prior, name) for name in names}
    for name in R2V_EVIDENCE:
        assert resolved[name] in prior.classes, name
    # The classes semsearch.sim.r2v names these fixtures (tests/sim/test_loaders.py).
    assert [resolved[n] for n in ("toilet", "washing_basin", "bathtub", "cooking_counter")] == [
        "Toilet", "Sink", "Bathtub", "CounterTop"
    ]


@pytest.mark.parametrize(
    ("fixture", "room_type"),
    [("bathtub", "Bathroom"), ("washing_basin", "Bathroom"), ("toilet", "Bathroom"),
     ("cooking_counter", "Kitchen"), ("entrance", "LivingRoom")],
)
def test_r2v_fixtures_give_evidence(prior, fixture, room_type):
    post = prior.room_type_posterior({fixture})
    assert next(iter(post)) == room_type
    assert post[room_type] > 0.5  # against 0.25 with no evidence


def test_unknown_names_still_warn_or_raise(prior):
    with pytest.raises(ValueError, match="unknown class 'flux capacitor'"):
        prior.target_probability("flux capacitor", {"Sofa"})
    with pytest.warns(UserWarning, match="not in the prior's vocabulary"):
        p = prior.target_probability("Toilet", {"Sink", "a name never seen"})
    assert p == prior.target_probability("Toilet", {"Sink"})


def test_aliases_and_groups_keep_targets_apart(prior):
    """A category is its own class: searching a DiningTable never stops at a SideTable."""
    assert prior.canonical_class("table") == "Table" != prior.canonical_class("dining table")
    assert prior.canonical_class("washing_basin") == prior.canonical_class("sink") == "Sink"
    assert prior.canonical_class("cooking_counter") == prior.canonical_class("counter")


# ------------------------------------------------------------------ existing answers


@pytest.mark.parametrize(("key", "expected"), sorted(PINNED.items()))
def test_existing_answers_are_unchanged(key, expected):
    combine, target, evidence = key
    p = SemanticPrior.default(combine=combine).target_probability(target, set(evidence))
    assert p == pytest.approx(expected, rel=0.0, abs=1e-12)


@pytest.mark.parametrize(("evidence", "expected"), sorted(PINNED_POSTERIOR.items()))
def test_existing_room_type_posteriors_are_unchanged(prior, evidence, expected):
    post = prior.room_type_posterior(set(evidence))
    assert post == pytest.approx(expected, rel=0.0, abs=1e-12)


def test_independent_classes_change_no_answer_that_does_not_name_them(prior):
    """The default prior against the same networks without independent classes: equal bits."""
    bare = SemanticPrior(list(prior), room_prior=prior.room_prior)
    assert set(bare.classes) | set(prior.independent_classes) == set(prior.classes)
    singles = [()] + [(c,) for c in bare.classes[::12]] + [("Toilet", "Sink"), ("Bed", "Sofa")]
    for combine in ("mixture", "max"):
        a = SemanticPrior(list(prior), room_prior=prior.room_prior, combine=combine)
        b = SemanticPrior.default(combine=combine)
        for target in bare.classes[::11]:
            for ev in singles:
                assert a.target_probability(target, ev) == b.target_probability(target, ev)
        for ev in singles:
            assert a.room_type_posterior(ev) == b.room_type_posterior(ev)


# ------------------------------------------------------------------ learned distributions


def _q_by_annotation(rooms, pa):
    """Mean frequency, per annotation value, of the classes the houses hold (from the JSON)."""
    keys = {"Bathroom": "inBathrooms", "Bedroom": "inBedrooms", "Kitchen": "inKitchens",
            "LivingRoom": "inLivingRooms"}
    seen = set().union(*(c for _, c in rooms))
    freqs: dict[int, list[float]] = {}
    for rt, key in keys.items():
        of_type = [c for t, c in rooms if t == rt]
        for cls, value in pa[key].items():
            if value is None or pa["isStructure"].get(cls) or cls not in seen:
                continue
            freqs.setdefault(int(value), []).append(sum(cls in c for c in of_type) / len(of_type))
    return {v: sum(f) / len(f) for v, f in freqs.items()}, keys


def test_bathtub_is_absent_from_procthor(procthor):
    db = json.loads((procthor / "asset-database.json").read_text(encoding="utf-8"))
    pa = json.loads((procthor / "placement-annotations.json").read_text(encoding="utf-8"))
    assert not any("bath" in t.lower() for t in db)
    assert not any("bath" in t.lower() for t in pa["inBathrooms"])


def test_annotation_learned_distributions_match_the_annotations(prior, procthor):
    """Classes ProcTHOR lacks: P_k = (n_k q(a_k) + alpha) / (n_k + 2 alpha), counted here anew."""
    rooms = [r for rs in read_houses(procthor / "houses", read_asset_types(
        procthor / "asset-database.json")).values() for r in rs]
    pa = json.loads((procthor / "placement-annotations.json").read_text(encoding="utf-8"))
    q, keys = _q_by_annotation(rooms, pa)
    n = Counter(rt for rt, _ in rooms)
    sources = prior.metadata["independent_sources"]
    like = {c: s.rsplit(" ", 1)[1] for c, s in sources.items() if s.startswith("placement")}
    assert {"Bathtub", "Oven", "Keyboard"} <= set(like)
    for cls, ref in like.items():
        assert all(cls not in c for _, c in rooms)
        for rt, p in prior.independent_classes[cls].items():
            a = pa[keys[rt]][ref]
            count = n[rt] * q[a] if a >= 1 else 0.0
            assert p == pytest.approx((count + 0.5) / (n[rt] + 1.0), abs=1e-9), (cls, rt)
    bathtub = prior.independent_classes["Bathtub"]
    assert max(bathtub, key=bathtub.get) == "Bathroom"
    assert bathtub["Bathroom"] > 0.4 > 0.03 > max(bathtub["Kitchen"], bathtub["Bedroom"],
                                                  bathtub["LivingRoom"])


def test_entrance_and_window_match_the_houses_doors_and_windows(prior, procthor):
    counts: dict[str, Counter] = {"Entrance": Counter(), "Window": Counter()}
    n = Counter()
    for path in sorted(Path(procthor / "houses").glob("*.json")):
        house = json.loads(path.read_text(encoding="utf-8"))
        types = {r["id"]: r["roomType"] for r in house["rooms"]}
        n.update(types.values())
        exterior = [d for d in house["doors"] if "exterior" in d["wall0"] + d["wall1"]]
        assert len(exterior) == 1  # one front door per house
        counts["Entrance"][types[exterior[0]["room0"]]] += 1
        windowed = {w["room0"] for w in house.get("windows", [])}
        counts["Window"].update(types[r] for r in windowed)
    assert sum(counts["Entrance"].values()) == 24
    for cls, per_type in counts.items():
        for rt, p in prior.independent_classes[cls].items():
            assert p == pytest.approx((per_type[rt] + 0.5) / (n[rt] + 1.0), abs=1e-12), (cls, rt)


def test_table_counts_the_rooms_holding_any_table(prior, procthor):
    houses = read_houses(procthor / "houses", read_asset_types(procthor / "asset-database.json"))
    tables = {"CoffeeTable", "Desk", "DiningTable", "SideTable"}
    n, hits = Counter(), Counter()
    for rooms in houses.values():
        for rt, classes in rooms:
            n[rt] += 1
            hits[rt] += bool(tables & classes)
    for rt, p in prior.independent_classes["Table"].items():
        assert p == pytest.approx((hits[rt] + 0.5) / (n[rt] + 1.0), abs=1e-12)


# ------------------------------------------------------------------ independent classes


ROOMS = [
    ("Bathroom", {"Toilet", "Sink"}), ("Bathroom", {"Toilet"}), ("Bathroom", {"Sink"}),
    ("Kitchen", {"Sink", "Fridge"}), ("Kitchen", {"Fridge"}),
]


def _with_bath(combine="mixture"):
    base = SemanticPrior.from_rooms(ROOMS, alpha=1.0)
    return SemanticPrior(
        list(base), independent={"Bathtub": {"Bathroom": 2.0}}, combine=combine, aliases={}
    )


def test_independent_class_queries_in_closed_form():
    prior = _with_bath()
    # P_k(Bathtub) = (count + alpha) / (n + 2 alpha): Bathroom (2+1)/(3+2), Kitchen 1/(2+2).
    assert prior.independent_classes == {"Bathtub": {"Bathroom": 0.6, "Kitchen": 0.25}}
    post = prior.room_type_posterior({"Bathtub"})
    assert post["Bathroom"] == pytest.approx(0.6 / 0.85)
    assert prior.target_probability("Bathtub", ()) == pytest.approx((0.6 + 0.25) / 2)
    # Target Bathtub with evidence Fridge: mixture of P_k(Bathtub) under P(k | Fridge).
    w = prior.room_type_posterior({"Fridge"})
    assert prior.target_probability("Bathtub", {"Fridge"}) == pytest.approx(
        w["Bathroom"] * 0.6 + w["Kitchen"] * 0.25
    )
    # Target Toilet with evidence Bathtub: independent given the type, so only the weights move.
    bare = SemanticPrior.from_rooms(ROOMS, alpha=1.0)
    wb = prior.room_type_posterior({"Bathtub"})
    marg = {net.room_type: net.marginals().get("Toilet", net.unseen_probability) for net in bare}
    assert prior.target_probability("Toilet", {"Bathtub"}) == pytest.approx(
        sum(wb[k] * marg[k] for k in wb)
    )
    # The max rule: only the networks that saw the bathtub and hold some evidence class.
    mx = _with_bath("max")
    # Only the Bathroom saw a bathtub, and it holds no Fridge: B_i is empty, the presence.
    assert mx.target_probability("Bathtub", {"Fridge"}) == pytest.approx((0.6 + 0.25) / 2)
    assert mx.target_probability("Bathtub", {"Toilet"}) == pytest.approx(0.6)
    assert mx.target_probability("Toilet", {"Bathtub"}) == pytest.approx(
        bare.room_network("Bathroom").marginals()["Toilet"]
    )


def test_independent_classes_survive_a_file_round_trip(tmp_path):
    prior = _with_bath()
    prior.to_json(tmp_path / "kb.json")
    again = SemanticPrior.from_json(tmp_path / "kb.json", aliases={})
    assert again.independent_classes == prior.independent_classes
    assert again.room_type_posterior({"Bathtub", "Sink"}) == prior.room_type_posterior(
        {"Bathtub", "Sink"}
    )


@pytest.mark.parametrize(
    ("independent", "error", "match"),
    [
        ({"Toilet": {"Bathroom": 1.0}}, ValueError, "must not be"),
        ({"toilet": {"Bathroom": 1.0}}, ValueError, "normalise like"),
        ({"Bathtub": {"Garage": 1.0}}, ValueError, "room type 'Garage'"),
        ({"Bathtub": {"Bathroom": 4.0}}, ValueError, r"in \[0, 3.0\]"),
        ({"Bathtub": {"Bathroom": -1.0}}, ValueError, "count of rooms"),
        ({"Bathtub": {"Bathroom": math.nan}}, ValueError, "Bathtub"),
        ({"Bathtub": 2.0}, TypeError, "mapping room type"),
        (["Bathtub"], TypeError, "independent must be a mapping"),
    ],
)
def test_bad_independent_classes_are_refused(independent, error, match):
    base = SemanticPrior.from_rooms(ROOMS)
    with pytest.raises(error, match=match):
        SemanticPrior(list(base), independent=independent)


def test_no_evidence_table_can_be_replaced():
    base = SemanticPrior.from_rooms(ROOMS)
    prior = SemanticPrior(list(base), no_evidence=["Window Frame"])
    assert prior.no_evidence == {"windowframe": "no evidence"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prior.room_type_posterior({"window_frame"})
    with pytest.raises(TypeError, match="no_evidence"):
        SemanticPrior(list(base), no_evidence="wall")


def test_group_and_annotation_counts():
    soft = [("Bathroom", {"Blinds": 0.5, "ShowerCurtain": 0.5}), ("Bedroom", {"Blinds": 1.0})]
    assert group_counts(soft, {"Curtain": ["Blinds", "ShowerCurtain"]}) == {
        "Curtain": {"Bathroom": 0.75, "Bedroom": 1.0}
    }
    with pytest.raises(ValueError, match="annotated ProcTHOR type"):
        annotation_counts(soft, {"Bathroom": {"Towel": 2}}, {2: 0.4}, {"Bathtub": "Nope"})
