"""Where a body sits on the co-evolution's MAP-Elites grid (`--algorithm map_elites`).

The body has two free genes, the thigh and the shank length (each 0.04-0.24 m); the upper body
is what the fixed height leaves (1.074 m - 2 (thigh + shank)). The map's two descriptors are
a change of coordinates of those two genes into what a body's proportions mean:

    leg_m        thigh + shank [m], 0.08-0.48: how long the legs are, and with them how short
                 the upper body (0.914-0.114 m); the height of the hips
    thigh_share  thigh / (thigh + shank), 1/7-6/7: where the knee sits along the leg (the
                 paper's body: 0.643, a thigh clearly longer than its shank)

Every body lands in exactly one cell, and one cell is one family of proportions. The corners
of low leg length and an extreme share are out of reach (a leg of 0.08 m has both links at
their 0.04 m minimum, share 0.5), so full coverage is below 100 %.

A cell is solved when its genome's evaluated episode walks (`pinojax.engine.gait.walks`: the
whole episode upright, alternating steps, far enough forward).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from pinojax.engine import gait

LINK_M = (0.04, 0.24)
"""The range of the thigh and of the shank gene [m] (`LAYOUT`)."""
DESCRIPTOR_NAMES = ("leg_m", "thigh_share")
DESCRIPTOR_BOUNDS = ((2 * LINK_M[0], 2 * LINK_M[1]),
                     (LINK_M[0] / sum(LINK_M), LINK_M[1] / sum(LINK_M)))


def body_descriptors(lengths: jax.Array) -> jax.Array:
    """(leg length [m], thigh share) (..., 2) of link lengths (..., 3): upper body, thigh,
    shank [m]."""
    leg = lengths[..., 1] + lengths[..., 2]
    return jnp.stack([leg, lengths[..., 1] / leg], axis=-1)


class BodyMap:
    """The members a problem gives MAP-Elites (`pinojax.ga.map_elites`): its descriptors and
    whether a genome's episode solved the task. Mixed into the co-evolution problem, which
    provides `lengths`, `first_episodes` and `sim`."""

    descriptor_names = DESCRIPTOR_NAMES
    descriptor_bounds = DESCRIPTOR_BOUNDS

    def descriptors(self, population: jax.Array) -> jax.Array:
        """(leg length [m], thigh share) (P, 2) of a population (P, G)."""
        return body_descriptors(jax.vmap(self.lengths)(population))

    def solved(self, metrics) -> jax.Array:
        """(P,) whether each genome's (first) episode walks."""
        return gait.walks(self.first_episodes(metrics), self.sim)
