"""The C engine's replay under the rollout's conditions: a push, a slope."""

import json
from pathlib import Path

import numpy as np
import pytest

from pinojax.problems.coevolution import replay_genome
from pinojax.robots import BIPED10
from pinojax.engine.rollout import Push
from pinojax.engine.sim_config import SimConfig

WALKER = (Path(__file__).resolve().parents[1] / "experiments" / "results" / "B-walking" / "walkers"
          / "seed-0")


@pytest.mark.parametrize("axis", [0, 1])
def test_a_push_in_the_c_engine_changes_the_velocity_once_at_its_time(axis):
    genes = json.loads((WALKER / "genome.json").read_text())["genes"]
    sim = SimConfig()
    still, _ = replay_genome(genes, sim, steps=80)
    velocity = np.zeros(2)
    velocity[axis] = 0.3
    pushed, _ = replay_genome(genes, sim, steps=80, push=Push(time_s=np.float64(0.04),
                                                                velocity_m_s=velocity))
    before = pushed["time_s"] < 0.04 - 1e-9
    np.testing.assert_array_equal(pushed["qpos"][before], still["qpos"][before])
    # After it the root drifts along the push: 0.3 m/s for the last 40 ms, less what the feet's
    # friction takes back.
    drift = pushed["qpos"][-1, axis] - still["qpos"][-1, axis]
    assert 0.004 < drift < 0.3 * 0.04 + 1e-3, drift


def test_left_touchdowns_follow_the_step_rule():
    from pinojax.problems.coevolution import show

    sim = SimConfig()
    up, down = sim.step_clearance_m + 1e-3, sim.touchdown_height_m / 2
    # A shuffle below the clearance counts nothing; each lift above it, then a landing, counts
    # once, at the first sample back down.
    left = [down, sim.step_clearance_m / 2, down, up, up, down, down, up, down]
    heights = np.stack([left, np.zeros(len(left))], axis=1)
    np.testing.assert_array_equal(show.left_touchdowns(heights, sim), [5, 8])


def test_the_robustness_check_replays_every_seed_under_every_condition(tmp_path, capsys):
    from conftest import load_experiment

    robustness = load_experiment("robustness")
    walkers = WALKER.parent
    out = tmp_path / "robust.json"
    assert robustness.main([str(walkers), "--episode-s", "0.1", "--push-at-s", "0.05",
                            "--push-m-s", "0.3", "--slope-deg", "10", "--mass-scale", "0.5",
                            "--mass-draws", "2", "--rough-m", "0.03", "--rough-draws", "1",
                            "--workers", "1", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    seeds = len(list(walkers.glob("seed-*/genome.json")))
    assert len(report["rows"]) == seeds * 10
    rows = {(r["seed"], r["condition"]): r for r in report["rows"]}
    # A push forward carries the robot farther than no push in the same 0.1 s, one back less;
    # so does a floor that descends along +x, and one that rises.
    for seed in {r["seed"] for r in report["rows"]}:
        assert (rows[seed, "push +x"]["forward_m"] > rows[seed, "unpushed"]["forward_m"]
                > rows[seed, "push -x"]["forward_m"])
        assert (rows[seed, "downhill"]["forward_m"] > rows[seed, "unpushed"]["forward_m"]
                > rows[seed, "uphill"]["forward_m"])
        # Other link masses move the robot otherwise than its own, and each draw differently
        masses = [rows[seed, f"masses {k}"]["forward_m"] for k in range(2)]
        assert len({*masses, rows[seed, "unpushed"]["forward_m"]}) == 3
        # The rough floor starts flat under the robot: its first 0.1 s is the plane's, within
        # what the heightfield's contacts change
        rough = rows[seed, "rough 0"]
        assert rough["survived"] and abs(rough["forward_m"] - rows[seed, "unpushed"]["forward_m"]) < 1e-3
    assert "| all pushes |" in capsys.readouterr().out
    draws = robustness.mass_draws(11, 2, 0.5, 1000)
    assert np.all(draws[:, 0] == 1) and np.all((draws >= 0.5) & (draws <= 1.5))
    np.testing.assert_array_equal(draws, robustness.mass_draws(11, 2, 0.5, 1000))
    from pinojax.engine import floor
    grid = floor.Grid.from_model(BIPED10.compile(rough_floor_m=0.03))
    floors = robustness.rough_draws(grid, 2, 0.03, 2000)
    np.testing.assert_array_equal(floors, robustness.rough_draws(grid, 2, 0.03, 2000))
    assert floors.max() == pytest.approx(1.0, abs=1e-3) and np.all(floors[:, grid.flat_patch()] == 0)
    with pytest.raises(SystemExit) as stop:
        robustness.main([str(walkers), "--push-at-s", "20"])
    assert stop.value.code == 2
