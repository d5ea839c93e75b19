"""Generate the Jupyter notebooks of ``examples/`` from the cell lists below.

Usage (from the repository root)::

    python scripts/build_notebooks.py           # (re)write examples/*.ipynb
    python scripts/build_notebooks.py --check   # exit 1 if a notebook differs from its cells

The notebooks are written here as Python cell lists so that they can be reviewed and diffed
as code; the ``.ipynb`` files are generated from them, without outputs (``execution_count``
None) and with stable cell ids, so the output is deterministic. ``tests/test_notebooks.py``
runs each notebook top to bottom (nbclient) and checks that the committed files are up to
date. Needs ``nbformat``.

Settings are small on purpose (short time budgets, one start and one seed): every notebook
runs in a couple of minutes on a laptop and in CI, and none needs ``../shared``: the planning
notebook falls back to a generated house's map when the real building maps are absent.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

Cell = tuple[str, str]  # ("md" | "code", source)


def md(text: str) -> Cell:
    return ("md", text.strip("\n"))


def code(text: str) -> Cell:
    return ("code", text.strip("\n"))


# --------------------------------------------------------------------------- quickstart

QUICKSTART: list[Cell] = [
    md("""
# Quickstart: one search

A robot is dropped into a house it has never seen and has to find a **television**. It has no
GPS: a simulated SLAM gives it an occupancy grid and a Gaussian belief of its pose, a simulated
RGB-D detector gives noisy range-bearing detections with class confidences, and its motion
slips. `semsearch` (Qian, Fu, Xiao, *Autonomous Search of Semantic Objects in Unknown
Environments*) keeps an object-level semantic map, segments the known grid into rooms, asks a
semantic prior how likely each room is to hold the target, and plans on a grid MDP solved by
LRTDP.

This notebook runs one episode in a procedurally generated house and shows it as an animation.
"""),
    code("""
import numpy as np
from IPython.display import Image, display

import semsearch
from semsearch.eval import run_episode
from semsearch.eval.render import Recorder, write_gif
from semsearch.sim import generate_house

print("semsearch", semsearch.__version__)
"""),
    md("""
## The world

`generate_house(seed)` builds a small house: rooms of typed kinds (kitchen, bathroom, ...) with
the objects one expects there. This is ground truth: the agent never sees it, only the
simulator does.
"""),
    code("""
world = generate_house(0)
start = world.sample_start(np.random.default_rng(0))
print("start pose (x [m], y [m], yaw [rad]):", np.round(start, 2))
print("room types:", sorted(set(world.room_types.values())))
print("objects:", len(world.objects), "of", len({o.cls for o in world.objects}), "classes")
"""),
    md("""
## One episode

`run_episode(world, start, target, method, seed, time_budget)` runs the agent against the
simulator until it declares an object (or gives up, or the simulated time budget runs out).
`method="full"` is the paper's method; others are ablations and baselines
(`semsearch.eval.METHODS`). `on_step` is called after every step; a `Recorder` keeps a frame
of what the robot knew every two seconds of simulated time.
"""),
    code("""
rec = Recorder(every=2.0, target="Television")
res = run_episode(world, start, "Television", "full", seed=0, time_budget=300.0, on_step=rec)
print(f"success       {res.success}  ({res.status}{', ' + res.reason if res.reason else ''})")
print(f"path length   {res.path_length:.2f} m (shortest possible {res.shortest_path_length:.2f} m)")
print(f"SPL           {res.spl:.2f}")
print(f"sim time      {res.sim_time:.1f} s")
print(f"planning time {res.planning_time:.2f} s of {res.wall_time:.2f} s wall time")
print(f"frames        {len(rec.frames)}")
"""),
    md("""
## The animation

Top-down: the known map, the segmented rooms, the frontier edges being explored, the
visibility region of a candidate, the objects with their 2-sigma covariance ellipses
(target candidates in red with their probability), the planned path and the driven
trajectory.
"""),
    code("""
write_gif(rec.frames, "episode.gif", title=f"Television, generated house 0: {res.status}")
display(Image(filename="episode.gif"))
"""),
    md("""
## The agent on its own

`run_episode` is a thin loop. The agent is a plain object,
`semsearch.agent.SearchAgent(target, classes)`, whose `step(observation)` takes one
`Observation` (the SLAM grid, the pose mean and covariance, the detections of a frame) and
returns a `Command` (a velocity `v`, `omega`, the planned `path` and the mission `status`; a
`declared` object on the last command). It never reads ground truth, so the same object runs
in a ROS 2 node on a real robot (`docs/ros2.md`). Here it is driven by hand against the
simulator for a few seconds:
"""),
    code("""
