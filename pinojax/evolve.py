"""The evolution loop: one jitted generation step, scanned chunks, and multi-seed vmaps.

    state_g --evaluate population_g--> fitness_g --select, cross, mutate--> population_{g+1}

`generation_step` is a pure function of (state, ga_params); everything random in generation g
comes from `fold_in(state.key, g)`, so a run resumed from a checkpoint of its state continues
exactly as the uninterrupted run would have. The GA (`pinojax.ga`) never sees MuJoCo: the step
gets fitness from `problem.evaluate`.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from pinojax import gait, objectives
from pinojax.ga import GAParams, next_generation, sanitize_fitness


#: fold_in stream of the first population; generation g uses stream g (never this large).
_INIT_STREAM = 2**32 - 1
#: fold_in stream of the evaluation (pushes); generation g folds g into it.
_EVALUATE_STREAM = 2**32 - 2


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EvolutionState:
    """Everything a run carries from one generation to the next."""

    population: jax.Array     # (P, G) genes in [0, 1], to be evaluated this generation
    best_genome: jax.Array    # (G,) best genome evaluated so far
    best_fitness: jax.Array   # () its fitness
    generation: jax.Array     # () int32, index of `population`
    key: jax.Array            # run key (typed); generation g uses fold_in(key, g)


def init_state(key: jax.Array, population_size: int, genome_size: int) -> EvolutionState:
    """A uniformly random first population, drawn from the run key."""
    population = jax.random.uniform(jax.random.fold_in(key, _INIT_STREAM),
                                    (population_size, genome_size))
    return EvolutionState(population=population, best_genome=population[0],
                          best_fitness=jnp.array(-jnp.inf, population.dtype),
                          generation=jnp.array(0, jnp.int32), key=key)


def generation_metrics(fitness: jax.Array, metrics, population: jax.Array, problem) -> dict:
    """Flat dict of namespaced scalars that summarise one evaluated generation."""
    finite = jnp.isfinite(fitness)
    safe = jnp.where(finite, fitness, jnp.nan)
    best = jnp.argmax(sanitize_fitness(fitness))
    lengths = jax.vmap(problem.lengths)(population)
    walking = gait.walks(metrics, problem.sim)
    out = {
        "fitness/best": fitness[best],
        "fitness/mean": jnp.nanmean(safe),
        "fitness/std": jnp.nanstd(safe),
        "episode/distance_best_m": metrics.distance_m[best],
        "episode/time_alive_best_s": metrics.time_alive_s[best],
        "episode/time_alive_mean_s": jnp.mean(metrics.time_alive_s),
        "episode/fell": jnp.sum(metrics.fell),
        "episode/stalled": jnp.sum(metrics.stalled),
        "episode/diverged": jnp.sum(metrics.diverged),
        "episode/steps_best": metrics.steps[best],
        "gait/walkers": jnp.sum(walking),
        "gait/best_walks": walking[best],
        "gait/walker_distance_best_m": jnp.max(jnp.where(walking, metrics.distance_m, 0.0)),
        "diversity/gene_std": jnp.mean(jnp.std(population, axis=0)),
    }
    for k, name in enumerate(problem.robot.length_names):
        out[f"morphology/{name}_best_m"] = lengths[best, k]
        out[f"morphology/{name}_mean_m"] = jnp.mean(lengths[:, k])
    return out


def evaluation_key(state: EvolutionState) -> jax.Array:
    """The key of generation `state.generation`'s evaluation (independent of its breeding)."""
    return jax.random.fold_in(jax.random.fold_in(state.key, _EVALUATE_STREAM), state.generation)


def _pushes(problem, key: jax.Array, count: int):
    """The problem's random pushes for one evaluation, or None if it has none or they are off."""
    if not hasattr(problem, "random_pushes") or not problem.sim.push_max_m_s > 0:
        return None
    return problem.random_pushes(key, count)


