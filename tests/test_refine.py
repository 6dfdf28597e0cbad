"""Gradient refinement through the MJX episode (`pinojax.refine`), on a committed walker."""

import dataclasses
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import cli, refine

WALKER = (Path(__file__).resolve().parents[1] / "experiments" / "results" / "B-walking" / "walkers"
          / "seed-0")
STEPS = 100  # control steps of 1 ms (two 50-ms chunks); the program is the same for any length


@pytest.fixture(scope="module")
def walker():
    folder, original, sim = refine.load_solution(WALKER)
    sim = dataclasses.replace(sim, episode_s=STEPS * sim.control_dt_s)
    problem = refine.coevolution_problem(sim)
    assert problem.sim.control_steps == STEPS
    return problem, jnp.asarray(original["genes"], jnp.float32)


@pytest.mark.slow
def test_the_surrogate_is_the_walk_and_its_gradient_is_truncated(walker):
    problem, genes = walker
    f = refine.value_and_grad(problem, STEPS)
    value, whole = f(genes, window=STEPS)
    # Upright the whole time, J is the forward displacement of the centre of mass: the C
    # engine's (float64; about 2 mm in these 0.1 s, within 1.3e-5 m of MJX's episode on the
    # CPU), which costs no second compile.
    native = refine.native_walk(problem, np.asarray(genes))
    assert native["time_alive_s"] == pytest.approx(STEPS * problem.sim.control_dt_s)
    assert float(value) == pytest.approx(native["forward_m"], abs=4e-5)
    assert abs(native["forward_m"]) > 1e-3
    assert np.all(np.isfinite(np.asarray(whole))) and float(jnp.linalg.norm(whole)) > 0
    same, _ = f(genes, window=STEPS)
    _, truncated = f(genes, window=20)
    assert float(same) == float(value)
    assert not np.allclose(np.asarray(truncated), np.asarray(whole))
    # The start's genes (initial velocity) act in the first window only, kept either way
    velocity = problem.genome.slices()["initial_vx_m_s"]
    assert float(jnp.abs(truncated[velocity]).sum()) > 0


def test_the_gene_mask_keeps_the_body_unless_asked():
    from pinojax.problems import coevolution
    from pinojax.sim_config import SimConfig

    problem = coevolution.problem_for(SimConfig())
    body = refine.gene_mask(problem, morphology=False)
    assert body[:2].tolist() == [0.0, 0.0] and body[2:].min() == 1.0
    assert refine.gene_mask(problem, morphology=True).min() == 1.0


@pytest.mark.parametrize("flags, message", [
    (["--steps", "0"], "--steps and --replay-every must be at least 1"),
    (["--learning-rate", "-1"], "--learning-rate must be a positive number"),
    (["--window-s", "nan"], "--window-s must be a positive number"),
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
