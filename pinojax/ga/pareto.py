"""Multi-objective tools: Pareto dominance, NSGA-II ranking and crowding, 2-D hypervolume, VEGA.

Shapes: ``P`` population size, ``K`` objectives. Objectives have shape (P, K) and every column
is higher-is-better. A row holding any non-finite value (NaN, +-inf) is *invalid*: it dominates
nothing, is never non-dominated, is ranked in one front after all valid fronts, gets crowding
distance 0 and adds no hypervolume.
"""

import jax
import jax.numpy as jnp

from pinojax.ga.operators import roulette_select


def dominates(a: jax.Array, b: jax.Array) -> jax.Array:
    """Whether ``a`` Pareto-dominates ``b``: no worse in every objective, better in one.

    Args:
        a, b: objective vectors, shape (K,).

    Returns:
        Scalar bool.
    """
    return jnp.all(a >= b) & jnp.any(a > b)


def _valid_rows(objectives: jax.Array) -> jax.Array:
    """(P, K) -> (P,) bool: rows whose objectives are all finite."""
    return jnp.all(jnp.isfinite(objectives), axis=1)


def _domination_matrix(objectives: jax.Array) -> jax.Array:
    """(P, K) -> (P, P) bool, entry ``[i, j]`` true when valid row i dominates valid row j."""
    valid = _valid_rows(objectives)
    matrix = jax.vmap(jax.vmap(dominates, in_axes=(None, 0)), in_axes=(0, None))(
        objectives, objectives
    )
    return matrix & valid[:, None] & valid[None, :]


def first_occurrences(genomes: jax.Array) -> jax.Array:
    """(N,) bool: row i of genomes (N, G) is the first of the rows equal to it, so that
    `genomes[first_occurrences(genomes)]` holds each distinct design once."""
    same = jnp.all(genomes[:, None, :] == genomes[None, :, :], axis=-1)
    return ~jnp.any(jnp.tril(same, k=-1), axis=1)


def non_dominated_mask(objectives: jax.Array) -> jax.Array:
    """Rows on the Pareto front: valid and dominated by no other row. O(P^2 K).

    Args:
        objectives: shape (P, K), higher is better.

    Returns:
        Bool mask, shape (P,).
    """
    dominated = jnp.any(_domination_matrix(objectives), axis=0)
    return _valid_rows(objectives) & ~dominated


def non_dominated_rank(objectives: jax.Array) -> jax.Array:
    """Front index of each row by non-dominated sorting (0 = Pareto front).

    Fronts are peeled off one at a time in a ``lax.while_loop`` (at most P passes, each
    O(P^2)). Invalid rows get the index one past the last valid front.

    Args:
        objectives: shape (P, K), higher is better.

    Returns:
        Ranks, int32, shape (P,).
    """
    domination = _domination_matrix(objectives)
    population_size = objectives.shape[0]

    def condition(state):
        _, remaining, _ = state
        return jnp.any(remaining)

    def peel_front(state):
        rank, remaining, front_index = state
        dominated = jnp.any(domination & remaining[:, None], axis=0)
        front = remaining & ~dominated
        return jnp.where(front, front_index, rank), remaining & ~front, front_index + 1

    initial_rank = jnp.full((population_size,), -1, dtype=jnp.int32)
    initial = (initial_rank, _valid_rows(objectives), jnp.int32(0))
    rank, _, num_fronts = jax.lax.while_loop(condition, peel_front, initial)
    return jnp.where(rank < 0, num_fronts, rank)


def _crowding_one_objective(values: jax.Array, rank: jax.Array) -> jax.Array:
    """(P,), (P,) -> (P,): one objective's NSGA-II crowding term within each front."""
    population_size = values.shape[0]
    order = jnp.lexsort((values, rank))  # by front, then by value
    sorted_values = values[order]
    sorted_rank = rank[order]
    starts_front = jnp.concatenate([jnp.array([True]), sorted_rank[1:] != sorted_rank[:-1]])
    ends_front = jnp.concatenate([sorted_rank[1:] != sorted_rank[:-1], jnp.array([True])])
    num_segments = population_size + 1
    front_low = jax.ops.segment_min(sorted_values, sorted_rank, num_segments)[sorted_rank]
    front_high = jax.ops.segment_max(sorted_values, sorted_rank, num_segments)[sorted_rank]
    span = front_high - front_low
    previous_value = jnp.roll(sorted_values, 1)
    next_value = jnp.roll(sorted_values, -1)
    safe_span = jnp.where(span > 0, span, 1.0)
    interior = jnp.where(span > 0, (next_value - previous_value) / safe_span, 0.0)
    sorted_distance = jnp.where(starts_front | ends_front, jnp.inf, interior)
    return jnp.zeros_like(values).at[order].set(sorted_distance)


def crowding_distance(objectives: jax.Array, rank: jax.Array) -> jax.Array:
    """NSGA-II crowding distance within each front.

    For every objective the members of a front are sorted; the two extremes get ``inf`` and
    every other member adds ``(next - previous) / (front max - front min)`` (0 when the front
    is flat in that objective). Invalid rows get 0.

    Args:
        objectives: shape (P, K), higher is better.
        rank: front index per row, int, shape (P,), values in [0, P] (see
            :func:`non_dominated_rank`).

    Returns:
        Distances, shape (P,).
    """
    valid = _valid_rows(objectives)
    rank = jnp.where(valid, rank, objectives.shape[0])  # invalid rows: a segment of their own
    values = jnp.where(valid[:, None], objectives, 0.0)
    per_objective = jax.vmap(_crowding_one_objective, in_axes=(1, None))(values, rank)
    return jnp.where(valid, jnp.sum(per_objective, axis=0), 0.0)


def hypervolume_2d(objectives: jax.Array, reference: jax.Array) -> jax.Array:
    """Area dominated by the rows and bounded below by ``reference`` (K = 2, maximisation).

    Sweeps rows by decreasing first objective and adds the strip each one raises above the
    running maximum of the second objective. Dominated rows, rows not above the reference
    and invalid rows add nothing.

    Args:
        objectives: shape (P, 2), higher is better.
        reference: reference point, shape (2,).

    Returns:
        Scalar area.
    """
    reference = jnp.asarray(reference, dtype=objectives.dtype)
    points = jnp.where(_valid_rows(objectives)[:, None], objectives, reference)
    points = points[jnp.argsort(-points[:, 0])]
    width = jnp.maximum(points[:, 0] - reference[0], 0.0)
    running_height = jax.lax.cummax(points[:, 1])
    previous_height = jnp.concatenate([reference[1:], running_height[:-1]])
    previous_height = jnp.maximum(previous_height, reference[1])
    strip = jnp.maximum(points[:, 1] - previous_height, 0.0)
    return jnp.sum(width * strip)


def vega_select(key: jax.Array, objectives: jax.Array, num: int) -> jax.Array:
    """Vector Evaluated GA selection (Schaffer 1985).

    ``num`` is split into K consecutive blocks of ``num // K`` (the last block takes the
    remainder); block k is drawn by roulette on objective column k alone.

    Args:
        key: PRNG key.
        objectives: shape (P, K), higher is better.
        num: number of indices to draw (static).

    Returns:
        Indices, int32, shape (num,).
    """
    num_objectives = objectives.shape[1]
    block_size = num // num_objectives
    sizes = [block_size] * (num_objectives - 1) + [num - block_size * (num_objectives - 1)]
    keys = jax.random.split(key, num_objectives)
    blocks = [
        roulette_select(keys[column], objectives[:, column], size)
        for column, size in enumerate(sizes)
    ]
    return jnp.concatenate(blocks)
