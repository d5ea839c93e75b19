"""The paper's semantic SLAM figures and table (``viz`` extra: matplotlib, imported lazily).

Qian, Fu, Xiao, Section "Semantic SLAM results": position error, number of objects, cross
entropy, class entropy and A/D/E-optimality over time (one curve per run), the covariance
"bells" at two instants, and the table of final values. The inputs are the ``trace`` dicts
and ``snapshots`` of :class:`~semsearch.eval.metrics.SlamTracer` (or their JSON form, with
``None`` for NaN). Figures are built with :class:`matplotlib.figure.Figure` directly, never
pyplot, so no global backend is set (safe in notebooks); each is written as a PNG atomically
and returned.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._io import atomic_write
from semsearch._validation import _short

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "TABLE_ROWS",
    "plot_bells",
    "plot_covariance_optimality",
    "plot_cross_entropy",
    "plot_entropy",
    "plot_object_count",
    "plot_position_error",
    "plot_room_posteriors",
    "slam_table",
]

TABLE_ROWS: tuple[tuple[str, str], ...] = (
    ("MEDIAN(m)", "pos_err_median"),
    ("MEAN(m)", "pos_err_mean"),
    ("RMSE(m)", "pos_err_rmse"),
    ("Cross Entropy", "cross_entropy"),
    ("Entropy", "entropy"),
    ("A-OPT", "a_opt"),
    ("D-OPT", "d_opt"),
    ("E-OPT", "e_opt"),
)
"""Rows of the paper's "Semantic SLAM results" table: (label, SlamMetrics field)."""

_F = NDArray[np.float64]


# --------------------------------------------------------------------------- helpers


def _figure(**kw: Any) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("plots need matplotlib: pip install 'semsearch[viz]'") from exc
    return Figure(**kw)


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {_short(path)}")
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=100)


