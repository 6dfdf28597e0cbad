"""What one generation of an algorithm returns (`pinojax.ga.algorithms`), in a module of its
own so that the genetic algorithms and the evolution strategies can both build it."""

from __future__ import annotations

from typing import NamedTuple

import jax


class Bred(NamedTuple):
    """What one step of an algorithm returns."""

    fitness: jax.Array
    """(P, K) the evaluated population's fitness as recorded (carried genomes keep theirs)."""
    population: jax.Array
    """(P, G) the next population."""
    archive: dict
    """What the algorithm carries to the next generation."""
    front: jax.Array
    """(N, K) fitness of the algorithm's current non-dominated set; rows of -inf are empty."""
