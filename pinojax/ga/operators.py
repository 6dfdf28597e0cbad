"""Genetic-algorithm operators on real genes in [0, 1].

Shapes: ``P`` population size, ``G`` genes per genome, ``K`` objectives. Fitness is
higher-is-better; NaN and +inf (a diverged simulation) count as the worst possible value,
``-inf``. Every operator is written for one individual and vmapped over the population in
:func:`next_generation`. Keys come first and are never returned. The rates come in a
:class:`pinojax.config.GAConfig`, whose rates are traced (a batch of configs vmaps as a sweep).
"""

import functools
from typing import Callable

import jax
import jax.numpy as jnp

from pinojax.config import GAConfig


def sanitize_fitness(fitness: jax.Array) -> jax.Array:
    """Map every non-finite value (NaN, and +inf from a diverged simulation) to ``-inf``.

    Any shape; finite values are unchanged.
    """
    return jnp.where(jnp.isfinite(fitness), fitness, -jnp.inf)


def blx_alpha(key: jax.Array, parent_a: jax.Array, parent_b: jax.Array, alpha) -> jax.Array:
    """BLX-alpha crossover of one pair of genomes.

    Each child gene is uniform in ``[min - alpha * I, max + alpha * I]`` with ``I = |a - b|``,
    then clipped to ``[0, 1]``.

    Args:
        key: PRNG key.
        parent_a, parent_b: parent genomes, shape (G,).
        alpha: extension factor, scalar.

    Returns:
        Child genome, shape (G,).
    """
    low = jnp.minimum(parent_a, parent_b)
    high = jnp.maximum(parent_a, parent_b)
    extension = alpha * (high - low)
    uniform = jax.random.uniform(key, parent_a.shape, dtype=parent_a.dtype)
    child = (low - extension) + uniform * (high - low + 2.0 * extension)
    return jnp.clip(child, 0.0, 1.0)


def crossover(
    key: jax.Array, parent_a: jax.Array, parent_b: jax.Array, crossover_rate, alpha
) -> jax.Array:
    """With probability ``crossover_rate`` the BLX-alpha child of the pair, else ``parent_a``.

    Args:
        key: PRNG key.
        parent_a, parent_b: parent genomes, shape (G,).
        crossover_rate: probability of blending, scalar.
        alpha: BLX-alpha extension factor, scalar.

    Returns:
        Child genome, shape (G,).
    """
    key_decide, key_blend = jax.random.split(key)
    do_cross = jax.random.bernoulli(key_decide, crossover_rate)
    return jnp.where(do_cross, blx_alpha(key_blend, parent_a, parent_b, alpha), parent_a)


def gaussian_mutation(key: jax.Array, genome: jax.Array, rate, scale) -> jax.Array:
    """Add ``scale * N(0, 1)`` to each gene with probability ``rate``, then clip to ``[0, 1]``.

    Args:
        key: PRNG key.
        genome: shape (G,).
        rate: per-gene mutation probability, scalar.
        scale: standard deviation of the added noise, scalar.

    Returns:
        Mutated genome, shape (G,).
    """
    key_mask, key_noise = jax.random.split(key)
    mutate = jax.random.bernoulli(key_mask, rate, genome.shape)
    noise = scale * jax.random.normal(key_noise, genome.shape, dtype=genome.dtype)
    return jnp.clip(jnp.where(mutate, genome + noise, genome), 0.0, 1.0)


def roulette_probabilities(fitness: jax.Array) -> jax.Array:
    """Fitness-proportional selection probabilities that cope with any real fitness.

    * If every finite fitness is positive, the probabilities are exactly proportional to it.
    * Otherwise the fitness is shifted so that the worst finite value gets the small positive
      weight ``0.01 * (max - min)`` (weight 1 for all when max == min, i.e. uniform).
    * Non-finite values (``-inf``, NaN, +inf) get probability zero; if nothing is finite, the
      result is uniform.

    Args:
        fitness: shape (P,).

    Returns:
        Probabilities, shape (P,), summing to 1.
    """
    fitness = sanitize_fitness(fitness)
    finite = jnp.isfinite(fitness)
    worst = jnp.min(jnp.where(finite, fitness, jnp.inf))
    best = jnp.max(jnp.where(finite, fitness, -jnp.inf))
    spread = best - worst
    epsilon = jnp.where(spread > 0, 0.01 * spread, 1.0)
    shift = jnp.where(worst > 0, 0.0, worst - epsilon)
    weights = jnp.where(finite, fitness - shift, 0.0)
    total = jnp.sum(weights)
    uniform = jnp.full_like(weights, 1.0 / fitness.shape[0])
    return jnp.where(total > 0, weights / jnp.where(total > 0, total, 1.0), uniform)


