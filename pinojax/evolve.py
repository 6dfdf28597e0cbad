"""The evolution loop: one jitted generation step, scanned chunks, and multi-seed vmaps.

    state_g --evaluate population_g--> fitness_g (P, K) --select, cross, mutate--> population_{g+1}

`generation_step` is a pure function of (state, GA config); everything random in generation g
comes from `fold_in(state.key, g)`, so a run resumed from a checkpoint of its state continues
exactly as the uninterrupted run would have. The loop knows no task: the problem
(`pinojax.problems.Problem`) evaluates a population, scores it with its K objectives and names
the history columns it adds; the algorithm (a `pinojax.ga.algorithms.Algorithm`: the paper's
GA, VEGA, NSGA-II, an evolution strategy or one of your own) turns a scored generation into
the next. Both are objects the step is given (the algorithm defaults to the one `ga.algorithm`
names); neither sees the other, and the algorithm never sees MuJoCo.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from pinojax.config import GAConfig
from pinojax.ga import algorithms, hypervolume_2d, primary, sanitize_fitness

#: fold_in stream of the first population; generation g uses stream g (never this large).
_INIT_STREAM = 2**32 - 1
#: fold_in stream of the evaluation conditions (the biped's pushes); generation g folds g in.
_EVALUATE_STREAM = 2**32 - 2


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EvolutionState:
    """Everything a run carries from one generation to the next (all of it checkpointed)."""

    population: jax.Array     # (P, G) genes in [0, 1], to be evaluated this generation
    fitness: jax.Array        # (P, K) fitness of the previous population (its parents), as
                              # recorded (elites keep theirs); -inf before the first evaluation
    best_genome: jax.Array    # (G,) best genome evaluated so far (by the first objective)
    best_fitness: jax.Array   # (K,) its fitness
    generation: jax.Array     # () int32, index of `population`
    key: jax.Array            # run key (typed); generation g uses fold_in(key, g)
    archive: dict = dataclasses.field(default_factory=dict)
    """What a multi-objective scheme carries between generations (e.g. a Pareto archive of
    genomes and their fitness); empty for the single-objective GA."""


def init_state(key: jax.Array, population_size: int, genome_size: int,
               num_objectives: int = 1, ga: GAConfig | None = None,
               algorithm: algorithms.Algorithm | None = None) -> EvolutionState:
    """A uniformly random first population, drawn from the run key, and the empty archive of
    the algorithm (`algorithm`, else the one `ga.algorithm` names; none without `ga`)."""
    population = jax.random.uniform(jax.random.fold_in(key, _INIT_STREAM),
                                    (population_size, genome_size))
    archive = {} if ga is None else algorithms.get(ga.algorithm, algorithm).init(
        population_size, genome_size, num_objectives, population.dtype, ga)
    return EvolutionState(population=population, archive=archive,
                          fitness=jnp.full((population_size, num_objectives), -jnp.inf,
                                           population.dtype),
                          best_genome=population[0],
                          best_fitness=jnp.full((num_objectives,), -jnp.inf, population.dtype),
                          generation=jnp.array(0, jnp.int32), key=key)


def fitness_summary(fitness: jax.Array, objectives: tuple[str, ...]) -> dict:
    """History columns of a generation's fitness (P, K): best, mean and std of the first
    objective (non-finite values left out of mean and std), and of every objective when K > 1."""
    def columns(values, prefix):
        safe = jnp.where(jnp.isfinite(values), values, jnp.nan)
        return {f"{prefix}best": values[jnp.argmax(sanitize_fitness(values))],
                f"{prefix}mean": jnp.nanmean(safe), f"{prefix}std": jnp.nanstd(safe)}

    out = columns(fitness[:, 0], "fitness/")
    if len(objectives) > 1:
        for k, name in enumerate(objectives):
            out.update(columns(fitness[:, k], f"fitness/{name}_"))
    return out


def evaluation_key(state: EvolutionState) -> jax.Array:
    """The key of generation `state.generation`'s evaluation (independent of its breeding)."""
    return jax.random.fold_in(jax.random.fold_in(state.key, _EVALUATE_STREAM), state.generation)


def generation_step(state: EvolutionState, ga: GAConfig, *, problem, algorithm=None):
    """Evaluate `state.population` (the `problem`), then breed the next one (the `algorithm`,
    default: the one `ga.algorithm` names). Returns (state, metrics dict)."""
    conditions = problem.sample_conditions(evaluation_key(state), state.population.shape[0])
    with jax.named_scope("evaluate"):
        metrics = problem.evaluate(state.population, conditions)
    return next_state(state, metrics, ga, problem=problem, algorithm=algorithm)


def seeds_generation_step(states: EvolutionState, ga: GAConfig, *, problem, algorithm=None):
    """`generation_step` of S independent runs, batched (S, ...): one evaluation of all S x P.

    The same as `jax.vmap(generation_step)`, but the population of every seed goes through one
    `problem.evaluate`, so a rollout is batched (and traced) once rather than twice.
    """
    seeds, size, genes = states.population.shape
    # Genome-major order (P, S): a sharding of the population axis stays one block per device.
    robots = jnp.swapaxes(states.population, 0, 1).reshape(size * seeds, genes)
    conditions = jax.vmap(lambda s: problem.sample_conditions(evaluation_key(s), size))(states)
    if conditions is not None:  # (S, P, ...) -> genome order (P x S, ...)
        conditions = jax.tree_util.tree_map(
            lambda x: jnp.swapaxes(x, 0, 1).reshape(size * seeds, *x.shape[2:]), conditions)
    with jax.named_scope("evaluate"):
        metrics = problem.evaluate(robots, conditions)
    metrics = jax.tree_util.tree_map(
        lambda x: jnp.swapaxes(x.reshape(size, seeds, *x.shape[1:]), 0, 1), metrics)
    evaluated = jax.vmap(problem.fitness)(metrics)  # (S, P, K)
    if ga.migrate_every:
        states, evaluated, metrics = migrate(states, evaluated, metrics, ga)
    advance = functools.partial(next_state, problem=problem, algorithm=algorithm)
    return jax.vmap(advance, in_axes=(0, 0, None, 0))(states, metrics, ga, evaluated)


