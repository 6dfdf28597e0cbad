"""GA operators and Pareto tools on CPU, against closed-form oracles and a stub objective."""

import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.config import GAConfig, RunConfig
from pinojax.ga import (
    blx_alpha,
    crowding_distance,
    dominates,
    elite_indices,
    gaussian_mutation,
    hypervolume_2d,
    next_generation,
    non_dominated_mask,
    non_dominated_rank,
    roulette_probabilities,
    roulette_select,
    sanitize_fitness,
    selection,
    vega_select,
)
from pinojax.ga.algorithms import vega_parents

CHI_SQUARE_999 = {1: 10.83, 2: 13.82, 3: 16.27, 4: 18.47}  # 0.999 quantiles by degrees of freedom


@pytest.fixture(autouse=True)
def check_key_reuse():
    with jax.debug_key_reuse(True):
        yield


def chi_square(counts, probabilities):
    expected = np.asarray(probabilities) * np.sum(counts)
    return float(np.sum((np.asarray(counts) - expected) ** 2 / expected))


def draw_counts(key, fitness, num):
    return np.bincount(np.asarray(roulette_select(key, fitness, num)), minlength=fitness.shape[0])


def rows_found_in(batch, population):
    """(N, G), (P, G) -> (N,) bool: which rows of batch equal some row of population."""
    return np.all(np.asarray(batch)[:, None] == np.asarray(population)[None], axis=2).any(axis=1)


def sphere_fitness(population):
    return -jnp.sum((population - 0.3) ** 2, axis=1)


# BLX-alpha


def test_blx_alpha_is_uniform_on_extended_interval_and_clipped():
    num_samples = 20_000
    parent_a = jnp.array([0.3, 0.95, 0.02])
    parent_b = jnp.array([0.6, 1.0, 0.0])
    alpha = 0.5
    keys = jax.random.split(jax.random.key(0), num_samples)
    crossover_many = jax.vmap(blx_alpha, in_axes=(0, None, None, None))
    children = np.asarray(crossover_many(keys, parent_a, parent_b, alpha))

    low, high = 0.3 - 0.5 * 0.3, 0.6 + 0.5 * 0.3
    first = np.sort(children[:, 0])
    assert first.min() >= low and first.max() <= high
    empirical = np.arange(1, num_samples + 1) / num_samples
    ks_statistic = np.max(np.abs(empirical - (first - low) / (high - low)))
    assert ks_statistic < 1.63 / np.sqrt(num_samples), ks_statistic
    counts, _ = np.histogram(first, bins=10, range=(low, high))
    assert np.all(np.abs(counts - num_samples / 10) < 0.1 * num_samples / 10), counts

    assert children.min() >= 0.0 and children.max() <= 1.0
    assert abs(np.mean(children[:, 1] == 1.0) - 0.25) < 0.02
    assert abs(np.mean(children[:, 2] == 0.0) - 0.25) < 0.02
    assert children[:, 1].min() >= 0.95 - 0.025


def test_blx_alpha_of_identical_parents_is_the_parent():
    parent = jnp.array([0.1, 0.5, 0.9])
    child = blx_alpha(jax.random.key(1), parent, parent, 0.3)
    np.testing.assert_allclose(child, parent, rtol=0, atol=1e-7)


# Mutation


def test_gaussian_mutation_rate_and_scale():
    rate, scale = 0.1, 0.01
    genomes = jnp.full((200, 1000), 0.5)
    keys = jax.random.split(jax.random.key(2), 200)
    mutated = jax.vmap(gaussian_mutation, in_axes=(0, 0, None, None))(keys, genomes, rate, scale)
    delta = np.asarray(mutated - genomes).ravel()
    changed = delta != 0.0
    assert abs(changed.mean() - rate) < 0.005, changed.mean()
    assert abs(delta[changed].std() / scale - 1.0) < 0.03, delta[changed].std()
    assert abs(delta[changed].mean()) < 0.001


def test_gaussian_mutation_clips_to_unit_interval():
    genome = jnp.array([0.0, 0.01, 0.99, 1.0] * 50)
    mutated = gaussian_mutation(jax.random.key(3), genome, 1.0, 1.0)
    assert float(mutated.min()) == 0.0 and float(mutated.max()) == 1.0
    assert np.all((np.asarray(mutated) >= 0.0) & (np.asarray(mutated) <= 1.0))


# Roulette and elitism


