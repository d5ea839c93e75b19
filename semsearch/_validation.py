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
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {_short(arr.tolist())}")
    return arr


def check_covariance(name: str, value: Any, dim: int, *, allow_singular: bool = True) -> NDArray[np.float64]:
    """A symmetrised (dim, dim) covariance; raise unless it is positive semi-definite.

    With ``allow_singular=False`` it must be positive definite.
    """
    arr = as_float_array(name, value, (dim, dim))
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
