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
import struct
import threading
import warnings
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._io import atomic_write, in_file, missing_file
from semsearch._lazy import lazy_module
from semsearch._validation import bounded_repr, check_positive
from semsearch.mapping.grid import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OccupancyGrid,
    _check_thresholds,
    ros_values_to_trinary,
)

if TYPE_CHECKING:
    import yaml
else:
    yaml = lazy_module("yaml")

__all__ = [
    "MAP_MODES",
    "MAX_GRID_CELLS",
    "MAX_IMAGE_PIXELS",
    "MAX_YAML_BYTES",
    "image_to_trinary",
    "load_image_map",
    "load_map",
    "save_map",
]

MAP_MODES = ("trinary", "scale", "raw")

#: Largest map (or room label) image [pixels] the loaders decode, checked from the image
#: header before decoding: 8192 x 8192, a 410 m square at 5 cm. Loading costs about 10
#: bytes per pixel. Raise it per call with ``max_pixels=``, or for every call by assigning
#: this constant.
MAX_IMAGE_PIXELS = 2**26

#: Largest grid [cells] ``FusedMap.load`` and ``World.load`` read, checked from the array
#: headers before anything is allocated (the same 2**26 as :data:`MAX_IMAGE_PIXELS`).
#: Raise it per call with ``max_cells=``, or by assigning this constant.
MAX_GRID_CELLS = 2**26

#: Largest map YAML file [bytes] :func:`load_map` reads (a map YAML is a few hundred bytes).
MAX_YAML_BYTES = 1 << 16

#: Deepest nesting of ``[ ]`` and ``{ }`` a map YAML may have (PyYAML's parser slows
#: quadratically with it: 1000 levels take seconds).
MAX_YAML_DEPTH = 32

#: Pixel values that map savers write (ROS map_saver, nav2 map_saver in trinary mode).
SAVE_FREE, SAVE_OCCUPIED, SAVE_UNKNOWN = 254, 0, 205

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


def _resolve_limit(name: str, value: int | None, default: int) -> int:
    """A size limit: ``value``, or the module's ``default`` when None; an int >= 1."""
    if value is None:
        return int(default)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an int >= 1, got {bounded_repr(value)}")
    return int(value)


_PIL_LOCK = threading.Lock()


def _open_image(
    path: Path, what: str, max_pixels: int, *, convert: bool = True
) -> tuple[NDArray[Any], str]:
    """Decode an image file to an array and its PIL mode, its size checked from the header first.

    With ``convert``, palette and 1-bit images become RGB(A) and L (map images); without,
    the array holds the stored values (palette indices: room label images).

    Pillow's own decompression-bomb limit (``PIL.Image.MAX_IMAGE_PIXELS``) is lifted while
    the header is read (under a lock; the header is all ``Image.open`` reads), so that
    ``max_pixels`` alone decides; nothing is decoded above it.
    """
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise missing_file(what, path)
    undecodable = (SyntaxError, ValueError, EOFError, struct.error, zlib.error, IndexError)
    try:
        with _PIL_LOCK:
            saved = Image.MAX_IMAGE_PIXELS
            Image.MAX_IMAGE_PIXELS = None
            try:
                img = Image.open(path)
            finally:
                Image.MAX_IMAGE_PIXELS = saved
    except UnidentifiedImageError as exc:
        raise ValueError(f"{what} is not a readable PGM/PNG image: {str(path)!r}") from exc
    except (OSError, *undecodable) as exc:
        if isinstance(exc, OSError) and exc.errno is not None:
            raise  # an I/O error (permissions, a device), not the file's content
        raise ValueError(f"{what} {str(path)!r} has a corrupt image header: {exc}") from exc
    with img:
        w, h = img.size
        if w * h > max_pixels:
            raise ValueError(
                f"{what} {str(path)!r} is {w} x {h} = {w * h:.3g} pixels, more than "
                f"max_pixels={max_pixels}; pass max_pixels= to load it "
                "(default semsearch.mapping.io.MAX_IMAGE_PIXELS)"
            )
        try:
            img.load()
            mode = img.mode
            conv: Any = img
            if convert and mode == "P":
                conv = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif convert and mode == "1":
                conv = img.convert("L")
            elif convert and mode == "PA":
                conv = img.convert("RGBA")
            arr = np.asarray(conv)
            mode = conv.mode
        except (OSError, *undecodable) as exc:  # truncated or corrupt pixel data
            if isinstance(exc, OSError) and exc.errno is not None:
                raise
            raise ValueError(f"{what} {str(path)!r} could not be decoded: {exc}") from exc
    return arr, mode


