"""The evolution algorithms (ga, vega, nsga2) on benchmark functions: Pareto sorting and the
hypervolume against independent oracles, the archive's invariants, progress on ZDT1, the
degenerate fronts, and elites that keep their fitness under a noisy evaluation."""

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest

from pinojax import evolve
from pinojax.problems import Problem
from pinojax.config import GAConfig
from pinojax.ga import algorithms, hypervolume_2d, non_dominated_mask, non_dominated_rank
from zdt_problem import ZDT1

ZDT1_OPTIMUM = 2.0 / 3.0  # hypervolume of the true front above (-1, -1)


def brute_force_ranks(points: np.ndarray) -> np.ndarray:
    """Front index of each row by peeling, with O(n^2) pairwise dominance per front."""
    ranks = np.full(len(points), -1)
    remaining = set(range(len(points)))
    front = 0
    while remaining:
        current = {i for i in remaining if not any(
            np.all(points[j] >= points[i]) and np.any(points[j] > points[i])
            for j in remaining)}
        for i in current:
            ranks[i] = front
        remaining -= current
        front += 1
    return ranks


@pytest.mark.parametrize("seed", range(6))
def test_non_dominated_sorting_equals_brute_force_with_ties_and_duplicates(seed):
    rng = np.random.default_rng(seed)
    objectives = rng.integers(0, 4, size=(30, 1 + seed % 3)).astype(np.float32)  # many ties
    objectives[5] = objectives[3]  # an exact duplicate
    ranks = np.asarray(non_dominated_rank(jnp.asarray(objectives)))
    np.testing.assert_array_equal(ranks, brute_force_ranks(objectives))
    np.testing.assert_array_equal(np.asarray(non_dominated_mask(jnp.asarray(objectives))),
                                  ranks == 0)


@pytest.mark.parametrize("seed", range(6))
def test_hypervolume_equals_moocore(seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 1.0, size=(1 + 7 * seed, 2))
    if seed % 2:  # a front proper: no point dominates another
        x = np.sort(points[:, 0])
        points = np.stack([x, 1.0 - np.sqrt(x)], axis=1)
    reference = np.array([-0.1, -0.2])
    ours = float(hypervolume_2d(jnp.asarray(points), jnp.asarray(reference)))
    # moocore minimizes: negate both the points and the reference
    assert ours == pytest.approx(float(moocore.hypervolume(-points, ref=-reference)), rel=1e-5)


@pytest.mark.parametrize("seed", range(4))
def test_the_archive_holds_no_dominated_point_and_respects_its_size(seed):
    rng = np.random.default_rng(seed)
    genomes = jnp.asarray(rng.uniform(size=(40, 3)), jnp.float32)
    fitness = np.round(rng.uniform(size=(40, 2)), 1).astype(np.float32)  # ties
    fitness[7] = -np.inf                        # a quarantined genome
    genomes = genomes.at[9].set(genomes[8])     # a repeated genome
    fitness[9] = fitness[8]
    size = 5
    kept_genomes, kept = (np.asarray(x) for x in
                          algorithms.pareto_archive(genomes, jnp.asarray(fitness), size))
    occupied = np.all(np.isfinite(kept), axis=1)
    assert kept.shape == (size, 2) and 1 <= occupied.sum() <= size
    assert np.all(occupied[:occupied.sum()])  # the kept rows come first
    kept, kept_genomes = kept[occupied], kept_genomes[occupied]
    front = np.asarray(non_dominated_mask(jnp.asarray(fitness)))
    for row in kept:  # every kept point is non-dominated among all candidates
        assert any(np.array_equal(row, fitness[i]) for i in np.flatnonzero(front))
    assert len({tuple(g) for g in kept_genomes}) == len(kept_genomes)  # no repeats
    if front.sum() <= size:  # everything on the front fits, then all of it is kept
        assert len(kept) == len({tuple(g) for g in np.asarray(genomes)[front]})


