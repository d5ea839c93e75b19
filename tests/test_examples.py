"""The scripts in examples/ run (so they cannot rot)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_segment_rooms_example(shared_data):
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "segment_rooms.py"),
         str(shared_data / "ipa_room_maps" / "office_e.png")],
        capture_output=True, text=True, timeout=300, check=True,
    ).stdout
    n_rooms = int(re.search(r"(\d+) rooms in", out).group(1))
    assert 25 <= n_rooms <= 40  # the ground truth has 32
    recall, precision = map(float, re.search(r"recall ([\d.]+), precision ([\d.]+)", out).groups())
    assert recall > 0.9 and precision > 0.9


def test_segment_rooms_example_missing_map(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "segment_rooms.py"), str(tmp_path / "x.png")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "map not found" in res.stderr
