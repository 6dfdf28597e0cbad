"""How often random genomes survive, step and walk: the measure behind experiments/WALKING.md.

    python experiments/analysis/walking_survey.py --genomes 200
    python experiments/analysis/walking_survey.py --genomes 200 --set sway_drive=0 --set ramp_s=0

Draws `--genomes` uniformly random genomes of the co-evolution problem (seed `--seed`), sets the
segments named by `--set SEGMENT=GENE` (a gene value in [0, 1], for every gene of the segment),
simulates them in MJX under the default setting (float32, 5 s episodes) and prints the share
that survive the episode, fall and stall, the median time alive, the steps, the walkers
(`pinojax.engine.gait.walks`) and the median and best eq. 10 and walk fitness. `--json` saves them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.engine import gait
from pinojax.problems import objectives
from pinojax.problems.coevolution import LAYOUT, CoevolutionProblem
from pinojax.engine.sim_config import SimConfig


def survey(genomes: int, seed: int, settings: dict[str, float], sim: SimConfig) -> dict:
    """Survival statistics of random genomes with `settings` {segment: gene} applied."""
    problem = CoevolutionProblem(sim)
    population = np.array(jax.random.uniform(jax.random.key(seed), (genomes, LAYOUT.size)))
    slices = LAYOUT.slices()
    for name, gene in settings.items():
        population[:, slices[name]] = gene
    t0 = time.perf_counter()
    metrics = jax.jit(problem.evaluate)(jnp.asarray(population, jnp.float32))
    alive = np.asarray(metrics.time_alive_s)
    wall = time.perf_counter() - t0
    episode = sim.episode_length_s
    out = {
        "genomes": genomes, "seed": seed, "settings": settings, "wall_s": wall,
        "survive": float(np.mean(alive >= episode - 0.5 * sim.control_dt_s)),
        "survive_half": float(np.mean(alive >= episode / 2)),
        "fell": float(np.mean(metrics.fell)), "stalled": float(np.mean(metrics.stalled)),
        "diverged": float(np.mean(metrics.diverged)),
        "time_alive_median_s": float(np.median(alive)),
        "steps_median": float(np.median(metrics.steps)), "steps_max": int(np.max(metrics.steps)),
        "walkers": int(np.sum(gait.walks(metrics, sim))),
    }
    for name in ("distance", "walk"):
        fitness = np.asarray(objectives.evaluate(name, metrics, sim))[:, 0]
        out[f"{name}_median"] = float(np.median(fitness))
        out[f"{name}_max"] = float(np.max(fitness))
    return out


def parse_setting(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    if name not in LAYOUT.slices():
        raise ValueError(f"unknown segment {name!r}; see coevolve --describe-genome")
    gene = float(value)
    if not 0.0 <= gene <= 1.0:
        raise ValueError(f"--set {text}: a gene value must be in [0, 1]")
    return name, gene


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--genomes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="SEGMENT=GENE")
    parser.add_argument("--json", default=None, help="write the numbers to this file")
    args = parser.parse_args(argv)
    try:
        settings = dict(parse_setting(s) for s in args.set)
    except ValueError as error:
        parser.exit(2, f"walking_survey: error: {error}\n")
    result = survey(args.genomes, args.seed, settings, SimConfig())
    for key, value in result.items():
        print(f"{key:22} {value:.3f}" if isinstance(value, float) else f"{key:22} {value}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
