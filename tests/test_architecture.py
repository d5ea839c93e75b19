"""The package's shape: dependency direction, lazy heavy imports, survival without a numba cache."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "semsearch"

CORE = "core"
# Which layers each layer may import (DEVELOPERS.md, STYLE.md section 2).
ALLOWED = {
    CORE: {CORE},
    "mapping": {CORE, "mapping"},
    "prior": {CORE, "prior"},
    "planning": {CORE, "mapping", "planning"},
    "sim": {CORE, "mapping", "sim"},
    "testing": {CORE, "mapping", "prior", "planning", "testing"},
    "agent": {CORE, "mapping", "prior", "planning", "agent"},
    # ROS 2 messages <-> semsearch types (semsearch.ros): the robot side's types, no sim.
    "ros": {CORE, "mapping", "prior", "planning", "agent", "ros"},
    "eval": {CORE, "mapping", "prior", "planning", "agent", "sim", "eval", "testing", "ros"},
    "cli": {CORE, "mapping", "prior", "planning", "agent", "sim", "eval", "testing", "ros", "cli"},
}
LAYERS = set(ALLOWED) - {CORE}
HEAVY = {"pgmpy", "matplotlib", "rosbags"}


def layer_of(module: str) -> str:
    """'semsearch.mapping.grid' -> 'mapping'; top-level helper modules are the core."""
    parts = module.split(".")
    if len(parts) < 2:
        return CORE
    name = parts[1]
    return name if name in LAYERS else CORE


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, module: str | None = None):
    """(imported module, line, at module level) for every import in a file.

    ``module`` is the file's dotted name (default: from its place in the package)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    mod = module_name(path) if module is None else module
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    top_level = {id(n) for n in tree.body}
    # Imports under `if TYPE_CHECKING:` are annotations only, never run: not an edge.
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno, id(node) in top_level
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target, node.lineno, id(node) in top_level
            for alias in node.names:  # `from semsearch import mapping`
                if target == "semsearch":
                    yield f"semsearch.{alias.name}", node.lineno, id(node) in top_level
        elif _is_lazy_import(node):  # `ndi = lazy_module("scipy.ndimage")`: an edge, not eager
            yield node.args[0].value, node.lineno, False


def _is_lazy_import(node: ast.AST) -> bool:
    """A call ``lazy_module("dotted.name")`` (semsearch._lazy)."""
    if not isinstance(node, ast.Call) or len(node.args) != 1:
        return False
    func = node.func
    name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
    arg = node.args[0]
    return name == "lazy_module" and isinstance(arg, ast.Constant) and isinstance(arg.value, str)


def python_files():
    return sorted(PKG.rglob("*.py"))


def test_layers_are_known():
    for path in python_files():
        assert layer_of(module_name(path)) in ALLOWED


@pytest.mark.parametrize("path", python_files(), ids=lambda p: str(p.relative_to(PKG.parent)))
def test_dependency_direction(path):
    src_layer = layer_of(module_name(path))
    bad = []
    for target, line, _ in imports_of(path):
        if target == "semsearch" or not target.startswith("semsearch."):
            continue
        dst_layer = layer_of(target)
        if dst_layer not in ALLOWED[src_layer]:
            bad.append(f"line {line}: {src_layer} imports {target} ({dst_layer})")
    assert not bad, f"{path.name} breaks the dependency direction:\n" + "\n".join(bad)


@pytest.mark.parametrize("path", python_files(), ids=lambda p: str(p.relative_to(PKG.parent)))
def test_heavy_packages_are_imported_lazily(path):
    eager = [
        f"line {line}: {target}"
        for target, line, top in imports_of(path)
        if top and target.split(".")[0] in HEAVY
    ]
    assert not eager, f"{path.name} imports heavy packages at module level:\n" + "\n".join(eager)


def test_the_checker_sees_a_bad_edge(tmp_path):
    bad = tmp_path / "probe.py"
    bad.write_text("from semsearch.planning import solve\nimport pgmpy\nfrom ..prior import x\n")
    edges = list(imports_of(bad, module="semsearch.mapping.probe"))
    assert ("semsearch.planning", 1, True) in edges
    assert layer_of("semsearch.planning") not in ALLOWED["mapping"]
    assert ("pgmpy", 2, True) in edges
    assert ("semsearch.prior", 3, True) in edges  # relative imports resolve
    assert layer_of("semsearch.prior") not in ALLOWED["mapping"]


def _run(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    full_env = {**os.environ, **env}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=full_env,
        timeout=300,
        cwd=PKG.parent,
    )


def test_import_semsearch_is_light():
    out = _run(
        """
        import sys
        import semsearch, semsearch.mapping, semsearch.prior, semsearch.planning
        heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('pgmpy', 'matplotlib', 'torch'))
        print(heavy)
        assert not heavy, heavy
        """
    )
    assert out.returncode == 0, out.stderr


