"""Selection schemes: who becomes a parent.

A scheme is ``select(key, fitness, num, config) -> (num,) int32 indices`` into the population,
drawn with replacement; ``fitness`` is (P,) or (P, K) (higher is better, non-finite counts as
worst) and ``config`` the run's :class:`pinojax.config.GAConfig`. `next_generation` takes the
scheme as an argument, so a new one is a function here and a name in `SCHEMES`.
"""

from typing import Callable

import jax
import jax.numpy as jnp

from pinojax.config import GAConfig
from pinojax.ga.operators import primary, roulette_select, sanitize_fitness


def roulette(key: jax.Array, fitness: jax.Array, num: int, config: GAConfig) -> jax.Array:
    """Fitness-proportional draws on the first objective (the paper's; see
    `roulette_probabilities` for negative and non-finite fitness)."""
    return roulette_select(key, primary(fitness), num)


def tournament(key: jax.Array, fitness: jax.Array, num: int, config: GAConfig) -> jax.Array:
    """Each draw: `config.tournament_size` genomes picked uniformly (with replacement), the one
    best on the first objective wins (the first of them on a tie)."""
    ranked = sanitize_fitness(primary(fitness))
    entrants = jax.random.randint(key, (num, config.tournament_size), 0, ranked.shape[0])
    winner = jnp.argmax(ranked[entrants], axis=1)
    return jnp.take_along_axis(entrants, winner[:, None], axis=1)[:, 0].astype(jnp.int32)


SCHEMES: dict[str, Callable] = {"roulette": roulette, "tournament": tournament}


def get(name: str) -> Callable:
    """The selection scheme called `name`; a one-line ValueError naming the choices otherwise."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown selection {name!r}; choose one of {', '.join(SCHEMES)}") from None
