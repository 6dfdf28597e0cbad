"""Genetic algorithm: single-objective operators and multi-objective (Pareto, VEGA) tools."""

from pinojax.ga.operators import (
    GAParams,
    blx_alpha,
    crossover,
    elite_indices,
    gaussian_mutation,
    next_generation,
    roulette_probabilities,
    roulette_select,
    sanitize_fitness,
)
from pinojax.ga.pareto import (
    crowding_distance,
    dominates,
    hypervolume_2d,
    non_dominated_mask,
    non_dominated_rank,
    vega_select,
)

__all__ = [
    "GAParams",
    "blx_alpha",
    "crossover",
    "crowding_distance",
    "dominates",
    "elite_indices",
    "gaussian_mutation",
    "hypervolume_2d",
    "next_generation",
    "non_dominated_mask",
    "non_dominated_rank",
    "roulette_probabilities",
    "roulette_select",
    "sanitize_fitness",
    "vega_select",
]
