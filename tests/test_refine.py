"""Gradient refinement through the MJX episode (`pinojax.problems.coevolution.refine`), on a
committed walker. Every test that differentiates the episode shares one compiled program (the
`walker` fixture's problem and episode length), so the file compiles it once."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import cli, problems
from pinojax.problems.coevolution import refine

RESULTS = Path(__file__).resolve().parents[1] / "experiments" / "results"
WALKER = RESULTS / "B-walking" / "walkers" / "seed-0"
#: Control steps of 1 ms: one 50-ms chunk, so the C engine's episode is exactly as long. The
#: program is the same for any length; a short one makes each gradient cheap.
STEPS = 50


@pytest.fixture(scope="session")
def walker():
    """The walker's problem under its own settings but a 50-ms episode, and its genes."""
    solution = refine.load_solution(WALKER)
    assert solution.task == "coevolution"
    problem = solution.problem(dataclasses.replace(solution.sim,
                                                   episode_s=STEPS * solution.sim.control_dt_s))
    assert problem.sim.control_steps == STEPS
    return problem, np.asarray(solution.genome["genes"])


@pytest.mark.slow
def test_the_surrogate_is_the_walk_and_its_gradient_is_truncated(walker):
    problem, genes = walker
    genes = jnp.asarray(genes, jnp.float32)
    f = refine.value_and_grad(problem, STEPS)
    value, whole = f(genes, window=STEPS)
    # Upright the whole time, J is the forward displacement of the centre of mass: the C
    # engine's (float64; about 1 mm in these 50 ms, within 1.1e-5 m of MJX's episode on the
    # CPU), which costs no second compile.
    native = refine.native_walk(problem, np.asarray(genes))
    assert native["time_alive_s"] == pytest.approx(STEPS * problem.sim.control_dt_s)
    assert float(value) == pytest.approx(native["forward_m"], abs=4e-5)
    assert abs(native["forward_m"]) > 5e-4
    assert np.all(np.isfinite(np.asarray(whole))) and float(jnp.linalg.norm(whole)) > 0
    same, _ = f(genes, window=STEPS)
    _, truncated = f(genes, window=20)
    assert float(same) == float(value)
    assert not np.allclose(np.asarray(truncated), np.asarray(whole))
    # The start's genes (initial velocity) act in the first window only, kept either way
    velocity = problem.genome.slices()["initial_vx_m_s"]
    assert float(jnp.abs(truncated[velocity]).sum()) > 0


def _downhill_first(monkeypatch):
    """`refine.value_and_grad` with the gradient of its first call turned around: the first
    step goes downhill, as a step that overshoots into a fall does (in 50 ms the surrogate
    rises along its gradient however far a step goes)."""
    real, calls = refine.value_and_grad, []

    def patched(problem, steps):
        f = real(problem, steps)

        def g(genes, window):
            value, grad = f(genes, window=window)
            calls.append(np.asarray(genes))
            return value, (-grad if len(calls) == 1 else grad)

        return g

    monkeypatch.setattr(refine, "value_and_grad", patched)
    return calls


@pytest.mark.slow
def test_refine_undoes_a_step_that_drops_the_surrogate(walker, monkeypatch):
    problem, genes = walker
    calls = _downhill_first(monkeypatch)
    config = refine.RefineConfig(steps=3, learning_rate=0.2, replay_every=1)
    result = refine.refine(problem, genes, config, log=lambda line: None)
    rows = result["history"]
    assert [row["step"] for row in rows] == [0, 1, 2, 3]
    # Step 1 fell below the start by more than `backtrack`: undone, the rate halved after it
    assert rows[1]["surrogate_m"] < (1 - config.backtrack) * rows[0]["surrogate_m"]
    assert rows[1].get("backtracked") and not any(r.get("backtracked") for r in rows[2:])
    assert [row["learning_rate"] for row in rows] == [0.2, 0.2, 0.1, 0.1]
    # ... so step 2 starts from the start's genes again, and climbs from there
    np.testing.assert_array_equal(calls[2], calls[0])
    assert rows[2]["surrogate_m"] == rows[0]["surrogate_m"]
    assert rows[3]["surrogate_m"] > rows[0]["surrogate_m"]
    # The C engine replayed the best genome by the surrogate; it walks farther, but a 50-ms
    # episode is no walk there, so no refined genome counts
    assert rows[3]["native_forward_m"] > result["start"]["forward_m"]
    assert not rows[3]["native_walks"] and result["best"] is None


