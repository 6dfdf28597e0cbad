"""How far a genome's fitness moves with the batch it is simulated in.

MJX simulates a population as one batched program; XLA compiles a different program for each
batch size (other fusions, other vector widths, other orders of the sums), so in float32 the
same robot can end its episode differently in a batch of 8 than alone. This script takes
evolved genomes (the committed walkers of experiments/results/B-walking/walkers by default) and scores
each one, unpushed, with the default objective:

    alone            a batch of 1
    batch B          row 0 of a batch of B, the other rows other walkers and random genomes
    recorded         `trajectory`, the single-robot episode recorded for best/trajectory.npz

and prints, per genome, the fitness of each and the spread (largest minus smallest); with
--x64 the same in float64, where all of them should agree. Results go to --json.

    python experiments/perf/batch_sensitivity.py --json batch.json            # float32
    python experiments/perf/batch_sensitivity.py --x64 --json batch64.json   # float64
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import tyro

WALKERS = Path(__file__).resolve().parents[1] / "results" / "B-walking" / "walkers"


@dataclasses.dataclass
class BatchSensitivity:
    """Score the same genomes alone, in batches of several sizes and as recorded."""

    genomes: tuple[Path, ...] = tuple(sorted(WALKERS.glob("seed-*/genome.json")))
    """genome.json files of the genomes to score (of the default biped problem)."""
    batch_sizes: tuple[int, ...] = (1, 8, 100)
    """Batch sizes; each genome is row 0 of every batch."""
    x64: bool = False
    """Simulate in float64 instead of float32."""
    objectives: tuple[str, ...] = ("walk", "distance")
    """Objectives to report (`pinojax.problems.objectives`): the default, capped at a walking pace,
    and eq. 10's distance, which is not capped and shows every move."""
    seed: int = 0
    """Seed of the random genomes that fill the batches."""
    json: Path | None = None
    """Write the results here."""


def main(argv=None) -> int:
    args = tyro.cli(BatchSensitivity, args=argv)
    import jax

    jax.config.update("jax_enable_x64", args.x64)
    import jax.numpy as jnp

    from pinojax.config import RunConfig
    from pinojax.problems import coevolution

    problem = coevolution.make(RunConfig(problem="coevolution", objectives=args.objectives))
    genes = np.array([json.loads(Path(p).read_text())["genes"] for p in args.genomes])
    rng = np.random.default_rng(args.seed)
    filler = rng.uniform(size=(max(args.batch_sizes), genes.shape[1]))
    evaluate = jax.jit(problem.evaluate)
    dtype = jnp.float64 if args.x64 else jnp.float32

    def score(metrics):
        return np.asarray(problem.fitness(metrics))  # (P, K)

    table = {name: [] for name in [*(f"batch {b}" for b in args.batch_sizes), "recorded"]}
    seconds = {}
    for size in args.batch_sizes:
        t0 = time.perf_counter()
        for i in range(len(genes)):
            others = np.concatenate([np.delete(genes, i, axis=0), filler])[:size - 1]
            batch = jnp.asarray(np.concatenate([genes[i:i + 1], others]), dtype)
            table[f"batch {size}"].append(score(evaluate(batch))[0].tolist())
        seconds[f"batch {size}"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for i in range(len(genes)):
        _, metrics = problem.jit_trajectory(jnp.asarray(genes[i], dtype))
        table["recorded"].append(score(jax.tree_util.tree_map(lambda x: x[None],
                                                              metrics))[0].tolist())
    seconds["recorded"] = time.perf_counter() - t0

    values = np.array(list(table.values()))  # (columns, genomes, K)
    spread = values.max(axis=0) - values.min(axis=0)  # (genomes, K)
    device = jax.devices()[0]
    for k, objective in enumerate(problem.objectives):
        print(f"\n{objective} (unpushed) on {device.device_kind} ({device.platform}), "
              f"{'float64' if args.x64 else 'float32'}")
        print(" | ".join(f"{h:>10}" for h in ["genome", *table, "spread"]))
        for i, path in enumerate(args.genomes):
            cells = [Path(path).parent.name, *(f"{table[c][i][k]:.4f}" for c in table),
                     f"{spread[i, k]:.4f}"]
            print(" | ".join(f"{c:>10}" for c in cells))
        print(f"median spread {np.median(spread[:, k]):.4f}, largest {spread[:, k].max():.4f}; "
              f"{int(np.sum(spread[:, k] > 1e-3))} of {len(spread)} genomes move by more than "
              "0.001")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "device": device.device_kind, "platform": device.platform,
            "dtype": "float64" if args.x64 else "float32",
            "objectives": list(problem.objectives),
            "genomes": [Path(p).parent.name for p in args.genomes], "fitness": table,
            "spread": spread.tolist(), "seconds_with_compile": seconds}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