@pytest.fixture(scope="module")
def zdt1_runs():
    """Two seeds of VEGA and of NSGA-II on ZDT1: population 40, 100 generations (4000
    evaluations each)."""
    problem = ZDT1()
    keys = jax.vmap(jax.random.key)(jnp.arange(2))
    out = {}
    for name in ("vega", "nsga2"):
        ga = GAConfig(population_size=40, algorithm=name, mutation_rate=0.1)
        evolve_fn = jax.jit(jax.vmap(evolve.make_evolve(problem, 100), in_axes=(0, None)))
        out[name] = jax.device_get(evolve_fn(keys, ga))
    return out


@pytest.mark.parametrize("name, fraction", [("vega", 0.65), ("nsga2", 0.9)])
def test_vega_and_nsga2_approach_the_zdt1_front(zdt1_runs, name, fraction):
    """Measured (2 seeds, 4000 evaluations): VEGA reaches 0.50 of 0.667, NSGA-II 0.64."""
    state, log = zdt1_runs[name]
    hypervolume = np.asarray(log["pareto/hypervolume"])  # (seeds, generations)
    assert np.all(hypervolume[:, -1] >= fraction * ZDT1_OPTIMUM), hypervolume[:, -1]
    assert np.all(hypervolume[:, -1] > hypervolume[:, 0])
    sizes = np.asarray(log["pareto/front_size"])
    assert np.all(sizes >= 1) and np.all(sizes <= state.archive["fitness"].shape[1])
    # The archive after the last generation holds only mutually non-dominated points.
    for seed in range(2):
        front = state.archive["fitness"][seed]
        front = front[np.all(np.isfinite(front), axis=1)]
        assert np.all(np.asarray(non_dominated_mask(jnp.asarray(front))))


def test_vega_keeps_its_archive_in_the_population(zdt1_runs):
    state, _ = zdt1_runs["vega"]
    for seed in range(2):
        archive = state.archive["genomes"][seed][np.all(
            np.isfinite(state.archive["fitness"][seed]), axis=1)]
        np.testing.assert_array_equal(state.population[seed][:len(archive)], archive)


class Flat(ZDT1):
    """Degenerate objectives: every genome scores the same (`equal`) or both objectives are
    the same function, so the front is a single point."""

    def __init__(self, kind):
        super().__init__()
        self.kind = kind

    def evaluate(self, population, conditions=None):
        x = population[:, :1]
        f = jnp.zeros_like(x) if self.kind == "equal" else x
        return {"f": jnp.concatenate([f, f], axis=1)}


@pytest.mark.parametrize("kind, algorithm", [("equal", "vega"), ("single", "vega"),
                                             ("equal", "nsga2")])
def test_degenerate_fronts_run_without_a_crash(kind, algorithm):
    ga = GAConfig(population_size=8, algorithm=algorithm)
    state, log = jax.jit(evolve.make_evolve(Flat(kind), 4))(jax.random.key(0), ga)
    assert np.all(np.isfinite(np.asarray(state.population)))
    assert np.all((np.asarray(state.population) >= 0) & (np.asarray(state.population) <= 1))
    sizes = np.asarray(log["pareto/front_size"])
    # all-equal: one point (repeats of it count once in VEGA's archive, all in NSGA-II's
    # front); correlated: one best genome
    assert np.all(sizes >= 1), sizes
    assert np.all(np.isfinite(np.asarray(log["pareto/hypervolume"])))


class Noisy(Problem):
    """A one-objective problem whose score moves from generation to generation: the mean of
    the genes plus a random offset of the generation's conditions (like a push)."""

    name = "noisy"
    objectives = ("score",)
    hypervolume_reference = (0.0,)

    def __init__(self):
        from pinojax.genome import GenomeLayout, Segment
        self.genome = GenomeLayout((Segment("x", 4, 0.0, 1.0, "-", "genes"),))

    def sample_conditions(self, key, count):
        return jax.random.uniform(key, (count,), minval=-0.2, maxval=0.2)

    def evaluate(self, population, conditions):
        return {"score": jnp.mean(population, axis=1) + conditions}

    def fitness(self, metrics):
        return metrics["score"][:, None]

    def summary(self, fitness, metrics, population):
        return {}

    def write_solution(self, folder, genes, fitness, *, seed):
        return {}


