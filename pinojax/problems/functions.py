"""Sphere and Rastrigin as pinojax problems: single-objective test functions of the genes.

Benchmark functions, not robots, for the optimizers (the GA and the evolution strategies of
`pinojax.ga.strategies`): they import no MuJoCo, so a generation step compiles in about a
second. Each of the G genes in
[0, 1] maps to x in [-5.12, 5.12]; the optimum sits off the centre of the box, at x = 1 (gene
0.5977), so that a search that only shrinks towards the centre does not find it.

    sphere(x)    = sum_i (x_i - 1)^2
    rastrigin(x) = 10 G + sum_i ((x_i - 1)^2 - 10 cos(2 pi (x_i - 1)))

Both are minimized, with minimum 0; the fitness is -f, the one objective `f`. Run them as
`--problem sphere` or `--problem rastrigin` (their presets: population 32, 100 generations).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from pinojax.genome import GenomeLayout, Segment
from pinojax.problems.base import Problem

GENES = 10
LOW, HIGH, OPTIMUM = -5.12, 5.12, 1.0


def sphere_value(x):
    return jnp.sum((x - OPTIMUM) ** 2, axis=-1)


def rastrigin_value(x):
    z = x - OPTIMUM
    return 10.0 * z.shape[-1] + jnp.sum(z ** 2 - 10.0 * jnp.cos(2 * jnp.pi * z), axis=-1)


class TestFunction(Problem):
    """A function f(x) of the decoded genes, as a one-objective problem (fitness -f)."""

    def __init__(self, name: str, function, genes: int = GENES):
        self.name, self.function = name, function
        self.genome = GenomeLayout((Segment("x", genes, LOW, HIGH, "-", "decision variables"),))
        self.objectives = ("f",)
        self.hypervolume_reference = (-1.0,)

    #: `--algorithm map_elites` maps the genomes by their first two genes.
    descriptor_names = ("gene_0", "gene_1")
    descriptor_bounds = ((0.0, 1.0), (0.0, 1.0))

    def descriptors(self, population):
        """(P, 2) the first two genes of a population (P, G)."""
        return population[:, :2]

    def value(self, genes):
        """f of genes (..., G) in [0, 1]."""
        return self.function(LOW + (HIGH - LOW) * jnp.asarray(genes))

    def evaluate(self, population, conditions=None):
        return {"f": self.value(population)}

    def fitness(self, metrics):
        return -metrics["f"][:, None]

    def summary(self, fitness, metrics, population):
        return {"f/min": jnp.min(metrics["f"])}

    def fingerprint(self):
        return {"function": self.name, "genome": self.genome.fingerprint()}

    def describe(self, genes):
        return {"f": np.asarray(self.value(genes))}

    def write_solution(self, folder: Path, genes, fitness, *, seed):
        folder.mkdir(parents=True, exist_ok=True)
        best = {"fitness": float(np.asarray(fitness)[0]), "objective": "f",
                "objectives": {"f": float(np.asarray(fitness)[0])},
                "f": float(self.value(genes)), "seed": seed, "genes": np.asarray(genes).tolist()}
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        return best

    def show(self, run_dir, *, video=True, log=print):
        best = json.loads((Path(run_dir) / "best" / "genome.json").read_text())
        log(f"best f = {best['f']}")
        return best


def presets(problem: str) -> dict:
    """The run configs of a test function (`--preset`): one objective f, tournament selection,
    population 32 for 100 generations (quick: 20), and no simulation settings."""
    from pinojax.config import GAConfig, RunConfig

    base = RunConfig(problem=problem, objectives=("f",), generations=100,
                     ga=GAConfig(population_size=32, selection="tournament"), sim=None,
                     preset="default")
    return {"default": base, "paper": dataclasses.replace(base, preset="paper"),
            "quick": dataclasses.replace(base, generations=20, preset="quick")}


def _checked(config, name, function):
    if tuple(config.objectives) != ("f",):
        raise ValueError(f"{name} has one objective, f (--objectives f)")
    return TestFunction(name, function)


def sphere(config) -> TestFunction:
    return _checked(config, "sphere", sphere_value)


def rastrigin(config) -> TestFunction:
    return _checked(config, "rastrigin", rastrigin_value)
