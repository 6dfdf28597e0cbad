"""Fidelity of fast simulation settings: distances of evolved robots against a converged reference.

A fast setting (fewer solver iterations, a longer timestep) is only worth its speed if the
robots it evolves walk as far in a converged simulation. This script takes a run folder, the
population of its latest checkpoint (the evolved children, elites included; a run's results
without checkpoints, as committed, give their population.json), and keeps the
`--top` robots that walk farthest under the run's own setting. It then simulates those robots

- in MJX (float32, as runs use it) under every candidate setting of `--candidates` (the whole
  population is simulated, in the batch it was ranked in, and the top robots' results kept),
  and
- in native MuJoCo (float64) under the reference: the paper's RK4 at 0.2 ms with the
  controller at 1 ms, and a converged solver (`--ref-iterations` Newton iterations,
  `--ref-ls-iterations` line-search iterations, tolerance `--ref-tolerance`),

and reports, per candidate, the relative error of the distance walked (eq. 10) against the
reference, robot by robot: the median, the 90th percentile, the largest, the error of the
robot that walks farthest under the candidate, and the share of robots within 5%.

    python experiments/analysis/fidelity.py runs/paper --top 32 --json fidelity.json \
        --candidates solver_iterations=4,line_search_iterations=8 timestep_s=0.002

A candidate is a comma-separated list of `field=value` of `pinojax.engine.sim_config.SimConfig` (any
field); the rest of the simulation setting (episode length, fall and stall rules) is the
run's own, with the controller at every physics step.
"""

import dataclasses
import functools
import json
import sys
import time
import typing
from pathlib import Path
from typing import Optional

import jax
import jax.numpy as jnp
import numpy as np
import tyro

from pinojax import cli, runner
from pinojax.engine import replay
from pinojax.problems.coevolution import replay_genome
from pinojax.config import RunConfig
from pinojax.engine.sim_config import SimConfig
from pinojax.io import results
from pinojax.io.checkpoint import CHECKPOINTS_FOLDER, Checkpointer
from pinojax.problems import coevolution
from pinojax import problems

TOLERANCE = 0.05  # relative distance error a fast setting may make
DEFAULT_CANDIDATES = ("integrator=euler,timestep_s=0.001,solver_iterations=1,"
                      "line_search_iterations=4",
                      "integrator=euler,timestep_s=0.001,solver_iterations=4,"
                      "line_search_iterations=8",
                      "integrator=euler,timestep_s=0.002,solver_iterations=1,"
                      "line_search_iterations=4")


def parse_candidate(text: str, base: SimConfig) -> SimConfig:
    """`field=value,...` (fields of SimConfig) on top of `base`, the controller at every
    physics step unless `control_every` is given; a one-line ValueError if bad."""
    types = typing.get_type_hints(SimConfig)
    changes = {"control_every": 1}
    for part in filter(None, text.split(",")):
        name, _, value = part.partition("=")
        if name not in types or not value:
            raise ValueError(f"candidate {text!r}: {part!r} is not field=value of a simulation "
                             f"setting ({', '.join(types)})")
        kind = types[name]
        try:
            changes[name] = kind(value)
        except ValueError:
            raise ValueError(f"candidate {text!r}: {name} must be a {kind.__name__}") from None
    try:
        return dataclasses.replace(base, **changes)
    except ValueError as error:
        raise ValueError(f"candidate {text!r}: {error}") from None


def reference_setting(base: SimConfig, iterations: int = 100,
                      ls_iterations: int = 50) -> SimConfig:
    """The reference on top of `base`: RK4 at 0.2 ms, the controller at 1 ms, and
    `iterations` Newton / `ls_iterations` line-search iterations."""
    return dataclasses.replace(base, integrator="rk4", timestep_s=0.0002, control_every=5,
                               solver_iterations=iterations, line_search_iterations=ls_iterations)


def label(sim: SimConfig) -> str:
    return (f"{sim.integrator} {sim.timestep_s * 1e3:g} ms, {sim.solver_iterations}/"
            f"{sim.line_search_iterations} it")


