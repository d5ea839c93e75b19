"""Shared argument checks. Every message names the argument, the value and what was expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "as_float_array",
    "check_covariance",
    "check_finite_scalar",
    "check_nonnegative",
    "check_positive",
    "check_probability",
    "check_rng",
    "readonly",
]


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


def check_finite_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {_short(value)} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def check_positive(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise unless it is finite and > 0."""
    out = check_finite_scalar(name, value)
    if out <= 0.0:
        suffix = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must be > 0{suffix}, got {out!r}")
    return out


def check_nonnegative(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise unless it is finite and >= 0."""
    out = check_finite_scalar(name, value)
    if out < 0.0:
        suffix = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must be finite and >= 0{suffix}, got {out!r}")
    return out


def check_probability(name: str, value: Any, *, open_low: bool = False, open_high: bool = False) -> float:
    """Return ``value`` as a float in [0, 1] (optionally open at either end)."""
    out = check_finite_scalar(name, value)
    low_ok = out > 0.0 if open_low else out >= 0.0
    high_ok = out < 1.0 if open_high else out <= 1.0
    if not (low_ok and high_ok):
        lo = "(0" if open_low else "[0"
        hi = "1)" if open_high else "1]"
        raise ValueError(f"{name} must lie in {lo}, {hi}, got {out!r}")
    return out


def as_float_array(name: str, value: Any, shape: tuple[int | None, ...] | None = None) -> NDArray[np.float64]:
    """``value`` as a finite float64 array of the given shape (``None`` = any length)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of numbers, got {_short(value)}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {_short(value)}") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.isfinite(arr).all():  # the method: np.all's wrapper costs more than the test
        raise ValueError(f"{name} must be finite, got {_short(arr.tolist())}")
    return arr


def check_covariance(name: str, value: Any, dim: int, *, allow_singular: bool = True) -> NDArray[np.float64]:
    """A symmetrised (dim, dim) covariance; raise unless it is positive semi-definite.

    With ``allow_singular=False`` it must be positive definite.
    """
    arr = as_float_array(name, value, (dim, dim))
    if dim == 2:
        return _check_covariance_2d(name, arr, allow_singular)
    scale = max(float(np.max(np.abs(arr))), 1e-300)
    # np.allclose(arr, arr.T, rtol=1e-6, atol=1e-9 * scale), without its overhead: this
    # runs for every object on every frame.
    if not np.all(np.abs(arr - arr.T) <= 1e-9 * scale + 1e-6 * np.abs(arr.T)):
        raise ValueError(f"{name} must be symmetric, got {_short(arr.tolist())}")
    sym = 0.5 * (arr + arr.T)
    if dim == 2:  # closed form of the smaller eigenvalue
        a, b, d = float(sym[0, 0]), float(sym[0, 1]), float(sym[1, 1])
        low = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b)
        eig = np.array([low, a + d - low])
    else:
        eig = np.linalg.eigvalsh(sym)
    tol = 1e-12 * scale
    if eig[0] < -tol or (not allow_singular and eig[0] <= tol):
        kind = "positive semi-definite" if allow_singular else "positive definite"
        raise ValueError(
            f"{name} must be {kind}, got eigenvalues {eig.tolist()} of {_short(sym.tolist())}"
        )
    return sym


def _check_covariance_2d(name: str, arr: NDArray[np.float64], allow_singular: bool) -> NDArray[np.float64]:
    """check_covariance for a finite (2, 2) float64 array, in Python floats (the same IEEE
    operations, so the same result bit for bit, at a third of the cost: it runs for every
    detection)."""
    a, b, c, d = arr.ravel().tolist()
    scale = max(abs(a), abs(b), abs(c), abs(d), 1e-300)
    if not (abs(b - c) <= 1e-9 * scale + 1e-6 * abs(c) and abs(c - b) <= 1e-9 * scale + 1e-6 * abs(b)):
        raise ValueError(f"{name} must be symmetric, got {_short(arr.tolist())}")
    s00, s01, s11 = 0.5 * (a + a), 0.5 * (b + c), 0.5 * (d + d)
    low = 0.5 * (s00 + s11) - math.hypot(0.5 * (s00 - s11), s01)
    tol = 1e-12 * scale
    if low < -tol or (not allow_singular and low <= tol):
        kind = "positive semi-definite" if allow_singular else "positive definite"
        eig = [low, s00 + s11 - low]
        raise ValueError(
            f"{name} must be {kind}, got eigenvalues {eig} of {_short([[s00, s01], [s01, s11]])}"
        )
    return np.array([[s00, s01], [0.5 * (c + b), s11]])


