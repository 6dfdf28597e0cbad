"""The genomes a run replayed to choose best/ (best/selection.csv: its final population's
leading rows and the evolution's best), each written as seed-<k>/ (genome.json, robot.xml,
trajectory.npz) so that experiments/analysis/robustness.py replays them on the held-out set.

    python export_candidates.py RUN OUT
"""
import csv
import json
import sys
from pathlib import Path

import numpy as np

from pinojax import problems
from pinojax.config import RunConfig

run, out = Path(sys.argv[1]), Path(sys.argv[2])
config = problems.load_config(run)
problem = problems.make(config)
population = np.asarray(json.loads((run / "population.json").read_text())["genes"])
best = json.loads((run / "best" / "genome.json").read_text())
with open(run / "best" / "selection.csv", newline="") as f:
    rows = list(csv.DictReader(f))
genomes = []
for row in rows:
    genes = (np.asarray(best["genes"]) if row["source"] == "best" and row["chosen"] == "1"
             else population[int(row["row"])] if row["source"] == "final" else None)
    if genes is not None and not any(np.array_equal(genes, g) for g, _ in genomes):
        genomes.append((genes, float(row["batch_walk"])))
for k, (genes, fitness) in enumerate(genomes):
    problem.write_solution(out / f"seed-{k}", genes, np.array([fitness]), seed=k)
    print(f"seed-{k}: batch fitness {fitness:.4f}")