def _read_image(
    path: Path, max_pixels: int, what: str = "image file"
) -> tuple[NDArray[Any], NDArray[Any] | None, int]:
    """Colour channels (H, W, k) and alpha (H, W) of an image, in their integer dtype, plus the max value."""
    arr, mode = _open_image(path, what, max_pixels)
    if mode in ("L", "RGB"):
        return arr.reshape(arr.shape[0], arr.shape[1], -1), None, 255
    if mode in ("LA", "RGBA"):
        return arr[:, :, :-1], arr[:, :, -1], 255
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        if arr.size and (arr.min() < 0 or arr.max() > 65535):
            raise ValueError(f"image {str(path)!r} of mode {mode!r} has values outside 0..65535")
        return arr[:, :, None], None, 65535
    raise ValueError(
        f"image {str(path)!r} has unsupported mode {mode!r}; expected L, LA, RGB, RGBA, P, 1 or I;16"
    )


#: Rows converted at a time by :func:`image_to_trinary` (bounds its float64 temporaries).
_ROW_BLOCK = 512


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
    col = np.asarray(color)
    if not (np.issubdtype(col.dtype, np.number) or col.dtype == np.bool_):
        col = np.asarray(color, dtype=np.float64)
    if col.ndim == 2:
        col = col[:, :, None]
    if col.ndim != 3 or col.shape[2] not in (1, 3):
        raise ValueError(f"color must have shape (H, W), (H, W, 1) or (H, W, 3), got {col.shape}")
    alp = None if alpha is None else np.asarray(alpha)
    if alp is not None and alp.shape != col.shape[:2]:
        raise ValueError(f"alpha must have shape {col.shape[:2]} (that of color), got {alp.shape}")
    out = np.full(col.shape[:2], UNKNOWN, dtype=np.int8)
    # Row blocks keep the float64 temporaries small (a map may have 1e8 pixels); every
    # pixel is computed as it would be on the whole image at once.
    for r0 in range(0, col.shape[0], _ROW_BLOCK):
        blk = slice(r0, r0 + _ROW_BLOCK)
        c = col[blk].astype(np.float64)
        a = None if alp is None else alp[blk].astype(np.float64)
        # A grey pixel stands for R = G = B: averaging with alpha weighs it three times.
        rgb_sum = c.sum(axis=2) * (3.0 / c.shape[2])
        if a is not None and mode == "trinary":
            shade = (rgb_sum + a) / (4.0 * max_value)
        else:
            shade = rgb_sum / (3.0 * max_value)
        occ = shade if negate else 1.0 - shade
        o = out[blk]
        if mode == "raw":
            percent = np.rint(shade * 255.0)
            valid = percent <= 100.0
            o[valid] = ros_values_to_trinary(percent[valid], free_t, occ_t)
        else:
            o[occ > occ_t] = OCCUPIED
            o[occ < free_t] = FREE
            if mode == "scale" and a is not None:
                o[a != max_value] = UNKNOWN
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
    max_pixels: int | None = None,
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
    max_pixels : int, optional
        Largest image [pixels] decoded, checked from the header first; default
        :data:`MAX_IMAGE_PIXELS`.

    Raises
    ------
    MissingFileError
        If the image does not exist (a ``FileNotFoundError``; also a ``ValueError``).
    ValueError
        If it is not a readable image, has more than ``max_pixels`` pixels or an
        unsupported mode, or for a bad argument.
    OSError
        When reading fails.
    """
    res = check_positive("resolution", resolution, "m")
    limit = _resolve_limit("max_pixels", max_pixels, MAX_IMAGE_PIXELS)
    ox, oy, oyaw = _check_origin(origin)
    color, alpha, max_value = _read_image(Path(image), limit)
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
        n_grey = sum(
            int(np.count_nonzero(
                np.rint(color[r0:r0 + _ROW_BLOCK].mean(axis=2) * (255.0 / max_value)) == SAVE_UNKNOWN
            ))
            for r0 in range(0, color.shape[0], _ROW_BLOCK)
        )
        if n_grey:
            warnings.warn(
                f"free_thresh={free_thresh!r} is above 0.196: the {n_grey} grey "
                f"(205) pixels of {str(image)!r}, which map savers write for unknown space, "
                "are loaded as free space. Use free_thresh: 0.196 to keep them unknown.",
                UserWarning,
                stacklevel=2,
            )
    return OccupancyGrid(data=data, resolution=res, origin=(ox, oy, oyaw))


def _check_origin(origin: Any, name: str = "origin") -> list[float]:
    if not isinstance(origin, (list, tuple)) or len(origin) not in (2, 3):
        raise ValueError(f"{name} must be [x, y, yaw], got {bounded_repr(origin)}")
    vals = list(origin) + ([0.0] if len(origin) == 2 else [])
    out = []
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise ValueError(f"{name} must be three finite numbers [x, y, yaw], got {bounded_repr(origin)}")
        out.append(float(v))
    return out


def _finite(v: int | float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond float range
        return False


def load_map(yaml_path: str | os.PathLike[str], *, max_pixels: int | None = None) -> OccupancyGrid:
    """Load a map_server map (YAML + image) as an :class:`OccupancyGrid`.

    Parameters
    ----------
    yaml_path : path
        The map YAML (at most :data:`MAX_YAML_BYTES`).
    max_pixels : int, optional
        Largest image [pixels] decoded, checked from its header first; default
        :data:`MAX_IMAGE_PIXELS`.

    Raises
    ------
    MissingFileError
        If the YAML or its image does not exist (a ``FileNotFoundError``; also a
        ``ValueError``).
    ValueError
        For a file that is not UTF-8 YAML, a missing or malformed key, an unknown mode, an
        image that is not readable or larger than ``max_pixels``, or a non-finite or
        non-positive resolution; the message names the file, the key and the value.
    OSError
        When reading fails.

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
    limit = _resolve_limit("max_pixels", max_pixels, MAX_IMAGE_PIXELS)
    if not path.is_file():
        raise missing_file("yaml_path", path)
    where = f"map YAML {str(path)!r}"
    size = path.stat().st_size
    if size > MAX_YAML_BYTES:
        raise ValueError(
            f"{where} is {size} bytes, more than MAX_YAML_BYTES={MAX_YAML_BYTES}: a map YAML "
            "names its image (for a bare image use load_image_map)"
        )
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(
            f"{where} is not UTF-8 text (is it the image? load_image_map reads bare images)"
        ) from None
    brackets = np.frombuffer(raw, dtype=np.uint8)
    step = np.isin(brackets, (ord("["), ord("{"))).astype(np.int32) - np.isin(brackets, (ord("]"), ord("}")))
    depth = int(np.cumsum(step).max(initial=0))
    if depth > MAX_YAML_DEPTH:
        raise ValueError(
            f"{where} nests brackets {depth} levels deep, more than MAX_YAML_DEPTH={MAX_YAML_DEPTH}"
        )
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"yaml_path {str(path)!r} is not valid YAML: {exc}") from exc
    except RecursionError:
        raise ValueError(f"{where} is nested too deeply to parse") from None
    if not isinstance(doc, dict):
        raise ValueError(f"yaml_path {str(path)!r} must hold a mapping, got {type(doc).__name__}")
    missing = [k for k in _REQUIRED_KEYS if k not in doc]
    if missing:
        raise ValueError(f"{where} lacks the key(s) {missing}")
    image = doc["image"]
    if not isinstance(image, str) or not image:
        raise ValueError(f"{where} key 'image' must be a file name, got {bounded_repr(image)}")
    mode = doc.get("mode", "trinary")
    if not isinstance(mode, str) or mode not in MAP_MODES:
        raise ValueError(f"{where} key 'mode' must be one of {MAP_MODES}, got {bounded_repr(mode)}")
    negate = doc["negate"]
    if isinstance(negate, (float, list, dict)) or negate not in (0, 1):
        raise ValueError(f"{where} key 'negate' must be 0 or 1, got {bounded_repr(negate)}")
    resolution = doc["resolution"]
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float)):
        raise ValueError(f"{where} key 'resolution' must be a number [m], got {bounded_repr(resolution)}")
    for key in ("occupied_thresh", "free_thresh"):
        v = doc[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise ValueError(f"{where} key {key!r} must be a number in [0, 1], got {bounded_repr(v)}")
    if "\x00" in image:
        raise ValueError(f"{where} key 'image' must be a file name, got {bounded_repr(image)}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    with in_file(where):
        origin = _check_origin(doc["origin"])
        res = check_positive("resolution", resolution, "m")
        _check_thresholds(float(doc["free_thresh"]), float(doc["occupied_thresh"]))
    if not image_path.is_file():
        err = missing_file("image file", image_path)
        err.args = (f"image file not found: {str(image_path)!r} (key 'image' of {where})",)
        raise err
    return load_image_map(
        image_path,
        res,
        origin,
        negate=bool(negate),
        occupied_thresh=float(doc["occupied_thresh"]),
        free_thresh=float(doc["free_thresh"]),
        mode=mode,
        max_pixels=limit,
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
