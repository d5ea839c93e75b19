"""Map files in the ROS map_server / nav2 format: a YAML file next to a PGM or PNG image.

The YAML keys are those of nav2's ``map_server``::

    image: map.pgm          # relative to the YAML file's folder, or absolute
    resolution: 0.05        # [m/pixel]
    origin: [x, y, yaw]     # pose of the lower-left pixel's lower-left corner [m, m, rad]
    negate: 0               # 1: black is free, white occupied
    occupied_thresh: 0.65
    free_thresh: 0.196
    mode: trinary           # optional: trinary (default), scale or raw

Each pixel is turned into a cell as map_server does it (``nav2_map_server/src/map_io.cpp``):
``shade`` is the mean of the pixel's R, G, B channels (grey images count once per channel)
in [0, 1]; in trinary mode an alpha channel is averaged in too. ``occ = 1 - shade``
(``shade`` if ``negate``). Trinary: occupied if ``occ > occupied_thresh``, free if
``occ < free_thresh``, unknown otherwise. Scale: the same, but a pixel that is not fully
opaque is unknown (map_server would publish the in-between as 1..99; the tri-state grid
calls it unknown). Raw: ``v = round(255 * shade)``, occupancy percent ``v`` if ``v <= 100``
(then thresholded like a ROS message), unknown otherwise. The image's top row is the grid's
last row (:func:`numpy.flipud`).

The known trap: map savers write unknown space as grey 205, whose ``occ`` is
``1 - 205/255 = 0.196``. With ``free_thresh`` above 0.196 (nav2's tutorials use 0.25)
that grey becomes *free*. :func:`load_map` warns when a file does that to a map that has
such pixels. :func:`save_map` writes free 254, occupied 0, unknown 205 with
``free_thresh: 0.196`` and ``occupied_thresh: 0.65``, so a round trip is exact.
"""

from __future__ import annotations

import io
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from semsearch._io import atomic_write
from semsearch._validation import check_positive
from semsearch.mapping.grid import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OccupancyGrid,
    _check_thresholds,
    ros_values_to_trinary,
)

__all__ = ["MAP_MODES", "image_to_trinary", "load_image_map", "load_map", "save_map"]

MAP_MODES = ("trinary", "scale", "raw")

#: Pixel values that map savers write (ROS map_saver, nav2 map_saver in trinary mode).
SAVE_FREE, SAVE_OCCUPIED, SAVE_UNKNOWN = 254, 0, 205

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


def _read_image(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, int]:
    """Colour channels (H, W, k) and alpha (H, W) of an image, as floats, plus the max value."""
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise ValueError(f"image file not found: {str(path)!r}")
    try:
        with Image.open(path) as img:
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
                mode = img.mode
            elif mode == "1":
                img = img.convert("L")
                mode = "L"
            elif mode == "PA":
                img = img.convert("RGBA")
                mode = "RGBA"
            arr = np.asarray(img)
    except UnidentifiedImageError as exc:
        raise ValueError(f"image is not a readable PGM/PNG image: {str(path)!r}") from exc
    if mode in ("L", "RGB"):
        color = arr.reshape(arr.shape[0], arr.shape[1], -1).astype(np.float64)
        return color, None, 255
    if mode in ("LA", "RGBA"):
        color = arr[:, :, :-1].astype(np.float64)
        return color, arr[:, :, -1].astype(np.float64), 255
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        vals = arr.astype(np.float64)
        if vals.size and (vals.min() < 0 or vals.max() > 65535):
            raise ValueError(f"image {str(path)!r} of mode {mode!r} has values outside 0..65535")
        return vals[:, :, None], None, 65535
    raise ValueError(
        f"image {str(path)!r} has unsupported mode {mode!r}; expected L, LA, RGB, RGBA, P, 1 or I;16"
    )


