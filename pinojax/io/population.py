"""population.json: genomes with the layout they belong to (what --initial-population reads)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

POPULATION = "population.json"


def write_population(path, genes, genome) -> None:
    """Save genomes (N, G) with the layout they belong to (`GenomeLayout`) as JSON."""
    Path(path).write_text(json.dumps({"genome": genome.fingerprint(),
                                      "genes": np.asarray(genes, np.float64).tolist()}))


def read_population(path, genome) -> np.ndarray:
    """Genomes (N, G) of a population.json written for `genome`, or (S, N, G): one population
    for each of S seeds; one-line ValueError if not."""
    path = Path(path)
    try:
        saved = json.loads(path.read_text())
        genes = np.asarray(saved["genes"], np.float64)
        fingerprint = saved["genome"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"cannot read the population {path}: {error}") from None
    if fingerprint != json.loads(json.dumps(genome.fingerprint())):
        raise ValueError(f"{path} holds genomes of another layout than this problem's")
    if genes.ndim not in (2, 3) or 0 in genes.shape or genes.shape[-1] != genome.size:
        raise ValueError(f"{path} holds genes of shape {genes.shape}, not (N, {genome.size}) "
                         f"or (seeds, N, {genome.size})")
    if not np.all(np.isfinite(genes)) or genes.min() < 0 or genes.max() > 1:
        raise ValueError(f"{path} holds genes outside [0, 1]")
    return genes