def latest_population(run_dir: Path, config: RunConfig) -> tuple[int | None, np.ndarray]:
    """(generation, genes (P, G)) of the first seed's population in the run's latest good
    checkpoint; in a folder without checkpoints (a run's results as committed), its
    population.json (the last population of the best seed; generation None)."""
    problem = coevolution.make(config)
    if not (run_dir / CHECKPOINTS_FOLDER).is_dir() and (run_dir / results.POPULATION).is_file():
        genes = results.read_population(run_dir / results.POPULATION, problem.genome)
        return None, genes.reshape(-1, genes.shape[-1])
    metadata = config.fingerprint(problem.fingerprint())
    template = runner.initial_state(config, problem)
    with Checkpointer(run_dir, metadata) as checkpointer:
        generation, state = checkpointer.restore(template)
    return generation, np.asarray(state.population[0])


@functools.cache
def _evaluate(sim: SimConfig):
    return jax.jit(coevolution.problem_for(sim).evaluate)


def mjx_distances(genes: np.ndarray, sim: SimConfig) -> dict:
    """Distance, time alive and fall flag of each genome in MJX under `sim` (float32), unpushed."""
    t0 = time.perf_counter()
    metrics = jax.device_get(_evaluate(sim)(jnp.asarray(genes, jnp.float32)))
    return {"distance_m": np.asarray(metrics.distance_m, np.float64),
            "time_alive_s": np.asarray(metrics.time_alive_s, np.float64),
            "fell": np.asarray(metrics.fell), "diverged": np.asarray(metrics.diverged),
            "wall_s": time.perf_counter() - t0}


def native_distances(genes: np.ndarray, sim: SimConfig, tolerance: float) -> dict:
    """The same numbers from the C engine (float64) under `sim`, solver tolerance `tolerance`."""
    out = {"distance_m": [], "time_alive_s": [], "fell": [], "diverged": []}
    t0 = time.perf_counter()
    for g in genes:
        _, metrics = replay_genome(g, sim, until_stopped=True, tolerance=tolerance)
        summary = replay.native_summary(metrics, sim)
        for key, values in out.items():
            values.append(summary[key])
    return {**{k: np.asarray(v) for k, v in out.items()}, "wall_s": time.perf_counter() - t0}


def compare(candidate: dict, reference: dict) -> dict:
    """Relative distance errors of a candidate against the reference, robot by robot."""
    ref = reference["distance_m"]
    error = np.abs(candidate["distance_m"] - ref) / np.maximum(ref, 1e-3)
    best = int(np.argmax(candidate["distance_m"]))
    return {"median": float(np.median(error)), "p90": float(np.percentile(error, 90)),
            "max": float(error.max()), "best_robot": float(error[best]),
            "best_robot_distance_m": float(candidate["distance_m"][best]),
            "best_robot_reference_m": float(ref[best]),
            "within": float(np.mean(error <= TOLERANCE)),
            "same_ending": float(np.mean(candidate["fell"] == reference["fell"])),
            "per_robot": error.tolist()}


@dataclasses.dataclass(frozen=True)
class Fidelity:
    """Distances of a run's evolved robots under fast simulation settings against a converged
    native reference."""

    run: tyro.conf.Positional[Path]
    """A run folder with checkpoints, or a run's results without them (its population.json)."""
    top: int = 32
    """Robots compared: those that walk farthest under the run's setting."""
    candidates: tuple[str, ...] = DEFAULT_CANDIDATES
    """Settings to compare, each `field=value,...` of the simulation settings (see --help of
    coevolve for the fields), on top of the run's."""
    episode_s: Optional[float] = None
    """Episode length [s] (default: the run's)."""
    ref_iterations: int = 100
    """Newton iterations of the reference."""
    ref_ls_iterations: int = 50
    """Line-search iterations of the reference."""
    ref_tolerance: float = 1e-10
    """Solver tolerance of the reference."""
    json: Optional[Path] = None
    """Write every number here."""

    def __post_init__(self):
        for name in ("top", "ref_iterations", "ref_ls_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be at least 1, got "
                                 f"{getattr(self, name)}")
        if not self.ref_tolerance > 0:
            raise ValueError(f"--ref-tolerance must be positive, got {self.ref_tolerance}")