def test_roulette_is_fitness_proportional():
    fitness = jnp.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(roulette_probabilities(fitness), [0.1, 0.2, 0.3, 0.4], rtol=1e-6)
    indices = roulette_select(jax.random.key(4), fitness, 40_000)
    assert indices.dtype == jnp.int32 and indices.shape == (40_000,)
    counts = np.bincount(np.asarray(indices), minlength=4)
    assert chi_square(counts, [0.1, 0.2, 0.3, 0.4]) < CHI_SQUARE_999[3], counts


def test_roulette_never_picks_non_finite():
    fitness = jnp.array([1.0, -jnp.inf, 2.0, jnp.nan, 3.0, jnp.inf])
    probabilities = np.asarray(roulette_probabilities(fitness))
    np.testing.assert_allclose(probabilities, [1 / 6, 0, 2 / 6, 0, 3 / 6, 0], rtol=1e-6)
    counts = draw_counts(jax.random.key(5), fitness, 20_000)
    assert counts[1] == 0 and counts[3] == 0 and counts[5] == 0
    assert chi_square(counts[[0, 2, 4]], [1 / 6, 2 / 6, 3 / 6]) < CHI_SQUARE_999[2], counts


def test_roulette_handles_negative_fitness():
    fitness = jnp.array([-5.0, -3.0, -1.0, -jnp.inf])
    probabilities = np.asarray(roulette_probabilities(fitness))
    spread = 4.0
    weights = np.array([0.01 * spread, 2.0 + 0.01 * spread, 4.0 + 0.01 * spread, 0.0])
    np.testing.assert_allclose(probabilities, weights / weights.sum(), rtol=1e-5)
    assert probabilities[0] > 0.0 and probabilities[3] == 0.0
    counts = draw_counts(jax.random.key(6), fitness, 20_000)
    assert counts[3] == 0 and counts[0] < counts[1] < counts[2]


def test_roulette_all_non_finite_or_equal_is_uniform():
    for fitness in (jnp.array([-jnp.inf, jnp.nan, -jnp.inf, -jnp.inf]), jnp.full((4,), -2.0)):
        np.testing.assert_allclose(roulette_probabilities(fitness), [0.25] * 4, rtol=1e-6)
    counts = draw_counts(jax.random.key(7), jnp.full((4,), -jnp.inf), 20_000)
    assert chi_square(counts, [0.25] * 4) < CHI_SQUARE_999[3], counts


def test_elite_indices_best_first_and_nan_worst():
    fitness = jnp.array([0.5, jnp.nan, 3.0, -jnp.inf, -1.0, 2.0])
    np.testing.assert_array_equal(elite_indices(fitness, 3), [2, 5, 0])
    all_ranked = np.asarray(elite_indices(fitness, 6))
    np.testing.assert_array_equal(all_ranked[:4], [2, 5, 0, 4])
    assert set(all_ranked[4:].tolist()) == {1, 3}
    assert elite_indices(fitness.at[2].set(jnp.inf), 1)[0] == 5
    sanitized = sanitize_fitness(jnp.array([jnp.nan, jnp.inf, -1.0]))
    np.testing.assert_array_equal(sanitized, [-jnp.inf, -jnp.inf, -1.0])


# Next generation


def test_elites_survive_next_generation_unchanged():
    key_population, key_fitness, key_step = jax.random.split(jax.random.key(8), 3)
    population = jax.random.uniform(key_population, (32, 6))
    fitness = jax.random.normal(key_fitness, (32,)).at[7].set(jnp.nan).at[9].set(jnp.inf)
    params = GAConfig(population_size=32, num_elites=4, crossover_rate=1.0, mutation_rate=0.5,
                      mutation_scale=0.2, blx_alpha=0.5)
    offspring = next_generation(key_step, population, fitness, params, selection.roulette)
    order = np.argsort(-np.where(np.isfinite(fitness), fitness, -np.inf))
    assert offspring.shape == population.shape
    np.testing.assert_array_equal(offspring[:4], population[order[:4]])
    assert not {7, 9} & set(order[:4].tolist())
    assert not rows_found_in(offspring[4:], population).any()
    assert float(offspring.min()) >= 0.0 and float(offspring.max()) <= 1.0


