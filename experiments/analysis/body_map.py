"""Which bodies walk: a finished MAP-Elites run of the biped (`--algorithm map_elites`) as map.csv,
a heatmap and every walking cell's robot.

    python experiments/analysis/body_map.py runs/map --out experiments/results/map
    python experiments/analysis/body_map.py runs/map --out experiments/results/map \\
        --mark "GA seed 0=runs/walkers/seeds/seed-0" --mark "CMA-ES=runs/cma"

From the run's last checkpoint it takes the repertoire of one seed (--seed-index, default the
first) and writes into OUT:

    map.csv      one row per filled cell: its index (cell, row, column: row the leg-length
                 bin, column the thigh-share bin), the descriptors, the evolution's fitness
                 and whether the cell's genome walked in its (pushed) evolution episode
                 (`solved_in_evolution`), then the problem's `describe` of it: its unpushed
                 MJX episode (walks, distance_m, time_alive_s, gait, the link lengths), and
                 `native_walks` for the exported cells; `paper` marks the cell of the paper's
                 body (a row of its own, empty fitness, when no genome reached that cell)
    map.png      fitness by cell; walking cells ringed, the paper's body a star, --mark bests
                 crosses
    cell-<c>/    every cell whose genome walks unpushed in MJX, written as best/ is
                 (genome.json, robot.xml, trajectory.npz) with replay.json, its replay in the
                 C engine (`pinojax.problems.coevolution.show.replay_report`)

The cells are written into RUN/map/ first (the C-engine replay reads a run folder), then
copied to OUT. --no-replay skips the C engine.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from pinojax import problems, runner
from pinojax.io.checkpoint import Checkpointer, CheckpointError
from pinojax.problems.coevolution import PAPER_BODY_M, show
from pinojax.problems.coevolution.body_map import body_descriptors


def repertoire(run_dir: Path, seed_index: int = 0):
    """(config, problem, the archive of seed `seed_index` as NumPy arrays) of a map run's last
    checkpoint."""
    config = problems.load_config(run_dir)
    if config.ga.algorithm != "map_elites":
        raise CheckpointError(f"{run_dir} is a run of --algorithm {config.ga.algorithm}, not "
                              "map_elites")
    if not 0 <= seed_index < config.seeds:
        raise CheckpointError(f"--seed-index {seed_index}: the run has {config.seeds} seed(s)")
    problem = problems.make(config)
    template = runner.initial_state(config, problem)
    metadata = config.fingerprint(problem.fingerprint())
    _, state = Checkpointer(run_dir, metadata).restore(template)
    archive = jax.tree_util.tree_map(lambda x: np.asarray(x)[seed_index], state.archive)
    return config, problem, archive


def cell_of(point, config, problem) -> int:
    """The cell of one descriptor pair (2,)."""
    from pinojax.ga import map_elites

    return int(map_elites.cells(jnp.asarray([point], jnp.float32), problem.descriptor_bounds,
                                config.ga.map_shape)[0])


def map_rows(config, problem, archive) -> list[dict]:
    """map.csv's rows (see the module's docstring), cells in index order."""
    filled = np.flatnonzero(archive["filled"])
    columns = problem.describe(archive["genomes"][filled]) if len(filled) else {}
    paper = body_descriptors(np.asarray(PAPER_BODY_M))
    paper_cell = cell_of(paper, config, problem)
    names = problem.descriptor_names
    rows = []
    for i, c in enumerate(filled):
        row = {"cell": int(c), "row": int(c // config.ga.map_shape[1]),
               "column": int(c % config.ga.map_shape[1])}
        row.update({n: float(archive["descriptors"][c, k]) for k, n in enumerate(names)})
        row.update({n: float(archive["fitness"][c, k]) for k, n in enumerate(problem.objectives)})
        row["solved_in_evolution"] = bool(archive["solved"][c])
        row.update({n: np.asarray(v)[i].item() for n, v in columns.items()})
        row["paper"] = bool(c == paper_cell)
        rows.append(row)
    if paper_cell not in set(filled.tolist()):
        rows.append({"cell": paper_cell, "row": paper_cell // config.ga.map_shape[1],
                     "column": paper_cell % config.ga.map_shape[1],
                     **{n: float(paper[k]) for k, n in enumerate(names)}, "paper": True})
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    names = list(dict.fromkeys(k for row in rows for k in row))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=names)
        writer.writeheader()
        writer.writerows(rows)


def plot_map(path: Path, config, problem, archive, rows, marks: dict) -> None:
    """The heatmap: fitness by cell (empty cells blank), walkers ringed, the paper's body a
    star, each of `marks` {label: descriptors (2,)} a labelled cross."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    shape = config.ga.map_shape
    grid = np.where(archive["filled"], archive["fitness"][:, 0], np.nan).reshape(shape)
    (y0, y1), (x0, x1) = problem.descriptor_bounds
    figure = Figure(figsize=(7.0, 5.5))
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    image = axes.imshow(grid, origin="lower", extent=(x0, x1, y0, y1), aspect="auto",
                        cmap="viridis", interpolation="nearest")
    figure.colorbar(image, ax=axes, label=f"fitness ({problem.objectives[0]})")
    walkers = [r for r in rows if r.get("walks") is True or r.get("walks") == "True"]
    dy, dx = (y1 - y0) / shape[0], (x1 - x0) / shape[1]
    axes.scatter([x0 + (r["column"] + 0.5) * dx for r in walkers],
                 [y0 + (r["row"] + 0.5) * dy for r in walkers], s=90, facecolors="none",
                 edgecolors="white", linewidths=1.5, label=f"walks ({len(walkers)} cells)")
    paper = body_descriptors(np.asarray(PAPER_BODY_M))
    axes.scatter([paper[1]], [paper[0]], marker="*", s=220, color="red", edgecolors="black",
                 label="the paper's body")
    for label, point in marks.items():
        axes.scatter([point[1]], [point[0]], marker="x", s=70, color="orange")
        axes.annotate(label, (point[1], point[0]), textcoords="offset points", xytext=(5, 4),
                      fontsize=8, color="orange")
    axes.set_xlabel(f"{problem.descriptor_names[1]} (thigh / leg)")
    axes.set_ylabel(f"{problem.descriptor_names[0]} [m] (thigh + shank)")
    filled = int(archive["filled"].sum())
    axes.set_title(f"MAP-Elites: {filled} of {grid.size} cells filled, {len(walkers)} walk")
    axes.legend(loc="upper right", fontsize=8)
    figure.savefig(path, dpi=120)


