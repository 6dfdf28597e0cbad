"""The co-evolution run end to end: determinism, resume, the run folder, and bad input."""

import csv
import dataclasses
import json
import shutil
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from conftest import load_experiment
from pinojax import cli, jax_setup, problems, runner
from pinojax.config import GAConfig, RunConfig
from pinojax.engine.sim_config import SimConfig
from pinojax.io import results
from pinojax.io.checkpoint import Checkpointer

# Four solver iterations: MJX and the C engine then converge to the same step, so the native
# replay tests (test_show) can ask for agreement to rounding.
TINY = RunConfig(
    problem="coevolution", objectives=("walk",), ga=GAConfig(population_size=8), generations=4,
    # No pushes: the fitness of the best genome is then that of its recorded episode (evolution's
    # pushes are not applied to the recording; see SimConfig.push_max_m_s).
    sim=SimConfig(timestep_s=0.002, episode_s=0.3, solver_iterations=4,
                  line_search_iterations=8, push_max_m_s=0.0),
    checkpoint_every=1, preset="quick")

FITNESS_COLUMNS = ("fitness/best", "fitness/mean", "fitness/std", "episode/distance_best_m")


# Whole runs and their compiles: deselect with -m "not slow".
pytestmark = pytest.mark.slow


def read_history(folder):
    with open(folder / "history.csv", newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def final_state(folder, config):
    problem = problems.make(config)
    template = runner.initial_state(config, problem)
    metadata = config.fingerprint(problem.fingerprint())
    return Checkpointer(folder, metadata).restore(template)[1]


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs") / "full"
    runner.run(TINY, folder, problem=problems.make(TINY), progress=False, log=lambda *_: None)
    return folder


def test_run_writes_every_file(full_run):
    for name in ("config.json", "history.csv", "best/genome.json", "best/robot.xml",
                 "best/trajectory.npz", "figures/fitness.png", "figures/morphology.png"):
        assert (full_run / name).is_file() and (full_run / name).stat().st_size > 0, name
    assert len(read_history(full_run)) == TINY.generations
    assert sorted(int(p.name) for p in (full_run / "checkpoints").iterdir())[-1] == 4


def test_robot_xml_compiles_with_the_decoded_lengths(full_run):
    best = json.loads((full_run / "best" / "genome.json").read_text())
    model = mujoco.MjModel.from_xml_path(str(full_run / "best" / "robot.xml"))
    lengths = best["lengths_m"]
    thigh = model.geom(model.geom("l_thigh").id)
    assert thigh.size[1] * 2 == pytest.approx(lengths["thigh"], rel=1e-9)
    upper = model.body("upper_body").id
    assert model.body_mass[upper] == pytest.approx(4.557 * lengths["upper_body"], rel=1e-9)
    assert lengths["upper_body"] + 2 * (lengths["thigh"] + lengths["shank"]) == pytest.approx(1.074)
    assert best["decoded"]["thigh_m"][0] == pytest.approx(lengths["thigh"])


def test_best_is_the_candidate_whose_replays_score_best(full_run, capsys):
    rows = read_history(full_run)
    best = json.loads((full_run / "best" / "genome.json").read_text())
    with open(full_run / "best" / "selection.csv", newline="") as f:
        candidates = list(csv.DictReader(f))
    assert 1 < len(candidates) <= TINY.best_candidates
    # The evolution's best comes first, with the best fitness of the history.
    assert candidates[0]["source"] == "best"
    assert float(candidates[0]["batch_walk"]) == pytest.approx(
        max(r["fitness/best"] for r in rows), rel=1e-12)
    assert len({(c["seed"], c["source"], c["row"]) for c in candidates}) == len(candidates)
    # best/ is the candidate whose worse replay (alone in MJX, in the C engine) scored best,
    # and it holds the score of its MJX episode alone.
    alone = [float(c["alone_walk"]) for c in candidates]
    native = [float(c["native_walk"]) if c["native_walk"] else None for c in candidates]
    assert native[int(np.argmax(alone))] is not None  # the best alone was replayed natively
    worse = [min(a, n) for a, n in zip(alone, native) if n is not None]
    assert [c["chosen"] for c in candidates].count("1") == 1
    chosen = next(c for c in candidates if c["chosen"] == "1")
    assert min(float(chosen["alone_walk"]), float(chosen["native_walk"])) == max(worse)
    # A candidate not replayed natively could not have won: its score alone is lower, or equal
    # and it comes after the chosen one (a tie goes to the earlier candidate).
    index = candidates.index(chosen)
    assert all(a < max(worse) or (a == max(worse) and i > index)
               for i, (a, n) in enumerate(zip(alone, native)) if n is None)
    assert best["fitness"] == best["episode"]["fitness"] == best["objectives"]["walk"]
    assert best["fitness"] == pytest.approx(float(chosen["alone_walk"]), rel=1e-12)
    assert best["evolution_fitness"]["walk"] == pytest.approx(float(chosen["batch_walk"]))
    # Unpushed and in float64, a genome scores alone as it did in its batch.
    np.testing.assert_allclose(alone, [float(c["batch_walk"]) for c in candidates], rtol=1e-9)
    # The command line's summary says which candidate best/ is.
    cli._print_summary(full_run, problems.load_config(full_run))
    origin = ("the evolution's best" if chosen["source"] == "best"
              else f"row {chosen['row']} of the final population")
    assert (f"best/ is {origin} of seed 0, chosen among {len(candidates)} candidates"
            in capsys.readouterr().out)


def test_same_seed_same_run(full_run, tmp_path):
    runner.run(TINY, tmp_path / "again", problem=problems.make(TINY), progress=False, log=lambda *_: None)
    a, b = read_history(full_run), read_history(tmp_path / "again")
    for column in FITNESS_COLUMNS:
        assert [r[column] for r in a] == [r[column] for r in b]


def test_resume_equals_uninterrupted(full_run, tmp_path, capsys):
    half = dataclasses.replace(TINY, generations=2)
    folder = tmp_path / "split"
    runner.run(half, folder, problem=problems.make(half), progress=False, log=lambda *_: None)
    # A setting given again with the run's own value is accepted; another value is refused.
    code, err = run_cli(capsys, "--resume", str(folder), "--pop", "9", "--no-progress")
    assert code == 2 and "--pop cannot be changed when resuming" in err.replace(
        "--population-size", "--pop"), err
    assert cli.coevolve_main(["--resume", str(folder), "--generations", "4", "--pop", "8",
                              "--no-progress", "--no-render"]) == 0
    a, b = read_history(full_run), read_history(folder)
    assert [r["generation"] for r in b] == [0, 1, 2, 3]
    for column in FITNESS_COLUMNS:
        assert [r[column] for r in a] == [r[column] for r in b]
    whole, split = final_state(full_run, TINY), final_state(folder, TINY)
    np.testing.assert_array_equal(np.asarray(whole.population), np.asarray(split.population))
    np.testing.assert_array_equal(np.asarray(whole.best_genome), np.asarray(split.best_genome))


def test_different_seed_differs(full_run, tmp_path):
    other = dataclasses.replace(TINY, seed=1)
    runner.run(other, tmp_path / "seed1", problem=problems.make(other), progress=False, log=lambda *_: None)
    assert ([r["fitness/mean"] for r in read_history(full_run)]
            != [r["fitness/mean"] for r in read_history(tmp_path / "seed1")])


def run_cli(capsys, *argv):
    with pytest.raises(SystemExit) as exit_info:
        cli.coevolve_main(list(argv))
    err = capsys.readouterr().err.strip()
    return exit_info.value.code, err


def test_resume_of_a_folder_that_is_not_a_run(capsys, tmp_path):
    code, err = run_cli(capsys, "--resume", str(tmp_path), "--no-progress")
    assert code == 2 and "not a pinojax run folder" in err and len(err.splitlines()) == 1


def test_existing_run_is_never_overwritten(capsys, full_run):
    before = (full_run / "history.csv").read_bytes()
    code, err = run_cli(capsys, "--out", str(full_run), "--pop", "8", "--no-progress")
    assert code == 2 and "already holds a run" in err
    assert (full_run / "history.csv").read_bytes() == before


def test_compile_cache_goes_where_the_environment_says(monkeypatch, tmp_path):
    import jax

    before = jax.config.jax_compilation_cache_dir
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path))
    try:
        jax_setup.enable_compile_cache()
        assert jax.config.jax_compilation_cache_dir == str(tmp_path)
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


