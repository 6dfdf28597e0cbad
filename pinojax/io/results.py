"""The run folder on disk: config.json, history.csv, best/ and figures/.

    runs/<name>/
      config.json          the RunConfig and the versions of pinojax, jax and mujoco
      history.csv          one row per generation and seed
      checkpoints/<gen>/   orbax checkpoints (pinojax.io.checkpoint)
      best/genome.json     genes, decoded physical values and episode metrics of the best robot
      best/robot.xml       MJCF of the best body, loads in plain MuJoCo
      best/trajectory.npz  its episode: time_s, qpos, joint_angles_rad, foot_force_per_weight
      figures/fitness.png  best and mean fitness per generation (fig. 7)
      figures/morphology.png
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from importlib import metadata as importlib_metadata
from pathlib import Path

import jax
import numpy as np

from pinojax import gait, objectives
from pinojax.config import MJCF_INTEGRATORS
from pinojax.io.checkpoint import CheckpointError

HISTORY = "history.csv"


def versions() -> dict:
    """Versions of the packages that decide a run's numbers (None where not installed)."""
    out = {}
    for package in ("pinojax", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy",
                    "orbax-checkpoint"):
        try:
            out[package] = importlib_metadata.version(package)
        except importlib_metadata.PackageNotFoundError:
            out[package] = None
    return out


def create_run_folder(out_dir, config: dict) -> Path:
    """Create a new run folder with its config.json; refuses to touch an existing run."""
    out_dir = Path(out_dir)
    if (out_dir / "config.json").exists():
        raise FileExistsError(f"{out_dir} already holds a run; resume it with --resume {out_dir} "
                              "or choose another --out")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if any(out_dir.iterdir()):
            raise FileExistsError(f"{out_dir} is not empty; choose another --out")
        (out_dir / "config.json").write_text(json.dumps(
            {"config": config, "versions": versions()}, indent=2))
    except PermissionError:
        raise PermissionError(f"cannot write to {out_dir}: permission denied") from None
    return out_dir


def history_rows(generation: int, metrics: dict, wall_s: float) -> list[dict]:
    """One history row per seed from the (seeds,)-batched metrics of one generation."""
    seeds = int(np.shape(next(iter(metrics.values())))[0])
    rows = []
    for k in range(seeds):
        row = {"generation": generation, "seed": k}
        row.update({name: float(np.asarray(v)[k]) for name, v in metrics.items()})
        row["wall_s"] = wall_s
        rows.append(row)
    return rows


def append_history(out_dir, rows: list[dict]) -> None:
    path = Path(out_dir) / HISTORY
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        if new:
            writer.writeheader()
        writer.writerows(rows)
        f.flush()
        os.fsync(f.fileno())


def read_history(out_dir, before_generation: int | None = None) -> list[dict]:
    """Rows of history.csv (as floats); with before_generation, later rows are dropped from
    the file too, so that a resumed run rewrites them exactly once."""
    path = Path(out_dir) / HISTORY
    if not path.exists():
        return []
    with path.open(newline="") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    if before_generation is not None:
        kept = [r for r in rows if r["generation"] < before_generation]
        if len(kept) != len(rows):
            path.unlink()
            if kept:
                append_history(out_dir, kept)
        rows = kept
    return rows


POPULATION = "population.json"


def write_population(path, genes, genome) -> None:
    """Save genomes (N, G) with the layout they belong to (`GenomeLayout`) as JSON."""
    Path(path).write_text(json.dumps({"genome": genome.fingerprint(),
                                      "genes": np.asarray(genes, np.float64).tolist()}))


def read_population(path, genome) -> np.ndarray:
    """Genomes (N, G) of a population.json written for `genome`; one-line ValueError if not."""
    path = Path(path)
    try:
        saved = json.loads(path.read_text())
        genes = np.asarray(saved["genes"], np.float64)
        fingerprint = saved["genome"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"cannot read the population {path}: {error}") from None
    if fingerprint != json.loads(json.dumps(genome.fingerprint())):
        raise ValueError(f"{path} holds genomes of another layout than this problem's")
    if genes.ndim != 2 or genes.shape[0] < 1 or genes.shape[1] != genome.size:
        raise ValueError(f"{path} holds genes of shape {genes.shape}, not (N, {genome.size})")
    if not np.all(np.isfinite(genes)) or genes.min() < 0 or genes.max() > 1:
        raise ValueError(f"{path} holds genes outside [0, 1]")
    return genes


