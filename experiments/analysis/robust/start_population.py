"""The first generation of the robust run: seed k starts from copies of the committed walker
of seed k (experiments/results/B-walking/walkers/seed-k), written as a population.json of genes
(8, 1, G), which `--initial-population` repeats to the population size within each seed."""
import json
from pathlib import Path

import numpy as np

from pinojax.io import results
from pinojax.problems import coevolution

walkers = Path("experiments/results/B-walking/walkers")
genes = np.stack([[json.loads((walkers / f"seed-{k}" / "genome.json").read_text())["genes"]]
                  for k in range(8)])
results.write_population(Path("experiments/results/robust/lineages/start_population.json"), genes,
                         coevolution.LAYOUT)
print(f"start_population.json: genes {genes.shape}")