def image_to_trinary(
    color: NDArray[Any],
    alpha: NDArray[Any] | None = None,
    *,
    max_value: int = 255,
    mode: str = "trinary",
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> NDArray[np.int8]:
    """Pixels, top row first, to an (H, W) int8 grid {-1, 0, 1}, bottom row first.

    Parameters
    ----------
    color : (H, W) or (H, W, k) array_like
        Grey (k = 1) or RGB (k = 3) pixel values in ``0..max_value``, top row first.
    alpha : (H, W) array_like or None
        Opacity, ``max_value`` = opaque.
    mode, negate, occupied_thresh, free_thresh
        As in the map YAML (module docstring).
    """
    if mode not in MAP_MODES:
        raise ValueError(f"mode must be one of {MAP_MODES}, got {mode!r}")
    free_t, occ_t = _check_thresholds(free_thresh, occupied_thresh)
    col = np.asarray(color, dtype=np.float64)
    if col.ndim == 2:
        col = col[:, :, None]
    if col.ndim != 3 or col.shape[2] not in (1, 3):
        raise ValueError(f"color must have shape (H, W), (H, W, 1) or (H, W, 3), got {col.shape}")
    # A grey pixel stands for R = G = B: averaging with alpha weighs it three times.
    rgb_sum = col.sum(axis=2) * (3.0 / col.shape[2])
    if alpha is not None and mode == "trinary":
        shade = (rgb_sum + np.asarray(alpha, dtype=np.float64)) / (4.0 * max_value)
    else:
        shade = rgb_sum / (3.0 * max_value)
    occ = shade if negate else 1.0 - shade
    out = np.full(occ.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        percent = np.rint(shade * 255.0)
        valid = percent <= 100.0
        out[valid] = ros_values_to_trinary(percent[valid], free_t, occ_t)
    else:
        out[occ > occ_t] = OCCUPIED
        out[occ < free_t] = FREE
        if mode == "scale" and alpha is not None:
            out[np.asarray(alpha) != max_value] = UNKNOWN
    return np.ascontiguousarray(np.flipud(out))


def load_image_map(
    image: str | os.PathLike[str],
    resolution: float,
    origin: tuple[float, float, float] | list[float] = (0.0, 0.0, 0.0),
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    mode: str = "trinary",
    use_alpha: bool = True,
) -> OccupancyGrid:
    """Load a bare map image (PGM or PNG) as an :class:`OccupancyGrid`.

    Thresholds and channels are handled as map_server does (module docstring).
    ``use_alpha=False`` drops an alpha channel before thresholding: map_server averages
    it in (trinary mode), which lifts an opaque dark grey such as the walls of
    ``Freiburg52_scan.png`` (luminance 53) from occupied to unknown.

    Parameters
    ----------
    image : path
        The image file; modes L, LA, RGB, RGBA, P, 1 and 16-bit grey are read.
    resolution : float
        [m/pixel], > 0.
    origin : (x, y, yaw)
        Pose of the lower-left pixel's lower-left corner [m, m, rad].
    """
    res = check_positive("resolution", resolution, "m")
    color, alpha, max_value = _read_image(Path(image))
    if not use_alpha:
        alpha = None
    data = image_to_trinary(
        color,
        alpha,
        max_value=max_value,
        mode=mode,
        negate=bool(negate),
        occupied_thresh=occupied_thresh,
        free_thresh=free_thresh,
    )
    if 1.0 - SAVE_UNKNOWN / 255.0 < free_thresh and not negate and mode != "raw":
        grey = np.rint(color.mean(axis=2) * (255.0 / max_value)) == SAVE_UNKNOWN
        if np.any(grey):
            warnings.warn(
                f"free_thresh={free_thresh!r} is above 0.196: the {int(grey.sum())} grey "
                f"(205) pixels of {str(image)!r}, which map savers write for unknown space, "
                "are loaded as free space. Use free_thresh: 0.196 to keep them unknown.",
                UserWarning,
                stacklevel=2,
            )
    ox, oy, oyaw = _check_origin(origin)
    return OccupancyGrid(data=data, resolution=res, origin=(ox, oy, oyaw))


def _check_origin(origin: Any) -> list[float]:
    if not isinstance(origin, (list, tuple)) or len(origin) not in (2, 3):
        raise ValueError(f"origin must be [x, y, yaw], got {origin!r}")
    vals = list(origin) + ([0.0] if len(origin) == 2 else [])
    out = []
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"origin must be three finite numbers [x, y, yaw], got {origin!r}")
        out.append(float(v))
    return out


def load_map(yaml_path: str | os.PathLike[str]) -> OccupancyGrid:
    """Load a map_server map (YAML + image) as an :class:`OccupancyGrid`.

    Raises
    ------
    ValueError
        For a missing file, missing or malformed key, unknown mode, missing image, or
        non-finite or non-positive resolution; the message names the key and the value.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from semsearch.mapping import OccupancyGrid, save_map, load_map
    >>> g = OccupancyGrid(data=np.array([[0, 1], [-1, 0]], np.int8), resolution=0.05)
    >>> path = os.path.join(tempfile.mkdtemp(), "map.yaml")
    >>> save_map(g, path)
    >>> h = load_map(path)
    >>> bool(np.array_equal(h.data, g.data)), h.resolution, h.origin
    (True, 0.05, (0.0, 0.0, 0.0))
    """
    path = Path(yaml_path)
    if not path.is_file():
        raise ValueError(f"yaml_path not found: {str(path)!r}")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"yaml_path {str(path)!r} is not valid YAML: {exc}") from exc
    if not isinstance(doc, dict):
        raise ValueError(f"yaml_path {str(path)!r} must hold a mapping, got {type(doc).__name__}")
    missing = [k for k in _REQUIRED_KEYS if k not in doc]
    if missing:
        raise ValueError(f"map YAML {str(path)!r} lacks the key(s) {missing}")
    image = doc["image"]
    if not isinstance(image, str) or not image:
        raise ValueError(f"map YAML key 'image' must be a file name, got {image!r}")
    mode = doc.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise ValueError(f"map YAML key 'mode' must be one of {MAP_MODES}, got {mode!r}")
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise ValueError(f"map YAML key 'negate' must be 0 or 1, got {negate!r}")
    resolution = doc["resolution"]
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float)):
        raise ValueError(f"map YAML key 'resolution' must be a number [m], got {resolution!r}")
    for key in ("occupied_thresh", "free_thresh"):
        v = doc[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"map YAML key {key!r} must be a number in [0, 1], got {v!r}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    return load_image_map(
        image_path,
        resolution,
        _check_origin(doc["origin"]),
        negate=bool(negate),
        occupied_thresh=float(doc["occupied_thresh"]),
        free_thresh=float(doc["free_thresh"]),
        mode=mode,
    )


