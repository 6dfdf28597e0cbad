"""The first N genomes of a population.json (as runs write it), each written as seed-<k>/
under a run's problem and settings, for experiments/analysis/robustness.py: the control, the pool a
run started from.

    python export_rows.py POPULATION_JSON RUN OUT N
"""
import json
import sys
from pathlib import Path

import numpy as np

from pinojax import problems
from pinojax.config import RunConfig

population, run, out, count = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4])
problem = problems.make(problems.load_config(run))
genes = np.asarray(json.loads(population.read_text())["genes"])[:count]
for k, row in enumerate(genes):
    best = problem.write_solution(out / f"seed-{k}", row, np.array([np.nan]), seed=k)
    print(f"seed-{k}: unpushed {best['episode']['distance_m']:.3f} m, walks {best['episode']['walks']}")