def test_zero_rates_copy_parents_and_params_vmap_as_a_sweep():
    key_population, key_step = jax.random.split(jax.random.key(9))
    population = jax.random.uniform(key_population, (16, 5))
    fitness = sphere_fitness(population)
    params = GAConfig(
        population_size=16, num_elites=1,
        crossover_rate=jnp.array([0.0, 1.0]),
        mutation_rate=jnp.array([0.0, 1.0]),
        mutation_scale=jnp.array([0.1, 0.1]),
        blx_alpha=jnp.array([0.05, 0.05]),
    )
    step = lambda p: next_generation(key_step, population, fitness, p, selection.roulette)
    copies, blends = jax.vmap(step)(params)
    assert rows_found_in(copies, population).all()
    assert not rows_found_in(blends[1:], population).any()
    np.testing.assert_array_equal(copies[0], blends[0])


def make_evolve(population_size, num_genes, num_generations, num_elites, scheme="roulette"):
    @jax.jit
    def evolve(key, params):
        params = GAConfig(population_size=population_size, num_elites=num_elites,
                          selection=scheme, **params)
        key_init, key_run = jax.random.split(key)
        population = jax.random.uniform(key_init, (population_size, num_genes))

        def generation_step(population, generation):
            fitness = sphere_fitness(population)
            key_generation = jax.random.fold_in(key_run, generation)
            population = next_generation(key_generation, population, fitness, params,
                                         selection.get(params.selection))
            return population, jnp.max(fitness)

        return jax.lax.scan(generation_step, population, jnp.arange(num_generations))

    return evolve


@pytest.mark.parametrize("scheme, bound, measured", [
    ("roulette", 0.03, "measured 0.0083 for this key, 0.006-0.011 over keys 0-7"),
    ("tournament", 0.005, "measured 0.0010 for this key, 0.0004-0.0013 over keys 0-7"),
])
def test_ga_solves_sphere(scheme, bound, measured):
    evolve = make_evolve(population_size=64, num_genes=10, num_generations=200, num_elites=2,
                         scheme=scheme)
    population, best_per_generation = evolve(jax.random.key(10), {})
    best_distance = float(jnp.min(jnp.linalg.norm(population - 0.3, axis=1)))
    best = np.asarray(best_per_generation)
    assert best_distance < bound, f"best distance {best_distance:.4f}, {measured}"
    assert np.all(np.diff(best) >= 0), "elitism must make the best fitness non-decreasing"
    assert best[-1] > best[0] + 0.1


def test_same_key_same_population_different_key_differs():
    evolve = make_evolve(population_size=16, num_genes=4, num_generations=5, num_elites=1)
    first, _ = evolve(jax.random.key(11), {})
    again, _ = evolve(jax.random.key(11), {})
    other, _ = evolve(jax.random.key(12), {})
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)


# Pareto


def test_dominates():
    assert bool(dominates(jnp.array([2.0, 2.0]), jnp.array([1.0, 2.0])))
    assert not bool(dominates(jnp.array([2.0, 2.0]), jnp.array([2.0, 2.0])))
    assert not bool(dominates(jnp.array([3.0, 1.0]), jnp.array([1.0, 3.0])))


def test_non_dominated_mask():
    objectives = jnp.array(
        [[1.0, 3.0], [2.0, 2.0], [3.0, 1.0], [1.0, 1.0], [2.0, 2.0], [jnp.nan, 5.0], [jnp.inf, 9.0]]
    )
    expected = [True, True, True, False, True, False, False]
    np.testing.assert_array_equal(non_dominated_mask(objectives), expected)


def test_non_dominated_rank():
    objectives = jnp.array(
        [[3.0, 3.0], [2.0, 2.0], [1.0, 1.0], [3.0, 1.0], [1.0, 3.0], [jnp.nan, 0.0]]
    )
    np.testing.assert_array_equal(non_dominated_rank(objectives), [0, 1, 2, 1, 1, 3])
    np.testing.assert_array_equal(jax.jit(non_dominated_rank)(objectives[:5]), [0, 1, 2, 1, 1])
    chain = jnp.stack([jnp.arange(6.0), jnp.arange(6.0)], axis=1)
    np.testing.assert_array_equal(non_dominated_rank(chain), [5, 4, 3, 2, 1, 0])


def test_crowding_distance():
    objectives = jnp.array(
        [[4.0, 2.0], [0.5, 0.5], [0.0, 10.0], [jnp.nan, 1.0], [10.0, 0.0], [1.0, 6.0], [0.1, 0.9]]
    )
    rank = non_dominated_rank(objectives)
    np.testing.assert_array_equal(rank, [0, 1, 0, 2, 0, 0, 1])
    distance = np.asarray(crowding_distance(objectives, rank))
    np.testing.assert_allclose(distance[[0, 5]], [0.9 + 0.6, 0.4 + 0.8], rtol=1e-6)
    assert np.all(np.isinf(distance[[1, 2, 4, 6]]))
    assert distance[3] == 0.0


