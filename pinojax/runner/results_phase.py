"""The end of a run: the final screening and what the results phase writes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
from jax.experimental import multihost_utils

from pinojax import _faults
from pinojax.config import RunConfig
from pinojax.io import results


def _results_phase(compiled, state, generation: int, config, problem, algorithm,
                   out_dir: Path, history, *, render: bool, primary: bool, log) -> None:
    """best/, population.json, figures (`results.write_results`) and, with `render`, what the
    problem shows (the biped's video); every process takes part in the final screening."""
    _faults.point("results:start")
    screen = final_screen(compiled, state, generation, config, problem)
    if jax.process_count() > 1:  # process 0 writes the results: every process sends its shards
        state = dataclasses.replace(
            state, population=multihost_utils.process_allgather(state.population, tiled=True))
        if screen is not None:
            screen = multihost_utils.process_allgather(screen, tiled=True)
    if primary:
        results.write_results(out_dir, problem, state, history, config, screen=screen,
                              generation=generation, algorithm=algorithm)
        _faults.point("results:written")
        if render:  # the biped skips its video where OpenGL is missing
            problem.show(out_dir, video=True, log=log)


def final_screen(compiled, state, generation: int, config: RunConfig, problem):
    """Fitness (S, P, K) of the final populations `state.population` (about to be generation
    `generation`), evaluated together as that generation would be: one more call of the
    compiled step, whose bred state is dropped. It ranks the candidates for best/
    (`results.best_candidates`). None when best/ is not chosen by replays, or when that
    generation would migrate (its fitness rows then belong partly to the migrants)."""
    if config.best_candidates < 2 or not problem.replays:
        return None
    migrate = config.ga.migrate_every
    if migrate and (generation + 1) % migrate == 0:
        return None
    screened, _ = compiled(state, config.ga)
    return screened.fitness

