"""Top-down frames of an episode and the animated GIF of ``semsearch demo`` (``viz`` extra).

A :class:`Recorder` keeps what the robot knew at some steps (the SLAM map, rooms, frontier
edges, the visibility region of the goal, objects with covariance and class belief, the
planned path, the driven trajectory); :func:`write_gif` draws them and writes a GIF with
Pillow. The drawing is made for a person who looks once:

- known free space white, occupied near black, unknown mid grey;
- rooms tinted in strong qualitative colours, stable per room id (:data:`ROOM_PALETTE`);
- the goal's frontier edges thick in bright magenta (:data:`FRONTIER_COLOUR`), the goal's
  visibility region hatched in green;
- objects with their 2-sigma covariance ellipse: target-class candidates in red with
  their target probability, the others small and grey with their most likely class;
- the planned path (blue, dashed), the driven trajectory (orange), the robot and its
  heading, a legend, a 1 m scale bar and a title line with sim time, status and target.

Drawing is done with numpy and ``PIL.ImageDraw`` (no matplotlib figure per frame), so 50
frames take well under a second or two; text uses matplotlib's DejaVu Sans when matplotlib
is installed, Pillow's default font otherwise. All frames share one palette.
"""

from __future__ import annotations

import io
import itertools
import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semsearch._io import atomic_write

__all__ = ["FRONTIER_COLOUR", "ROOM_PALETTE", "Frame", "Recorder", "render_frame", "write_gif"]

RGB = tuple[int, int, int]

FREE_COLOUR: RGB = (255, 255, 255)
OCCUPIED_COLOUR: RGB = (25, 25, 30)
UNKNOWN_COLOUR: RGB = (150, 150, 155)
#: Room tints (a qualitative palette without the red, blue, orange, green and magenta of
#: the overlays); room ``k`` gets ``ROOM_PALETTE[(k - 1) % len(ROOM_PALETTE)]``.
ROOM_PALETTE: tuple[RGB, ...] = (
    (117, 112, 179),  # purple
    (230, 171, 2),  # mustard
    (86, 180, 233),  # sky
    (166, 118, 29),  # brown
    (188, 189, 34),  # olive
    (252, 141, 98),  # salmon
    (120, 144, 156),  # slate
    (202, 178, 214),  # lavender
)
ROOM_ALPHA = 0.45
FRONTIER_COLOUR: RGB = (255, 0, 220)
REGION_COLOUR: RGB = (0, 150, 60)
PATH_COLOUR: RGB = (0, 70, 255)
TRAJECTORY_COLOUR: RGB = (255, 130, 0)
TARGET_COLOUR: RGB = (225, 0, 0)
OTHER_COLOUR: RGB = (95, 95, 95)
ROBOT_COLOUR: RGB = (255, 130, 0)
STATUS_COLOURS: dict[str, RGB] = {
    "EXPLORE": (0, 70, 255),
    "REDUCE_UNCERTAINTY": (200, 100, 0),
    "DONE": (0, 140, 50),
    "FAILED": (225, 0, 0),
}

_TITLE_H = 30  # [px]
_LEGEND_W = 190  # [px]
_MAP_PX = 600  # [px] aimed at along the map's longer side


@dataclass(frozen=True, slots=True, kw_only=True)
class Frame:
    """What the robot knew at one instant (recorded by :class:`Recorder`).

    ``grid`` and ``rooms`` are (H, W) in the grid convention (row with +y); ``extent`` is
    (x_min, x_max, y_min, y_max) [m]; ``objects`` holds (mean (2,), cov (2, 2), most
    likely class, target probability) per object.
    """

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
    target: str = ""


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
        goal = getattr(agent, "goal", None)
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
        rooms = getattr(fused, "rooms", None)
        self.frames.append(
            Frame(
                time=float(obs.time),
                status=str(cmd.status),
                grid=np.asarray(grid.data).copy(),
                rooms=np.zeros((h, w), np.int32) if rooms is None else np.asarray(rooms).copy(),
                extent=extent,
                frontier=frontier,
                region=region,
                objects=objs,
                path=np.asarray(cmd.path, dtype=np.float64).reshape(-1, 2).copy(),
                trajectory=np.array(self.trajectory).reshape(-1, 2),
                pose=np.asarray(obs.pose_mean).copy(),
                target=self.target,
            )
        )


