"""Drawing a room type's Bayesian network (needs the ``viz`` extra: matplotlib)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from semsearch._validation import _short
from semsearch.prior.network import RoomTypeNetwork, SemanticPrior

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_network", "tree_layout"]


def _matplotlib() -> Any:
    try:
        import matplotlib
        from matplotlib import patches
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(
            "semsearch.prior.viz needs matplotlib: install the viz extra, "
            "pip install 'semsearch[viz]'"
        ) from exc
    return matplotlib, patches, Figure


def tree_layout(net: RoomTypeNetwork) -> dict[str, tuple[float, float]]:
    """Positions of a tree network: depth downwards, leaves side by side, parents centred.

    Examples
    --------
    >>> net = RoomTypeNetwork(room_type="K", n_rooms=2.0, alpha=1.0, classes=("A", "B", "C"),
    ...                       parents=(None, "A", "A"),
    ...                       counts=([0, 2], [[0, 1], [0, 1]], [[0, 1], [0, 1]]))
    >>> tree_layout(net)
    {'B': (0.0, -1.0), 'C': (1.0, -1.0), 'A': (0.5, 0.0)}
    """
    children: dict[str, list[str]] = {c: [] for c in net.classes}
    roots = []
    for c, p in zip(net.classes, net.parents):
        if p is None:
            roots.append(c)
        else:
            children[p].append(c)
    pos: dict[str, tuple[float, float]] = {}
    next_x = 0.0
    # Iterative post-order: a node is placed after all its children.
    for root in roots:
        stack: list[tuple[str, int, bool]] = [(root, 0, False)]
        while stack:
            node, depth, done = stack.pop()
            kids = children[node]
            if done or not kids:
                if kids:
                    x = sum(pos[k][0] for k in kids) / len(kids)
                else:
                    x, next_x = next_x, next_x + 1.0
                pos[node] = (x, -float(depth))
                continue
            stack.append((node, depth, True))
            stack.extend((k, depth + 1, False) for k in reversed(kids))
    return pos


def plot_network(
    network: SemanticPrior | RoomTypeNetwork,
    room_type: str | None = None,
    *,
    ax: Axes | None = None,
    cmap: str = "viridis",
) -> Axes:
    """Draw a room type's network, nodes coloured by their presence probability.

    Parameters
    ----------
    network : SemanticPrior or RoomTypeNetwork
        A prior (then ``room_type`` picks the network) or one network.
    room_type : str, optional
        Needed with a prior.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure (no pyplot, so no GUI backend is needed).
    cmap : str
        Colour map of the marginal ``P(present)`` in [0, 1].

    Returns
    -------
    matplotlib Axes

    Raises
    ------
    ImportError
        If matplotlib (the ``viz`` extra) is missing.

    Examples
    --------
    >>> import pytest; _ = pytest.importorskip("matplotlib")  # the viz extra
    >>> prior = SemanticPrior.from_rooms([("Kitchen", {"Fridge", "Sink"}), ("Kitchen", {"Fridge"})])
    >>> ax = plot_network(prior, "Kitchen")
    >>> sorted(t.get_text() for t in ax.texts)
    ['Fridge', 'Sink']
    """
    matplotlib, patches, figure_cls = _matplotlib()
    if isinstance(network, SemanticPrior):
        if room_type is None:
            raise ValueError(f"room_type is needed with a SemanticPrior, one of {network.room_types}")
        net = network.room_network(room_type)
    elif isinstance(network, RoomTypeNetwork):
        net = network
    else:
        raise TypeError(
            f"network must be a SemanticPrior or a RoomTypeNetwork, got {_short(network)}"
        )
    if ax is None:
        width = max(4.0, 0.9 * len(net))
        ax = figure_cls(figsize=(min(width, 40.0), 5.0)).add_subplot()
    pos = tree_layout(net)
    marg = net.marginals()
    colours = matplotlib.colormaps[cmap]
    for parent, child in net.edges:
        (x0, y0), (x1, y1) = pos[parent], pos[child]
        ax.add_patch(
            patches.FancyArrowPatch(
                (x0, y0), (x1, y1), arrowstyle="->", color="0.5", shrinkA=8, shrinkB=8,
                mutation_scale=10,
            )
        )
    for c, (x, y) in pos.items():
        p = marg[c]
        ax.text(
            x, y, c, ha="center", va="center", fontsize=7, rotation=30,
            bbox={"boxstyle": "round", "facecolor": colours(p), "alpha": 0.8},
            color="white" if p < 0.5 else "black",
        )
    xs = [x for x, _ in pos.values()]
    ys = [y for _, y in pos.values()]
    ax.set_xlim(min(xs) - 1.0, max(xs) + 1.0)
    ax.set_ylim(min(ys) - 0.7, max(ys) + 0.7)
    ax.set_axis_off()
    ax.set_title(f"{net.room_type}: {len(net)} classes, {net.n_rooms:g} rooms (colour: P(present))")
    return ax
