"""MAP-Elites (`pinojax.ga.map_elites`): cells and replacement against a NumPy oracle, the exact
resume of a map run, and a tiny map run of the biped through the command line."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import cli, problems
from pinojax.config import GAConfig
from pinojax.ga import map_elites
from pinojax.problems.coevolution import PAPER_BODY_M
from pinojax.problems.coevolution.body_map import DESCRIPTOR_BOUNDS, body_descriptors

ROOT = Path(__file__).resolve().parents[1]
BOUNDS = ((-1.0, 3.0), (0.0, 1.0))
SHAPE = (4, 3)


def oracle_cells(descriptors, bounds, shape):
    out = []
    for d in descriptors:
        index = []
        for k in range(2):
            low, high = bounds[k]
            scaled = (d[k] - low) / (high - low)
            i = math.floor(scaled * shape[k]) if math.isfinite(scaled) else 0
            index.append(min(max(i, 0), shape[k] - 1))
        out.append(index[0] * shape[1] + index[1])
    return np.array(out)


def oracle_insert(repertoire, genomes, fitness, where):
    """One genome at a time, in row order: it takes its cell when strictly better."""
    out = {k: np.array(v) for k, v in repertoire.items()}
    for i, c in enumerate(where):
        f = fitness[i, 0]
        if np.isfinite(f) and (not out["filled"][c] or f > out["fitness"][c, 0]):
            out["genomes"][c], out["fitness"][c], out["filled"][c] = genomes[i], fitness[i], True
    return out


def test_cells_match_the_oracle_with_edges_and_outsiders():
    rng = np.random.default_rng(0)
    descriptors = rng.uniform(-2.0, 4.0, (200, 2)).astype(np.float32)
    descriptors[:4] = [[-1.0, 0.0], [3.0, 1.0], [0.0, 1 / 3], [np.nan, 0.5]]  # edges, NaN
    got = np.asarray(map_elites.cells(jnp.asarray(descriptors), BOUNDS, SHAPE))
    np.testing.assert_array_equal(got, oracle_cells(descriptors, BOUNDS, SHAPE))
    assert got[0] == 0 and got[1] == SHAPE[0] * SHAPE[1] - 1


@pytest.mark.parametrize("seed", range(5))
def test_insertion_matches_the_oracle_over_generations(seed):
    rng = np.random.default_rng(seed)
    ga = GAConfig(population_size=16, algorithm="map_elites", map_shape=SHAPE)
    repertoire = map_elites.init(16, 3, 2, jnp.float32, ga)
    expected = {k: np.asarray(v) for k, v in repertoire.items()}
    for _ in range(4):
        genomes = rng.uniform(size=(16, 3)).astype(np.float32)
        # Few distinct values: ties within a cell and with what a cell holds
        fitness = rng.integers(0, 4, (16, 2)).astype(np.float32)
        fitness[rng.uniform(size=16) < 0.2, 0] = rng.choice([-np.inf, np.nan, np.inf])
        descriptors = rng.uniform(-1.5, 3.5, (16, 2)).astype(np.float32)
        where = map_elites.cells(jnp.asarray(descriptors), BOUNDS, SHAPE)
        solved = jnp.asarray(fitness[:, 0] > 2)
        repertoire = map_elites.insert(repertoire, jnp.asarray(genomes), jnp.asarray(fitness),
                                       where, jnp.asarray(descriptors), solved)
        expected = oracle_insert(expected, genomes, fitness, np.asarray(where))
        for name in ("genomes", "fitness", "filled"):
            np.testing.assert_array_equal(np.asarray(repertoire[name]), expected[name])
    assert np.asarray(repertoire["filled"]).any()
    summary = map_elites.summary(repertoire)
    filled = expected["filled"]
    assert float(summary["map/qd_score"]) == float(expected["fitness"][filled, 0].sum())
    assert float(summary["map/coverage"]) == pytest.approx(filled.mean())
    # A cell's flag is its genome's: genomes of fitness 3 solved
    np.testing.assert_array_equal(np.asarray(repertoire["solved"])[filled],
                                  expected["fitness"][filled, 0] > 2)


def test_parents_come_from_filled_cells_only():
    filled = jnp.array([False, True, False, True, False])
    pairs = np.asarray(map_elites.parents(jax.random.key(1), filled, 4, 500))
    assert set(np.unique(pairs)) == {1, 3}
    # With no cell filled, from the fallback rows (the evaluated population) after the cells
    none = np.asarray(map_elites.parents(jax.random.key(1), jnp.zeros(5, bool), 4, 500))
    assert set(np.unique(none)) == {5, 6, 7, 8}


def test_the_body_descriptors_place_the_paper_body():
    leg, share = np.asarray(body_descriptors(jnp.asarray(PAPER_BODY_M)))
    assert leg == pytest.approx(0.1309 + 0.0726) and share == pytest.approx(0.1309 / 0.2035)
    corner = np.asarray(body_descriptors(jnp.asarray([0.0, 0.24, 0.04])))
    assert DESCRIPTOR_BOUNDS[1][1] == pytest.approx(corner[1])


def _history(folder):
    with open(folder / "history.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def test_a_map_run_resumes_exactly(tmp_path):
    plugin = ["--problem", "sphere"]
    flags = [*plugin, "--pop", "8", "--algorithm", "map_elites", "--map-shape", "3", "4",
             "--checkpoint-every", "2", "--no-progress", "--no-compile-cache"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    assert cli.coevolve_main([*flags, "--generations", "5", "--out", str(whole)]) == 0
    assert cli.coevolve_main([*flags, "--generations", "3", "--out", str(split)]) == 0
    assert cli.coevolve_main(["--resume", str(split), *plugin, "--generations", "5",
                              "--no-progress", "--no-compile-cache"]) == 0
    rows = _history(whole)
    assert len(rows) == 5 and rows == _history(split)
    coverage = [float(r["map/coverage"]) for r in rows]
    assert coverage == sorted(coverage) and 0 < coverage[-1] <= 1
    assert float(rows[-1]["map/qd_score"]) >= float(rows[0]["map/qd_score"])
    assert "map/solved_cells" not in rows[0]  # sphere says nothing of solving
    config = problems.load_config(whole)
    assert config.ga.algorithm == "map_elites" and config.ga.map_shape == (3, 4)


def test_a_problem_without_descriptors_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "zdt_problem:make", "--objectives", "f1", "--pop", "8",
                           "--algorithm", "map_elites", "--generations", "1",
                           "--out", str(tmp_path / "run"), "--no-progress"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "needs a problem that gives descriptors" in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "run").exists()


def test_a_bad_map_shape_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "sphere", "--algorithm", "map_elites",
                           "--map-shape", "0", "4", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "map_shape" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow  # two processes: a compiled biped generation step and its results
def test_a_tiny_map_run_of_the_biped_through_the_command_line(tmp_path):
    out = tmp_path / "map"
    done = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "coevolve.py"), "--algorithm", "map_elites",
         "--pop", "8", "--generations", "2", "--map-shape", "3", "3", "--episode-s", "0.3",
         "--timestep-s", "0.002", "--solver-iterations", "4", "--best-candidates", "1",
         "--no-progress", "--no-render", "--out", str(out)],
        capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = _history(out)
    assert len(rows) == 2
    assert {"map/qd_score", "map/coverage", "map/filled", "map/solved_cells"} <= set(rows[0])
    assert 0 < float(rows[-1]["map/coverage"]) <= 1
    assert float(rows[-1]["map/solved_cells"]) == 0  # no walk in 0.3 s
    # The results side: map.csv has a row per filled cell and one for the paper's body (in a
    # process of its own, in the run's float32 as the run's checkpoint is)
    done = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "analysis" / "body_map.py"), str(out),
         "--out", str(tmp_path / "results"), "--no-replay", "--mark", f"best={out}"],
        capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(tmp_path / "results" / "map.csv", newline="") as f:
        cells = list(csv.DictReader(f))
    filled = [c for c in cells if c["walk"] != ""]
    assert len(filled) == round(float(rows[-1]["map/filled"])) > 0
    assert sum(c["paper"] == "True" for c in cells) == 1
    assert {"leg_m", "thigh_share", "walks", "distance_m"} <= set(cells[0])
    assert (tmp_path / "results" / "map.png").stat().st_size > 0
