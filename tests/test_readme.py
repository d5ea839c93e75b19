"""The README's example runs as written (against the shared map it names)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs(shared_data, tmp_path, monkeypatch, capsys):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        code = code.replace("../shared/data", str(shared_data))
        exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    assert (tmp_path / "building.npz").is_file()
    assert capsys.readouterr().out.strip()