def _series(name: str, values: Any) -> _F:
    """A 1-D float series with ``None`` read as NaN (traces loaded from JSON)."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TypeError(f"{name} must be a sequence of numbers, got {_short(values)}")
    try:
        arr = np.array([math.nan if v is None else v for v in values], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a sequence of numbers or None, got {_short(values)}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    return arr


def _check_traces(traces: Any, keys: Sequence[str]) -> list[dict[str, _F]]:
    """Each trace as ``{"time": t, key: values}`` arrays of one length."""
    if isinstance(traces, Mapping):
        raise TypeError("traces must be a list of trace dicts (one per run), got a single dict")
    if isinstance(traces, (str, bytes)) or not isinstance(traces, Iterable):
        raise TypeError(f"traces must be a list of trace dicts, got {_short(traces)}")
    out = []
    for r, tr in enumerate(traces):
        if not isinstance(tr, Mapping):
            raise TypeError(f"traces[{r}] must be a dict, got {_short(tr)} ({type(tr).__name__})")
        arrays = {}
        for key in ("time", *keys):
            if key not in tr:
                raise ValueError(f"traces[{r}] lacks the key {key!r}; it has {sorted(tr)!r}")
            arrays[key] = _series(f"traces[{r}][{key!r}]", tr[key])
        n = arrays["time"].shape[0]
        for key, arr in arrays.items():
            if arr.shape[0] != n:
                raise ValueError(
                    f"traces[{r}][{key!r}] must have len(traces[{r}]['time']) = {n} entries, "
                    f"got {arr.shape[0]}"
                )
        out.append(arrays)
    if not out:
        raise ValueError("traces must hold at least one trace, got an empty list")
    return out


def _time_panels(
    traces: Any,
    path: str | os.PathLike[str],
    panels: Sequence[tuple[str, str]],
    title: str,
) -> Figure:
    """One panel per (field, y label), a curve per run, time on x; saved to ``path``."""
    runs = _check_traces(traces, [f for f, _ in panels])
    fig = _figure(figsize=(7.0, 2.4 * len(panels) + 0.6), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (key, ylabel) in zip(axes, panels):
        for r, run in enumerate(runs):
            ax.plot(run["time"], run[key], label=f"T{r + 1}", lw=1.2)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title)
    if len(runs) > 1:
        axes[0].legend(fontsize="small", ncol=min(len(runs), 5))
    _save(fig, path)
    return fig


# --------------------------------------------------------------------------- figures over time


def plot_position_error(traces: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Figure:
    """Median, mean and RMSE of the position error [m] over time, one curve per run.

    Parameters
    ----------
    traces : list of dict
        One :attr:`SlamTracer.trace <semsearch.eval.metrics.SlamTracer.trace>` per run.
    path : str or os.PathLike
        PNG file to write (atomically; its folder must exist).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    TypeError, ValueError
        On malformed traces (missing keys, unequal lengths, non-numbers) or a bad path.

    Notes
    -----
    Qian, Fu, Xiao, figure "position error".
    """
    panels = [("pos_err_median", "median [m]"), ("pos_err_mean", "mean [m]"), ("pos_err_rmse", "RMSE [m]")]
    return _time_panels(traces, path, panels, "Object position error")


def plot_object_count(traces: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Figure:
    """Number of map objects over time, one curve per run (arguments as :func:`plot_position_error`)."""
    return _time_panels(traces, path, [("n_objects", "objects")], "Number of identified objects")


def plot_cross_entropy(traces: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Figure:
    """Cross entropy against the true classes [nats] over time (as :func:`plot_position_error`)."""
    return _time_panels(traces, path, [("cross_entropy", "cross entropy [nats]")], "Class cross entropy")


def plot_entropy(traces: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Figure:
    """Mean class entropy [nats] over time (as :func:`plot_position_error`)."""
    return _time_panels(traces, path, [("entropy", "entropy [nats]")], "Class entropy")


def plot_covariance_optimality(traces: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Figure:
    """Mean A-, D- and E-optimality of the position covariances over time, three panels.

    As :func:`plot_position_error`; A-opt is the trace [m^2], D-opt the determinant [m^4],
    E-opt the largest eigenvalue [m^2]. Qian, Fu, Xiao, figure "object covariance".
    """
    panels = [("a_opt", "A-opt [m²]"), ("d_opt", "D-opt [m⁴]"), ("e_opt", "E-opt [m²]")]
    return _time_panels(traces, path, panels, "Object position covariance")


# --------------------------------------------------------------------------- snapshots


def _check_snapshot(name: str, snap: Any, key: str) -> None:
    """Raise unless ``snap`` is a snapshot dict holding ``time`` and ``key``."""
    if not isinstance(snap, Mapping):
        raise TypeError(f"{name} must be a snapshot dict, got {_short(snap)} ({type(snap).__name__})")
    for k in ("time", key):
        if k not in snap:
            raise ValueError(f"{name} lacks the key {k!r}; it has {sorted(snap)!r}")


def _snapshot_objects(name: str, snap: Any) -> tuple[float, _F, _F]:
    """``(time, means (n, 2), covs (n, 2, 2))`` of a snapshot dict."""
    _check_snapshot(name, snap, "objects")
    t = snap["time"]
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}['time'] must be a number [s], got {_short(t)}")
    means, covs = [], []
    for k, o in enumerate(snap["objects"]):
        if not isinstance(o, Mapping) or "mean" not in o or "cov" not in o:
            raise ValueError(f"{name}['objects'][{k}] must be a dict with 'mean' and 'cov', got {_short(o)}")
        m = np.asarray(o["mean"], dtype=np.float64)
        c = np.asarray(o["cov"], dtype=np.float64)
        if m.shape != (2,) or c.shape != (2, 2) or not (np.all(np.isfinite(m)) and np.all(np.isfinite(c))):
            raise ValueError(
                f"{name}['objects'][{k}] must have a finite (2,) mean and (2, 2) cov, got {_short(o)}"
            )
        if np.linalg.det(c) <= 0.0:
            raise ValueError(f"{name}['objects'][{k}]['cov'] must be positive definite, got {c.tolist()}")
        means.append(m)
        covs.append(c)
    return float(t), np.array(means).reshape(-1, 2), np.array(covs).reshape(-1, 2, 2)


def _density(means: _F, covs: _F, X: _F, Y: _F) -> _F:
    """Sum of the 2D Gaussian densities N(x; mean_i, cov_i) [1/m^2] on the grid (X, Y)."""
    z = np.zeros_like(X)
    for m, c in zip(means, covs):
        inv = np.linalg.inv(c)
        dx, dy = X - m[0], Y - m[1]
        q = inv[0, 0] * dx * dx + (inv[0, 1] + inv[1, 0]) * dx * dy + inv[1, 1] * dy * dy
        z += np.exp(-0.5 * q) / (2.0 * math.pi * math.sqrt(np.linalg.det(c)))
    return z


def plot_bells(
    snapshots: Sequence[Mapping[str, Any]],
    path: str | os.PathLike[str],
    *,
    kind: str = "image",
    resolution: int = 300,
) -> Figure:
    """The covariance "bells": per snapshot, the sum of the objects' Gaussian densities.

    Parameters
    ----------
    snapshots : list of dict
        :attr:`SlamTracer.snapshots <semsearch.eval.metrics.SlamTracer.snapshots>` (or a
        chosen few); one panel each, titled with its time.
    path : str or os.PathLike
        PNG file to write.
    kind : {"image", "surface"}
        A top-down image (``origin="lower"``, one square-root colour scale for all panels, so
        thin bells stay visible) or a 3D surface.
    resolution : int
        Grid points per axis, >= 10.

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Qian, Fu, Xiao, figure "covariance map" (t = 8 s and 70 s). The grid covers every
    object of every snapshot to 3 standard deviations, the same for all panels, so the
    peaks can be compared: a bell that grows taller and narrower is a position belief
    that became more certain.
    """
    if kind not in ("image", "surface"):
        raise ValueError(f"kind must be 'image' or 'surface', got {kind!r}")
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)):
        raise TypeError(f"resolution must be an int, got {_short(resolution)}")
    if resolution < 10:
        raise ValueError(f"resolution must be >= 10 grid points, got {int(resolution)!r}")
    if isinstance(snapshots, Mapping) or isinstance(snapshots, (str, bytes)) or not isinstance(
        snapshots, Iterable
    ):
        raise TypeError(f"snapshots must be a list of snapshot dicts, got {_short(snapshots)}")
    snaps = [_snapshot_objects(f"snapshots[{k}]", s) for k, s in enumerate(snapshots)]
    if not snaps:
        raise ValueError("snapshots must hold at least one snapshot, got an empty list")
    all_means = np.concatenate([m for _, m, _ in snaps])
    if all_means.shape[0]:
        sd = np.concatenate([np.sqrt(np.stack([c[:, 0, 0], c[:, 1, 1]], axis=1)) for _, _, c in snaps])
        lo = (all_means - 3.0 * sd).min(axis=0) - 0.1
        hi = (all_means + 3.0 * sd).max(axis=0) + 0.1
    else:
        lo, hi = np.zeros(2), np.ones(2)
    xs = np.linspace(lo[0], hi[0], int(resolution))
    ys = np.linspace(lo[1], hi[1], int(resolution))
    X, Y = np.meshgrid(xs, ys)
    Z = [_density(m, c, X, Y) for _, m, c in snaps]
    vmax = max(max(float(z.max()) for z in Z), 1e-12)

    from matplotlib.colors import PowerNorm

    n = len(snaps)
    fig = _figure(figsize=(5.0 * n, 4.2), layout="constrained")
    for k, ((t, means, _), z) in enumerate(zip(snaps, Z)):
        if kind == "image":
            ax = fig.add_subplot(1, n, k + 1)
            im = ax.imshow(
                z, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), norm=PowerNorm(0.5, 0.0, vmax),
                cmap="viridis", aspect="equal", interpolation="bilinear",
            )
            if means.shape[0]:
                ax.plot(means[:, 0], means[:, 1], "w+", ms=5)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            if k == n - 1:
                fig.colorbar(im, ax=ax, label="density [1/m²] (square-root scale)")
        else:
            ax = fig.add_subplot(1, n, k + 1, projection="3d")
            ax.plot_surface(X, Y, z, cmap="viridis", vmin=0.0, vmax=vmax, linewidth=0, rstride=2, cstride=2)
            ax.set_zlim(0.0, vmax)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
        ax.set_title(f"t = {t:g} s ({means.shape[0]} objects)")
    _save(fig, path)
    return fig


def _posteriors(name: str, snap: Any) -> tuple[float, dict[str, dict[str, float]]]:
    _check_snapshot(name, snap, "room_posteriors")
    posts = snap["room_posteriors"]
    if not isinstance(posts, Mapping):
        raise TypeError(f"{name}['room_posteriors'] must be a dict, got {_short(posts)}")
    out: dict[str, dict[str, float]] = {}
    for room, post in posts.items():
        if not isinstance(post, Mapping):
            raise TypeError(f"{name}['room_posteriors'][{room!r}] must be a dict, got {_short(post)}")
        try:
            out[str(room)] = {str(k): float(v) for k, v in post.items()}
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"{name}['room_posteriors'][{room!r}] must map room types to numbers, got {_short(post)}"
            ) from exc
    return float(snap["time"]), out


def plot_room_posteriors(
    snapshot_start: Mapping[str, Any],
    snapshot_end: Mapping[str, Any],
    path: str | os.PathLike[str],
) -> Figure:
    """Grouped bars of P(room type | objects) per room, at two instants (two panels).

    Parameters
    ----------
    snapshot_start, snapshot_end : dict
        Two :class:`~semsearch.eval.metrics.SlamTracer` snapshots (their
        ``"room_posteriors"`` and ``"time"``).
    path : str or os.PathLike
        PNG file to write.

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Qian, Fu, Xiao, Section "Semantic SLAM results" and the "semantic room labels" of
    the prior. Rooms on x (one group each), one bar per room type; a room not yet labelled
    in a snapshot has no bars there.
    """
    t0, p0 = _posteriors("snapshot_start", snapshot_start)
    t1, p1 = _posteriors("snapshot_end", snapshot_end)

    def _key(r: str) -> tuple[int, Any]:
        return (0, int(r)) if r.lstrip("-").isdigit() else (1, r)

    rooms = sorted(set(p0) | set(p1), key=_key)
    types = sorted({rt for p in (p0, p1) for post in p.values() for rt in post})
    fig = _figure(figsize=(max(7.0, 1.2 * len(rooms) + 4.0), 6.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    width = 0.8 / max(len(types), 1)
    x = np.arange(len(rooms), dtype=np.float64)
    for ax, (t, posts) in zip(axes, ((t0, p0), (t1, p1))):
        for k, rt in enumerate(types):
            vals = [posts.get(r, {}).get(rt, math.nan) for r in rooms]
            ax.bar(x - 0.4 + (k + 0.5) * width, vals, width, label=rt)
        ax.set_ylim(0.0, 1.0)
        ax.set_ylabel("P(room type)")
        ax.set_title(f"t = {t:g} s")
        ax.grid(True, axis="y", alpha=0.3)
    axes[-1].set_xticks(x, [f"room {r}" for r in rooms])
    if types:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper", fontsize="small")
    _save(fig, path)
    return fig


# --------------------------------------------------------------------------- table


def _fmt(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.3g}"


def slam_table(final_rows: Sequence[Mapping[str, Any]], labels: Sequence[str] | None = None) -> str:
    """The paper's "Semantic SLAM results" table as Markdown.

    Parameters
    ----------
    final_rows : list of dict
        Per run, ``SlamMetrics.to_dict()`` of its last sample (``None`` or NaN where
        undefined).
    labels : sequence of str, optional
        Column labels, one per run; default ``T1 .. Tn``.

    Returns
    -------
    str
        Rows MEDIAN(m), MEAN(m), RMSE(m), Cross Entropy, Entropy, A-OPT, D-OPT, E-OPT
        (:data:`TABLE_ROWS`); columns the runs and "Average", the mean over the runs with
        NaN/``None`` left out ("n/a" when all are). Values have 3 significant digits.

    Raises
    ------
    TypeError, ValueError
        On a missing field, a non-number, or ``labels`` of the wrong length.

    Examples
    --------
    >>> from semsearch.eval.metrics import SLAM_FIELDS
    >>> row = dict.fromkeys(SLAM_FIELDS, 0.5) | {"n_objects": 3, "n_matched": 2}
    >>> print(slam_table([row, row | {"entropy": None}]).splitlines()[6])
    | Entropy | 0.5 | n/a | 0.5 |
    """
    if isinstance(final_rows, Mapping) or isinstance(final_rows, (str, bytes)) or not isinstance(
        final_rows, Iterable
    ):
        raise TypeError(f"final_rows must be a list of dicts (one per run), got {_short(final_rows)}")
    rows = list(final_rows)
    if not rows:
        raise ValueError("final_rows must hold at least one run, got an empty list")
    if labels is None:
        names = [f"T{k + 1}" for k in range(len(rows))]
    else:
        if isinstance(labels, (str, bytes)) or not isinstance(labels, Iterable):
            raise TypeError(f"labels must be a sequence of str, got {_short(labels)}")
        names = [str(s) for s in labels]
        if len(names) != len(rows):
            raise ValueError(f"labels must have len(final_rows) = {len(rows)} entries, got {len(names)}")
    values = np.full((len(TABLE_ROWS), len(rows)), math.nan)
    for r, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise TypeError(f"final_rows[{r}] must be a dict, got {_short(row)} ({type(row).__name__})")
        for k, (_, key) in enumerate(TABLE_ROWS):
            if key not in row:
                raise ValueError(f"final_rows[{r}] lacks the field {key!r}; it has {sorted(row)!r}")
            v = row[key]
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"final_rows[{r}][{key!r}] must be a number or None, got {_short(v)}")
            values[k, r] = float(v)
    lines = [
        "| Metrics | " + " | ".join(names) + " | Average |",
        "|---|" + "---|" * (len(names) + 1),
    ]
    for k, (label, _) in enumerate(TABLE_ROWS):
        finite = values[k][np.isfinite(values[k])]
        avg = float(finite.mean()) if finite.size else math.nan
        lines.append(f"| {label} | " + " | ".join(_fmt(v) for v in values[k]) + f" | {_fmt(avg)} |")
    return "\n".join(lines)
