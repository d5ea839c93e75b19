"""The network plot helper (drawing tests skipped without the viz extra)."""

from __future__ import annotations

import sys

import pytest

from semsearch.prior import SemanticPrior
from semsearch.prior.viz import plot_network, tree_layout

ROOMS = [
    ("Kitchen", {"Fridge", "Sink", "Microwave"}),
    ("Kitchen", {"Fridge", "Sink"}),
    ("Kitchen", {"Fridge"}),
]


def test_plot_network_draws_every_class_and_edge():
    pytest.importorskip("matplotlib")
    prior = SemanticPrior.from_rooms(ROOMS)
    ax = plot_network(prior, "Kitchen")
    net = prior.room_network("Kitchen")
    assert sorted(t.get_text() for t in ax.texts) == sorted(net.classes)
    arrows = [p for p in ax.patches if type(p).__name__ == "FancyArrowPatch"]
    assert len(arrows) == len(net.edges) == 2
    pos = tree_layout(net)
    for parent, child in net.edges:
        assert pos[child][1] == pos[parent][1] - 1.0
    with pytest.raises(ValueError, match="room_type is needed"):
        plot_network(prior)
    with pytest.raises(TypeError, match="network must be"):
        plot_network("Kitchen")


def test_missing_matplotlib_names_the_viz_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    prior = SemanticPrior.from_rooms(ROOMS)
    with pytest.raises(ImportError, match=r"semsearch\[viz\]"):
        plot_network(prior, "Kitchen")