def test_describe_genome_lists_every_segment(capsys):
    assert cli.coevolve_main(["--describe-genome"]) == 0
    out = capsys.readouterr().out
    for name in ("thigh_m", "shank_m", "intra_leg_weights", "initial_vx_m_s"):
        assert name in out
    assert "42 genes in all" in out


def test_fidelity_compares_a_runs_robots_with_the_reference(full_run, tmp_path, capsys):
    fidelity = load_experiment("fidelity")
    sim = TINY.sim
    own = f"integrator={sim.integrator},timestep_s={sim.timestep_s}"  # the run's own setting
    path = tmp_path / "fidelity.json"
    report = fidelity.main([str(full_run), "--top", "2", "--candidates", own,
                            "--json", str(path)])
    assert json.loads(path.read_text())["top"] == 2
    (row,) = report["candidates"]
    # The run's own setting picks the top 2, so it sees them farthest first.
    assert row["distance_m"] == sorted(row["distance_m"], reverse=True)
    reference = np.array(report["reference"]["distance_m"])
    assert reference.shape == (2,) and np.all(reference >= 0)
    errors = np.abs(np.array(row["distance_m"]) - reference) / np.maximum(reference, 1e-3)
    np.testing.assert_allclose(row["per_robot"], errors, rtol=1e-9)
    assert row["median"] == pytest.approx(np.median(errors))
    assert "median" in capsys.readouterr().out

    with pytest.raises(SystemExit) as exit_info:
        fidelity.main([str(full_run), "--candidates", "euler:0.001:1"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "is not field=value of a simulation setting" in err and len(err.splitlines()) == 1
    with pytest.raises(SystemExit) as exit_info:
        fidelity.main([str(full_run), "--top", "0"])
    assert exit_info.value.code == 2 and "--top must be at least 1" in capsys.readouterr().err


def test_fidelity_reads_the_population_of_results_without_checkpoints(full_run, tmp_path):
    """Committed results carry config.json and population.json but no checkpoints."""
    fidelity = load_experiment("fidelity")
    folder = tmp_path / "results"
    folder.mkdir()
    for name in ("config.json", "population.json"):
        shutil.copy(full_run / name, folder / name)
    config = problems.load_config(folder)
    generation, genes = fidelity.latest_population(folder, config)
    saved = json.loads((full_run / "population.json").read_text())["genes"]
    assert generation is None and np.array_equal(genes, np.asarray(saved))
    generation, _ = fidelity.latest_population(full_run, config)  # checkpoints come first
    assert generation == TINY.generations


def test_one_float32_generation_step_in_process(full_run):
    """The suite runs in float64; runs on a GPU run in float32. One generation step of TINY in
    float32 gives float32 genes and fitness close to the float64 run's first generation."""
    import jax

    from pinojax import evolve
    from pinojax.problems.coevolution import CoevolutionProblem

    genes = np.asarray(runner.initial_state(TINY, problems.make(TINY)).population)  # float64
    with jax.enable_x64(False):
        problem = CoevolutionProblem(TINY.sim, TINY.objectives)  # its model in float32
        state = runner.initial_state(TINY, problem)
        # float32 draws from the run key differ from float64 ones: evaluate full_run's genomes
        state = dataclasses.replace(state, population=jax.numpy.asarray(genes, np.float32))
        step = jax.jit(lambda s, ga: evolve.seeds_generation_step(s, ga, problem=problem))
        state, metrics = step(state, TINY.ga)
        # A genome with a gene outside [0, 1] (a negative thigh) is quarantined, not scored
        outside = state.population.at[0, 3, 0].set(-0.5)
        quarantined, outside_metrics = step(dataclasses.replace(state, population=outside),
                                            TINY.ga)
    assert np.isneginf(np.asarray(quarantined.fitness)[0, 3, 0])
    assert int(outside_metrics["episode/diverged"][0]) >= 1
    assert state.population.dtype == np.float32 and state.fitness.dtype == np.float32
    assert int(state.generation[0]) == 1
    assert np.all((np.asarray(state.population) >= 0) & (np.asarray(state.population) <= 1))
    first = read_history(full_run)[0]
    # Rounding moves a 0.3 s episode a little (best: 1.2 % measured); a wrong dtype path or a
    # broken step would move it by far more.
    for column in ("fitness/best", "fitness/mean"):
        assert float(metrics[column][0]) == pytest.approx(first[column], rel=0.05), column


def test_best_candidates_rank_and_deduplicate(tmp_path):
    # Two seeds of three genomes; the final population's row 0 is seed 0's best (an elite).
    genes = np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2) / 20
    state = SimpleNamespace(best_fitness=np.array([[0.3], [0.5]]),
                            best_genome=np.array([genes[0, 0], [0.9, 0.9]]), population=genes)
    screen = np.array([[[0.3], [0.1], [np.nan]], [[0.2], [0.6], [0.5]]])
    chosen = results.best_candidates(state, screen, count=4)
    # The evolution's best (seed 1) first, then by batched score. Seed 0's best and its elite
    # copy (final row 0) tie; the pool lists each seed's best first, and the copy is dropped.
    assert [(c.seed, c.source, c.row) for c in chosen] == [
        (1, "best", -1), (1, "final", 1), (1, "final", 2), (0, "best", -1)]
    assert float(chosen[1].fitness[0]) == 0.6
    assert [c.source for c in results.best_candidates(state, None, count=8)] == ["best", "best"]
    assert len(results.best_candidates(state, screen, count=1)) == 1
    # The best score wins, a score being the worse of the replays; ties and non-finite scores
    # go to the earlier candidate. The second replay runs only where it may still win.
    calls = []

    def replay(table):
        def fitness(genes, name):
            i = next(k for k, c in enumerate(chosen) if c.genes is genes)
            calls.append((i, name))
            return [table[name][i]]
        return fitness

    table = {"alone": [0.1, 0.4, 0.5, 0.4], "native": [0.3, 0.4, 0.2, 0.4]}
    scores, best = results.replay_candidates(chosen, replay(table), ("alone", "native"))
    # 1 is 0.4 in both; 2 (replayed first, alone 0.5) is 0.2 natively; 3 could only tie with 1,
    # and loses a tie to it, so it is not replayed natively.
    assert best == 1
    assert [n for n in calls if n[1] == "native"] == [(2, "native"), (1, "native")]
    assert "native" not in scores[0] and "native" not in scores[3]
    assert float(scores[2]["native"][0]) == 0.2
    calls.clear()
    table = {"alone": [np.nan, -np.inf, np.nan, -np.inf], "native": [1.0] * 4}
    assert results.replay_candidates(chosen, replay(table), ("alone", "native"))[1] == 0
    assert not [n for n in calls if n[1] == "native"]
    scores, best = results.replay_candidates(chosen, replay(table), ("alone",))
    assert best == 0 and len(scores) == 4
    # selection.csv numbers the seeds as the run does (from --seed), leaves replays not run
    # empty and marks the choice.
    table = {"alone": [0.1, 0.4, 0.5, 0.4], "native": [0.3, 0.4, 0.2, 0.4]}
    scores, best = results.replay_candidates(chosen, replay(table), ("alone", "native"))
    results.write_selection(tmp_path / "selection.csv", chosen, scores, best, ("walk",),
                            ("alone", "native"), first_seed=5)
    with open(tmp_path / "selection.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["seed"], r["source"], r["row"], r["chosen"]) for r in rows] == [
        ("6", "best", "-1", "0"), ("6", "final", "1", "1"), ("6", "final", "2", "0"),
        ("5", "best", "-1", "0")]
    assert float(rows[1]["batch_walk"]) == 0.6 and float(rows[1]["alone_walk"]) == 0.4
    assert rows[0]["native_walk"] == rows[3]["native_walk"] == ""
    assert float(rows[2]["native_walk"]) == 0.2