def _ellipse(mean: NDArray[np.float64], cov: NDArray[np.float64], k: float = 2.0) -> NDArray[np.float64]:
    """(40, 2) points [m] of the ``k``-sigma ellipse of ``cov`` around ``mean``."""
    vals, vecs = np.linalg.eigh(np.asarray(cov, dtype=np.float64))
    t = np.linspace(0, 2 * math.pi, 40)
    circle = np.stack([np.cos(t), np.sin(t)])
    return np.asarray((vecs @ (k * np.sqrt(np.maximum(vals, 0))[:, None] * circle)).T + mean)


# ----------------------------------------------------------------------------- drawing


@lru_cache(maxsize=8)
def _font(size: int, bold: bool = False) -> Any:
    from PIL import ImageFont

    try:
        import matplotlib

        name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
        return ImageFont.truetype(os.path.join(matplotlib.get_data_path(), "fonts", "ttf", name), size)
    except (ImportError, OSError):
        try:
            return ImageFont.load_default(size=size)
        except TypeError:  # pragma: no cover - Pillow < 10.1
            return ImageFont.load_default()


def _is_target(cls: str, p: float, target: str) -> bool:
    """Drawn as a target candidate: most likely the target, or a fair chance of it."""
    return (bool(target) and cls == target) or p >= 0.2


def _map_image(f: Frame, scale: int) -> NDArray[np.uint8]:
    """(H s, W s, 3) uint8 image of the grid, rooms, goal region and frontier, top row first."""
    grid = f.grid
    img = np.empty((*grid.shape, 3), np.float32)
    img[:] = UNKNOWN_COLOUR
    free = grid == 0
    img[free] = FREE_COLOUR
    img[grid == 1] = OCCUPIED_COLOUR
    rooms = np.asarray(f.rooms)
    if rooms.shape == grid.shape:
        tinted = free & (rooms > 0)
        if tinted.any():
            pal = np.asarray(ROOM_PALETTE, np.float32)
            tint = pal[(rooms[tinted] - 1) % len(pal)]
            img[tinted] = (1.0 - ROOM_ALPHA) * img[tinted] + ROOM_ALPHA * tint
    region = np.asarray(f.region, bool)
    frontier = np.asarray(f.frontier, bool)
    if region.shape == grid.shape and region.any():
        img[region] = 0.75 * img[region] + 0.25 * np.asarray(REGION_COLOUR, np.float32)
    out = np.repeat(np.repeat(img.astype(np.uint8), scale, axis=0), scale, axis=1)
    if region.shape == grid.shape and region.any():
        big = np.repeat(np.repeat(region, scale, axis=0), scale, axis=1)
        rr, cc = np.indices(big.shape)
        hatch = big & (((rr + cc) % 8) < 2)
        out[hatch] = REGION_COLOUR
    if frontier.shape == grid.shape and frontier.any():
        from scipy import ndimage as ndi

        thick = ndi.binary_dilation(frontier, np.ones((3, 3), bool))
        big = np.repeat(np.repeat(thick, scale, axis=0), scale, axis=1)
        out[big] = FRONTIER_COLOUR
    return np.ascontiguousarray(out[::-1])


def _dashed(draw: Any, pts: list[tuple[float, float]], colour: RGB, width: int, dash: float = 9.0) -> None:
    """A dashed polyline (``dash`` px on, ``dash`` px off)."""
    on = True
    left = dash
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        seg = math.hypot(x1 - x0, y1 - y0)
        pos = 0.0
        while pos < seg:
            step = min(left, seg - pos)
            if on:
                a, b = pos / seg, (pos + step) / seg
                draw.line(
                    [(x0 + a * (x1 - x0), y0 + a * (y1 - y0)), (x0 + b * (x1 - x0), y0 + b * (y1 - y0))],
                    fill=colour,
                    width=width,
                )
            pos += step
            left -= step
            if left <= 1e-9:
                on, left = not on, dash


