"""Top-down frames of an episode and the animated GIF of ``semsearch demo`` (``viz`` extra).

A :class:`Recorder` keeps what the robot knew at some steps (the SLAM map, rooms, frontier
edges, the visibility region of the goal, objects with covariance and class belief, the
planned path, the driven trajectory); :func:`write_gif` draws them with matplotlib
(imported lazily) and writes a GIF with Pillow.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._io import atomic_write

__all__ = ["Frame", "Recorder", "write_gif"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Frame:
    time: float
    status: str
    grid: NDArray[np.int8]
    rooms: NDArray[np.int32]
    extent: tuple[float, float, float, float]
    frontier: NDArray[np.bool_]
    region: NDArray[np.bool_]
    objects: tuple[tuple[NDArray[np.float64], NDArray[np.float64], str, float], ...]
    path: NDArray[np.float64]
    trajectory: NDArray[np.float64]
    pose: NDArray[np.float64]


@dataclass
class Recorder:
    """``on_step`` callback of :func:`~semsearch.eval.run_episode` that keeps frames.

    Parameters
    ----------
    every : float
        Keep a frame every this many seconds of simulated time.
    target : str
        The target class (its objects are drawn in red with their probability).
    """

    every: float = 2.0
    target: str = ""
    frames: list[Frame] = field(default_factory=list)
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    _next: float = 0.0

    def __call__(self, obs: Any, cmd: Any, agent: Any, info: dict[str, Any]) -> None:
        self.trajectory.append((float(obs.pose_mean[0]), float(obs.pose_mean[1])))
        ended = info.get("terminated") or info.get("truncated")
        if obs.time + 1e-9 < self._next and not ended:
            return
        self._next = obs.time + self.every
        fused = agent.fused_map
        if fused is None:
            return
        grid = fused.grid
        h, w = grid.shape
        ox, oy, _ = grid.origin
        extent = (ox, ox + w * grid.resolution, oy, oy + h * grid.resolution)
        goal = agent.goal
        frontier = np.zeros((h, w), bool)
        region = np.zeros((h, w), bool)
        if goal is not None and goal.target_mask.shape == (h, w):
            if goal.status.name == "EXPLORE":
                for e in goal.edges:
                    frontier[e.cells[:, 0], e.cells[:, 1]] = True
            else:
                region = np.asarray(goal.target_mask).copy()
        cols = [i for i, c in enumerate(fused.classes) if c == self.target]
        objs = tuple(
            (
                o.mean.copy(),
                o.cov.copy(),
                fused.classes[o.most_likely_class],
                float(o.class_probs[cols].sum()) if cols else 0.0,
            )
            for o in fused.objects
        )
        self.frames.append(
            Frame(
                time=float(obs.time),
                status=str(cmd.status),
                grid=np.asarray(grid.data).copy(),
                rooms=np.asarray(fused.rooms).copy(),
                extent=extent,
                frontier=frontier,
                region=region,
                objects=objs,
                path=np.asarray(cmd.path, dtype=np.float64).reshape(-1, 2).copy(),
                trajectory=np.array(self.trajectory),
                pose=np.asarray(obs.pose_mean).copy(),
            )
        )


def _ellipse(mean: NDArray[np.float64], cov: NDArray[np.float64], k: float = 2.0) -> NDArray[np.float64]:
    vals, vecs = np.linalg.eigh(cov)
    t = np.linspace(0, 2 * math.pi, 40)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (vecs @ (k * np.sqrt(np.maximum(vals, 0))[:, None] * circle)).T + mean


def write_gif(frames: list[Frame], path: str | os.PathLike[str], *, title: str = "", fps: int = 8) -> None:
    """Draw ``frames`` and write them as an animated GIF (needs the ``viz`` extra)."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - exercised without the extra
        raise ImportError("write_gif needs matplotlib: pip install 'semsearch[viz]'") from exc
    import io

    from PIL import Image

    if not frames:
        raise ValueError("frames must not be empty")
    images = []
    cmap = plt.get_cmap("tab20")
    for f in frames:
        fig, ax = plt.subplots(figsize=(6, 6), dpi=80)
        base = np.full((*f.grid.shape, 3), 0.55)
        base[f.grid == 0] = 1.0
        base[f.grid == 1] = 0.05
        rooms = f.rooms
        tint = np.zeros_like(base)
        has = (rooms > 0) & (f.grid == 0)
        if has.any():
            tint[has] = np.asarray([cmap((int(r) % 20) / 20)[:3] for r in rooms[has]])
            base[has] = 0.65 * base[has] + 0.35 * tint[has]
        base[f.frontier] = (0.1, 0.4, 1.0)
        base[f.region] = 0.5 * base[f.region] + 0.5 * np.array((0.2, 0.9, 0.2))
        ax.imshow(base, origin="lower", extent=f.extent, interpolation="nearest")
        if len(f.trajectory) > 1:
            ax.plot(f.trajectory[:, 0], f.trajectory[:, 1], "-", color="orange", lw=1.5, label="driven")
        if len(f.path) > 1:
            ax.plot(f.path[:, 0], f.path[:, 1], "--", color="magenta", lw=1.5, label="planned")
        for mean, cov, _cls, p in f.objects:
            e = _ellipse(mean, cov)
            is_target = p > 0.05
            ax.plot(e[:, 0], e[:, 1], "-", color="red" if is_target else "k", lw=0.8)
            ax.plot(*mean, "o", ms=3, color="red" if is_target else "k")
            if is_target:
                ax.annotate(
                    f"{p:.2f}",
                    (float(mean[0]), float(mean[1])),
                    fontsize=7,
                    color="red",
                    xytext=(3, 3),
                    textcoords="offset points",
                )
        x, y, yaw = f.pose
        ax.plot(x, y, "o", ms=7, color="orange", mec="k")
        ax.arrow(x, y, 0.4 * math.cos(yaw), 0.4 * math.sin(yaw), width=0.03, color="k")
        ax.set_title(f"{title}  t = {f.time:.0f} s  {f.status}", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, format="png")
        plt.close(fig)
        buf.seek(0)
        images.append(Image.open(buf).convert("P", palette=Image.Palette.ADAPTIVE))
    out = io.BytesIO()
    images[0].save(
        out, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
    )
    with atomic_write(path, "wb") as fh:
        fh.write(out.getvalue())
