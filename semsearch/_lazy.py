"""Modules imported on first use, so that ``import semsearch.agent`` stays light.

scipy's submodules, scikit-image and the numba kernel modules (which import numba) cost
seconds to import; most of the package needs them only inside functions. A module binds
``ndi = lazy_module("scipy.ndimage")`` at its top and writes ``ndi.label(...)`` as before;
the real import happens on the first attribute access, and every later access is one
``getattr`` on the imported module (so tests that monkeypatch the real module still see
their patch). For type checkers, import the real module under ``if TYPE_CHECKING:``.

``tests/test_architecture.py`` counts ``lazy_module("semsearch.x")`` as an import of
``semsearch.x`` when it checks the dependency direction.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

__all__ = ["LazyModule", "lazy_module"]


class LazyModule:
    """A stand-in for the module ``name`` that imports it on first attribute access."""

    __slots__ = ("_lazy_module", "_lazy_name")

    def __init__(self, name: str) -> None:
        if not isinstance(name, str) or not name:
            raise TypeError(f"name must be a dotted module name, got {name!r}")
        object.__setattr__(self, "_lazy_name", name)
        object.__setattr__(self, "_lazy_module", None)

    def _load(self) -> ModuleType:
        module = self._lazy_module
        if module is None:
            module = importlib.import_module(self._lazy_name)
            object.__setattr__(self, "_lazy_module", module)
        return module

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._load(), attr)

    def __setattr__(self, attr: str, value: Any) -> None:
        setattr(self._load(), attr, value)

    def __delattr__(self, attr: str) -> None:
        delattr(self._load(), attr)

    def __dir__(self) -> list[str]:
        return dir(self._load())

    def __repr__(self) -> str:
        state = "imported" if self._lazy_module is not None else "not imported yet"
        return f"<lazy module {self._lazy_name!r} ({state})>"


def lazy_module(name: str) -> Any:
    """A :class:`LazyModule` for ``name`` (typed ``Any``: import the real one for checkers)."""
    return LazyModule(name)