def _legend(draw: Any, x0: int, y0: int, target: str) -> None:
    font = _font(12)
    s = 14
    rows: list[tuple[str, str, RGB]] = [
        ("box", "free", FREE_COLOUR),
        ("box", "occupied", OCCUPIED_COLOUR),
        ("box", "unknown", UNKNOWN_COLOUR),
        ("rooms", "rooms", ROOM_PALETTE[0]),
        ("box", "frontier (goal)", FRONTIER_COLOUR),
        ("hatch", "goal visibility region", REGION_COLOUR),
        ("dash", "planned path", PATH_COLOUR),
        ("line", "driven trajectory", TRAJECTORY_COLOUR),
        ("robot", "robot", ROBOT_COLOUR),
        ("target", f"{target or 'target'} (P)", TARGET_COLOUR),
        ("other", "other object", OTHER_COLOUR),
    ]
    y = y0
    for kind, label, colour in rows:
        box = (x0, y, x0 + s, y + s)
        if kind == "box":
            draw.rectangle(box, fill=colour, outline=(0, 0, 0))
        elif kind == "rooms":
            w3 = s // 3 + 1
            for i in range(3):
                c = ROOM_PALETTE[i]
                mix = tuple(int((1 - ROOM_ALPHA) * 255 + ROOM_ALPHA * v) for v in c)
                draw.rectangle((x0 + i * w3, y, x0 + (i + 1) * w3, y + s), fill=mix)
            draw.rectangle(box, outline=(0, 0, 0))
        elif kind == "hatch":
            draw.rectangle(box, fill=(230, 242, 232), outline=(0, 0, 0))
            for k in range(-s, s, 6):
                draw.line(
                    [(x0 + max(k, 0), y + s - max(-k, 0)), (x0 + min(k + s, s), y + s - min(s - k, s))],
                    fill=colour,
                    width=2,
                )
        elif kind == "dash":
            _dashed(draw, [(x0, y + s / 2), (x0 + s + 6, y + s / 2)], colour, 3, dash=5.0)
        elif kind == "line":
            draw.line([(x0, y + s / 2), (x0 + s + 6, y + s / 2)], fill=colour, width=3)
        elif kind == "robot":
            draw.ellipse((x0 + 2, y + 2, x0 + s - 2, y + s - 2), fill=colour, outline=(0, 0, 0), width=2)
        elif kind == "target":
            draw.ellipse((x0, y, x0 + s, y + s), outline=colour, width=2)
            draw.ellipse((x0 + s / 2 - 2, y + s / 2 - 2, x0 + s / 2 + 2, y + s / 2 + 2), fill=colour)
        else:
            draw.ellipse((x0 + 3, y + 3, x0 + s - 3, y + s - 3), outline=colour, width=1)
            draw.ellipse((x0 + s / 2 - 1.5, y + s / 2 - 1.5, x0 + s / 2 + 1.5, y + s / 2 + 1.5), fill=colour)
        draw.text((x0 + s + 12, y + s / 2), label, fill=(0, 0, 0), font=font, anchor="lm")
        y += s + 9