@pytest.mark.slow
def test_the_best_replay_the_c_engine_walks_farther_is_kept(walker, monkeypatch):
    problem, genes = walker
    real = refine.native_walk

    def walks(problem, genes):  # as the walker's 5-s episode would say of each of them
        return real(problem, genes) | {"walks": True}

    monkeypatch.setattr(refine, "native_walk", walks)
    config = refine.RefineConfig(steps=2, learning_rate=0.1, replay_every=1)
    result = refine.refine(problem, genes, config, log=lambda line: None)
    best, rows = result["best"], result["history"]
    assert best is not None and best["step"] == 2
    assert best["native"]["forward_m"] == rows[2]["native_forward_m"]
    assert best["native"]["forward_m"] > rows[1]["native_forward_m"] > result["start"]["forward_m"]
    assert best["surrogate_m"] == rows[2]["surrogate_m"]


@pytest.mark.slow
def test_refine_writes_no_robot_unless_the_c_engine_agrees(walker, tmp_path, capsys):
    problem, genes = walker
    # The walker with the test's settings recorded in its robot.xml: the command makes the
    # same problem of it, whose program is compiled already
    robot = tmp_path / "walker"
    robot.mkdir()
    (robot / "genome.json").write_text((WALKER / "genome.json").read_text())
    (robot / "robot.xml").write_text(problem.solution_xml(genes))
    out = tmp_path / "out"
    status = cli.main(["refine", str(robot), "--steps", "1", "--replay-every", "1",
                       "--learning-rate", "0.1", "--out", str(out)])
    said = capsys.readouterr().out
    assert status == 1 and "nothing written but" in said, said
    assert sorted(p.name for p in out.iterdir()) == ["refine.json"]
    record = json.loads((out / "refine.json").read_text())
    assert record["best_step"] is None and record["config"]["learning_rate"] == 0.1
    surrogate = [row["surrogate_m"] for row in record["history"]]
    assert surrogate[1] > surrogate[0]  # better by the surrogate, yet not by the C engine
    assert record["history"][1]["native_walks"] is False


def test_the_gene_mask_keeps_the_body_unless_asked():
    from pinojax.engine.sim_config import SimConfig

    problem = refine.task_problem("coevolution", SimConfig())
    body = refine.gene_mask(problem, morphology=False)
    assert body[:2].tolist() == [0.0, 0.0] and body[2:].min() == 1.0
    assert refine.gene_mask(problem, morphology=True).min() == 1.0


@pytest.mark.parametrize("flags, message", [
    (["--steps", "0"], "--steps and --replay-every must be at least 1"),
    (["--learning-rate", "-1"], "--learning-rate must be a positive number"),
    (["--window-s", "nan"], "--window-s must be a positive number"),
    (["--no-such-flag"], "--no-such-flag"),
])
def test_bad_refine_settings_are_one_line_errors(flags, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["refine", str(WALKER), *flags])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_refine_of_a_folder_without_a_robot_is_a_one_line_error(capsys, tmp_path):
    (tmp_path / "genome.json").write_text("{not json")
    (tmp_path / "robot.xml").write_text("<mujoco/>")
    with pytest.raises(SystemExit) as exit_:
        cli.main(["refine", str(tmp_path)])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "not a readable genome" in err, err
    with pytest.raises(SystemExit):
        cli.main(["refine", str(tmp_path / "missing")])
    assert "holds no evolved robot" in capsys.readouterr().err


@pytest.mark.parametrize("path, names", [
    (RESULTS / "A-pino" / "seeds" / "seed-0", "holds no biped genome"),
    (RESULTS / "A-pino" / "s4", "holds a robot of pino_controller"),
])
def test_refine_of_another_task_s_robot_is_a_one_line_error(path, names, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["refine", str(path)])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and len(err.strip().splitlines()) == 1, err
    assert "refine is for the biped co-evolution" in err and names in err, err


def test_a_paper_body_robot_is_refined_as_its_own_task():
    folder = RESULTS / "robust" / "paper_body" / "seed-0"
    assert refine.load_solution(folder).task == "coevolution_paper_body"
    assert isinstance(refine.task_problem("coevolution_paper_body", refine.SimConfig()),
                      refine.PaperBodyProblem)


def test_refine_is_the_task_s_command_imported_only_when_it_runs(tmp_path):
    assert problems.commands()["refine"].main.endswith("commands:refine_main")
    code = ("import sys; from pinojax import cli\n"
            "try: cli.main(['show', sys.argv[1]])\n"
            "except SystemExit as e: print(e.code)\n"
            "print(any('refine' in name for name in sys.modules))")
    shown = subprocess.run([sys.executable, "-c", code, str(tmp_path / "none")],
                           capture_output=True, text=True, check=True).stdout.split()
    assert shown == ["2", "False"]
