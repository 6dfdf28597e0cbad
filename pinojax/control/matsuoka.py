"""Matsuoka-type neural oscillator network (eq. 3-5 of the paper), as a pure init/step pair.

For neuron i with inner state u_i and adaptation state v_i:

    T  du_i/dt = -u_i - sum_j w_ij y(u_j) - beta v_i + U0 + FB_i       (eq. 3)
    T' dv_i/dt = -v_i + y(u_i)                                         (eq. 4)
    y(x) = 1 / (1 + exp(-slope x))                                     (eq. 5)

A positive w_ij is an inhibition of neuron i by neuron j. The paper prints `-y_i` in eq. 4; the
adaptation follows the neuron's own output, as in Matsuoka's model, so that is read as `+y(u_i)`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MatsuokaParams:
    """Parameters of an N-neuron network (all traced, so they can differ per genome)."""

    weights: jax.Array
    """(N, N) connection weights w_ij, dimensionless; positive inhibits."""
    time_constant_s: jax.Array
    """T, time constant of the inner state [s]."""
    adaptation_time_constant_s: jax.Array
    """T', time constant of the self-inhibition [s]."""
    beta: jax.Array
    """Strength of the self-inhibition, dimensionless."""
    tonic_input: jax.Array
    """U0, constant external input, dimensionless."""
    slope: jax.Array
    """tau in eq. 5, slope of the sigmoid output, dimensionless."""


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MatsuokaState:
    inner: jax.Array       # u (N,)
    adaptation: jax.Array  # v (N,)


def output(params: MatsuokaParams, state: MatsuokaState) -> jax.Array:
    """Neuron outputs y(u) in (0, 1), shape (N,)."""
    return jax.nn.sigmoid(params.slope * state.inner)


def init(inner: jax.Array) -> MatsuokaState:
    """Network state with the given inner states (N,) and zero adaptation.

    The initial inner states break the symmetry between neurons that would otherwise stay in
    lock-step (e.g. left and right legs).
    """
    return MatsuokaState(inner=inner, adaptation=jnp.zeros_like(inner))


def step(params: MatsuokaParams, state: MatsuokaState, feedback: jax.Array,
         dt_s: float) -> MatsuokaState:
    """Advance the network by dt_s seconds (explicit Euler) under feedback FB (N,)."""
    y = output(params, state)
    du = (-state.inner - params.weights @ y - params.beta * state.adaptation
          + params.tonic_input + feedback) / params.time_constant_s
    dv = (-state.adaptation + y) / params.adaptation_time_constant_s
    return MatsuokaState(inner=state.inner + dt_s * du, adaptation=state.adaptation + dt_s * dv)
