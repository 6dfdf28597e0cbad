"""A multi-objective run's final front: pareto.csv, front/ and figures/pareto.png."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np

PARETO = "pareto.csv"


def knee_index(fitness: np.ndarray) -> int:
    """The front's knee point (F, K): the most balanced row, whose worst objective is best
    when every objective is scaled to [0, 1] over the front (a flat one counts as 1). Unlike
    the row nearest the ideal point, this never picks an extreme of an L-shaped front."""
    low, high = fitness.min(axis=0), fitness.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    scaled = np.where(high > low, (fitness - low) / span, 1.0)
    return int(np.argmax(scaled.min(axis=1)))


def write_front(folder, problem, genomes: np.ndarray, fitness: np.ndarray, *, seed: int) -> None:
    """pareto.csv (the front's distinct designs sorted by the first objective: their fitness
    in evolution under each objective's name, then the problem's `describe` columns),
    figures/pareto.png, and in front/ the members written as
    `Problem.write_solution` writes a genome: knee/ (the knee point), trivial_end/, the first
    member kept (front/<the problem's `front_kept_end`, else first_kept>/) and member-<i>/ for
    every member kept: whose `describe` column named by the problem's `front_kept` is true (i: its
    row in pareto.csv), of one seed's final non-dominated set (F, G), (F, K). The problem's
    `front_label` column, if any, labels the points of figures/pareto.png."""
    from pinojax.viz import plots

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(folder / "front", ignore_errors=True)  # members of a former front
    _, distinct = np.unique(np.asarray(genomes), axis=0, return_index=True)
    genomes, fitness = genomes[np.sort(distinct)], fitness[np.sort(distinct)]
    order = np.argsort(-fitness[:, 0], kind="stable")
    genomes, fitness = genomes[order], fitness[order]
    columns = problem.describe(genomes) if len(genomes) else {}
    rows = []
    for i in range(len(genomes)):
        row = {"rank_in_front": i}
        row.update({name: float(fitness[i, k]) for k, name in enumerate(problem.objectives)})
        row.update({name: np.asarray(values)[i].item() for name, values in columns.items()})
        rows.append(row)
    with (folder / PARETO).open("w", newline="") as f:
        names = list(rows[0]) if rows else ["rank_in_front", *problem.objectives]
        writer = csv.DictWriter(f, fieldnames=names)
        writer.writeheader()
        writer.writerows(rows)
    if not rows:
        return
    knee = knee_index(fitness)
    kept_column = problem.front_kept
    kept = np.asarray(columns.get(kept_column, np.zeros(len(rows), bool)), bool)
    members = {"front/knee": knee, "front/trivial_end": len(rows) - 1}
    if kept.any():  # rows run from high to low
        members[f"front/{problem.front_kept_end}"] = int(np.argmax(kept))
    members.update({f"front/member-{i}": i for i in np.flatnonzero(kept)})
    for name, i in members.items():
        problem.write_solution(folder / name, genomes[i], fitness[i], seed=seed)
    if fitness.shape[1] == 2:
        labels = np.asarray(columns.get(problem.front_label, [""] * len(rows)))
        marks = {str(label): labels == label for label in dict.fromkeys(labels.tolist()) if label}
        plots.plot_pareto(fitness, np.ones(len(fitness), bool), problem.objectives,
                          folder / "figures" / "pareto.png", marks=marks, knee=knee,
                          title=f"final front: {len(fitness)} distinct non-dominated designs"
                                f"{problem.front_summary(rows)}")