def roulette_select(key: jax.Array, fitness: jax.Array, num: int) -> jax.Array:
    """Draw ``num`` indices with replacement by :func:`roulette_probabilities`.

    Args:
        key: PRNG key.
        fitness: shape (P,).
        num: number of draws (static).

    Returns:
        Indices into the population, int32, shape (num,).
    """
    probabilities = roulette_probabilities(fitness)
    indices = jax.random.choice(key, fitness.shape[0], (num,), replace=True, p=probabilities)
    return indices.astype(jnp.int32)


def elite_indices(fitness: jax.Array, num_elites: int) -> jax.Array:
    """Indices of the ``num_elites`` best individuals, best first; non-finite ranks as worst.

    Args:
        fitness: shape (P,).
        num_elites: number of elites (static).

    Returns:
        Indices, int32, shape (num_elites,).
    """
    _, indices = jax.lax.top_k(sanitize_fitness(fitness), num_elites)
    return indices.astype(jnp.int32)


def primary(fitness: jax.Array) -> jax.Array:
    """The fitness that ranks genomes for elitism: (P,) as given, or objective 0 of (P, K)."""
    return fitness if fitness.ndim == 1 else fitness[:, 0]


@functools.partial(jax.jit, static_argnames="select")
def next_generation(
    key: jax.Array,
    population: jax.Array,
    fitness: jax.Array,
    config: GAConfig,
    select: Callable,
) -> jax.Array:
    """One GA generation: elitism, selection, BLX-alpha crossover, Gaussian mutation.

    Rows ``[:config.num_elites]`` of the result are the best genomes by the first objective,
    copied unchanged (best first). Each remaining row is a child of two parents drawn by
    ``select(key, fitness, num, config) -> (num,) indices`` (`pinojax.ga.selection`): with
    probability ``config.crossover_rate`` their BLX-alpha blend, else a copy of the first
    parent; the child is then mutated gene by gene.

    Args:
        key: PRNG key.
        population: genomes, shape (P, G), genes in [0, 1].
        fitness: shape (P,) or (P, K), higher is better; non-finite values count as worst.
        config: the rates and sizes, see :class:`pinojax.config.GAConfig`.
        select: the selection scheme (static).

    Returns:
        The next population, shape (P, G).
    """
    population_size = population.shape[0]
    num_offspring = population_size - config.num_elites
    key_select, key_cross, key_mutate = jax.random.split(key, 3)

    with jax.named_scope("elitism"):
        elites = population[elite_indices(primary(fitness), config.num_elites)]
    if num_offspring == 0:
        return elites

    with jax.named_scope("select_parents"):
        parent_indices = select(key_select, fitness, 2 * num_offspring, config)
        parent_indices = parent_indices.reshape(num_offspring, 2)
    children = _children(key_cross, key_mutate, population, parent_indices, config)
    return jnp.concatenate([elites, children], axis=0)


def offspring(key: jax.Array, population: jax.Array, parent_indices: jax.Array,
              config: GAConfig) -> jax.Array:
    """Children of the pairs of rows `parent_indices` (N, 2) of `population` (P, G): with
    probability ``config.crossover_rate`` their BLX-alpha blend, else a copy of the first
    parent, then mutated gene by gene. Returns (N, G), genes in [0, 1]."""
    return _children(*jax.random.split(key), population, parent_indices, config)


def _children(key_cross, key_mutate, population, parent_indices, config):
    num_offspring = parent_indices.shape[0]
    parents_a = population[parent_indices[:, 0]]
    parents_b = population[parent_indices[:, 1]]

    with jax.named_scope("crossover"):
        children = jax.vmap(crossover, in_axes=(0, 0, 0, None, None))(
            jax.random.split(key_cross, num_offspring),
            parents_a,
            parents_b,
            config.crossover_rate,
            config.blx_alpha,
        )

    with jax.named_scope("mutate"):
        return jax.vmap(gaussian_mutation, in_axes=(0, 0, None, None))(
            jax.random.split(key_mutate, num_offspring),
            children,
            config.mutation_rate,
            config.mutation_scale,
        )