def generation_step(state: EvolutionState, ga_params: GAParams, *, problem,
                    objective: str, num_elites: int):
    """Evaluate `state.population`, then breed the next one. Returns (state, metrics dict)."""
    pushes = _pushes(problem, evaluation_key(state), state.population.shape[0])
    with jax.named_scope("evaluate"):
        metrics = problem.evaluate(state.population, pushes)
    return next_state(state, metrics, ga_params, problem=problem, objective=objective,
                      num_elites=num_elites)


def seeds_generation_step(states: EvolutionState, ga_params: GAParams, *, problem,
                          objective: str, num_elites: int):
    """`generation_step` of S independent runs, batched (S, ...): one rollout of all S x P robots.

    The same as `jax.vmap(generation_step)`, but the population of every seed goes through one
    `problem.evaluate`, so the rollout is batched (and traced) once rather than twice.
    """
    seeds, size, genes = states.population.shape
    # Robot-major order (P, S): a sharding of the population axis stays one block per device.
    robots = jnp.swapaxes(states.population, 0, 1).reshape(size * seeds, genes)
    pushes = jax.vmap(lambda s: _pushes(problem, evaluation_key(s), size))(states)
    if pushes is not None:  # (S, P, ...) -> robot order (P x S, ...)
        pushes = jax.tree_util.tree_map(
            lambda x: jnp.swapaxes(x, 0, 1).reshape(size * seeds, *x.shape[2:]), pushes)
    with jax.named_scope("evaluate"):
        metrics = problem.evaluate(robots, pushes)
    metrics = jax.tree_util.tree_map(
        lambda x: jnp.swapaxes(x.reshape(size, seeds, *x.shape[1:]), 0, 1), metrics)
    advance = functools.partial(next_state, problem=problem, objective=objective,
                                num_elites=num_elites)
    return jax.vmap(advance, in_axes=(0, 0, None))(states, metrics, ga_params)


def next_state(state: EvolutionState, metrics, ga_params: GAParams, *, problem,
               objective: str, num_elites: int):
    """Score the evaluated `state.population` (its episode `metrics`), keep the best, breed the
    next population. Returns (state, metrics dict)."""
    fitness = objectives.evaluate(objective, metrics, problem.sim)[:, 0]
    log = generation_metrics(fitness, metrics, state.population, problem)

    ranked = sanitize_fitness(fitness)
    best = jnp.argmax(ranked)
    # Ties go to the newer genome: under a capped objective such as `walk` many genomes reach
    # the cap, and the one that reached it again in the latest generation (an elite that kept
    # its score when re-simulated among other robots) is the sturdier record.
    improved = ranked[best] >= state.best_fitness
    best_genome = jnp.where(improved, state.population[best], state.best_genome)
    best_fitness = jnp.where(improved, fitness[best], state.best_fitness)

    with jax.named_scope("breed"):
        key = jax.random.fold_in(state.key, state.generation)
        population = next_generation(key, state.population, fitness, ga_params, num_elites)
    state = EvolutionState(population=population, best_genome=best_genome,
                           best_fitness=best_fitness, generation=state.generation + 1,
                           key=state.key)
    return state, log


def make_step(problem, objective: str, num_elites: int):
    """The jitted `step(state, ga_params) -> (state, metrics)`; vmap-able over seeds."""
    step = functools.partial(generation_step, problem=problem, objective=objective,
                             num_elites=num_elites)
    return jax.jit(step)


def make_evolve(problem, objective: str, population_size: int, generations: int,
                num_elites: int = 2):
    """A pure `evolve(key, ga_params) -> (final state, per-generation metrics)` for notebooks.

    One `lax.scan` over all generations, so it vmaps over keys (independent seeds) and over
    GA parameters (sweeps). It returns to Python only at the end: for long runs with progress,
    checkpoints and resume, use `pinojax.run`.
    """
    step = functools.partial(generation_step, problem=problem, objective=objective,
                             num_elites=num_elites)

    def evolve(key, ga_params):
        state = init_state(key, population_size, problem.genome.size)
        return jax.lax.scan(lambda s, _: step(s, ga_params), state, None, length=generations)

    return evolve
