"""A committed walker (seed 0 of the paper-scale H100 run) still walks 5 s, in MJX (float32)
and in the C engine (float64): a regression test of the model, start, controller and gait."""

import json
import pathlib

import mujoco
import numpy as np
import pytest

from pinojax.engine import replay
from pinojax.io import results
from pinojax.problems.coevolution import replay_genome, show
from pinojax.engine.sim_config import SimConfig

WALKER = (pathlib.Path(__file__).resolve().parents[1]
          / "experiments/results/B-walking/walkers/seed-0")


# The committed walker's 5-s episodes: deselect with -m "not slow".
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def walker():
    return json.loads((WALKER / "genome.json").read_text())


def test_the_recorded_episode_is_a_walk(walker):
    episode = walker["episode"]
    assert episode["walks"] and not episode["fell"] and episode["steps"] >= 8
    npz = results.load_trajectory(WALKER / "trajectory.npz", ("time_s", "qpos", "alive"))
    assert npz["time_s"][-1] == pytest.approx(5.0, abs=2e-3)
    assert show.stop_index(npz["alive"]) == len(npz["alive"]) - 1  # never stopped


def test_walks_in_the_c_engine(walker):
    model = mujoco.MjModel.from_xml_path(str(WALKER / "robot.xml"))
    _, metrics = replay_genome(walker["genes"], SimConfig(), mj_model=model)
    native = replay.native_summary(metrics, SimConfig())
    assert native["walks"], native
    assert native["time_alive_s"] == pytest.approx(5.0, abs=2e-3)
    assert native["distance_m"] == pytest.approx(walker["episode"]["distance_m"], rel=0.05)


def test_walks_in_mjx_float32(walker):
    """The suite runs in float64; the runs do not. In this process, with x64 off for the problem's
    construction and its call (as `test_evolve`'s float32 step), the model, genes and episode
    are float32, with no second process to start and import JAX and MuJoCo in."""
    import jax

    from pinojax.engine import gait
    from pinojax.problems.coevolution import CoevolutionProblem

    with jax.enable_x64(False):
        problem = CoevolutionProblem(SimConfig())
        record, metrics = problem.jit_trajectory(jax.numpy.asarray(walker["genes"], np.float32))
        walks = bool(gait.walks(metrics, problem.sim))
    assert record["qpos"].dtype == np.float32 and metrics.distance_m.dtype == np.float32
    assert walks and not bool(metrics.fell), metrics
    assert float(metrics.distance_m) == pytest.approx(walker["episode"]["distance_m"], rel=0.05)
