#!/usr/bin/env bash
# The wheel as a user gets it: build it, install it (no extras) in a fresh virtual
# environment, and from an empty folder with no checkout beside it run the demo on a
# packaged ProcTHOR house and the smoke benchmark suite. Any failure exits non-zero.
#   bash .ci/wheel_check.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$(mktemp -d -t semsearch-wheel-XXXXXX)"
start=$(date +%s)
unset SEMSEARCH_PROCTHOR || true

echo "== wheel: build (pip wheel --no-deps)"
python3 -m venv "$work/venv"
py="$work/venv/bin/python"
"$py" -m pip install -q uv
"$py" -m pip wheel -q --no-deps -w "$work/dist" "$root"
wheel="$(ls "$work"/dist/semsearch-*.whl)"
echo "built $(basename "$wheel") ($(du -k "$wheel" | cut -f1) kB)"

echo "== wheel: install into a fresh venv"
"$py" -m uv pip install -q --python "$py" "$wheel"

empty="$(mktemp -d -t semsearch-empty-XXXXXX)"
cd "$empty"
test ! -e ../shared/data && test ! -e shared
"$py" - <<'PY'
import pathlib, sys
import semsearch
from importlib import resources
from semsearch.eval.benchmark import suite
from semsearch.sim.houses import packaged_houses
site = pathlib.Path(semsearch.__file__).resolve()
assert pathlib.Path(sys.prefix).resolve() in site.parents, f"semsearch imported from {site}, not the venv"
assert len(packaged_houses()) == 24, packaged_houses()
data = resources.files("semsearch.sim").joinpath("data")
assert data.joinpath("NOTICE").read_text().count("procthor/") >= 1
assert data.joinpath("LICENSE-procthor").read_text().startswith(" " * 33 + "Apache License")
from semsearch.eval.benchmark import load_world, start_pose
paper = suite("paper")
houses = [e for e in paper if e.source.startswith("procthor:")]
assert len(houses) == 5, [e.source for e in paper]
for e in houses:  # the paper suite's packaged worlds load, and have their starts
    world = load_world(e.source, e.targets)
    assert world.name == e.source.split(":", 1)[1]
    for t in e.targets:
        assert world.objects_of_class(t), (e.source, t)
        start_pose(world, e.source, 0, t)
print("semsearch", semsearch.__version__, "from", site.parent, "with", len(packaged_houses()), "houses")
PY

echo "== wheel: semsearch demo --world procthor:zg_houses20_2 (from an empty folder)"
"$work/venv/bin/semsearch" demo --world procthor:zg_houses20_2 --out out 2>/dev/null
test -s out/summary.json

echo "== wheel: semsearch bench --suite smoke"
"$work/venv/bin/semsearch" bench --suite smoke --out bench --workers 2 2>/dev/null
test -s bench/table.md && test -s bench/table.csv

cd "$root"
rm -rf "$work" "$empty"
echo "== wheel check took $(( $(date +%s) - start )) s"
