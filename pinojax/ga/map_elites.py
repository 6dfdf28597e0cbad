"""MAP-Elites (Mouret and Clune 2015): a grid of cells over two descriptors, each cell keeping
the best genome found in it, new genomes bred from the occupied cells.

Where the GA keeps a population and the best of it, MAP-Elites keeps a repertoire: which
genome does best in every region of a descriptor space. The descriptors come from the problem
(`descriptors(population (P, G)) -> (P, D)` in the units of its `descriptor_bounds`, D = 2),
so the algorithm sees numbers, never what they measure; with the problem's optional
`solved(metrics) -> (P,)` booleans (whether each genome's episode does what the task asks),
each cell also records whether its genome did, and the history counts those cells.

One generation, inside the compiled step:

    evaluated population --descriptors--> cells (P,) --insert--> repertoire
    repertoire --uniform choice of occupied cells, crossover, mutation--> next population

The repertoire lives in the algorithm's archive (`EvolutionState.archive`), so a checkpoint
holds it whole and a resumed run continues exactly:

    genomes (C, G), fitness (C, K), filled (C,) bool, solved (C,) bool,
    descriptors (C, D) of the genome kept (in the problem's units)

with C = rows x columns (`GAConfig.map_shape`), cell c = row * columns + column, row the
first descriptor's bin. A genome replaces a cell's genome only when strictly better by the
first objective; among genomes of one generation that fall in one cell and tie, the first
row wins. A genome of a non-finite first objective never enters. Descriptors outside the
bounds are clipped into the edge cells.

The elites are not re-evaluated: every row of the next population is a child, and a cell's
fitness is the one its genome was inserted with (as the GA's elites keep theirs). Before any
cell is filled (every genome of generation 0 diverged) the children come from the evaluated
population.

No library of the stack offers a repertoire on plain JAX arrays (evosax has strategies only;
QDax's needs Brax), so this one is small and tested against a NumPy oracle.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from pinojax.ga.bred import Bred
from pinojax.ga.operators import offspring, primary, sanitize_fitness
from pinojax.ga.pareto import first_occurrences, non_dominated_mask


def cells(descriptors: jax.Array, bounds, shape: tuple[int, int]) -> jax.Array:
    """The cell (P,) int32 of descriptors (P, 2) on a grid of `shape` (rows, columns) over
    `bounds` ((low, high), (low, high)): equal bins, values outside clipped to the edges."""
    low = jnp.asarray([b[0] for b in bounds], descriptors.dtype)
    high = jnp.asarray([b[1] for b in bounds], descriptors.dtype)
    bins = jnp.asarray(shape, jnp.int32)
    scaled = (descriptors - low) / (high - low)
    index = jnp.clip(jnp.floor(scaled * bins).astype(jnp.int32), 0, bins - 1)
    index = jnp.where(jnp.isfinite(scaled), index, 0)
    return index[:, 0] * shape[1] + index[:, 1]


def insert(repertoire: dict, genomes: jax.Array, fitness: jax.Array, where: jax.Array,
           descriptors: jax.Array, solved: jax.Array) -> dict:
    """The repertoire with a generation inserted: genomes (P, G), fitness (P, K), their cells
    `where` (P,), descriptors (P, D) and solved flags (P,). A cell takes the best of its
    genomes by the first objective if that beats what it holds (see the module's docstring)."""
    count = repertoire["filled"].shape[0]
    score = sanitize_fitness(primary(fitness))
    # Each genome's rank among the generation's by score, ties by row: the first row ranks
    # first, so the best of a cell is its genome of the smallest rank
    order = jnp.lexsort((jnp.arange(score.shape[0]), -score))
    rank = jnp.zeros_like(where).at[order].set(jnp.arange(score.shape[0], dtype=where.dtype))
    first = jax.ops.segment_min(rank, where, num_segments=count)          # (C,)
    winner = order[jnp.clip(first, 0, score.shape[0] - 1)]               # (C,) row per cell
    arrived = first < score.shape[0]
    held = jnp.where(repertoire["filled"], primary(repertoire["fitness"]), -jnp.inf)
    better = arrived & jnp.isfinite(score[winner]) & (score[winner] > held)

    def take(new, old):
        mask = better.reshape((count,) + (1,) * (old.ndim - 1))
        return jnp.where(mask, new[winner].astype(old.dtype), old)

    return {"genomes": take(genomes, repertoire["genomes"]),
            "fitness": take(fitness, repertoire["fitness"]),
            "filled": repertoire["filled"] | better,
            "solved": take(solved, repertoire["solved"]),
            "descriptors": take(descriptors, repertoire["descriptors"])}


def init(population_size, genome_size, num_objectives, dtype, ga):
    """The empty repertoire of `ga.map_shape` cells (see the module's docstring)."""
    count = ga.map_shape[0] * ga.map_shape[1]
    return {"genomes": jnp.zeros((count, genome_size), dtype),
            "fitness": jnp.full((count, num_objectives), -jnp.inf, dtype),
            "filled": jnp.zeros(count, bool), "solved": jnp.zeros(count, bool),
            "descriptors": jnp.zeros((count, 2), dtype)}


def parents(key: jax.Array, filled: jax.Array, fallback: int, count: int) -> jax.Array:
    """`count` pairs (count, 2) of rows into [the C cells, then `fallback` more rows]: cells
    drawn uniformly among the `filled` (C,) ones, or the fallback rows when none is."""
    weights = jnp.concatenate([filled, jnp.full(fallback, ~jnp.any(filled))]).astype(jnp.float32)
    return jax.random.categorical(key, jnp.log(weights), shape=(count, 2)).astype(jnp.int32)


def step_with(descriptor_fn, bounds, solved_fn=None):
    """`step(key, state, fitness, ga) -> Bred` of MAP-Elites on the descriptors
    `descriptor_fn(population) -> (P, 2)` within `bounds`, and the solved flags
    `solved_fn() -> (P,)` of the evaluated generation (None: none solved)."""

    def step(key, state, fitness, ga) -> Bred:
        population = state.population
        size = population.shape[0]
        descriptors = descriptor_fn(population).astype(population.dtype)
        solved = jnp.zeros(size, bool) if solved_fn is None else solved_fn().astype(bool)
        where = cells(descriptors, bounds, ga.map_shape)
        archive = insert(state.archive, population, fitness, where, descriptors, solved)
        key_parents, key_children = jax.random.split(key)
        pairs = parents(key_parents, archive["filled"], size, size)
        children = offspring(key_children, jnp.concatenate([archive["genomes"], population]),
                             pairs, ga)
        front = fitness
        if fitness.shape[1] > 1:  # the history's front: the generation's distinct designs
            on_front = non_dominated_mask(fitness) & first_occurrences(population)
            front = jnp.where(on_front[:, None], fitness, -jnp.inf)
        return Bred(fitness, children, archive, front)

    return step


def summary(archive: dict, solved: bool = True) -> dict:
    """History columns of the repertoire: `map/qd_score` (the sum of the first objective over
    the filled cells), `map/coverage` (the fraction of cells filled), `map/filled` and, where
    the problem says what solves it (`solved`), `map/solved_cells` (filled cells whose genome
    solved the task)."""
    filled = archive["filled"]
    score = jnp.where(filled, primary(archive["fitness"]), 0.0)
    out = {"map/qd_score": jnp.sum(score), "map/coverage": jnp.mean(filled.astype(jnp.float32)),
           "map/filled": jnp.sum(filled)}
    if solved:
        out["map/solved_cells"] = jnp.sum(filled & archive["solved"])
    return out