def load_best(run_dir, best_dir: str = "best") -> dict:
    path = Path(run_dir) / best_dir / "genome.json"
    if not path.is_file():
        raise CheckpointError(f"{run_dir} has no {best_dir}/genome.json; has the run finished a "
                              "generation?")
    return json.loads(path.read_text())


def write_results(out_dir, problem, state, history: list[dict], config) -> dict:
    """best/ (genome.json, robot.xml, trajectory.npz) and figures/ of a run; returns the best.

    With several seeds, best/ holds the best of all seeds and seeds/seed-<k>/ the best of each
    seed k (the same three files). population.json holds the next generation of the best seed
    (what `--initial-population` starts from).
    """
    out_dir = Path(out_dir)
    best_fitness = np.asarray(state.best_fitness)
    ranked = np.where(np.isfinite(best_fitness), best_fitness, -np.inf)
    best_seed = int(np.argmax(ranked))
    best = write_best(out_dir / "best", problem, state, best_seed, config)
    write_population(out_dir / POPULATION, np.asarray(state.population[best_seed]),
                     problem.genome)
    if len(best_fitness) > 1:
        for seed in range(len(best_fitness)):
            write_best(out_dir / "seeds" / f"seed-{config.seed + seed}", problem, state, seed,
                       config)
    write_figures(out_dir, history, problem.robot.length_names)
    return best


def write_best(folder: Path, problem, state, seed: int, config) -> dict:
    """genome.json, robot.xml and trajectory.npz of the best genome of seed index `seed`.

    `fitness` is the genome's score in the evaluation that made it the best (under that
    generation's push, if pushes are on); `episode` is its recorded episode without a push,
    with `episode.fitness` that episode's score.
    """
    genes = np.asarray(state.best_genome[seed])

    # Re-simulate the best genome to record its episode.
    record, metrics = problem.jit_trajectory(jax.numpy.asarray(genes))
    record = {k: np.asarray(v) for k, v in record.items()}
    episode = {k: np.asarray(v).tolist() for k, v in dataclasses.asdict(metrics).items()}
    episode["distance_m"] = float(np.asarray(metrics.distance_m))
    episode["forward_m"] = float(np.asarray(metrics.forward_m))
    episode["speed_m_s"] = float(np.asarray(metrics.speed_m_s))
    episode["walks"] = bool(gait.walks(metrics, config.sim))
    episode["fitness"] = float(np.asarray(
        objectives.evaluate(config.objective, metrics, config.sim))[0])

    lengths = np.asarray(problem.lengths(jax.numpy.asarray(genes)), dtype=float)
    best = {
        "fitness": float(np.asarray(state.best_fitness)[seed]),
        "objective": config.objective,
        "seed": config.seed + seed,
        "genes": genes.tolist(),
        "decoded": problem.genome.to_dict(genes),
        "lengths_m": dict(zip(problem.robot.length_names, lengths.tolist())),
        "episode": episode,
    }
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "genome.json").write_text(json.dumps(best, indent=2))
    (folder / "robot.xml").write_text(problem.robot.mjcf(
        tuple(lengths), problem.robot.spec, timestep_s=config.sim.timestep_s,
        integrator=MJCF_INTEGRATORS[config.sim.integrator],
        name=f"{problem.robot.name}_evolved"))
    np.savez_compressed(folder / "trajectory.npz", **record)
    return best


def write_figures(out_dir, history: list[dict], length_names) -> None:
    from pinojax.viz import plots

    if not history:
        return
    figures = Path(out_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    seed0 = [r for r in history if r["seed"] == 0]
    generations = np.array([r["generation"] for r in seed0])
    plots.plot_fitness(generations, np.array([r["fitness/best"] for r in seed0]),
                       np.array([r["fitness/mean"] for r in seed0]), figures / "fitness.png",
                       std=np.array([r["fitness/std"] for r in seed0]))
    best_lengths = np.array([[r[f"morphology/{n}_best_m"] for n in length_names] for r in seed0])
    mean_lengths = np.array([[r[f"morphology/{n}_mean_m"] for n in length_names] for r in seed0])
    plots.plot_morphology(generations, best_lengths, length_names, figures / "morphology.png",
                          mean_lengths=mean_lengths)
