"""The graded push test (`python -m pinojax robustness`): its episodes on a constructed case,
a humanoid standing in its posture that a small push leaves standing and a large one topples,
and the same push in MJX and in the C engine."""

import dataclasses
import json

import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.engine.conditions import Perturbation
from pinojax.engine.rollout import Push
from pinojax.problems import pino_controller as pc
from pinojax.problems import push_report, push_test

#: A short episode that never stalls: the standing robot would stall otherwise.
SIM = dataclasses.replace(pc.SIM, episode_s=1.0, stall_time_s=1e3, push_max_m_s=0.0)
PUSH_AT_S = 0.3


@pytest.fixture(scope="module")
def problem():
    return pc.problem_for(SIM)


@pytest.fixture(scope="module")
def standing(problem):
    """Genes of the symmetric gait with no sway, stride or lift: the robot holds its posture."""
    return problem.encode_gait(pc.hand_designed_gait(sway_rad=0.0, stride_rad=0.0,
                                                     lift_rad=0.0))


@pytest.fixture(scope="module")
def robot_dir(tmp_path_factory, problem, standing):
    folder = tmp_path_factory.mktemp("standing") / "design-0"
    folder.mkdir()
    (folder / "genome.json").write_text(json.dumps(
        {"gait": "symmetric", "genes": np.asarray(standing, float).tolist()}))
    (folder / "robot.xml").write_text(problem.robot_xml())
    return folder


def _pushed(folder, size_m_s, direction=(1.0, 0.0), solver="run"):
    return push_test.episode({"folder": str(folder), "solver": solver, "episode_s": 1.0,
                              "size_m_s": size_m_s, "time_s": PUSH_AT_S,
                              "direction": direction, "friction": 1.0, "masses": None})


def test_a_small_push_leaves_the_standing_robot_up_and_a_large_one_topples_it(robot_dir):
    calm = _pushed(robot_dir, 0.0)
    small = _pushed(robot_dir, 0.05)
    large = _pushed(robot_dir, 1.5, direction=(0.0, 1.0))
    assert calm["episode_length_s"] == 1.0
    assert calm["survived"] and small["survived"] and not small["fell"]
    assert small["time_alive_s"] == pytest.approx(1.0, abs=2e-3)
    assert large["fell"] and not large["survived"]
    assert PUSH_AT_S < large["time_alive_s"] < 1.0
    assert large["head_tilt_max_deg"] > 30 > small["head_tilt_max_deg"]


def test_the_command_tabulates_survival_by_push_size(robot_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert push_report.main([str(robot_dir.parent), "--label", "stand", "--sizes", "0", "1.5",
                             "--directions", "2", "--phases", "1", "--per-size", "2",
                             "--solvers", "run", "--episode-s", "1", "--workers", "1",
                             "--out", str(out)]) == 0
    summary = json.loads((out / "push_test.json").read_text())["summary"]
    by_size = {s["push_m_s"]: s for s in summary}
    assert by_size["nominal"]["survive"] == 1.0 and by_size[0.0]["survive"] == 1.0
    assert by_size[1.5]["survive"] == 0.0 and by_size[1.5]["falls"] == 2
    rows = (out / "push_test.csv").read_text().splitlines()
    assert len(rows) == 1 + 1 + 2 * 2  # header, nominal, two sizes of two episodes
    assert (out / "push_test.png").stat().st_size > 0
    assert "| stand | run | 1.5 | 2 | 0% |" in capsys.readouterr().out


def test_the_grid_holds_every_direction_at_every_phase_once():
    grid = push_test.Grid()
    pairs = {(grid.direction(j), grid.phase(j)) for j in range(grid.per_size)}
    assert len(pairs) == grid.directions * grid.phases == grid.per_size
    # Its first eight pushes: each direction once, the phases spread
    assert len({grid.direction(j) for j in range(8)}) == 8
    assert sorted(grid.phase(j) for j in range(8)) == [0, 0, 1, 1, 2, 2, 3, 3]
    friction, masses = push_test.draws(grid, 5)
    again_friction, again_masses = push_test.draws(grid, 7)
    np.testing.assert_array_equal(friction, again_friction)  # whatever the robot's bodies
    np.testing.assert_array_equal(masses, push_test.draws(grid, 5)[1])
    assert np.all(masses[:, 0] == 1) and np.all(np.abs(masses - 1) <= 0.1)
    assert np.all((friction >= 0.5) & (friction <= 1.5)) and again_masses.shape == (32, 7)


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        push_report.main([str(tmp_path), "--out", str(tmp_path / "o")])
    assert exit_.value.code == 2
    assert "holds no robot" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        push_report.main([str(tmp_path), "--solvers", "exact", "--out", str(tmp_path / "o")])
    assert exit_.value.code == 2 and "unknown solver" in capsys.readouterr().err


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_the_same_push_moves_the_robot_alike_in_mjx_and_the_c_engine(problem, standing):
    """A push of 0.3 m/s at 0.3 s on a floor of 1.2 times the friction: in the C engine the
    centre of mass takes the push's velocity change at once (less what the planted feet's
    friction takes back in that millisecond), and at the end of the 1-s episode it stands where
    MJX's episode under the same push and floor ends."""
    velocity = np.array([0.24, -0.18])
    push = Push(time_s=np.float64(PUSH_AT_S), velocity_m_s=velocity)
    dtype = problem.dtype
    conditions = Perturbation(
        push=Push(time_s=jnp.full(2, PUSH_AT_S, dtype),
                  velocity_m_s=jnp.asarray([velocity, [0.0, 0.0]], dtype)),
        friction_scale=jnp.full(2, 1.2, dtype))
    mjx = problem.jit_evaluate(jnp.asarray(np.stack([standing] * 2), dtype), conditions)
    pushed, native = problem.native_episode(standing, push=push, friction_scale=1.2)
    unpushed, still = problem.native_episode(standing, friction_scale=1.2)
    dt = problem.sim.control_dt_s
    moved = pushed["com_m"][:, :2] - unpushed["com_m"][:, :2]
    after = int(np.argmax(pushed["time_s"] > PUSH_AT_S + dt + 1e-9))
    np.testing.assert_array_equal(moved[:after - 1], 0.0)  # nothing before the push
    change = (moved[after] - moved[after - 1]) / dt  # [m/s]
    assert np.dot(change, velocity) > 0.99 * np.linalg.norm(change) * np.linalg.norm(velocity)
    assert 0.85 * np.linalg.norm(velocity) < np.linalg.norm(change) <= np.linalg.norm(velocity)
    # The two engines end the pushed episode and the unpushed one alike
    np.testing.assert_allclose(np.asarray(mjx.com_end_m), np.stack(
        [native.metrics.com_end_m, still.metrics.com_end_m]), atol=2e-3)
    end_moved = np.asarray(native.metrics.com_end_m) - np.asarray(still.metrics.com_end_m)
    assert np.linalg.norm(end_moved[:2]) > 0.01  # the push still shows at the end
    np.testing.assert_allclose(np.asarray(mjx.com_end_m[0] - mjx.com_end_m[1]), end_moved,
                               atol=2e-3)
    assert not bool(mjx.fell[0]) and not bool(native.metrics.fell)
