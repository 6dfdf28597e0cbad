"""A committed walker (seed 0 of the paper-scale H100 run) still walks 5 s, in MJX (float32)
and in the C engine (float64): a regression test of the model, start, controller and gait."""

import json
import os
import pathlib
import subprocess
import sys

import mujoco
import pytest

from pinojax.engine import replay
from pinojax.io import results
from pinojax.problems.coevolution import replay_genome, show
from pinojax.engine.sim_config import SimConfig

WALKER = (pathlib.Path(__file__).resolve().parents[1]
          / "experiments/results/B-walking/walkers/seed-0")

MJX_FLOAT32 = """
import json, sys
import jax.numpy as jnp
from pinojax.engine import gait
from pinojax.problems.coevolution import CoevolutionProblem
from pinojax.engine.sim_config import SimConfig
genes = json.load(open(sys.argv[1]))["genes"]
problem = CoevolutionProblem(SimConfig())
record, metrics = problem.jit_trajectory(jnp.asarray(genes, jnp.float32))
print(json.dumps({"dtype": str(record["qpos"].dtype), "walks": bool(gait.walks(metrics, problem.sim)),
                  "steps": int(metrics.steps), "distance_m": float(metrics.distance_m),
                  "time_alive_s": float(metrics.time_alive_s), "fell": bool(metrics.fell)}))
"""


# The committed walker's 5-s episodes, in a second process too: deselect with -m "not slow".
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
    env = dict(os.environ, JAX_ENABLE_X64="0")  # the suite runs in float64; the runs do not
    out = subprocess.run([sys.executable, "-c", MJX_FLOAT32, str(WALKER / "genome.json")],
                         capture_output=True, text=True, env=env, timeout=600, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["dtype"] == "float32"
    assert result["walks"] and not result["fell"], result
    assert result["distance_m"] == pytest.approx(walker["episode"]["distance_m"], rel=0.05)