from semsearch.agent import SearchAgent
from semsearch.sim import Simulator

classes = sorted({o.cls for o in world.objects} | {"Television"})
agent = SearchAgent("Television", classes)
sim = Simulator(world, start, rng=0, target="Television", classes=classes, time_budget=300.0)
obs = sim.reset(seed=0)
for _ in range(30):
    cmd = agent.step(obs)
    obs, info = sim.step(cmd)
print(f"t = {obs.time:.1f} s: {len(obs.detections)} detections in the last frame")
print(f"command: v = {cmd.v:.2f} m/s, omega = {cmd.omega:.2f} rad/s, status {cmd.status}, "
      f"path of {len(cmd.path)} waypoints")
"""),
]

# --------------------------------------------------------------------------- semantic prior

SEMANTIC_PRIOR: list[Cell] = [
    md("""
# The semantic prior

Where is a towel? Probably in a room that already holds a toilet. The semantic prior turns such
co-occurrences into numbers: one Bayesian network per room type over binary presence variables
(is there at least one object of this class in the room?), a Chow-Liu tree learned from
labelled rooms. The planner asks it `P(target | evidence)` for every room of the map, the
evidence being the classes already seen in that room.

This notebook learns a prior from a dozen hand-written rooms, inspects one of its networks,
queries it, and compares it with the knowledge base shipped with semsearch (learned from
ProcTHOR houses).
"""),
    code("""
%matplotlib inline
import warnings

from IPython.display import display

from semsearch.prior import SemanticPrior
from semsearch.prior.viz import plot_network

# pgmpy imports tqdm, which asks for ipywidgets in a notebook: not needed here
warnings.filterwarnings("ignore", message="IProgress not found")
"""),
    md("""
## Learn one from your own labelled rooms

