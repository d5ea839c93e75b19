"""Griffe extension: Sphinx roles in docstrings -> mkdocstrings cross-references.

A role such as ``:func:`~semsearch.mapping.segment_rooms``` becomes a link to
``semsearch.mapping.rooms.segment_rooms`` when the target is an object of the loaded
package that the API pages render (public path, has a docstring); anything else (numpy,
scipy, private kernels) becomes a code span, so the strict build never sees a dangling
reference.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:func|meth|class|mod|data|attr|exc|obj|const):`(~?)([^`<>]+?)`")


def _lookup(root: griffe.Module, path: str) -> griffe.Object | griffe.Alias | None:
    parts = path.split(".")
    if parts[0] != root.name:
        return None
    obj: Any = root
    try:
        for part in parts[1:]:
            obj = obj.members[part]
    except (KeyError, AttributeError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None
    return obj


def _rendered(obj: Any) -> str | None:
    try:
        target = obj.final_target if obj.is_alias else obj
    except (griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None
    path = target.path
    if any(p.startswith("_") for p in path.split(".")):
        return None
    if not target.is_module and not target.has_docstring:
        return None
    return path


def _resolve(root: griffe.Module, owner: griffe.Object, name: str) -> str | None:
    name = name.strip().rstrip("()")
    candidates = [name]
    scope: Any = owner
    while scope is not None:  # relative names: the owner, its class, its module
        candidates.append(f"{scope.path}.{name}")
        scope = scope.parent
    for cand in candidates:
        obj = _lookup(root, cand)
        if obj is not None:
            return _rendered(obj)
    return None


class SphinxRoles(griffe.Extension):
    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        self._walk(pkg, pkg)

    def _walk(self, root: griffe.Module, obj: Any) -> None:
        if obj.is_alias:
            return
        if obj.docstring is not None:
            obj.docstring.value = self._rewrite(root, obj, obj.docstring.value)
        for member in obj.members.values():
            self._walk(root, member)

    def _rewrite(self, root: griffe.Module, owner: griffe.Object, text: str) -> str:
        def sub(m: re.Match[str]) -> str:
            tilde, name = m.group(1), m.group(2).strip()
            label = name.rsplit(".", 1)[-1] if tilde else name
            path = _resolve(root, owner, name)
            if path is None:
                return f"`{label}`"
            return f"[`{label}`][{path}]"

        return ROLE.sub(sub, text)