def test_package_imports_and_kernels_run_without_a_writable_numba_cache(tmp_path):
    """A read-only install: numba finds no cache locator, semsearch still imports and runs."""
    kernel_file = tmp_path / "probe_kernels.py"
    kernel_file.write_text(
        "from semsearch._jit import njit\n\n@njit\ndef twice(x):\n    return 2 * x\n"
    )
    out = _run(
        f"""
        import importlib, pkgutil, sys, warnings
        import numba.core.caching as caching
        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
        impl._locator_classes = []   # no writable place for a cache anywhere
        warnings.simplefilter("always")
        with warnings.catch_warnings(record=True) as caught:
            import semsearch
            for m in pkgutil.walk_packages(semsearch.__path__, "semsearch."):
                if m.name.split(".")[-1] in ("cli", "__main__"):
                    continue
                importlib.import_module(m.name)
            sys.path.insert(0, {str(tmp_path)!r})
            import probe_kernels
            assert probe_kernels.twice(21) == 42
        msgs = [str(w.message) for w in caught if "no writable cache" in str(w.message)]
        assert len(msgs) == 1, msgs
        print("ok")
        """,
        SEMSEARCH_WARMUP="0",  # warnings from the warm-up thread would race the recorder
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def test_numba_cache_error_other_than_locator_propagates(monkeypatch):
    import numba

    from semsearch import _jit

    def boom(*args, **kwargs):
        raise RuntimeError("something else entirely")

    monkeypatch.setattr(numba, "njit", lambda *a, **k: boom)
    with pytest.raises(RuntimeError, match="something else"):
        _jit.njit(lambda x: x)


def test_the_checker_sees_a_lazy_edge(tmp_path):
    bad = tmp_path / "probe.py"
    bad.write_text(
        "from semsearch._lazy import lazy_module\n"
        "_k = lazy_module('semsearch.planning._kernels')\n"
        "plt = lazy_module('matplotlib.pyplot')\n"
    )
    edges = list(imports_of(bad, module="semsearch.mapping.probe"))
    assert ("semsearch.planning._kernels", 2, False) in edges  # an edge mapping -> planning
    assert ("matplotlib.pyplot", 3, False) in edges  # lazy: not an eager heavy import


#: What `import semsearch.agent` must leave unimported (issue 15: it took 5.4 s, mostly these).
NOT_AT_AGENT_IMPORT = (
    "scipy.stats", "scipy.ndimage", "scipy.optimize", "scipy.signal", "scipy.special",
    "pgmpy", "matplotlib", "skimage", "networkx", "numba",
    "semsearch.mapping._kernels", "semsearch.planning._kernels",
)


def test_import_agent_leaves_heavy_packages_unimported():
    out = _run(
        f"""
        import sys
        import semsearch.agent
        from semsearch.agent import SearchAgent, AgentConfig  # noqa: F401
        from semsearch.mapping import ObjectMap, segment_rooms, visibility_region  # noqa: F401
        from semsearch.planning import GridMDP, solve  # noqa: F401
        loaded = sorted(m for m in {NOT_AT_AGENT_IMPORT!r} if m in sys.modules)
        print(loaded)
        assert not loaded, loaded
        """,
        SEMSEARCH_WARMUP="0",
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_lazy_module_imports_on_first_use_and_sees_patches():
    out = _run(
        """
        import sys
        from semsearch._lazy import lazy_module
        ndi = lazy_module("scipy.ndimage")
        assert "scipy.ndimage" not in sys.modules and "not imported" in repr(ndi)
        import numpy as np
        lab, n = ndi.label(np.array([[1, 0, 1]]))
        assert n == 2 and "scipy.ndimage" in sys.modules and "(imported)" in repr(ndi)
        real = sys.modules["scipy.ndimage"]
        saved = real.label
        real.label = lambda a: "patched"   # a monkeypatch of the real module is seen
        assert ndi.label(None) == "patched"
        real.label = saved
        missing = lazy_module("semsearch.no_such_module")
        try:
            missing.anything
        except ModuleNotFoundError as exc:
            assert "semsearch.no_such_module" in str(exc)
        else:
            raise AssertionError("a missing module must raise at first use")
        print("ok")
        """
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().endswith("ok")


def test_kernels_cache_in_the_user_cache_dir_when_the_install_is_read_only(tmp_path):
    """A read-only site-packages (no in-tree __pycache__): numba falls back to the user
    cache folder (XDG_CACHE_HOME), and a second process loads the kernel from there."""
    code = """
        import numba.core.caching as caching
        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
        impl._locator_classes = [c for c in impl._locator_classes
                                 if c.__name__.lstrip("_") != "InTreeCacheLocator"]
        assert len(impl._locator_classes) == 4, impl._locator_classes
        import numpy as np
        from semsearch.mapping import OccupancyGrid, line_of_sight
        from semsearch.mapping import _kernels
        grid = OccupancyGrid(data=np.zeros((6, 6), np.int8), resolution=0.1, origin=(0.0, 0.0, 0.0))
        assert line_of_sight(grid, (0.05, 0.05), (0.55, 0.35))
        d = _kernels.segments_clear
        print(d._cache._cache_path, sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()))
        """
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(tmp_path), SEMSEARCH_WARMUP="0", NUMBA_DISABLE_JIT="0")
    runs = [
        subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, env=env, timeout=300, cwd=PKG.parent)
        for _ in range(2)
    ]
    for out in runs:
        assert out.returncode == 0, out.stderr
    (path1, hits1, misses1), (path2, hits2, misses2) = (r.stdout.split() for r in runs)
    assert path1 == path2 and path1.startswith(str(tmp_path)), path1
    assert (int(hits1), int(misses1)) == (0, 1)
    assert (int(hits2), int(misses2)) == (1, 0)