def main(argv=None) -> dict:
    args = cli.parse_or_exit(Fidelity, argv, prog="fidelity.py")
    run_dir = Path(args.run)
    try:
        config = problems.load_config(run_dir)
        base = config.sim if args.episode_s is None else dataclasses.replace(
            config.sim, episode_s=args.episode_s)
        candidates = [parse_candidate(c, base) for c in args.candidates]
        generation, population = latest_population(run_dir, config)
    except ValueError as error:
        cli.fail("fidelity.py", str(error))

    own = mjx_distances(population, base)
    order = np.argsort(-own["distance_m"])[:args.top]
    genes = population[order]
    reference_sim = reference_setting(base, args.ref_iterations, args.ref_ls_iterations)
    when = f"generation {generation}" if generation is not None else "population.json"
    print(f"{run_dir}: {when}, top {len(genes)} of {len(population)} robots "
          f"by distance under {label(base)} (best {own['distance_m'][order[0]]:.3f} m)")
    reference = native_distances(genes, reference_sim, args.ref_tolerance)
    print(f"reference: native rk4 0.2 ms, control 1 ms, {args.ref_iterations}/"
          f"{args.ref_ls_iterations} it, tolerance {args.ref_tolerance:g}, float64 "
          f"({reference['wall_s']:.0f} s); distances {np.min(reference['distance_m']):.3f}.."
          f"{np.max(reference['distance_m']):.3f} m")
    # Is the reference converged? The same at half its timestep (control still at 1 ms).
    finer_sim = dataclasses.replace(reference_sim, timestep_s=reference_sim.timestep_s / 2,
                                    control_every=2 * reference_sim.control_every)
    finer = native_distances(genes, finer_sim, args.ref_tolerance)
    self_check = compare(finer, reference)
    print(f"reference at 0.1 ms against 0.2 ms: median {self_check['median']:.2%}, max "
          f"{self_check['max']:.2%}")

    header = (f"{'candidate (MJX float32)':28s} {'median':>7s} {'p90':>7s} {'max':>7s} "
              f"{'best robot':>18s} {'within 5%':>9s} {'same end':>8s}")
    print(header)
    rows = []
    for sim in candidates:
        # The whole population, as it was ranked: one program per setting (the run's own one
        # is not compiled twice), and every robot simulated in the batch it was ranked in.
        result = mjx_distances(population, sim)
        result = {k: (v[order] if isinstance(v, np.ndarray) else v) for k, v in result.items()}
        stats = compare(result, reference)
        rows.append({"sim": dataclasses.asdict(sim), "label": label(sim), **stats,
                     "distance_m": result["distance_m"].tolist()})
        best = (f"{stats['best_robot']:6.1%} ({stats['best_robot_distance_m']:.2f}/"
                f"{stats['best_robot_reference_m']:.2f})")
        print(f"{label(sim):28s} {stats['median']:7.1%} {stats['p90']:7.1%} "
              f"{stats['max']:7.1%} {best:>18s} {stats['within']:9.0%} "
              f"{stats['same_ending']:8.0%}", flush=True)
    report = {"run": str(run_dir), "generation": generation, "top": len(genes),
              "reference": {"sim": dataclasses.asdict(reference_sim),
                            "tolerance": args.ref_tolerance,
                            "distance_m": reference["distance_m"].tolist(),
                            "time_alive_s": reference["time_alive_s"].tolist(),
                            "half_timestep": self_check},
              "candidates": rows}
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))
        print(f"wrote {args.json}")
    return report


if __name__ == "__main__":
    sys.exit(main() and 0)
