"""Genetic algorithm: operators, selection schemes, and multi-objective (Pareto, VEGA) tools.

Nothing here knows MuJoCo or any problem: the GA sees genes in [0, 1] and their fitness.
"""

from pinojax.ga import selection
from pinojax.ga.operators import (
    blx_alpha,
    crossover,
    elite_indices,
    gaussian_mutation,
    next_generation,
    primary,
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
    "blx_alpha", "crossover", "crowding_distance", "dominates", "elite_indices",
    "gaussian_mutation", "hypervolume_2d", "next_generation", "non_dominated_mask",
    "non_dominated_rank", "primary", "roulette_probabilities", "roulette_select",
    "sanitize_fitness", "selection", "vega_select",
]
