"""The island model (`--islands K`): which genomes migrate, that no migration is `--seeds K`,
and that a run of islands resumes exactly."""

import csv
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import cli, evolve
from pinojax.config import GAConfig
from pinojax import problems
from test_algorithms import Noisy


def _states(ga, generation):
    """Three islands of five genomes (genes (island, row)), one elite each, at `generation`."""
    seeds, size = 3, 5
    population = jnp.stack(jnp.meshgrid(jnp.arange(seeds), jnp.arange(size), indexing="ij"),
                           axis=-1).astype(jnp.float64)
    # The parents' fitness: island 2's elite (row 0) was chosen with 10, more than any row
    # scores this generation, so it is island 2's best by the fitness the GA keeps.
    parents = jnp.array([[0.0, 1.0, 0.5, 0.2, 0.1], [3.0, 0.0, 0.0, 0.0, 0.0],
                         [10.0, 0.0, 0.0, 0.0, 0.0]])[..., None]
    keys = jax.vmap(jax.random.key)(jnp.arange(seeds))
    states = jax.vmap(lambda k: evolve.init_state(k, size, 2, 1, ga))(keys)
    return dataclasses.replace(states, population=population, fitness=parents,
                               generation=jnp.full(seeds, generation, jnp.int32))


EVALUATED = jnp.array([[0.0, 0.9, 0.3, 0.2, 0.5],     # elite row 0 re-scored lowest
                       [0.4, 0.1, 0.8, 0.05, 0.6],
                       [0.2, 0.7, 0.1, 0.3, 0.25]])[..., None]


def test_migration_moves_each_islands_best_into_the_next_islands_worst_newborn():
    ga = GAConfig(population_size=5, num_elites=1, migrate_every=5)
    states = _states(ga, generation=4)  # the fifth evaluated generation: due
    metrics = {"score": EVALUATED[..., 0]}
    moved, fitness, moved_metrics = evolve.migrate(states, EVALUATED, metrics, ga)
    # Kept fitness: island 0's elite keeps 1.0 (its parents' best), island 1's 3.0, island 2's
    # 10.0, so each island's best is its elite (row 0) with that fitness.
    # The worst newborn (rows 1-4): island 0 row 3 (0.2 < 0.3 < 0.5 < 0.9), island 1 row 3,
    # island 2 row 2. Island i receives from island i - 1 (island 0 from island 2).
    expected = {0: (3, (2, 0), 10.0), 1: (3, (0, 0), 1.0), 2: (2, (1, 0), 3.0)}
    for island, (row, genes, value) in expected.items():
        np.testing.assert_array_equal(np.asarray(moved.population[island, row]), genes)
        assert float(fitness[island, row, 0]) == value
        assert float(moved_metrics["score"][island, row]) == float(
            EVALUATED[genes[0], genes[1], 0])  # its episode's metrics travel with it
        others = np.arange(5) != row
        np.testing.assert_array_equal(np.asarray(moved.population[island])[others],
                                      np.asarray(states.population[island])[others])
        np.testing.assert_array_equal(np.asarray(fitness[island])[others],
                                      np.asarray(EVALUATED[island])[others])
    assert float(fitness[0, 0, 0]) == 0.0  # the elite row, worst as re-scored, is never replaced

    not_due = _states(ga, generation=3)
    same, fitness, _ = evolve.migrate(not_due, EVALUATED, metrics, ga)
    np.testing.assert_array_equal(np.asarray(same.population), np.asarray(not_due.population))
    np.testing.assert_array_equal(np.asarray(fitness), np.asarray(EVALUATED))


def _run(ga, generations=8, seeds=3):
    problem = Noisy()
    keys = jax.vmap(jax.random.key)(jnp.arange(seeds))
    states = jax.vmap(lambda k: evolve.init_state(k, 8, problem.genome.size, 1, ga))(keys)
    step = jax.jit(lambda s: evolve.seeds_generation_step(s, ga, problem=problem))
    for _ in range(generations):
        states, _ = step(states)
    return np.asarray(states.population)


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_islands_without_migration_are_the_seeds():
    seeds = cli.parse_coevolve(["--seeds", "3"]).config
    args = cli.parse_coevolve(["--islands", "3", "--migrate-every", "0"])
    islands = cli.with_islands(args.config, args.islands, migrate_every_given=True)
    assert islands == seeds
    # a migration never due leaves the run as it was; one every 2 generations changes it
    plain = _run(GAConfig(population_size=8))
    np.testing.assert_array_equal(_run(GAConfig(population_size=8, migrate_every=1000)), plain)
    assert not np.array_equal(_run(GAConfig(population_size=8, migrate_every=2)), plain)
    default = cli.parse_coevolve(["--islands", "4"])
    assert cli.with_islands(default.config, 4).ga.migrate_every == cli.ISLAND_MIGRATE_EVERY


@pytest.mark.parametrize("flags, message", [
    (["--islands", "1"], "--islands must be at least 2"),
    (["--islands", "2", "--seeds", "2"], "not both"),
    (["--islands", "2", "--algorithm", "vega", "--objectives", "f1,f2"], "need --algorithm ga"),
    (["--migrate-every", "3"], "need two or more populations"),
])
def test_bad_island_settings_are_one_line_errors(flags, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "zdt_problem:make", "--objectives", "f1", *flags,
                           "--out", str(tmp_path / "run"), "--no-progress"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run").exists()


def _history(folder):
    with open(folder / "history.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow  # three runs through the command line: deselect with -m "not slow"
def test_a_run_of_islands_resumes_exactly(tmp_path):
    flags = ["--problem", "zdt_problem:make", "--objectives", "f1", "--pop", "8",
             "--islands", "3", "--migrate-every", "2", "--no-progress", "--no-compile-cache"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    assert cli.coevolve_main([*flags, "--generations", "6", "--out", str(whole)]) == 0
    assert cli.coevolve_main([*flags, "--generations", "3", "--out", str(split)]) == 0
    assert cli.coevolve_main(["--resume", str(split), "--problem", "zdt_problem:make",
                              "--generations", "6", "--no-progress", "--no-compile-cache"]) == 0
    config = problems.load_config(whole, problem="zdt_problem:make")
    assert config.seeds == 3 and config.ga.migrate_every == 2
    assert _history(whole) != [] and [
        {k: v for k, v in row.items() if k != "wall_s"} for row in _history(whole)
    ] == [{k: v for k, v in row.items() if k != "wall_s"} for row in _history(split)]
    assert (whole / "best" / "genome.json").read_text() == (
        split / "best" / "genome.json").read_text()
