"""The run folder on disk: config.json, history.csv, population.json, best/ and figures/.

    runs/<name>/
      config.json          the RunConfig and the versions of pinojax, jax and mujoco
      history.csv          one row per generation and seed
      checkpoints/<gen>/   orbax checkpoints (pinojax.io.checkpoint)
      population.json      the last population of best/'s seed
      pareto.csv           multi-objective runs (vega, nsga2): the final non-dominated set, one
                           row per genome (its objectives and the problem's `describe` columns)
      front/knee/          ... the front's knee point, written as best/ is
      best/                the best genome, as its problem writes it (`Problem.write_solution`;
                           for the biped: genome.json, robot.xml, trajectory.npz), and
                           selection.csv: the candidates replayed to choose it
      seeds/seed-<k>/      the same for each seed of a run of several
      figures/fitness.png  best and mean fitness per generation (fig. 7), and the problem's own
      videos/, best/replay.json, ...  what the problem's `show` draws of best/ (`Problem.shown`)
      results.json         written last by the results phase: the generation of the results
                           above and each file's SHA-256 (`check_results`)
      .lock                while a process writes the folder (`pinojax.io.lock`)

This module writes the results phase's files and gathers the run folder's names: the folder and
config.json (`run_folder`), history.csv (`history`), population.json (`population`), best/ and
the trajectories read back (`solution`), the choice of best/ (`candidates`), the front
(`front`), and putting the results in place with results.json (`publish`); every write stays
inside the folder (`inside`). It knows no problem: what best/ holds, which figures besides the
fitness plot are drawn and what `show` draws (`Problem.shown`) are the problem's business.
"""

from __future__ import annotations

from pathlib import Path

import jax
import numpy as np

from pinojax import _faults
from pinojax.ga import algorithms
from pinojax.io.candidates import (Candidate, best_candidates, replay_candidates,  # noqa: F401
                                   write_selection)
from pinojax.io.front import PARETO, knee_index, write_front  # noqa: F401
from pinojax.io.history import append_history, clear_history, history_rows  # noqa: F401
from pinojax.io.history import read_history  # noqa: F401
from pinojax.io.inside import remove_tree
from pinojax.io.population import POPULATION, read_population, write_population  # noqa: F401
from pinojax.io.publish import (RESULTS, _STAGING, ResultsIncomplete,  # noqa: F401
                                check_results, last_checkpoint, publish, results_generation,
                                results_whole)
from pinojax.io.run_folder import (HISTORY, create_run_folder, remove_new_run,  # noqa: F401
                                   versions, write_config)
from pinojax.io.solution import THIN, load_best, load_trajectory, thin_trajectory  # noqa: F401


def write_results(out_dir, problem, state, history: list[dict], config, screen=None, *,
                  generation: int | None = None, algorithm=None) -> dict:
    """best/, seeds/seed-<k>/ (several seeds only), population.json and figures/ of a run (and
    pareto.csv and front/ of a multi-objective one); returns what best/genome.json holds.

    They are written into a staging folder and moved into place together, then results.json
    (`RESULTS`) records the generation they come from and each file's size and SHA-256: a run
    killed while writing them leaves the previous results whole or a results.json that says
    they are not complete (`check_results`), never a new genome.json beside an old
    trajectory. `generation` is the generation of the state (the run's last checkpoint);
    `algorithm` the run's (default: the one `config.ga.algorithm` names), whose archive
    holds a multi-objective run's final front.

    best/ holds, of up to `config.best_candidates` genomes (`best_candidates`: the evolution's
    best, then the best scored of each seed's best and of the final populations, whose batched
    scores (S, P, K) are `screen`), the one whose replays (the problem's `replay_fitness` for
    each of its `replays`, e.g. alone in MJX and in the C engine) score best by the first
    objective in the worse of them (`replay_candidates`); best/selection.csv lists them. A
    problem without `replay_fitness` gets the evolution's best. population.json holds the next
    generation of best/'s seed (what `--initial-population` starts from); seeds/seed-<k>/ each
    seed's best of the evolution.
    """
    out_dir = Path(out_dir)
    staging = out_dir / _STAGING
    remove_tree(staging)
    try:
        best = _write_results_into(staging, problem, state, history, config, screen,
                                   algorithms.get(config.ga.algorithm, algorithm))
        _faults.point("results:staged")
        publish(out_dir, staging, generation, shown=problem.shown)
    except OSError as error:  # a full disk, say: the message names the folder and the way on
        where = f" ({error.filename})" if getattr(error, "filename", None) else ""
        raise OSError(f"cannot write the results in {out_dir}{where}: "
                      f"{error.strerror or error}; once that is fixed, finish them with "
                      f"--resume {out_dir}") from None
    finally:
        remove_tree(staging)
    return best


def _write_results_into(out_dir, problem, state, history, config, screen, algorithm) -> dict:
    best_fitness = np.asarray(state.best_fitness)  # (S, K)
    replays = tuple(problem.replays)
    replay = problem.replay_fitness if replays else None
    count = config.best_candidates if replay is not None else 1
    candidates = best_candidates(state, screen, count)
    scores, chosen = replay_candidates(candidates, replay, replays) if replay else ([], 0)
    pick = candidates[chosen]

    def write(folder, seed):
        return problem.write_solution(folder, np.asarray(state.best_genome[seed]),
                                      best_fitness[seed], seed=config.seed + seed)

    best = problem.write_solution(out_dir / "best", pick.genes, pick.fitness,
                                  seed=config.seed + pick.seed)
    if replay is not None:
        write_selection(out_dir / "best" / "selection.csv", candidates, scores, chosen,
                        problem.objectives, replays, first_seed=config.seed)
    write_population(out_dir / POPULATION, np.asarray(state.population[pick.seed]),
                     problem.genome)
    if len(best_fitness) > 1:
        for seed in range(len(best_fitness)):
            write(out_dir / "seeds" / f"seed-{config.seed + seed}", seed)
    front = algorithm.front
    if len(problem.objectives) > 1:
        for seed in range(len(best_fitness)):
            archive = jax.tree_util.tree_map(lambda x: np.asarray(x)[seed], state.archive)
            genomes_fitness = front(archive)
            if genomes_fitness is None:
                break
            folder = out_dir if seed == 0 else out_dir / "seeds" / f"seed-{config.seed + seed}"
            write_front(folder, problem, *genomes_fitness, seed=config.seed + seed)
    write_figures(out_dir, history, problem)
    return best


def write_figures(out_dir, history: list[dict], problem) -> None:
    """figures/fitness.png (seed 0's best and mean of the first objective per generation) and
    the problem's own figures."""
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
    problem.figures(out_dir, history)