def test_hypervolume_2d():
    front = jnp.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]])
    assert float(hypervolume_2d(front, jnp.array([0.0, 0.0]))) == pytest.approx(6.0)
    extra = jnp.array([[1.0, 1.0], [-1.0, 5.0], [jnp.nan, 9.0], [2.0, 2.0]])
    noisy = jnp.concatenate([front, extra])
    assert float(hypervolume_2d(noisy[::-1], jnp.array([0.0, 0.0]))) == pytest.approx(6.0)
    assert float(hypervolume_2d(front, jnp.array([1.0, 1.0]))) == pytest.approx(1.0)
    assert float(hypervolume_2d(front, jnp.array([5.0, 5.0]))) == 0.0


def test_vega_select_blocks_use_their_own_objective():
    objectives = jnp.array(
        [
            [1.0, -jnp.inf, -jnp.inf],
            [2.0, -jnp.inf, -jnp.inf],
            [-jnp.inf, 5.0, -jnp.inf],
            [-jnp.inf, -jnp.inf, -3.0],
            [-jnp.inf, -jnp.inf, -1.0],
        ]
    )
    indices = np.asarray(vega_select(jax.random.key(13), objectives, 3001))
    assert indices.shape == (3001,)
    assert set(indices[:1000]) == {0, 1} and set(indices[1000:2000]) == {2}
    assert set(indices[2000:]) == {3, 4}
    assert np.sum(indices[:1000] == 1) > np.sum(indices[:1000] == 0)


def test_vega_parents_shuffle_the_shares_together_or_pair_them_in_blocks():
    # Roulette draws row 0 alone on objective 0 and row 1 alone on objective 1.
    objectives = jnp.array([[1.0, -jnp.inf], [-jnp.inf, 1.0], [-jnp.inf, -jnp.inf]])
    pairs = 400
    blocks = np.asarray(vega_parents(jax.random.key(3), objectives, pairs, "blocks"))
    shuffled = np.asarray(vega_parents(jax.random.key(4), objectives, pairs, "shuffled"))
    assert blocks.shape == shuffled.shape == (pairs, 2)
    assert np.all(blocks[:pairs // 2] == 0) and np.all(blocks[pairs // 2:] == 1)
    # The shares shuffled together: as many draws of each, pairs across them.
    assert np.sum(shuffled == 0) == np.sum(shuffled == 1) == pairs
    kept = shuffled[3 * pairs // 4:]  # the children kept beside a full archive
    assert 0.3 < np.mean(kept == 0) < 0.7
    assert np.any(shuffled[:, 0] != shuffled[:, 1])


def test_vega_runs_saved_before_the_mating_setting_resume_with_blocks():
    config = RunConfig(ga=GAConfig(population_size=8, algorithm="vega"), sim=None,
                       problem="sphere", objectives=("f1", "f2"))
    saved = config.to_dict()
    del saved["ga"]["vega_mating"]
    assert RunConfig.from_dict(saved).ga.vega_mating == "blocks"
    assert RunConfig.from_dict(config.to_dict()).ga.vega_mating == "shuffled"
    with pytest.raises(ValueError, match="unknown vega mating 'pairs'"):
        GAConfig(vega_mating="pairs")


def test_ga_does_not_import_mujoco():
    code = "import sys, pinojax.ga; print('mujoco' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False", result.stdout + result.stderr


def test_tournament_win_probabilities_follow_the_ranks():
    fitness = jnp.array([0.0, 1.0, 2.0, 3.0, jnp.nan, -jnp.inf])[:, None]  # (P, K=1)
    config = GAConfig(population_size=6, tournament_size=2)
    picks = np.asarray(selection.tournament(jax.random.key(14), fitness, 60000, config))
    counts = np.bincount(picks, minlength=6) / len(picks)
    # Size 2 with replacement: a genome with j genomes worse than it wins with probability
    # (2 j + 1) / 36; NaN and -inf rank equal and worst, so they win only when both entrants
    # are one of them (4 / 36).
    assert counts[3] == pytest.approx(11 / 36, abs=0.01)
    assert counts[0] == pytest.approx(5 / 36, abs=0.01)
    assert np.all(np.diff(counts[:4]) > 0)
    assert counts[4] + counts[5] == pytest.approx(4 / 36, abs=0.005)
