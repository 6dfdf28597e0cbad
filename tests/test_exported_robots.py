"""Committed exports replay in plain MuJoCo as recorded.

A robot.xml is compiled by MuJoCo alone (`mujoco.MjModel.from_xml_path`, whatever its
`<option>` says) and stepped with `mj_step` under the genome's controller; its distance and
time alive must be the C-engine replay that replay.json records. A file without the run's
solver settings runs MuJoCo's defaults (100 solver / 50 line-search iterations) and walks up to
35 mm off.
"""

import dataclasses
import json
import runpy
from pathlib import Path

import mujoco
import pytest

from pinojax.problems.coevolution import replay_genome
from pinojax.engine.sim_config import SimConfig

ROOT = Path(__file__).resolve().parents[1]
WALKERS = ROOT / "experiments" / "results" / "B-walking" / "walkers"

#: Same engine and settings, another machine and library build: round-off grows over a 5-s walk.
#: Measured for seeds 0 and 2: 4e-14 and 6.5e-7 m; under MuJoCo's default iterations instead
#: (the files before they carried the run's), 0.7 and 35 mm.
TOLERANCE_M = 1e-5


def test_every_committed_robot_xml_carries_its_runs_solver_settings():
    script = runpy.run_path(str(ROOT / "scripts" / "robot_xml_options.py"))
    assert script["main"](["--check"]) == 0


@pytest.mark.slow  # two 5-s episodes in the C engine
@pytest.mark.parametrize("seed", [0, 2])
def test_a_committed_walker_replays_in_plain_mujoco_to_its_replay_json(seed):
    folder = WALKERS / f"seed-{seed}"
    model = mujoco.MjModel.from_xml_path(str(folder / "robot.xml"))
    recorded = json.loads((folder / "replay.json").read_text())
    # The physics is the file's own: the settings the replay applies are read from the model.
    settings = recorded["settings"]
    sim = dataclasses.replace(SimConfig(), timestep_s=float(model.opt.timestep),
                              solver_iterations=int(model.opt.iterations),
                              line_search_iterations=int(model.opt.ls_iterations),
                              episode_s=settings["episode_s"],
                              control_every=settings["control_every"])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    genes = json.loads((folder / "genome.json").read_text())["genes"]
    _, tally = replay_genome(genes, sim, mj_model=model)
    native = recorded["native"]
    assert abs(float(tally.metrics.time_alive_s) - native["time_alive_s"]) < 1e-9
    assert abs(float(_distance(tally)) - native["distance_m"]) < TOLERANCE_M


def _distance(tally):
    import numpy as np

    start, end = (np.asarray(tally.metrics.com_start_m), np.asarray(tally.metrics.com_end_m))
    return np.linalg.norm(end[:2] - start[:2])
