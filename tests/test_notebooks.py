"""The notebooks of examples/ run top to bottom (so they cannot rot) and match their source.

``scripts/build_notebooks.py`` generates the notebooks from cell lists; each one is executed
here with nbclient in a fresh temporary working directory (so files it writes, such as
``episode.gif``, land there). Skipped when nbclient, nbformat, ipykernel or matplotlib are
missing. The planning notebook reads ``../shared/data/ipa_room_maps`` when present (or
``SEMSEARCH_SHARED``) and falls back to a generated house's map otherwise.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
NOTEBOOKS = ["quickstart", "semantic_prior", "planning", "evaluation"]


def _builder():
    spec = importlib.util.spec_from_file_location("build_notebooks", ROOT / "scripts" / "build_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_notebooks_are_up_to_date():
    pytest.importorskip("nbformat")
    builder = _builder()
    assert sorted(builder.NOTEBOOKS) == sorted(NOTEBOOKS)
    for name, cells in builder.NOTEBOOKS.items():
        committed = json.loads((EXAMPLES / f"{name}.ipynb").read_text(encoding="utf-8"))
        assert committed == json.loads(builder.render(name, cells)), (
            f"examples/{name}.ipynb is out of date: run python scripts/build_notebooks.py"
        )


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("matplotlib")  # the viz extra: the notebooks draw figures
    nb = nbformat.read(EXAMPLES / f"{name}.ipynb", as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.execution_count is None and not cell.outputs, "committed notebooks hold no outputs"
    # A headless backend for the kernel (the inline backend still shows figures).
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute(env=dict(os.environ))
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type in ("display_data", "execute_result") and any(k.startswith("image/") for k in o.data)]
    assert images, f"{name} shows no image"
