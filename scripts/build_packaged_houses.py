"""Rebuild semsearch/sim/data/procthor/*.json.gz from the shared ProcTHOR houses.

    python scripts/build_packaged_houses.py [../shared/data/procthor/houses]

Each house is the shared JSON, parsed and written back compact (no whitespace, keys in
file order), gzip level 9 with mtime 0 so that a rebuild is byte-identical.
"""

from __future__ import annotations

import gzip
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "semsearch" / "sim" / "data" / "procthor"


def main(src: str = str(ROOT.parent / "shared" / "data" / "procthor" / "houses")) -> None:
    folder = Path(src)
    files = sorted(folder.glob("*.json"))
    if not files:
        raise SystemExit(f"no *.json in {folder}")
    OUT.mkdir(parents=True, exist_ok=True)
    total = 0
    for p in files:
        doc = json.loads(p.read_text(encoding="utf-8"))
        raw = json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
        blob = gzip.compress(raw, compresslevel=9, mtime=0)
        (OUT / f"{p.stem}.json.gz").write_bytes(blob)
        total += len(blob)
    print(f"wrote {len(files)} houses, {total / 1e3:.0f} kB, into {OUT}")


if __name__ == "__main__":
    main(*sys.argv[1:])
