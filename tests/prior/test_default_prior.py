"""The shipped knowledge base, and learning from the shared ProcTHOR houses."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from semsearch.prior import SemanticPrior
from semsearch.prior.procthor import read_asset_types, read_houses

ROOT = Path(__file__).resolve().parents[2]
DATA_FILE = ROOT / "semsearch" / "prior" / "data" / "procthor_prior.json"


@pytest.fixture(scope="module")
def prior():
    return SemanticPrior.default()


@pytest.fixture(scope="module")
def houses(shared_data):
    procthor = shared_data / "procthor"
    if not procthor.is_dir():
        pytest.skip(f"ProcTHOR data not found at {procthor}")
    return read_houses(procthor / "houses", read_asset_types(procthor / "asset-database.json"))


def test_shipped_file_is_small_open_json_with_its_notice():
    assert DATA_FILE.stat().st_size < 200_000
    assert DATA_FILE.read_text(encoding="utf-8").lstrip().startswith("{")
    licence = DATA_FILE.parent / "LICENSE-procthor"
    assert "Apache License" in licence.read_text(encoding="utf-8")
    assert "Allen Institute for AI" in (DATA_FILE.parent / "NOTICE").read_text(encoding="utf-8")


def test_default_prior_room_types_and_vocabulary(prior):
    assert prior.room_types == ("Bathroom", "Bedroom", "Kitchen", "LivingRoom")
    for name in ("Towel", "Toilet", "Sink", "Bed", "Sofa", "Television", "Fridge", "Microwave"):
        assert name in prior.classes
    assert prior.room_prior == pytest.approx(dict.fromkeys(prior.room_types, 0.25))


def test_default_prior_behaviour(prior):
    towel_bathroom = prior.target_probability("Towel", {"Toilet", "Sink"})
    towel_bedroom = prior.target_probability("Towel", {"Bed"})
    assert towel_bathroom > towel_bedroom
    assert prior.target_probability("Television", {"Sofa"}) > prior.target_probability(
        "Television", {"Toilet"}
    )
    assert prior.target_probability("Microwave", {"Fridge"}) > prior.target_probability(
        "Microwave", {"Bed"}
    )
    # Detector names reach the same answers through the alias table.
    assert prior.target_probability("tv_monitor", {"couch"}) == prior.target_probability(
        "Television", {"Sofa"}
    )


@pytest.mark.parametrize(
    ("evidence", "room_type"),
    [({"Toilet"}, "Bathroom"), ({"Bed"}, "Bedroom"), ({"Fridge"}, "Kitchen"),
     ({"Sofa"}, "LivingRoom"), ({"toilet", "sink"}, "Bathroom")],
)
def test_room_type_posterior_puts_the_right_type_first(prior, evidence, room_type):
    post = prior.room_type_posterior(evidence)
    assert next(iter(post)) == room_type
    assert sum(post.values()) == pytest.approx(1.0)


def test_no_evidence_gives_the_room_prior(prior):
    assert prior.room_type_posterior(set()) == pytest.approx(prior.room_prior)


def test_held_back_rooms_get_their_room_type_first(houses):
    """6-fold split of the 24 houses: learn on 20, rank the room types of the other 4's rooms."""
    names = sorted(houses)
    hits = total = 0
    for fold in range(6):
        held_back = names[fold::6]
        train = [room for n in names if n not in held_back for room in houses[n]]
        learned = SemanticPrior.from_rooms(train)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # classes the training houses never hold
            for n in held_back:
                for room_type, classes in houses[n]:
                    total += 1
                    hits += next(iter(learned.room_type_posterior(classes))) == room_type
    assert total == 84
    # Measured 76 / 84 = 0.905 (alpha = 0.5; chance is about 0.25); the misses are living
    # rooms taken for bedrooms. benchmarks/bench_prior.py --held-back prints the figures.
    assert hits / total >= 0.85, f"{hits} of {total} held-back rooms ranked first"


def test_rebuilding_the_default_prior_gives_the_same_file(shared_data, tmp_path):
    procthor = shared_data / "procthor"
    out = tmp_path / "procthor_prior.json"
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "build_default_prior.py"),
         "--data-dir", str(procthor), "--out", str(out)],
        check=True, capture_output=True, text=True,
    )
    assert out.read_bytes() == DATA_FILE.read_bytes()
    assert (tmp_path / "LICENSE-procthor").read_bytes() == (procthor / "LICENSE").read_bytes()