def check_range(name: str, value: Any, unit: str = "m") -> tuple[float, float]:
    """``value`` as ``(lo, hi)`` floats with ``0 <= lo < hi < inf`` (a sensor's range), else
    ``ValueError`` naming ``name``."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (d_min, d_max) [{unit}], got {_short(value)}") from None
    if not (0.0 <= lo < hi < math.inf):
        raise ValueError(f"{name} must be (d_min, d_max) with 0 <= d_min < d_max, got {value!r}")
    return lo, hi


def check_rng(rng: Any) -> np.random.Generator:
    """Coerce ``int | Generator | None`` into a Generator (once, at a public entry point)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool)):
        return np.random.default_rng(rng)
    raise TypeError(f"rng must be a numpy.random.Generator, an int seed or None, got {_short(rng)}")


def readonly(arr: NDArray[Any]) -> NDArray[Any]:
    """A read-only view of ``arr`` (the caller's array stays writable)."""
    view = arr.view()
    view.flags.writeable = False
    return view


# -- helpers for the file loaders (appended; the error contract is in docs/conventions.md) --


def bounded_repr(value: Any, limit: int = 200) -> str:
    """A repr of ``value`` cut to about ``limit`` characters, in bounded time.

    Unlike :func:`_short`, it never builds the full repr: nested containers are shown to a
    few levels and items (``reprlib``), so a YAML alias bomb or a self-referencing list
    costs no more than a small value.
    """
    import reprlib

    r = reprlib.Repr()
    r.maxlevel, r.maxdict, r.maxlist, r.maxtuple, r.maxset = 3, 6, 6, 6, 6
    r.maxstring, r.maxother, r.maxlong = limit, limit, 60
    text = r.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_finite_number(name: str, value: Any) -> float:
    """``value`` (a JSON/YAML number) as a finite float.

    Raises ``TypeError`` unless it is a real number (bools and strings are not), and
    ``ValueError`` when it is NaN, infinite or an integer too large for a float.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(
            f"{name} must be a number, got {bounded_repr(value)} ({type(value).__name__})"
        )
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite, got an integer of {len(str(value))} digits") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def check_json_list(name: str, value: Any, *, max_len: int | None = None) -> list[Any]:
    """``value`` if it is a list (at most ``max_len`` items), else ``TypeError`` naming ``name``."""
    if not isinstance(value, list):
        raise TypeError(f"{name} must be a list, got {bounded_repr(value)} ({type(value).__name__})")
    if max_len is not None and len(value) > max_len:
        raise ValueError(f"{name} has {len(value)} items, more than the limit {max_len}")
    return value


def check_json_mapping(name: str, value: Any) -> dict[str, Any]:
    """``value`` if it is a mapping, else ``TypeError`` naming ``name``."""
    from collections.abc import Mapping

    if not isinstance(value, Mapping):
        raise TypeError(
            f"{name} must be an object (a mapping), got {bounded_repr(value)} ({type(value).__name__})"
        )
    return value  # type: ignore[return-value]


def check_json_label(name: str, value: Any, default: str) -> str:
    """A name or id field of a parsed document as a str: ``default`` for None or "",
    numbers as their decimal text; ``TypeError`` naming ``name`` for anything else."""
    if value is None or value == "":
        return default
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return bounded_repr(value, 80)
    raise TypeError(f"{name} must be a string, got {bounded_repr(value)} ({type(value).__name__})")
