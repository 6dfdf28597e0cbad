"""The first state of a run: random populations, or those of --initial-population."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from pinojax import evolve
from pinojax.config import GAConfig, RunConfig
from pinojax.io import results


def _initial_states(seed: int, seeds: int, ga: GAConfig, genome_size: int,
                    num_objectives: int, algorithm=None) -> evolve.EvolutionState:
    keys = jax.vmap(jax.random.key)(jnp.arange(seed, seed + seeds))
    return jax.vmap(lambda k: evolve.init_state(k, ga.population_size, genome_size,
                                                num_objectives, ga, algorithm))(keys)


def initial_state(config: RunConfig, problem, algorithm=None) -> evolve.EvolutionState:
    """The (seeds,)-batched state of a new run (the archive `algorithm`'s, default the one
    `config.ga.algorithm` names). An initial population (N, G) starts every seed; one of
    (seeds, N, G) starts each seed from its own."""
    states = _initial_states(config.seed, config.seeds, config.ga,
                             problem.genome.size, len(problem.objectives), algorithm)
    if config.initial_population is None:
        return states
    genes = results.read_population(config.initial_population, problem.genome)
    if genes.ndim == 3 and genes.shape[0] != config.seeds:
        raise ValueError(f"{config.initial_population} holds the populations of "
                         f"{genes.shape[0]} seeds; the run has {config.seeds} (--seeds)")
    shape = (config.ga.population_size, genes.shape[-1])
    rows = (np.stack([np.resize(seed, shape) for seed in genes]) if genes.ndim == 3
            else np.resize(genes, shape))  # repeats rows
    population = jnp.broadcast_to(jnp.asarray(rows, states.population.dtype),
                                  states.population.shape)
    return dataclasses.replace(states, population=population, best_genome=population[:, 0])

