"""Atomic file writing, shared by every writer in the package."""

from __future__ import annotations

import io
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["atomic_write", "read_npz_json", "write_npz_json"]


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


def read_npz_json(
    path: str | os.PathLike[str],
    *,
    arrays: tuple[str, ...],
    format_name: str,
    version: int,
    meta_keys: tuple[str, ...] = (),
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a file of :func:`write_npz_json` (never unpickles) and check its format record.

    Returns the named arrays and the meta record. Raises ``ValueError`` naming the path for
    a missing file, a file that is not such an archive (or holds pickled arrays), missing
    arrays or meta keys, another format, or another version.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"path not found: {str(p)!r}")
    try:
        with np.load(p, allow_pickle=False) as archive:
            missing = sorted((set(arrays) | {"meta"}) - set(archive.files))
            if missing:
                raise _NotOurs(f"{str(p)!r} is not a {format_name} file: it lacks {missing}")
            out = {k: archive[k] for k in arrays}
            meta_bytes = archive["meta"].tobytes()
    except _NotOurs as exc:
        raise ValueError(str(exc)) from None
    except (OSError, EOFError, ValueError) as exc:  # not a zip, truncated, pickled arrays
        raise ValueError(f"{str(p)!r} is not a readable .npz {format_name} file: {exc}") from exc
    try:
        meta = json.loads(meta_bytes.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{str(p)!r} has a corrupt meta record: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != format_name:
        got = meta.get("format") if isinstance(meta, dict) else meta
        raise ValueError(f"{str(p)!r} is not a {format_name} file: format is {got!r}")
    if meta.get("version") != version:
        raise ValueError(
            f"{str(p)!r} has {format_name} format version {meta.get('version')!r}; "
            f"this semsearch reads version {version}"
        )
    lacking = [k for k in meta_keys if k not in meta]
    if lacking:
        raise ValueError(f"{str(p)!r} meta record lacks {lacking}")
    return out, meta


class _NotOurs(Exception):
    pass
