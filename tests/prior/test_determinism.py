"""Queries give bit-identical answers in every process, whatever Python's string hashing.

Parallel benchmark sweeps run episodes in other processes; one last-bit difference in a
room probability is enough to make an episode take another path.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

QUERIES = """
import warnings
warnings.simplefilter("ignore")
from semsearch.prior import SemanticPrior
p = SemanticPrior.default()
sets = [["Sofa", "Bed"], ["Toilet", "Sink", "Bed"], ["Sofa", "ArmChair", "Laptop", "Bed"],
        ["Fridge", "Microwave", "Toaster"], ["Bed", "Desk", "Laptop", "Toilet", "Sofa"]]
out = []
for t in ("Television", "Towel", "Laptop", "Toilet"):
    for e in sets:
        out.append(repr(p.target_probability(t, set(e))))
for e in sets:
    out.append(repr(sorted(p.room_type_posterior(set(e)).items())))
print("|".join(out))
"""


def test_queries_do_not_depend_on_string_hash_order():
    outs = []
    for seed in ("0", "1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = subprocess.run([sys.executable, "-c", QUERIES], capture_output=True, text=True, env=env,
                              timeout=600, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        outs.append(proc.stdout.strip())
    assert outs[0] == outs[1] == outs[2]


def test_tree_conditional_matches_pgmpy_variable_elimination():
    """The deterministic sum-product equals pgmpy's exact inference on the shipped networks."""
    import warnings

    from pgmpy.inference import VariableElimination

    from semsearch.prior import SemanticPrior

    warnings.simplefilter("ignore")
    prior = SemanticPrior.default()
    n = 0
    for rt in prior.room_types:
        net = prior.room_network(rt)
        ve = VariableElimination(net.to_pgmpy())
        names = list(net.classes)
        for k, target in enumerate(names[:15]):
            evidence = [c for c in names[k + 1 : k + 5 : 2] if c != target]
            q = ve.query([target], evidence={c: 1 for c in evidence}, show_progress=False)
            want = float(q.values[q.name_to_no[target][1]])
            assert abs(net.conditional(target, evidence) - want) < 1e-12
            n += 1
    assert n >= 40
