"""ZDT1 (Zitzler, Deb and Thiele, 2000) as a pinojax problem: two objectives of the GA's genes.

A benchmark function, not a robot: it shows that the evolution loop, the runner, checkpoints,
resume and the command line work for any `pinojax.problems.Problem`, and it imports no MuJoCo.

    f1(x) = x_1,   g(x) = 1 + 9 / (n - 1) * sum_{i >= 2} x_i,   f2(x) = g (1 - sqrt(f1 / g))

Both are minimized; the fitness is (-f1, -f2), or -f1 alone for `--objectives f1` (a
single-objective problem of no cost). The Pareto front is f2 = 1 - sqrt(f1), at g = 1.
Use it as `--problem zdt_problem:make` with this folder on the Python path.
"""

from __future__ import annotations

import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from pinojax.ga import non_dominated_mask
from pinojax.genome import GenomeLayout, Segment
from pinojax.problems import Problem

GENES = 8


class ZDT1(Problem):
    name = "zdt1"
    objectives = ("f1", "f2")
    hypervolume_reference = (-1.0, -1.0)  # the optimal front's hypervolume is 2/3
    #: What a `show` of this problem would draw of best/ (the results phase removes it)
    shown = ("best/replay.json", "figures/filmstrip.png", "videos/best.mp4")

    def __init__(self, genes: int = GENES, objectives: tuple[str, ...] = ("f1", "f2")):
        self.genome = GenomeLayout((Segment("x", genes, 0.0, 1.0, "-", "decision variables"),))
        self.objectives = tuple(objectives)
        self.hypervolume_reference = (-1.0,) * len(self.objectives)
        self._columns = [ZDT1.objectives.index(name) for name in self.objectives]

    def evaluate(self, population, conditions=None):
        f1 = population[:, 0]
        g = 1.0 + 9.0 * jnp.mean(population[:, 1:], axis=1)
        return {"f": jnp.stack([f1, g * (1.0 - jnp.sqrt(f1 / g))], axis=1)}

    def fitness(self, metrics):
        return -metrics["f"][:, self._columns]

    def summary(self, fitness, metrics, population):
        return {"zdt/f1_min": jnp.min(metrics["f"][:, 0]), "zdt/f2_min": jnp.min(metrics["f"][:, 1]),
                "zdt/non_dominated": jnp.sum(non_dominated_mask(fitness))}

    def memory_bytes(self, count):
        return 16 * count * self.genome.size

    def fingerprint(self):
        return {"genome": self.genome.fingerprint()}

    def describe(self, genes):
        genes = np.asarray(genes)
        return {"x1": genes[:, 0], "g": 1.0 + 9.0 * genes[:, 1:].mean(axis=1)}

    def write_solution(self, folder: Path, genes, fitness, *, seed):
        folder.mkdir(parents=True, exist_ok=True)
        f = np.asarray(self.evaluate(jnp.asarray(genes)[None])["f"][0], dtype=float)
        best = {"fitness": float(np.asarray(fitness)[0]), "objective": self.objectives[0],
                "objectives": dict(zip(self.objectives, np.asarray(fitness, float).tolist())),
                "f": f.tolist(), "seed": seed, "genes": np.asarray(genes).tolist()}
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        return best

    def show(self, run_dir, *, video=True, log=print):
        best = json.loads((Path(run_dir) / "best" / "genome.json").read_text())
        log(f"best f = {best['f']}")
        return best


def make(config) -> ZDT1:
    unknown = set(config.objectives) - set(ZDT1.objectives)
    if unknown:
        raise ValueError(f"unknown objective {', '.join(sorted(unknown))}; ZDT1 has f1, f2")
    return ZDT1(objectives=config.objectives)