A room is `(room type, set of classes present)`. `alpha` is the Lidstone pseudo-count that
smooths every conditional probability table (the paper's smoothing).
"""),
    code("""
rooms = [
    ("Bathroom", {"Toilet", "Sink", "Towel", "Mirror"}),
    ("Bathroom", {"Toilet", "Sink", "Towel"}),
    ("Bathroom", {"Toilet", "Sink", "Bathtub", "Towel"}),
    ("Bathroom", {"Toilet", "Sink", "Mirror"}),
    ("Kitchen", {"Fridge", "Sink", "Microwave", "Towel"}),
    ("Kitchen", {"Fridge", "Sink", "Stove"}),
    ("Kitchen", {"Fridge", "Microwave", "Stove", "Chair"}),
    ("LivingRoom", {"Sofa", "Television", "Painting"}),
    ("LivingRoom", {"Sofa", "Television", "Chair"}),
    ("LivingRoom", {"Sofa", "Painting", "Plant"}),
    ("Bedroom", {"Bed", "Dresser", "Painting"}),
    ("Bedroom", {"Bed", "Television", "Dresser", "Mirror"}),
]
prior = SemanticPrior.from_rooms(rooms, alpha=0.5)
print("room types:", prior.room_types)
print("classes:   ", prior.classes)
"""),
    md("""
## Inspect a network

`prior.network(room_type)` is a pgmpy `DiscreteBayesianNetwork` (built on first use; treat it
as read-only): a tree whose root is the class present in most rooms of the type, each other
class hanging under the class it shares the most mutual information with.
"""),
    code("""
bathroom = prior.network("Bathroom")
print("nodes:", sorted(bathroom.nodes()))
print("edges (parent -> child):")
for parent, child in bathroom.edges():
    print(f"  {parent} -> {child}")
print(bathroom.get_cpds("Towel"))
"""),
    md("""
`plot_network` draws the tree, nodes coloured by their marginal presence probability. It
builds a matplotlib figure without pyplot (no GUI backend needed), so we show it with `display`
(`%matplotlib inline` above registers the notebook's image formatter for figures).
"""),
    code("""
ax = plot_network(prior, "Bathroom")
ax.set_title("Bathroom network of the hand-written rooms")
display(ax.figure)
"""),
    md("""
## Query it

`target_probability(target, evidence)` is the probability that a room with the evidence set
holds the target; `room_type_posterior(evidence)` says which kind of room the evidence
suggests.
"""),
    code("""
for evidence in [set(), {"Toilet"}, {"Fridge"}, {"Sofa"}, {"Toilet", "Sink"}]:
    p = prior.target_probability("Towel", evidence)
    print(f"P(Towel | {sorted(evidence)}) = {p:.3f}")
print()
for evidence in [{"Toilet"}, {"Sink"}, {"Painting"}]:
    post = prior.room_type_posterior(evidence)
    print(f"room type | {sorted(evidence)}:", {k: round(v, 3) for k, v in post.items()})
"""),
    md("""
## The shipped knowledge base and the two combination modes

`SemanticPrior.default()` is learned from ProcTHOR houses. How `target_probability` combines the
room-type networks is a query-time choice:

- `combine="max"` (the paper): the most optimistic network that holds the target and some
  evidence class;
- `combine="mixture"`: Bayesian model averaging over room types,
  `sum_k P(k | E) P_k(target | E)`, weighted by `room_type_posterior`.

The max lets one ubiquitous class decide: a painting, which bathrooms also hold, makes any room
look like a bathroom.
"""),
    code("""
shipped_max = SemanticPrior.default(combine="max")
shipped_mix = SemanticPrior.default(combine="mixture")
print(len(shipped_max.room_types), "room types,", len(shipped_max.classes), "classes")
print(f"{'target':<12}{'evidence':<22}{'max':>8}{'mixture':>10}{'own rooms':>11}")
for target, evidence in [("Toilet", {"Painting"}), ("Toilet", {"Bed"}), ("Toilet", {"Sink"}),
                         ("Towel", {"Toilet"}), ("Television", {"Sofa"})]:
    p_max = shipped_max.target_probability(target, evidence)
    p_mix = shipped_mix.target_probability(target, evidence)
    p_own = prior.target_probability(target, evidence)
    print(f"{target:<12}{', '.join(sorted(evidence)):<22}{p_max:>8.3f}{p_mix:>10.3f}{p_own:>11.3f}")
"""),
    code("""
ax = plot_network(shipped_max, "Bathroom")
ax.set_title("Bathroom network of the shipped knowledge base (ProcTHOR)")
display(ax.figure)
"""),
    md("""
Any of these priors can be passed to the agent (`SearchAgent(target, classes, prior=prior)`,
`run_episode(..., prior=prior)`); `prior.to_json(path)` and `SemanticPrior.from_json(path)`
store one. `scripts/build_default_prior.py` shows how the shipped one is learned.
"""),
]

# --------------------------------------------------------------------------- planning

PLANNING: list[Cell] = [
    md("""
# Planning: a grid MDP on a real map

The agent plans where to drive on a grid MDP: the states are the free cells of the
obstacle-inflated map, coarsened to about the robot's size; eight moves, each of which slips 45
degrees with some probability; a reward on arrival at the goal cells, which are absorbing. It is
solved from the robot's cell by LRTDP (labelled real-time dynamic programming), which only
visits the states the greedy policy can reach, or by value iteration over all states.

This notebook builds such an MDP on a real office map, solves it both ways and plots the value
function with the greedy path.
"""),
    code("""
import os
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display
from scipy import ndimage

import semsearch
from semsearch.mapping import load_image_map
from semsearch.planning.mdp import GridMDP, planning_grid
from semsearch.planning.solvers import solve
"""),
    md("""
## A real map

The office maps of the IPA room segmentation data set live in `../shared/data/ipa_room_maps`
next to the repository. We look for them via `SEMSEARCH_SHARED` (the `shared` folder), then in
the folders above the working directory and next to the installed package. Without them the
notebook falls back to the occupancy grid of a generated house.
"""),
    code("""
def find_map(name="office_a.png"):
    roots = [Path(os.environ["SEMSEARCH_SHARED"])] if os.environ.get("SEMSEARCH_SHARED") else []
    roots += [p / "shared" for p in (Path.cwd(), *Path.cwd().parents)]
    roots.append(Path(semsearch.__file__).resolve().parents[2] / "shared")
    for root in roots:
        for path in (root / "data" / "ipa_room_maps" / name, root / "ipa_room_maps" / name):
            if path.is_file():
                return path
    return None


path = find_map()
if path is not None:
    grid = load_image_map(path, resolution=0.05, use_alpha=False)
    source = f"{path.name} (IPA room maps)"
else:
    from semsearch.sim import generate_house

    grid = generate_house(0).occupancy
    source = "generated house 0 (the shared maps were not found)"
print(f"{source}: {grid.data.shape[1]} x {grid.data.shape[0]} cells of {grid.resolution} m")
"""),
    md("""
## The planning grid

`planning_grid(grid, robot_radius, factor)` inflates the obstacles by the robot radius at full
resolution, then coarsens by `factor`: a planning cell is free when every fine cell in it is free
in the configuration space. We keep the largest connected free region.
"""),
    code("""
coarse, free = planning_grid(grid, 0.2, 4)
labels, n = ndimage.label(free, structure=np.ones((3, 3)))
free = labels == 1 + np.argmax(np.bincount(labels.ravel())[1:])
print(f"planning grid {free.shape[1]} x {free.shape[0]} cells of {coarse.resolution:.2f} m, "
      f"{free.sum()} free (largest of {n} regions)")
"""),
    md("""
## Start, goal and the MDP

Start at one end of the free region; the goal is a disc of cells at the far end (the farthest
free cell by path length from the start), with reward 1 on arrival and absorbing. `slip` is the
probability that a move slips 45 degrees.
"""),
    code("""
cells = np.argwhere(free)
start = tuple(int(v) for v in cells[np.argmin(cells.sum(axis=1))])

# the farthest free cell by path length (breadth-first search over the 8-connected free cells)
dist = np.full(free.shape, -1)
dist[start] = 0
frontier = [start]
while frontier:
    nxt = []
    for r, c in frontier:
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                inside = 0 <= rr < free.shape[0] and 0 <= cc < free.shape[1]
                if inside and free[rr, cc] and dist[rr, cc] < 0:
                    dist[rr, cc] = dist[r, c] + 1
                    nxt.append((rr, cc))
    frontier = nxt
goal = np.unravel_index(np.argmax(dist), free.shape)

rows, cols = np.indices(free.shape)
terminal = free & ((rows - goal[0]) ** 2 + (cols - goal[1]) ** 2 <= 3**2)
reward = np.where(terminal, 1.0, 0.0)
mdp = GridMDP.from_grid(free, reward, terminal, slip=0.2, grid=coarse)
print(f"start {start}, goal {tuple(int(v) for v in goal)} ({dist[goal]} moves away), "
      f"{terminal.sum()} goal cells")
"""),
    md("""
## Solve: LRTDP and value iteration

The discount must leave some value at the start when the goal is a few hundred moves away, so
we use `gamma = 0.99` here (the agent uses the paper's 0.9 on its goals, which are near).
LRTDP's values are exact (to `tol`) on the states the greedy policy reaches from the start and
an admissible upper bound elsewhere; value iteration's are exact everywhere.
"""),
    code("""
gamma = 0.99
solutions, rows_md = {}, []
for method in ("lrtdp", "vi"):
    t0 = time.perf_counter()
    sol = solve(mdp, start, gamma=gamma, method=method, rng=0)
    seconds = time.perf_counter() - t0
    solutions[method] = sol
    rows_md.append(f"| {method} | {seconds:.3f} | {sol.converged} | {sol.n_backups:,} "
                   f"| {sol.values[mdp.state_of(start)]:.4f} | {len(sol.path(start, 5000)) - 1} |")
display(Markdown("| method | time [s] | converged | backups | V(start) | greedy path [moves] |\\n"
                 "|---|---|---|---|---|---|\\n" + "\\n".join(rows_md)))
"""),
    md("""
The first call of each method also compiles its numba kernels (unless they are cached), so run
the cell again for the steady-state times.

## The value function and the greedy path

`Solution.values` holds one value per state; `mdp.cells` maps the states back to (row, col)
cells. `Solution.path(start)` follows the greedy action's most likely outcome.
"""),
    code("""
from matplotlib.colors import LogNorm

fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
for ax, (method, sol) in zip(axes, solutions.items()):
    image = np.full(free.shape, np.nan)
    image[mdp.cells[:, 0], mdp.cells[:, 1]] = sol.values
    image[terminal] = np.nan  # 0 on the absorbing goal cells: drawn as their outline instead
    # the grid convention: row 0 at the bottom (rows grow with +y)
    shown = ax.imshow(image, origin="lower", cmap="viridis", interpolation="nearest",
                      norm=LogNorm(vmin=np.nanmin(image[image > 0]), vmax=np.nanmax(image)))
    route = sol.path(start, 5000)
    ax.plot(route[:, 1], route[:, 0], color="red", lw=1.5, label="greedy path")
    ax.plot(start[1], start[0], "o", color="white", mec="black", label="start")
    ax.contour(terminal, levels=[0.5], colors="orange", linewidths=2)
    ax.plot([], [], color="orange", label="goal")
    ax.set_title(f"{method}: value function (log scale), {source.split(' (')[0]}")
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    ax.legend(loc="lower right", fontsize="small")
    fig.colorbar(shown, ax=ax, shrink=0.8)
plt.show()
"""),
    md("""
The two agree along the greedy path; away from the states LRTDP visited, its values are its
admissible heuristic (an upper bound, here a tight one), which is why it needs no sweep over the
whole grid. On these small problems value iteration's sweeps are cheap too; LRTDP pays off on
large grids with a near goal, which is the agent's case (`method="auto"` picks one,
`semsearch.planning.solvers.choose_method`). In the agent, the same
solver runs every planning cycle on the current SLAM map, warm-started from the last solution
(`value_init`), with a cap on trials so that its commands are deterministic.
"""),
]

# --------------------------------------------------------------------------- evaluation

EVALUATION: list[Cell] = [
    md("""
# Evaluation: a small benchmark and its table

`run_benchmark` sweeps worlds x targets x methods x start poses x seeds and returns one row per
episode; `to_markdown()` is the paper's comparison table (success, path length, SPL, time,
planning time). Here: one generated house, target Television, three methods, one start and
one seed, a short budget.
"""),
    code("""
%matplotlib inline
import tempfile

from IPython.display import Markdown, display

from semsearch.eval import ALL_METHODS, SuiteEntry, run_benchmark
from semsearch.eval.plots import plot_object_count, plot_position_error

print("methods:", ALL_METHODS)
"""),
    md("""
`"procedural:0"` names the generated house of seed 0 (a ProcTHOR JSON file, an R2V floor plan
or a scenario file work too). `full` is the paper's method, `frontier` the nearest-frontier
exploration baseline, and `oracle` knows the true map and drives the shortest path (an upper
bound); `no_prior` (Method-S, uniform prior) and `no_ur` (Method-UR, no uncertainty reduction)
are the paper's ablations.
"""),
    code("""
res = run_benchmark(
    [SuiteEntry("procedural:0", ("Television",))],
    ["full", "frontier", "oracle"],
    starts=1,
    seeds=1,
    time_budget=200.0,
    workers=1,
)
display(Markdown(res.to_markdown()))
"""),
    md("""
Each row is a dict (JSON-friendly) with the episode's result and, with `record_trace=True` (the
default), the semantic SLAM metrics per second of simulated time (`trace`) and snapshots of
the object map.
"""),
    code("""
