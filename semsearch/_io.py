"""Atomic file writing, and the safe readers shared by every loader in the package.

The error contract of the loaders (``docs/conventions.md``): malformed content raises
``ValueError`` or ``TypeError`` naming the file and the field; a missing file raises
:class:`MissingFileError` (a ``FileNotFoundError``, so an ``OSError``, and for backward
compatibility also a ``ValueError``); other I/O failures raise ``OSError``.
"""

from __future__ import annotations

import errno
import io
import json
import math
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "MissingFileError",
    "atomic_write",
    "in_file",
    "missing_file",
    "parse_json",
    "read_npz_json",
    "write_npz_json",
]

#: Deflate cannot expand data by more than about 1032:1; an archive member that claims
#: more bytes per compressed byte than this is corrupt or hostile.
_MAX_DEFLATE_RATIO = 1100

#: Largest ``meta`` record of an ``.npz`` file [bytes].
MAX_META_BYTES = 64 * 1024 * 1024


class MissingFileError(FileNotFoundError, ValueError):
    """A file a loader was asked to read does not exist.

    A ``FileNotFoundError`` (an ``OSError``, as the error contract asks for I/O); also a
    ``ValueError``, which the loaders raised for a missing file before, so that old
    ``except ValueError`` code keeps working.
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def missing_file(what: str, path: str | os.PathLike[str]) -> MissingFileError:
    """The error for a missing file: ``"{what} not found: '{path}'"``."""
    p = str(path)
    err = MissingFileError(f"{what} not found: {p!r}")
    err.filename = p
    return err


def _retyped(exc: BaseException, message: str) -> Exception:
    """``message`` as a plain ValueError or TypeError, of the kind ``exc`` is."""
    if isinstance(exc, TypeError):
        return TypeError(message)
    return ValueError(message)


@contextmanager
def in_file(where: str) -> Iterator[None]:
    """Prefix ``where`` (the file, and the record in it) to a ValueError or TypeError raised inside.

    ``OverflowError`` (a number too large for a float) becomes ``ValueError``. A
    :class:`MissingFileError` passes unchanged.
    """
    try:
        yield
    except MissingFileError:
        raise
    except (ValueError, TypeError, OverflowError) as exc:
        text = str(exc)
        message = text if text.startswith(where) else f"{where}: {text}"
        raise _retyped(exc, message) from exc


def parse_json(data: str | bytes, what: str) -> Any:
    """Parse JSON text; any failure is a ``ValueError`` naming ``what`` (a file, a line).

    Too deep a nesting (Python's parser stops at its recursion limit,
    ``sys.getrecursionlimit()``, 1000 by default) and integers longer than Python's digit
    limit are malformed content too.
    """
    import sys

    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else data
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} is not UTF-8 text: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} is not valid JSON: {exc}") from None
    except RecursionError:
        raise ValueError(
            f"{what} is nested deeper than the JSON parser's limit of "
            f"{sys.getrecursionlimit()} levels (sys.getrecursionlimit())"
        ) from None
    except ValueError as exc:  # e.g. an integer literal beyond Python's digit limit
        raise ValueError(f"{what} is not valid JSON: {exc}") from None


@contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; on success it replaces ``path`` atomically.

    A reader never sees a half-written file, and a failure leaves the old file as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    if not target.parent.is_dir():
        raise ValueError(f"path's folder does not exist: {str(target.parent)!r}")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        fh: IO[Any] = os.fdopen(fd, mode) if "b" in mode else os.fdopen(fd, mode, encoding="utf-8")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file 0600; give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_npz_json(
    path: str | os.PathLike[str], arrays: dict[str, np.ndarray], meta: dict[str, Any]
) -> None:
    """Write ``arrays`` and a JSON ``meta`` record (array ``meta``) as one ``.npz``, atomically.

    ``meta`` must hold plain JSON types (no NaN); floats keep their shortest round-trip repr.
    """
    if "meta" in arrays:
        raise ValueError("arrays must not contain the key 'meta' (it holds the JSON record)")
    blob = np.frombuffer(json.dumps(meta, allow_nan=False).encode("utf-8"), dtype=np.uint8)
    buf = io.BytesIO()
    payload: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    np.savez_compressed(buf, meta=blob, **payload)
    with atomic_write(path, "wb") as fh:
        fh.write(buf.getvalue())


#: Exceptions a corrupt or truncated zip archive or .npy member raises while being read.
_CORRUPT = (
    zipfile.BadZipFile,
    zlib.error,
    EOFError,
    ValueError,
    NotImplementedError,  # an unknown compression method
    RuntimeError,  # zipfile: an encrypted member
    KeyError,
)


def _read_member(
    zf: zipfile.ZipFile,
    name: str,
    where: str,
    check: Callable[[str, tuple[int, ...], np.dtype[Any]], None] | None,
) -> np.ndarray:
    """One ``.npy`` member, its header checked before any allocation."""
    info = zf.getinfo(f"{name}.npy")
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _fortran, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, _fortran, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            raise ValueError(f"array {name!r} has .npy format version {version}, expected 1.0 or 2.0")
        if dtype.hasobject:
            raise ValueError(
                f"array {name!r} holds Python objects, which only pickle can read "
                "(refused: allow_pickle=False)"
            )
        count = math.prod(shape)
        nbytes = count * dtype.itemsize
        if nbytes > info.file_size:
            raise ValueError(
                f"array {name!r} claims shape {shape} of {dtype} ({nbytes} bytes), more than the "
                f"{info.file_size} bytes its archive member holds (truncated or corrupt)"
            )
        deflated = info.compress_type != zipfile.ZIP_STORED
        if deflated and nbytes > _MAX_DEFLATE_RATIO * info.compress_size + 4096:
            raise ValueError(
                f"array {name!r} claims {nbytes} bytes from {info.compress_size} compressed "
                "bytes, more than deflate can produce (corrupt)"
            )
        if check is not None:
            try:
                check(name, tuple(int(s) for s in shape), dtype)
            except ValueError as exc:
                raise _NotOurs(f"{where}: {exc}") from None
    with zf.open(info) as fh:
        arr = np.lib.format.read_array(fh, allow_pickle=False)
    return arr


def read_npz_json(
    path: str | os.PathLike[str],
    *,
    arrays: tuple[str, ...],
    format_name: str,
    version: int,
    meta_keys: tuple[str, ...] = (),
    check_array: Callable[[str, tuple[int, ...], np.dtype[Any]], None] | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a file of :func:`write_npz_json` (never unpickles) and check its format record.

    Returns the named arrays and the meta record. Every array's ``.npy`` header is read
    first: a shape whose bytes exceed what its archive member holds (or what deflate can
    make of its compressed size) is refused before anything is allocated, and
    ``check_array(name, shape, dtype)``, if given, may refuse it too (a size limit).

    Raises
    ------
    MissingFileError
        If ``path`` is not a file.
    ValueError
        Naming the path, for a file that is not such an archive (a truncated one, or one
        holding pickled arrays), missing arrays or meta keys, an array too large, another
        format or another version.
    OSError
        When reading fails (permissions, a device error).
    """
    p = Path(path)
    if not p.is_file():
        raise missing_file("path", p)
    where = repr(str(p))
    try:
        with zipfile.ZipFile(p) as zf:
            present = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
            missing = sorted((set(arrays) | {"meta"}) - present)
            if missing:
                raise _NotOurs(f"{where} is not a {format_name} file: it lacks {missing}")

            def check_meta(name: str, shape: tuple[int, ...], dtype: np.dtype[Any]) -> None:
                if len(shape) != 1 or dtype != np.uint8 or shape[0] > MAX_META_BYTES:
                    raise _NotOurs(
                        f"{where} has a corrupt meta record: expected at most {MAX_META_BYTES} "
                        f"uint8 bytes, got shape {shape} of {dtype}"
                    )

            meta_bytes = _read_member(zf, "meta", where, check_meta).tobytes()
            meta = parse_json(meta_bytes, f"the meta record of {where}")
            if not isinstance(meta, dict) or meta.get("format") != format_name:
                got = meta.get("format") if isinstance(meta, dict) else meta
                raise _NotOurs(f"{where} is not a {format_name} file: format is {got!r}")
            if meta.get("version") != version:
                raise _NotOurs(
                    f"{where} has {format_name} format version {meta.get('version')!r}; "
                    f"this semsearch reads version {version}"
                )
            lacking = [k for k in meta_keys if k not in meta]
            if lacking:
                raise _NotOurs(f"{where} meta record lacks {lacking}")
            out = {k: _read_member(zf, k, where, check_array) for k in arrays}
    except _NotOurs as exc:
        raise ValueError(str(exc)) from None
    except _CORRUPT as exc:  # not a zip, truncated, pickled arrays, a refused header
        text = str(exc)
        if text.startswith(where) or text.startswith("the meta record of"):
            raise ValueError(text) from None
        raise ValueError(f"{where} is not a readable .npz {format_name} file: {text}") from exc
    except OSError as exc:
        # A corrupt directory sends zipfile seeking to a negative offset (EINVAL); that is
        # the file's content. Other errors (permissions, a device) are I/O and stay OSError.
        if exc.errno not in (None, errno.EINVAL):
            raise
        raise ValueError(f"{where} is not a readable .npz {format_name} file: {exc}") from exc
    return out, meta


class _NotOurs(Exception):
    pass