def save_map(
    grid: OccupancyGrid,
    yaml_path: str | os.PathLike[str],
    *,
    image_format: str | None = None,
) -> None:
    """Write ``grid`` as a map_server map: ``yaml_path`` and an image beside it.

    The image takes the YAML's stem and the extension of ``image_format`` ("pgm", the
    default, or "png"). Free cells are written 254, occupied 0, unknown 205, top row first,
    with ``mode: trinary``, ``negate: 0``, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``
    (what ROS's map_saver writes), so :func:`load_map` gives back the same grid. Both
    files are written atomically (image first).
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    path = Path(yaml_path)
    fmt = (image_format or "pgm").lower()
    if fmt not in ("pgm", "png"):
        raise ValueError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    from PIL import Image

    pixels = np.full(grid.shape, SAVE_UNKNOWN, dtype=np.uint8)
    pixels[grid.data == FREE] = SAVE_FREE
    pixels[grid.data == OCCUPIED] = SAVE_OCCUPIED
    image_name = f"{path.stem}.{fmt}"
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(np.flipud(pixels))).save(
        buf, format="PPM" if fmt == "pgm" else "PNG"
    )
    with atomic_write(path.parent / image_name, "wb") as fh:
        fh.write(buf.getvalue())
    doc = {
        "image": image_name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(v) for v in grid.origin],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    with atomic_write(path, "w") as fh:
        fh.write(yaml.safe_dump(doc, sort_keys=False))
