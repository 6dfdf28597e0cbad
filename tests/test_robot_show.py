"""replay.json's comparison of the two engines, on constructed records."""

import numpy as np
import pytest

from pinojax.engine.sim_config import SimConfig
from pinojax.problems import robot_show

EPISODE = {"distance_m": 0.5, "time_alive_s": 2.0, "fell": False, "stalled": False,
           "diverged": False, "steps": 8, "walks": True}


def records(steps: int = 100, every: int = 1):
    """A C-engine record of `steps` control steps whose root moves 1 mm a step in x, and the
    MJX record of the same steps, kept every `every` (an exported trajectory.npz: every
    tenth), whose root runs 2 mm a step behind from step 50 on."""
    time_s = (np.arange(steps) + 1) * 0.02
    qpos = np.zeros((steps, 7))
    qpos[:, 0] = 1e-3 * np.arange(steps)
    shifted = qpos.copy()
    shifted[50:, 0] -= 2e-3
    kept = np.r_[np.arange(0, steps, every), steps - 1] if every > 1 else np.arange(steps)
    native = {"time_s": time_s, "qpos": qpos}
    mjx = {"time_s": time_s[kept], "qpos": shifted[kept], "alive": np.ones(len(kept), bool)}
    return native, mjx


def test_the_root_gap_is_measured_at_the_steps_both_engines_recorded():
    sim = SimConfig()
    for every in (1, 10):  # a whole record, and one thinned as an export keeps it
        native, mjx = records(every=every)
        report = robot_show.engines_report(EPISODE, {**EPISODE, "distance_m": 0.51}, mjx,
                                           native, sim)
        assert report["difference"]["max_pelvis_gap_episode_m"] == pytest.approx(2e-3)
        assert report["difference"]["distance_m"] == pytest.approx(0.01)
        assert report["difference"]["same_ending"]
        assert report["settings"]["steps"] == 100
