"""Start-up: the import of ``semsearch.agent`` and the first plan after a fresh install.

Run on demand (not a test)::

    python benchmarks/bench_startup.py [--repeat 7] [--cold 1] [--world procedural:0]

Every figure comes from fresh subprocesses, so nothing is already imported or compiled:

- **import**: ``import semsearch.agent`` with a warm bytecode cache, timed inside the
  child around the import statement, against ``import numpy`` (the floor: the agent
  needs numpy) in the same run, interleaved; medians of ``--repeat`` runs, wall time and
  the child's CPU time (``time.process_time``: on a machine loaded by others the wall
  time grows, the CPU time much less). The warm-up thread is off for this figure
  (``SEMSEARCH_WARMUP=0``), so it is the import alone.
- **cold first plan**: a child with an empty numba cache (``NUMBA_CACHE_DIR`` a new
  temporary folder, as after a fresh install) imports the agent, builds a world, the
  agent and the simulator, and steps until the first planning cycle that solved an MDP.
  It reports the time from the first ``step()`` to that plan, the whole run from the
  child's start, and the seconds numba spent compiling during those first steps, with
  the background warm-up thread off and on (``semsearch.planning.warmup``), and the
  child's CPU time (all threads) from the first ``step()`` to that plan and in all, and
  the number of steps it took (an agent that plans in the background keeps stepping
  while its first plan compiles). Then the same again with the cache the first run left
  (warm), for reference.

The machine may be loaded by others: compare the ratios and the rows of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap

_IMPORT = """
import time
t0, c0 = time.perf_counter(), time.process_time()
import {module}
print(time.perf_counter() - t0, time.process_time() - c0)
"""

_FIRST_PLAN = """
import json, sys, time
T0 = time.perf_counter()
from numba.core import event

class _Compiles(event.Listener):
    def __init__(self):
        self.depth, self.total = 0, 0.0
    def on_start(self, ev):
        self.depth += 1
        if self.depth == 1:
            self.t = time.perf_counter()
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            self.total += time.perf_counter() - self.t

compiles = _Compiles()
event.register("numba:compile", compiles)
import semsearch.agent  # starts the warm-up thread unless SEMSEARCH_WARMUP=0
T1 = time.perf_counter()
from semsearch.eval.benchmark import load_world, start_pose
from semsearch.eval.episodes import make_agent
from semsearch.prior import SemanticPrior
from semsearch.sim import Simulator

source, target = sys.argv[1], "Television"
world = load_world(source, [target])
start = start_pose(world, source, 0, target)
names = tuple(sorted({o.cls for o in world.objects} | {target}))
agent = make_agent("full", target, names, prior=SemanticPrior.default(), rng=0)
sim = Simulator(world, start, rng=0, target=target, classes=names, time_budget=60.0)
obs = sim.reset(seed=0)
before = compiles.total
T2, C2 = time.perf_counter(), time.process_time()
steps = 0
while not any(c.n_states > 0 for c in agent.cycles) and steps < 600:
    cmd = agent.step(obs)
    steps += 1
    obs, info = sim.step(cmd)
T3, C3 = time.perf_counter(), time.process_time()
print(json.dumps({"import": T1 - T0, "setup": T2 - T1, "first_plan": T3 - T2, "total": T3 - T0,
                  "steps": steps, "compile_in_steps": compiles.total - before,
                  "cpu_first_plan": C3 - C2, "cpu": C3}))
"""


def _child(code: str, env: dict[str, str], *args: str) -> str:
    # From a neutral folder: `python -c` puts the working directory first on sys.path,
    # which would shadow the installed package (and a --baseline's PYTHONPATH).
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *args],
        capture_output=True, text=True, env={**os.environ, **env}, check=False,
        cwd=tempfile.gettempdir(),
    )
    if out.returncode != 0:
        raise RuntimeError(f"child failed ({out.returncode}):\n{out.stderr[-3000:]}")
    return out.stdout.strip().splitlines()[-1]


def import_times(repeat: int, baseline: str | None = None) -> dict[str, tuple[float, float]]:
    """Median import times (wall, CPU) [s]; with ``baseline`` (another checkout's root) also
    its modules, interleaved in the same runs, under the key ``"baseline " + module``."""
    env = {"SEMSEARCH_WARMUP": "0"}
    runs = [(m, m, env) for m in ("numpy", "semsearch.mapping", "semsearch.agent")]
    if baseline is not None:
        base_env = {**env, "PYTHONPATH": baseline}
        runs += [("baseline " + m, m, base_env) for m in ("semsearch.mapping", "semsearch.agent")]
    for _, module, e in runs:  # warm the bytecode caches
        _child(_IMPORT.format(module=module), e)
    times: dict[str, list[tuple[float, float]]] = {key: [] for key, _, _ in runs}
    for _ in range(repeat):
        for key, module, e in runs:
            wall, cpu = _child(_IMPORT.format(module=module), e).split()
            times[key].append((float(wall), float(cpu)))
    return {m: (statistics.median(w for w, _ in t), statistics.median(c for _, c in t))
            for m, t in times.items()}


def first_plan(world: str, warm_up: bool, cache_dir: str) -> dict[str, float]:
    env = {"NUMBA_CACHE_DIR": cache_dir, "SEMSEARCH_WARMUP": "1" if warm_up else "0"}
    return json.loads(_child(_FIRST_PLAN, env, world))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="import runs (medians)")
    ap.add_argument("--cold", type=int, default=1, help="cold first-plan runs per mode")
    ap.add_argument("--world", default="procedural:0")
    ap.add_argument("--baseline", default=None,
                    help="root of another checkout (say `git archive` of an older commit) whose "
                         "imports are timed in the same runs")
    args = ap.parse_args()

    t = import_times(args.repeat, args.baseline)
    print(f"import, warm bytecode cache, median of {args.repeat} (seconds; CPU = the child's"
          " process time, which others' load on the machine does not inflate):")
    print(f"  {'':<38} {'wall':>6} {'CPU':>6}  {'CPU above numpy':>15}")
    for key, (wall, cpu) in t.items():
        extra = "" if key == "numpy" else f"  {cpu - t['numpy'][1]:15.2f}"
        print(f"  {'import ' + key:<38} {wall:6.2f} {cpu:6.2f}{extra}")
    print()
    print(f"first plan on {args.world} (seconds; compile = numba compiling during the first steps):")
    print(f"  {'numba cache':<12} {'warm-up':<8} {'import':>7} {'setup':>7} {'1st plan':>9} "
          f"{'compile':>8} {'total':>7} {'CPU 1st':>8} {'CPU all':>8} {'steps':>6}")
    for warm_up in (False, True):
        for _ in range(args.cold):
            with tempfile.TemporaryDirectory(prefix="semsearch-numba-") as cache:
                for state in ("empty", "warm"):
                    r = first_plan(args.world, warm_up, cache)
                    print(f"  {state:<12} {'on' if warm_up else 'off':<8} {r['import']:7.2f} "
                          f"{r['setup']:7.2f} {r['first_plan']:9.2f} {r['compile_in_steps']:8.2f} "
                          f"{r['total']:7.2f} {r['cpu_first_plan']:8.2f} {r['cpu']:8.2f} "
                          f"{r['steps']:6d}")


if __name__ == "__main__":
    main()
