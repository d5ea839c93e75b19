"""The one place that decides how numba kernels are compiled.

Every kernel in a ``_kernels.py`` module is decorated with :func:`njit`, which is
``numba.njit(cache=True)`` with one difference: when numba finds no writable place for
its cache (a read-only install with no writable ``__pycache__``, no ``NUMBA_CACHE_DIR``
and no writable user cache directory), ``numba.njit(cache=True)`` raises ``RuntimeError``
at *decoration*, that is at import. Here the kernel is compiled without a cache instead,
and one warning says so; the package still imports and every kernel still runs.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

__all__ = ["njit"]

F = TypeVar("F", bound=Callable[..., Any])

#: Options every kernel gets unless it says otherwise: ``nogil`` lets the agent's planning
#: thread run a kernel while the control loop goes on (``AgentConfig.synchronous``);
#: it changes no result.
_DEFAULTS: dict[str, Any] = {"nogil": True}

_warned = False
_warn_lock = threading.Lock()  # kernels modules may be imported from two threads


def njit(fn: F | None = None, **options: Any) -> Any:
    """``numba.njit(cache=True, nogil=True, **options)`` that survives an unwritable cache.

    Usable bare (``@njit``) or with options (``@njit(parallel=False)``).
    """

    def decorate(f: F) -> F:
        global _warned
        try:
            return numba.njit(cache=True, **{**_DEFAULTS, **options})(f)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            with _warn_lock:
                first, _warned = not _warned, True
            if first:
                warnings.warn(
                    "semsearch: numba found no writable cache directory "
                    f"({exc}); kernels are compiled at first use in every process. "
                    "Set NUMBA_CACHE_DIR to a writable folder to cache them.",
                    RuntimeWarning,
                    stacklevel=3,
                )
            return numba.njit(cache=False, **{**_DEFAULTS, **options})(f)

    if fn is not None:
        return decorate(fn)
    return decorate
