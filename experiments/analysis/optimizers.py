"""The paper's GA against evolution strategies on the co-evolution problem, at one budget.

    python experiments/analysis/optimizers.py --pop 32 --seeds 2 --generations 100 --out runs/optimizers
    python experiments/analysis/optimizers.py --report runs/optimizers --out experiments/results/optimizers/compare

    python experiments/analysis/optimizers.py --functions --out experiments/results/optimizers/compare

The first command runs (or resumes) one `coevolve` run per algorithm (`--algorithms`, default
ga, es, pgpe, snes, cma_es): the same population, seeds, generations, problem and default
simulation, so every algorithm gets the same number of robot-episodes; the robot-steps
actually simulated (a robot stops when it falls or stalls) are counted from each generation's
mean time alive. The second reads their history.csv and writes table.json, table.md and
optimizers.png (best fitness and walkers against robot-steps and wall time): per algorithm and
seed, when the first walker appeared (generation, robot-steps, seconds) and the farthest
walker found. The third runs every algorithm on the 10-D sphere and Rastrigin functions
(`pinojax.problems.functions`; 4 seeds, population 32, 100 generations, in seconds) into
functions.json and functions.md: the best f of each seed, and random search's best at the
same number of evaluations.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from pinojax import problems

ALGORITHMS = ("ga", "es", "pgpe", "snes", "cma_es")


def run_all(out: Path, algorithms, pop: int, seeds: int, generations: int,
            extra: list[str]) -> None:
    from pinojax import cli

    for name in algorithms:
        folder = out / name
        if (folder / "config.json").is_file():
            argv = ["--resume", str(folder), "--generations", str(generations)]
        else:
            argv = ["--algorithm", name, "--pop", str(pop), "--seeds", str(seeds),
                    "--generations", str(generations), "--out", str(folder), *extra]
        print(f"== {name}: coevolve {' '.join(argv)}", flush=True)
        status = cli.coevolve_main([*argv, "--no-render", "--no-progress"])
        if status != 0:
            raise SystemExit(status)


def _history(folder: Path) -> list[dict]:
    with (folder / "history.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def summarize(folder: Path) -> list[dict]:
    """Per seed of one run: the first walker and the farthest walker, against the budget."""
    from pinojax.config import RunConfig

    config = problems.load_config(folder)
    rows = _history(folder)
    out = []
    for seed in sorted({int(r.get("seed", 0) or 0) for r in rows}):
        mine = [r for r in rows if int(r.get("seed", 0) or 0) == seed]
        steps = np.cumsum([float(r["episode/time_alive_mean_s"]) * config.ga.population_size
                           / config.sim.timestep_s for r in mine])
        wall = np.cumsum([float(r["wall_s"]) for r in mine])
        walkers = np.array([int(float(r["gait/walkers"])) for r in mine])
        farthest = np.array([float(r["gait/walker_distance_best_m"]) for r in mine])
        best = np.array([float(r["fitness/best"]) for r in mine])
        first = int(np.argmax(walkers > 0)) if np.any(walkers > 0) else None
        out.append({
            "algorithm": config.ga.algorithm, "seed": config.seed + seed,
            "generations": len(mine), "robot_steps": float(steps[-1]),
            "wall_s": float(wall[-1]),
            "first_walker_generation": first,
            "first_walker_robot_steps": None if first is None else float(steps[first]),
            "first_walker_wall_s": None if first is None else float(wall[first]),
            "farthest_walker_m": float(farthest.max()),
            "best_fitness": float(np.max(best)),
            "walkers_last": int(walkers[-1]),
            "curve": {"robot_steps": steps.tolist(), "wall_s": wall.tolist(),
                      "best_fitness": np.maximum.accumulate(best).tolist(),
                      "walkers": walkers.tolist()},
        })
    return out


def report(runs: Path, out: Path) -> list[dict]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = []
    for folder in sorted(p for p in runs.iterdir() if (p / "history.csv").is_file()):
        table += summarize(folder)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.json").write_text(json.dumps(table, indent=1))
    lines = ["| algorithm | seed | generations | robot-steps (M) | wall (s) | first walker: "
             "generation, M robot-steps, s | farthest walker (m) | best fitness | walkers in "
             "the last generation |", "|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        first = ("none" if r["first_walker_generation"] is None else
                 f"{r['first_walker_generation']}, {r['first_walker_robot_steps'] / 1e6:.2f}, "
                 f"{r['first_walker_wall_s']:.0f}")
        lines.append(f"| {r['algorithm']} | {r['seed']} | {r['generations']} | "
                     f"{r['robot_steps'] / 1e6:.2f} | {r['wall_s']:.0f} | {first} | "
                     f"{r['farthest_walker_m']:.3f} | {r['best_fitness']:.4f} | "
                     f"{r['walkers_last']} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    colors = {}
    for r in table:
        color = colors.setdefault(r["algorithm"], f"C{len(colors)}")
        label = r["algorithm"] if r["seed"] == min(
            t["seed"] for t in table if t["algorithm"] == r["algorithm"]) else None
        c = r["curve"]
        steps = np.asarray(c["robot_steps"]) / 1e6
        axes[0].plot(steps, c["best_fitness"], color=color, label=label)
        axes[1].plot(c["wall_s"], c["best_fitness"], color=color, label=label)
        axes[2].plot(steps, c["walkers"], color=color, label=label)
    axes[0].set(xlabel="robot-steps simulated (millions)", ylabel="best fitness so far",
                title="best fitness against robot-steps")
    axes[1].set(xlabel="wall time (s)", ylabel="best fitness so far",
                title="best fitness against wall time")
    axes[2].set(xlabel="robot-steps simulated (millions)", ylabel="walkers in the generation",
                title="walkers per generation")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend()
    figure.tight_layout()
    figure.savefig(out / "optimizers.png", dpi=110)
    print("\n".join(lines))
    return table


def functions(out: Path, algorithms, pop: int = 32, generations: int = 100,
              seeds: int = 4) -> dict:
    import jax

    from pinojax.config import GAConfig, RunConfig
    from pinojax.evolve import make_evolve
    from pinojax.problems import functions as f

    table = {}
    for make in (f.sphere, f.rastrigin):
        problem = make(RunConfig(problem="sphere", objectives=("f",)))
        genes = jax.random.uniform(jax.random.key(0), (pop * generations, problem.genome.size))
        row = {"random_search": float(np.min(np.asarray(problem.value(genes))))}
        for name in algorithms:
            ga = GAConfig(population_size=pop, algorithm=name, selection="tournament")
            evolve = jax.jit(jax.vmap(make_evolve(problem, generations), in_axes=(0, None)))
            states, _ = evolve(jax.random.split(jax.random.key(0), seeds), ga)
            row[name] = (-np.asarray(states.best_fitness[:, 0])).tolist()
        table[problem.name] = row
    out.mkdir(parents=True, exist_ok=True)
    (out / "functions.json").write_text(json.dumps(
        {"population": pop, "generations": generations, "seeds": seeds, "genes": f.GENES,
         "best_f": table}, indent=1))
    lines = ["| function | random search | " + " | ".join(algorithms) + " |",
             "|---|---|" + "---|" * len(algorithms)]
    for name, row in table.items():
        cells = [f"{np.median(row[a]):.3g} ({np.min(row[a]):.3g}-{np.max(row[a]):.3g})"
                 for a in algorithms]
        lines.append(f"| {name} | {row['random_search']:.3g} | " + " | ".join(cells) + " |")
    (out / "functions.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, help="summarize the runs in this folder")
    parser.add_argument("--functions", action="store_true",
                        help="the algorithms on the sphere and Rastrigin functions")
    parser.add_argument("--algorithms", default=",".join(ALGORITHMS))
    parser.add_argument("--pop", type=int, default=32)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--out", type=Path, required=True)
    args, extra = parser.parse_known_args(argv)
    if args.report:
        report(args.report, args.out)
        return 0
    if args.functions:
        functions(args.out, args.algorithms.split(","))
        return 0
    run_all(args.out, args.algorithms.split(","), args.pop, args.seeds, args.generations, extra)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