def export_cells(run_dir: Path, out: Path, config, problem, archive, rows, replay: bool):
    """cell-<c>/ of every walking row (see the module's docstring); sets `native_walks`."""
    for row in rows:
        if row.get("walks") is not True:
            continue
        c, name = row["cell"], f"map/cell-{row['cell']}"
        problem.write_solution(run_dir / name, archive["genomes"][c], archive["fitness"][c],
                               seed=config.seed)
        if replay:
            row["native_walks"] = bool(show.replay_report(run_dir, best_dir=name)["native"]
                                       ["walks"])
        shutil.rmtree(out / f"cell-{c}", ignore_errors=True)
        shutil.copytree(run_dir / name, out / f"cell-{c}")
        print(f"cell {c}: walks in MJX, C engine {row.get('native_walks', '-')}", flush=True)


def best_descriptors(problem, folder: Path) -> np.ndarray:
    """The descriptors (2,) of the genome in `folder`/genome.json (a run's best/ or seeds/)."""
    import json

    path = folder / "genome.json" if (folder / "genome.json").is_file() else folder / "best" / \
        "genome.json"
    genes = json.loads(path.read_text())["genes"]
    return np.asarray(problem.descriptors(jnp.asarray([genes], jnp.float32))[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seed-index", type=int, default=0)
    parser.add_argument("--mark", action="append", default=[], metavar="LABEL=FOLDER",
                        help="mark the best genome of another run (FOLDER/best/genome.json or "
                             "FOLDER/genome.json) on the heatmap")
    parser.add_argument("--no-replay", action="store_true", help="skip the C-engine replays")
    args = parser.parse_args(argv)
    if any("=" not in m for m in args.mark):
        parser.error("--mark takes LABEL=FOLDER")
    try:
        config, problem, archive = repertoire(args.run_dir, args.seed_index)
        marks = {label: best_descriptors(problem, Path(folder))
                 for label, folder in (m.split("=", 1) for m in args.mark)}
        rows = map_rows(config, problem, archive)
        args.out.mkdir(parents=True, exist_ok=True)
        export_cells(args.run_dir, args.out, config, problem, archive, rows,
                     not args.no_replay)
    except (CheckpointError, OSError, KeyError) as error:
        print(f"body_map: error: {error}", file=sys.stderr)
        return 2
    write_csv(args.out / "map.csv", rows)
    plot_map(args.out / "map.png", config, problem, archive, rows, marks)
    walking = sum(r.get("walks") is True for r in rows)
    print(f"{int(archive['filled'].sum())} cells filled, {walking} walk unpushed in MJX; "
          f"wrote {args.out / 'map.csv'} and {args.out / 'map.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