@pytest.mark.parametrize("reevaluate", [False, True])
def test_elites_keep_their_fitness_unless_reevaluated(reevaluate):
    ga = GAConfig(population_size=16, num_elites=2, reevaluate_elites=reevaluate)
    _, log = jax.jit(evolve.make_evolve(Noisy(), 40))(jax.random.key(1), ga)
    best = np.asarray(log["fitness/best"])
    drops = int(np.sum(best[1:] < best[:-1]))
    if reevaluate:
        assert drops > 0  # the same elite scores anew under each generation's noise
    else:
        assert drops == 0


def test_the_knee_point_is_the_most_balanced_member_of_the_front():
    from pinojax.io.results import knee_index
    l_shape = np.array([[0.0, 20.0], [0.02, 3.0], [0.7, 0.5], [1.2, 0.1]])
    assert knee_index(l_shape) == 2  # not an extreme, though (1.2, 0.1) is nearest the ideal
    x = np.linspace(0.0, 1.0, 11)
    convex = np.stack([x, 1.0 - x**2], axis=1)
    assert knee_index(convex) == 6  # scaled min(x, 1 - x^2) is largest at x = 0.6
    assert knee_index(np.array([[1.0, 2.0]])) == 0  # a front of one


def test_seeds_run_independently_in_one_program():
    """`seeds_generation_step` of two seeds (one evaluation of both populations, the random
    conditions of each seed reordered to the genome-major batch) equals each seed run alone."""
    problem, ga = Noisy(), GAConfig(population_size=8)
    keys = jax.vmap(jax.random.key)(jnp.arange(2))
    states = jax.vmap(lambda k: evolve.init_state(k, 8, problem.genome.size, 1, ga))(keys)
    single = evolve.init_state(jax.random.key(0), 8, problem.genome.size, 1, ga)
    both = jax.jit(lambda s: evolve.seeds_generation_step(s, ga, problem=problem))
    alone = jax.jit(lambda s: evolve.generation_step(s, ga, problem=problem))
    for _ in range(3):
        states, metrics = both(states)
        single, single_metrics = alone(single)
        assert float(metrics["fitness/mean"][0]) == pytest.approx(
            float(single_metrics["fitness/mean"]), rel=1e-9)
        assert float(metrics["fitness/mean"][0]) != float(metrics["fitness/mean"][1])
    np.testing.assert_allclose(np.asarray(states.population[0]), np.asarray(single.population),
                               rtol=1e-9)


@pytest.mark.parametrize("algorithm", ["vega", "nsga2"])
def test_a_front_holds_each_design_once(algorithm):
    """With neither crossover nor mutation every child copies a parent, so the population
    fills with repeats of a few designs: the front an algorithm keeps holds each design once,
    the history's front size counts designs, and NSGA-II's parents stay the 16 distinct
    designs it started from (copies rank after every distinct design)."""
    ga = GAConfig(population_size=16, algorithm=algorithm, crossover_rate=0.0,
                  mutation_rate=0.0)
    state, log = jax.device_get(jax.jit(evolve.make_evolve(ZDT1(), 8))(jax.random.key(1), ga))
    assert len({tuple(g) for g in state.population}) < 16  # repeats did arise
    genomes, fitness = algorithms.get(algorithm).front(state.archive)
    assert len(genomes) >= 1 and len({tuple(g) for g in genomes}) == len(genomes)
    assert np.all(np.asarray(non_dominated_mask(jnp.asarray(fitness))))
    last = int(np.asarray(log["pareto/front_size"])[-1])
    assert last == len(genomes)
    if algorithm == "nsga2":  # 16 distinct designs from the start, all kept as parents
        assert len({tuple(g) for g in state.archive["genomes"]}) == 16


def test_first_occurrences_keeps_each_row_once():
    from pinojax.ga.pareto import first_occurrences

    genomes = jnp.asarray([[0.1, 0.2], [0.3, 0.4], [0.1, 0.2], [0.5, 0.5], [0.3, 0.4]])
    np.testing.assert_array_equal(np.asarray(first_occurrences(genomes)),
                                  [True, True, False, True, False])