row = next(r for r in res.rows if r["method"] == "full")
print({k: row[k] for k in ("method", "success", "path_length", "spl", "sim_time", "n_objects")})
print("trace keys:", sorted(row["trace"]))
"""),
    md("""
## One row's trace

The plot functions of `semsearch.eval.plots` take a list of traces (one curve per run), write a
PNG and return the matplotlib `Figure`.
"""),
    code("""
out = tempfile.mkdtemp()
display(plot_object_count([row["trace"]], f"{out}/objects.png"))
display(plot_position_error([row["trace"]], f"{out}/position_error.png"))
"""),
    md("""
## The full benchmark

The paper's tables come from the command line:

```bash
semsearch bench --suite paper --out DIR
```

(5 starts x 5 seeds per world and target, 1000 s budget; resumable: run the same command again
after an interruption; `--suite smoke` is a few minutes). From Python, pass `out=DIR` to
`run_benchmark` for the same resumable files (`episodes.jsonl`, `table.md`, `table.csv`).
Episodes run in a local process pool of `workers` processes by default; any
`concurrent.futures.Executor` can take them instead, for example a Dask cluster's:

```python
from dask.distributed import Client

from semsearch.eval import run_benchmark, suite

client = Client("scheduler:8786")
res = run_benchmark(suite("paper"), executor=client.get_executor(), out="bench")
```
"""),
]

NOTEBOOKS: dict[str, list[Cell]] = {
    "quickstart": QUICKSTART,
    "semantic_prior": SEMANTIC_PRIOR,
    "planning": PLANNING,
    "evaluation": EVALUATION,
}


def build(name: str, cells: list[Cell]) -> object:
    """The notebook of ``cells`` (no outputs, stable ids)."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    for i, (kind, source) in enumerate(cells):
        new = nbformat.v4.new_markdown_cell if kind == "md" else nbformat.v4.new_code_cell
        cell = new(source)
        cell.id = f"{name.replace('_', '-')}-{i:02d}"
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def render(name: str, cells: list[Cell]) -> str:
    import nbformat

    return nbformat.writes(build(name, cells)) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check that the notebooks are up to date")
    args = parser.parse_args(argv)
    stale = []
    for name, cells in NOTEBOOKS.items():
        path = EXAMPLES / f"{name}.ipynb"
        text = render(name, cells)
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(path)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print("out of date (run python scripts/build_notebooks.py):", *map(str, stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