def render_frame(f: Frame, *, title: str = "", scale: int | None = None) -> Any:
    """One frame as an RGB ``PIL.Image``: title line, map, legend and scale bar.

    ``scale`` is the number of pixels per grid cell (default: the map's longer side
    about 600 px).
    """
    from PIL import Image, ImageDraw

    h, w = f.grid.shape
    s = max(1, round(_MAP_PX / max(h, w, 1))) if scale is None else int(scale)
    mh, mw = h * s, w * s
    width, height = mw + _LEGEND_W, max(mh, 330) + _TITLE_H
    canvas = Image.new("RGB", (width, height), (255, 255, 255))
    canvas.paste(Image.fromarray(_map_image(f, s)), (0, _TITLE_H))
    draw = ImageDraw.Draw(canvas)
    x_min, x_max, _, y_max = f.extent
    px_per_m = mw / max(x_max - x_min, 1e-9)

    def to_px(xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        u = (xy[:, 0] - x_min) * px_per_m
        v = _TITLE_H + (y_max - xy[:, 1]) * px_per_m
        return list(zip(u.tolist(), v.tolist(), strict=True))

    # Trajectory, then the plan over it.
    traj = np.asarray(f.trajectory, dtype=np.float64).reshape(-1, 2)
    if len(traj) > 1:
        draw.line(to_px(traj), fill=TRAJECTORY_COLOUR, width=3, joint="curve")
    path = np.asarray(f.path, dtype=np.float64).reshape(-1, 2)
    if len(path) > 1:
        _dashed(draw, to_px(path), PATH_COLOUR, 3)

    # Objects: the others first (small, grey), target candidates on top.
    small, big = _font(10), _font(13, bold=True)
    order = sorted(f.objects, key=lambda o: (_is_target(o[2], o[3], f.target), o[3]))
    for mean, cov, cls, p in order:
        ell = to_px(_ellipse(np.asarray(mean), np.asarray(cov)))
        ((cx, cy),) = to_px(np.asarray(mean))
        if _is_target(cls, p, f.target):
            draw.line(ell + ell[:1], fill=TARGET_COLOUR, width=2)
            draw.ellipse(
                (cx - 3.5, cy - 3.5, cx + 3.5, cy + 3.5), fill=TARGET_COLOUR, outline=(255, 255, 255)
            )
            draw.text(
                (cx + 6, cy - 6),
                f"{p:.2f}",
                fill=TARGET_COLOUR,
                font=big,
                anchor="lb",
                stroke_width=2,
                stroke_fill=(255, 255, 255),
            )
        else:
            draw.line(ell + ell[:1], fill=OTHER_COLOUR, width=1)
            draw.ellipse((cx - 1.5, cy - 1.5, cx + 1.5, cy + 1.5), fill=OTHER_COLOUR)
            draw.text(
                (cx + 3, cy + 2),
                cls,
                fill=(70, 70, 70),
                font=small,
                anchor="lt",
                stroke_width=1,
                stroke_fill=(255, 255, 255),
            )

    # The robot: a disc of its radius (at least a few pixels) and its heading.
    x, y, yaw = (float(v) for v in np.asarray(f.pose)[:3])
    ((rx, ry),) = to_px(np.array([x, y]))
    rr = max(5.0, 0.18 * px_per_m)
    draw.ellipse((rx - rr, ry - rr, rx + rr, ry + rr), fill=ROBOT_COLOUR, outline=(0, 0, 0), width=2)
    hx, hy = rx + 2.2 * rr * math.cos(yaw), ry - 2.2 * rr * math.sin(yaw)
    draw.line([(rx, ry), (hx, hy)], fill=(0, 0, 0), width=3)

    # Title line: what, when, status.
    draw.rectangle((0, 0, width, _TITLE_H - 1), fill=(245, 245, 245))
    draw.line([(0, _TITLE_H - 1), (width, _TITLE_H - 1)], fill=(180, 180, 180))
    head = title or (f"find {f.target}" if f.target else "")
    if f.target and f.target not in head:
        head = f"{head}  target {f.target}" if head else f"target {f.target}"
    text = f"{head}   t = {f.time:5.0f} s   "
    font = _font(15, bold=True)
    draw.text((8, _TITLE_H // 2), text, fill=(0, 0, 0), font=font, anchor="lm")
    tx = 8 + draw.textlength(text, font=font)
    status = f.status or "?"
    draw.text((tx, _TITLE_H // 2), status, fill=STATUS_COLOURS.get(status, (0, 0, 0)), font=font, anchor="lm")

    # Legend and a 1 m scale bar on the right.
    lx = mw + 12
    _legend(draw, lx, _TITLE_H + 10, f.target)
    by = height - 22
    bar = min(px_per_m, _LEGEND_W - 40)
    draw.line([(lx, by), (lx + bar, by)], fill=(0, 0, 0), width=4)
    draw.text(
        (lx + bar + 6, by),
        "1 m" if bar == px_per_m else f"{bar / px_per_m:.1f} m",
        fill=(0, 0, 0),
        font=_font(12),
        anchor="lm",
    )
    return canvas


def write_gif(frames: list[Frame], path: str | os.PathLike[str], *, title: str = "", fps: int = 8) -> None:
    """Draw ``frames`` (:func:`render_frame`) and write them as an animated GIF.

    All frames share one adaptive palette, made from the first, middle and last frame;
    the last frame is held for two seconds.
    """
    from PIL import Image

    if not frames:
        raise ValueError("frames must not be empty")
    images = [render_frame(f, title=title) for f in frames]
    size = images[0].size
    images = [im if im.size == size else im.resize(size) for im in images]
    keys = sorted({0, len(images) // 2, len(images) - 1})
    sample = Image.new("RGB", (size[0], size[1] * len(keys)))
    for i, k in enumerate(keys):
        sample.paste(images[k], (0, i * size[1]))
    palette = sample.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    quant = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frame_ms = int(1000 / fps)
    durations = [frame_ms] * len(quant)
    durations[-1] = max(frame_ms, 2000)
    out = io.BytesIO()
    quant[0].save(out, format="GIF", save_all=True, append_images=quant[1:], duration=durations, loop=0)
    with atomic_write(path, "wb") as fh:
        fh.write(out.getvalue())