def migrate(states: EvolutionState, evaluated: jax.Array, metrics, ga: GAConfig):
    """The island model's migration, on S evaluated populations (S, P, ...) before breeding.

    When `ga.migrate_every` generations have been evaluated (generation g with
    (g + 1) % migrate_every == 0), the best genome of island i - 1 (by the first objective,
    with the fitness the GA keeps for it: `algorithms.ga_kept_fitness`) replaces the worst
    newborn of island i (the worst row past its E elites, so no elite is lost), together with
    its fitness and episode metrics; island 0 receives from island S - 1. Otherwise the
    populations pass unchanged. Returns (states, evaluated, metrics), migrated.
    """
    seeds, size = evaluated.shape[:2]
    kept = jax.vmap(lambda s, f: algorithms.ga_kept_fitness(s, f, ga))(states, evaluated)
    score = sanitize_fitness(kept[..., 0])                               # (S, P)
    best = jnp.argmax(score, axis=1)                                     # (S,)
    newborn = jnp.arange(size) >= ga.num_elites
    worst = jnp.argmin(jnp.where(newborn, score, jnp.inf), axis=1)       # (S,)
    islands = jnp.arange(seeds)
    source = (islands - 1) % seeds
    due = (states.generation[0] + 1) % ga.migrate_every == 0

    def move(x, kept_rows=None):
        rows = (x if kept_rows is None else kept_rows)[source, best[source]]
        return jnp.where(due, x.at[islands, worst].set(rows), x)

    states = dataclasses.replace(states, population=move(states.population))
    return (states, move(evaluated, kept), jax.tree_util.tree_map(move, metrics))


def front_summary(front: jax.Array, reference) -> dict:
    """History columns of a non-dominated set (N, K) (rows of -inf are empty): its size, and
    for two objectives its hypervolume above `reference` (K,)."""
    out = {"pareto/front_size": jnp.sum(jnp.all(jnp.isfinite(front), axis=1))}
    if front.shape[1] == 2:
        out["pareto/hypervolume"] = hypervolume_2d(front, jnp.asarray(reference, front.dtype))
    return out


def next_state(state: EvolutionState, metrics, ga: GAConfig, evaluated=None, *, problem,
               algorithm=None):
    """Score the evaluated `state.population` (its `metrics`; or take its fitness (P, K)
    `evaluated`), keep the best, breed the next population by `algorithm` (default: the one
    `ga.algorithm` names). Returns (state, history columns)."""
    if evaluated is None:
        evaluated = problem.fitness(metrics)  # (P, K)
    algorithm = algorithms.bound(algorithms.get(ga.algorithm, algorithm), problem, metrics)
    with jax.named_scope("breed"):
        key = jax.random.fold_in(state.key, state.generation)
        bred = algorithm.step(key, state, evaluated, ga)
    fitness = bred.fitness  # (P, K), elites' as kept
    log = fitness_summary(fitness, problem.objectives)
    if len(problem.objectives) > 1:
        log.update(front_summary(bred.front, problem.hypervolume_reference))
    log.update(problem.summary(fitness, metrics, state.population))
    log.update(algorithm.summary(bred.archive))
    log["diversity/gene_std"] = jnp.mean(jnp.std(state.population, axis=0))

    ranked = sanitize_fitness(primary(fitness))
    best = jnp.argmax(ranked)
    # Ties go to the newer genome: under a capped objective such as `walk` many genomes reach
    # the cap, and the one that reached it again in the latest generation (an elite that kept
    # its score when re-simulated among other robots) is the sturdier record.
    improved = ranked[best] >= state.best_fitness[0]
    best_genome = jnp.where(improved, state.population[best], state.best_genome)
    best_fitness = jnp.where(improved, fitness[best], state.best_fitness)
    state = EvolutionState(population=bred.population, fitness=fitness, best_genome=best_genome,
                           best_fitness=best_fitness, generation=state.generation + 1,
                           key=state.key, archive=bred.archive)
    return state, log


def make_evolve(problem, generations: int, algorithm=None):
    """A pure `evolve(key, ga) -> (final state, per-generation metrics)` for notebooks, of
    `problem` bred by `algorithm` (default: the one `ga.algorithm` names).

    One `lax.scan` over all generations, so it vmaps over keys (independent seeds) and over
    GA configs (sweeps of the rates). It returns to Python only at the end: for long runs with
    progress, checkpoints and resume, use `pinojax.runner.run`.
    """
    step = functools.partial(generation_step, problem=problem, algorithm=algorithm)

    def evolve(key, ga):
        state = init_state(key, ga.population_size, problem.genome.size,
                           len(problem.objectives), ga, algorithm)
        return jax.lax.scan(lambda s, _: step(s, ga), state, None, length=generations)

    return evolve
