"""Evolution algorithms: how a scored generation becomes the next one.

    ga     the paper's GA (section 4.2): elitism on the first objective, parents drawn by the
           selection scheme (`GAConfig.selection`), BLX-alpha crossover, Gaussian mutation.
    vega   the paper's multi-objective method (section 6): VEGA selection (the mating pool split
           into one share per objective, each drawn by roulette on its own objective, the
           shares shuffled together before pairing unless `GAConfig.vega_mating` is blocks)
           with Pareto preservation: an archive of the non-dominated genomes found so far, at
           most `GAConfig.archive_size`, copied into every next population (its first rows).
    nsga2  NSGA-II (Deb et al. 2002) on the same genome and operators: of the parents and their
           children the best P by non-dominated rank, then crowding distance, survive as the
           next parents; each child's parents win a binary tournament on (rank, crowding).
    es, openai_es, pgpe, snes, cma_es
           evolution strategies on the first objective (`pinojax.ga.strategies`, evosax's
           methods): a search distribution around a mean, moved by the ranked fitness of
           its samples; no elites, no crossover.
    map_elites MAP-Elites (`pinojax.ga.map_elites`): a grid over two descriptors that the
           problem gives of each genome, each cell keeping its best genome by the first
           objective; the next population bred from the occupied cells by the GA's crossover
           and mutation.

An algorithm is an object (`Algorithm`) of pure functions of fixed shapes, its state explicit
as in evosax's init/ask/tell, so that a generation stays one compiled step:
`init(P, G, K, dtype, ga) -> archive` (a dict of arrays carried in the EvolutionState) and
`step(key, state, fitness, ga) -> Bred` (the fitness kept, the next population, the archive).
An algorithm that places genomes by what the problem says of them (MAP-Elites) also has
`bind(problem, metrics) -> Algorithm`, called in the traced step to give the algorithm of that
problem and evaluated generation.
The loop takes the object (`pinojax.evolve`, `pinojax.runner.run(..., algorithm=)`); a run's
config.json records its name, and `register` makes a new one known to the command line and to
resume.

A genome is scored once, when it is evaluated after its birth: elites and archive members
copied into the next population are evaluated again with it (the shapes are fixed), but keep
the fitness they were chosen with unless `GAConfig.reevaluate_elites` is set. In float32 a
robot's fitness moves with the batch it is simulated in, and with the random pushes of each
generation; keeping it makes the best fitness of a run never decrease.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.config import ALGORITHMS, GAConfig
from pinojax.ga import map_elites, selection, strategies
from pinojax.ga.bred import Bred
from pinojax.ga.operators import elite_indices, next_generation, offspring, primary
from pinojax.ga.pareto import (crowding_distance, first_occurrences, non_dominated_mask,
                               non_dominated_rank, vega_select)


def _no_front(archive):
    return None


def _no_summary(archive):
    return {}


class Algorithm(NamedTuple):
    """How a scored generation becomes the next one (see the module's docstring)."""

    name: str
    """What config.json's `ga.algorithm` says of a run that uses it."""
    init: Callable
    """`init(P, G, K, dtype, ga) -> archive`: the state the algorithm carries (a dict)."""
    step: Callable
    """`step(key, state, fitness (P, K), ga) -> Bred`."""
    front: Callable = _no_front
    """`front(archive) -> (genomes (F, G), fitness (F, K))` as NumPy arrays, the final Pareto
    set of a run (host side), or None when the algorithm keeps none."""
    summary: Callable = _no_summary
    """`summary(archive) -> {name: scalar}`: history columns of the archive after a step."""
    bind: Callable | None = None
    """`bind(problem, metrics) -> Algorithm`, for an algorithm that needs more of an evaluated
    generation than its fitness (MAP-Elites: the problem's descriptors of each genome): the
    algorithm of this problem and these metrics, called inside the traced step. None: the
    fitness is all the algorithm sees."""


def _kept(fitness, evaluated, carried):
    """Fitness of rows `carried` (P,) replaced by `evaluated` ones' stored values."""
    return jnp.where(carried[:, None], evaluated, fitness)


# -- ga ------------------------------------------------------------------------------------------

def _ga_init(population_size, genome_size, num_objectives, dtype, ga):
    return {}


def ga_kept_fitness(state, fitness, ga: GAConfig):
    """The GA's fitness (P, K) of the evaluated `state.population`: as `fitness` says, except
    that the elites copied into rows [:E] keep the fitness they were chosen with (unless
    `ga.reevaluate_elites`)."""
    size = fitness.shape[0]
    if ga.reevaluate_elites or not ga.num_elites:
        return fitness
    # Rows [:E] are the elites of the parents' fitness, best first (`next_generation`).
    parents = state.fitness
    stored = parents[elite_indices(primary(parents), ga.num_elites)]
    stored = jnp.concatenate([stored, fitness[ga.num_elites:]])
    carried = (jnp.arange(size) < ga.num_elites) & (state.generation > 0)
    return _kept(fitness, stored, carried)


def _ga_step(key, state, fitness, ga: GAConfig) -> Bred:
    fitness = ga_kept_fitness(state, fitness, ga)
    population = next_generation(key, state.population, fitness, ga, selection.get(ga.selection))
    front = fitness
    if fitness.shape[1] > 1:  # each distinct design of the front once
        on_front = non_dominated_mask(fitness) & first_occurrences(state.population)
        front = jnp.where(on_front[:, None], fitness, -jnp.inf)
    return Bred(fitness, population, {}, front)


# -- vega ----------------------------------------------------------------------------------------

def archive_size(ga: GAConfig) -> int:
    """VEGA's archive limit: `ga.archive_size`, or three quarters of the population if 0."""
    return ga.archive_size or (3 * ga.population_size) // 4


def pareto_archive(genomes: jax.Array, fitness: jax.Array, size: int):
    """The non-dominated rows of candidates (N, G), (N, K), at most `size` of them.

    Rows with a non-finite objective, and repeats of an earlier row's genome, are left out.
    When more than `size` rows are non-dominated, those of the largest crowding distance
    (computed once, over the whole front; the extremes of each objective first) are kept.
    Returns (genomes (size, G), fitness (size, K)): the kept rows first, the empty slots after
    them with fitness -inf.
    """
    count = genomes.shape[0]
    valid = jnp.all(jnp.isfinite(fitness), axis=1)
    # Repeats: rows whose genome an earlier valid row has (invalid rows first, so that a
    # scored copy of a genome is not dropped for an unscored one before it)
    order = jnp.argsort(~valid, stable=True)
    first = jnp.zeros(count, bool).at[order].set(first_occurrences(genomes[order]))
    valid = valid & first
    fitness = jnp.where(valid[:, None], fitness, -jnp.inf)
    front = non_dominated_mask(fitness)
    on_front = jnp.where(front[:, None], fitness, -jnp.inf)
    crowding = crowding_distance(on_front, jnp.zeros(count, jnp.int32))
    order = jnp.lexsort((-crowding, ~front))[:size]
    kept = front[order]
    return genomes[order], jnp.where(kept[:, None], fitness[order], -jnp.inf)


def vega_parents(key: jax.Array, fitness: jax.Array, num_pairs: int, mating: str) -> jax.Array:
    """VEGA's parent pairs (num_pairs, 2), rows into `fitness` (P, K).

    The mating pool of 2 * num_pairs draws is one share per objective, in order, each drawn by
    roulette on its own objective (`vega_select`). `mating` "shuffled" shuffles the shares
    together before they are paired (Schaffer 1985), so any pair may join two shares; "blocks"
    pairs the pool in order, so the first pairs come from the first objective's share and the
    last from the last's.
    """
    if mating == "blocks":
        return vega_select(key, fitness, 2 * num_pairs).reshape(num_pairs, 2)
    key_pool, key_shuffle = jax.random.split(key)
    pool = vega_select(key_pool, fitness, 2 * num_pairs)
    return jax.random.permutation(key_shuffle, pool).reshape(num_pairs, 2)


def _vega_init(population_size, genome_size, num_objectives, dtype, ga):
    size = archive_size(ga)
    return {"genomes": jnp.zeros((size, genome_size), dtype),
            "fitness": jnp.full((size, num_objectives), -jnp.inf, dtype)}


def _vega_step(key, state, fitness, ga: GAConfig) -> Bred:
    population, archive = state.population, state.archive
    size, slots = population.shape[0], archive["genomes"].shape[0]
    in_archive = jnp.all(jnp.isfinite(archive["fitness"]), axis=1)          # (A,)
    carried = jnp.zeros(size, bool).at[:slots].set(in_archive)               # rows [:A] copied
    keep = not ga.reevaluate_elites
    if keep:
        stored = jnp.concatenate([archive["fitness"], fitness[slots:]])
        fitness = _kept(fitness, stored, carried)
    # Candidates: the archive with the fitness it keeps, and the rows born this generation
    # (with re-evaluation: every row of the population, archive members as re-scored).
    candidates = jnp.concatenate([archive["genomes"], population])
    candidate_fitness = jnp.concatenate([
        jnp.where((in_archive & keep)[:, None], archive["fitness"], -jnp.inf),
        jnp.where((~carried | (not keep))[:, None], fitness, -jnp.inf)])
    genomes, kept_fitness = pareto_archive(candidates, candidate_fitness, slots)

    key_select, key_children = jax.random.split(key)
    parents = vega_parents(key_select, fitness, size, ga.vega_mating)
    children = offspring(key_children, population, parents, ga)
    occupied = jnp.all(jnp.isfinite(kept_fitness), axis=1)
    copied = jnp.zeros(size, bool).at[:slots].set(occupied)
    padded = jnp.zeros_like(population).at[:slots].set(genomes)
    next_population = jnp.where(copied[:, None], padded, children)
    archive = {"genomes": genomes, "fitness": kept_fitness}
    return Bred(fitness, next_population, archive, kept_fitness)


def _archive_front(archive):
    fitness = np.asarray(archive["fitness"])
    rows = np.all(np.isfinite(fitness), axis=1)
    rows &= np.asarray(first_occurrences(jnp.asarray(archive["genomes"])))
    if fitness.shape[1] > 1:
        rows &= np.asarray(non_dominated_mask(jnp.asarray(np.where(rows[:, None], fitness,
                                                                   -np.inf))))
    return np.asarray(archive["genomes"])[rows], fitness[rows]


# -- nsga2 ---------------------------------------------------------------------------------------

def _nsga2_init(population_size, genome_size, num_objectives, dtype, ga):
    return {"genomes": jnp.zeros((population_size, genome_size), dtype),
            "fitness": jnp.full((population_size, num_objectives), -jnp.inf, dtype)}


def _nsga2_step(key, state, fitness, ga: GAConfig) -> Bred:
    population, archive = state.population, state.archive
    size = population.shape[0]
    candidates = jnp.concatenate([archive["genomes"], population])
    candidate_fitness = jnp.concatenate([archive["fitness"], fitness])
    # A repeated design competes once: its copies rank after every distinct one, so they
    # survive only where fewer than P distinct designs are left
    distinct = first_occurrences(candidates)
    rank = jnp.where(distinct, non_dominated_rank(
        jnp.where(distinct[:, None], candidate_fitness, -jnp.inf)), 2 * size)
    crowding = crowding_distance(candidate_fitness, rank)
    survivors = jnp.lexsort((-crowding, rank))[:size]
    parents, parents_fitness = candidates[survivors], candidate_fitness[survivors]
    rank, crowding = rank[survivors], crowding[survivors]

    key_select, key_children = jax.random.split(key)
    entrants = jax.random.randint(key_select, (2 * size, 2), 0, size)
    a, b = entrants[:, 0], entrants[:, 1]
    a_wins = (rank[a] < rank[b]) | ((rank[a] == rank[b]) & (crowding[a] >= crowding[b]))
    chosen = jnp.where(a_wins, a, b).reshape(size, 2)
    children = offspring(key_children, parents, chosen, ga)
    front = jnp.where((rank == 0)[:, None], parents_fitness, -jnp.inf)
    return Bred(fitness, children, {"genomes": parents, "fitness": parents_fitness}, front)


# -- map_elites ----------------------------------------------------------------------------------

def _map_elites_unbound(key, state, fitness, ga):
    raise ValueError("map_elites places genomes by the problem's descriptors: its step is "
                     "bound to a problem (Algorithm.bind), as pinojax.evolve.next_state does")


def _map_elites_bind(problem, metrics) -> Algorithm:
    """MAP-Elites on `problem`'s `descriptors` and `descriptor_bounds`, and on whether each
    genome of `metrics` `solved` the task (where the problem says)."""
    if problem.descriptor_bounds is None:
        raise ValueError(f"--algorithm map_elites needs a problem that gives descriptors of "
                         f"its genomes (descriptors, descriptor_bounds); {problem.name} gives "
                         "none")
    solved = None if metrics is None else problem.solved(metrics)
    step = map_elites.step_with(problem.descriptors, problem.descriptor_bounds,
                                None if solved is None else lambda: solved)
    return ALGORITHMS_BY_NAME["map_elites"]._replace(
        step=step, bind=None,
        summary=lambda archive: map_elites.summary(archive, solved is not None))


ALGORITHMS_BY_NAME: dict[str, Algorithm] = {
    "ga": Algorithm("ga", _ga_init, _ga_step),
    "vega": Algorithm("vega", _vega_init, _vega_step, _archive_front),
    "nsga2": Algorithm("nsga2", _nsga2_init, _nsga2_step, _archive_front),
    **{name: Algorithm(name, strategies.init(name), strategies.step(name))
       for name in strategies.STRATEGIES},
    "map_elites": Algorithm("map_elites", map_elites.init, _map_elites_unbound,
                            summary=map_elites.summary, bind=_map_elites_bind),
}
assert tuple(ALGORITHMS_BY_NAME) == ALGORITHMS


def register(algorithm: Algorithm) -> None:
    """Make `algorithm` known by its name (`--algorithm NAME`, and the resume of a run that
    used it)."""
    ALGORITHMS_BY_NAME[algorithm.name] = algorithm


def bound(algorithm: Algorithm, problem, metrics) -> Algorithm:
    """`algorithm` bound to a problem and an evaluated generation's metrics where it needs
    them (`Algorithm.bind`), else itself."""
    return algorithm if algorithm.bind is None else algorithm.bind(problem, metrics)


def get(name: str, given: Algorithm | None = None) -> Algorithm:
    """The algorithm `given`, else the one called `name`; a one-line ValueError naming the
    choices when there is none of that name."""
    if given is not None:
        return given
    try:
        return ALGORITHMS_BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown algorithm {name!r}; choose one of "
                         f"{', '.join(ALGORITHMS_BY_NAME)}") from None
