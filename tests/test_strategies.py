"""The evolution strategies (`pinojax.ga.strategies`) on test functions that need no MuJoCo."""

import csv

import jax
import numpy as np
import pytest

from pinojax import cli
from pinojax.config import GAConfig, RunConfig
from pinojax.evolve import make_evolve
from pinojax.problems.functions import rastrigin, sphere
from pinojax import problems

pytest.importorskip("evosax")

GENERATIONS, POP, SEEDS = 100, 32, 4
F = RunConfig(problem="sphere", objectives=("f",))


def _best_values(problem, algorithm, generations=GENERATIONS):
    """Best f of SEEDS runs of `algorithm` (P = POP, `generations`), one program for all."""
    ga = GAConfig(population_size=POP, algorithm=algorithm, selection="tournament")
    evolve = jax.jit(jax.vmap(make_evolve(problem, generations), in_axes=(0, None)))
    states, _ = evolve(jax.random.split(jax.random.key(0), SEEDS), ga)
    return -np.asarray(states.best_fitness[:, 0])


def _random_search(problem, evaluations, seed=0):
    genes = jax.random.uniform(jax.random.key(seed), (evaluations, problem.genome.size))
    return float(np.min(np.asarray(problem.value(genes))))


# The quality each strategy reaches on the 10-D sphere in 100 generations of 32 (3200
# evaluations), in every one of 4 seeds; uniform random search's best of 3200 is 10-60
# (15.1 for the draw of experiments/analysis/optimizers.py --functions, in float32).
# OpenAI-ES keeps its sigma (0.1 of the gene box, about 1 in x) and so stops near f = 1;
# PGPE's per-gene sigma shrinks slowly from it; SNES and CMA-ES adapt theirs and converge.
SPHERE = {"es": 3.0, "openai_es": 3.0, "pgpe": 1.0, "snes": 1e-3, "cma_es": 1e-3}


@pytest.mark.parametrize("algorithm", list(SPHERE))
def test_a_strategy_reaches_its_quality_on_the_sphere(algorithm):
    problem = sphere(F)
    best = _best_values(problem, algorithm)
    random = _random_search(problem, GENERATIONS * POP)
    assert random > 5.0
    assert np.all(best < SPHERE[algorithm]), (algorithm, best)
    assert np.all(best < random / 10), (algorithm, best, random)


def test_cma_es_beats_random_search_on_rastrigin():
    problem = rastrigin(F)
    best = _best_values(problem, "cma_es")
    random = _random_search(problem, GENERATIONS * POP)
    assert np.median(best) < random / 4, (best, random)


def _history(folder):
    with open(folder / "history.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


@pytest.mark.slow  # three runs through the command line: deselect with -m "not slow"
@pytest.mark.parametrize("algorithm", ["es", "pgpe", "cma_es"])
def test_a_strategy_run_resumes_exactly(algorithm, tmp_path):
    plugin = ["--problem", "sphere"]
    flags = [*plugin, "--pop", "8", "--algorithm", algorithm,
             "--checkpoint-every", "2", "--no-progress", "--no-compile-cache"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    # Five generations: the split run stops off the checkpoint cadence (at 3), and the resumed
    # one saves on it (at 4) and at its end
    assert cli.coevolve_main([*flags, "--generations", "5", "--out", str(whole)]) == 0
    assert cli.coevolve_main([*flags, "--generations", "3", "--out", str(split)]) == 0
    # (a problem with presets of its own, named again on the resume's command line)
    assert cli.coevolve_main(["--resume", str(split), *plugin, "--generations", "5",
                              "--no-progress", "--no-compile-cache"]) == 0
    rows = _history(whole)
    assert len(rows) == 5 and rows == _history(split)
    # The strategy improves on the random first generation
    assert float(rows[-1]["fitness/best"]) > float(rows[0]["fitness/best"])
    assert (whole / "best" / "genome.json").read_text() == (
        split / "best" / "genome.json").read_text()
    assert problems.load_config(whole).ga.algorithm == algorithm


@pytest.mark.parametrize("flags, message", [
    (["--algorithm", "openai_es", "--pop", "9"], "population must be even"),
    (["--algorithm", "snes", "--es-sigma", "0"], "es_sigma must be a number"),
    (["--algorithm", "es2"], "unknown algorithm"),
])
def test_bad_strategy_settings_are_one_line_errors(flags, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "sphere", *flags, "--out", str(tmp_path / "run"),
                           "--no-progress"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run").exists()


def test_a_strategy_without_evosax_is_a_one_line_error(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(__import__("sys").modules, "evosax", None)  # import evosax fails
    monkeypatch.setitem(__import__("sys").modules, "evosax.algorithms", None)
    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "sphere", "--algorithm", "snes", "--pop", "8",
                           "--generations", "2",
                           "--out", str(tmp_path / "run"), "--no-progress"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "pip install 'pinojax[es]'" in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run").exists()
