"""One loop, many problems: a benchmark function through the runner and the command line,
and every simulation setting declared once (command lines, config.json, robot.xml)."""

import csv
import dataclasses
import json
import os
import pathlib
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from pinojax import cli, problems
from pinojax.config import RunConfig
from pinojax.engine import mjcf
from pinojax.robots import BIPED10
from pinojax.engine.sim_config import ADDED_LATER, SimConfig

TESTS = pathlib.Path(__file__).resolve().parent
ZDT_FLAGS = ["--problem", "zdt_problem:make", "--objectives", "f1", "f2", "--pop", "16",
             "--checkpoint-every", "2", "--no-progress", "--no-render"]

ALGORITHMS = ("ga", "vega", "nsga2")

#: Runs ZDT1 with each algorithm for 6 generations straight, and for 3 then resumed to 6,
#: through the coevolve command line in one process (folders <algorithm>/whole and
#: <algorithm>/split); prints which modules it loaded.
ZDT_SCRIPT = """
import csv, json, sys
from pinojax import cli
out = sys.argv[1]
for algorithm in json.loads(sys.argv[3]):
    flags = json.loads(sys.argv[2]) + ["--algorithm", algorithm]
    run = out + "/" + algorithm
    assert cli.coevolve_main(flags + ["--generations", "6", "--out", run + "/whole"]) == 0
    assert cli.coevolve_main(flags + ["--generations", "3", "--out", run + "/split"]) == 0
    assert cli.coevolve_main(["--resume", run + "/split", "--problem", "zdt_problem:make",
                              "--generations", "6", "--no-progress", "--no-render"]) == 0
loaded = [m for m in sys.modules if m.startswith(("mujoco", "pinojax.robots", "pinojax.engine.rollout",
                                                  "pinojax.problems.coevolution"))]
print("LOADED", json.dumps(loaded))
"""


def read_history(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# The tests of these runs (a process of its own, nine runs) are slow: deselect with -m "not slow".
@pytest.fixture(scope="module")
def zdt_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("zdt")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(TESTS), os.environ.get("PYTHONPATH", "")]), JAX_ENABLE_X64="0")
    result = subprocess.run([sys.executable, "-c", ZDT_SCRIPT, str(out), json.dumps(ZDT_FLAGS),
                             json.dumps(ALGORITHMS)],
                            capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    loaded = json.loads(result.stdout.split("LOADED", 1)[1])
    return out, loaded, result.stdout


@pytest.mark.slow
def test_a_benchmark_function_runs_without_any_robot_code(zdt_runs):
    out, loaded, stdout = zdt_runs
    assert loaded == [], loaded
    best = json.loads((out / "ga" / "whole" / "best" / "genome.json").read_text())
    assert set(best["objectives"]) == {"f1", "f2"} and len(best["genes"]) == 8
    assert "best f1" in stdout  # the command line's summary of a problem without episodes
    assert (out / "ga" / "whole" / "figures" / "fitness.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["vega", "nsga2"])
def test_multi_objective_runs_write_their_front(zdt_runs, algorithm):
    run = zdt_runs[0] / algorithm / "whole"
    front = read_history(run / "pareto.csv")
    rows = read_history(run / "history.csv")
    assert len(front) == int(float(rows[-1]["pareto/front_size"])) >= 1
    assert set(front[0]) >= {"rank_in_front", "f1", "f2", "x1", "g"}
    f1 = [float(r["f1"]) for r in front]
    assert f1 == sorted(f1, reverse=True)  # sorted by the first objective
    assert float(rows[-1]["pareto/hypervolume"]) >= float(rows[0]["pareto/hypervolume"]) >= 0
    assert (run / "figures" / "pareto.png").stat().st_size > 0
    assert (run / "front" / "knee" / "genome.json").is_file()
    assert not (zdt_runs[0] / "ga" / "whole" / "pareto.csv").exists()
    assert "distinct non-dominated designs" in zdt_runs[2]


@pytest.mark.slow
def test_k_objectives_reach_the_history_and_improve(zdt_runs):
    rows = read_history(zdt_runs[0] / "ga" / "whole" / "history.csv")
    assert [int(r["generation"]) for r in rows] == list(range(6))
    for column in ("fitness/best", "fitness/f1_best", "fitness/f2_best", "fitness/f2_mean",
                   "zdt/f1_min", "zdt/non_dominated"):
        assert column in rows[0], column
    # The first objective ranks the elites: the best -f1 never gets worse.
    best = [float(r["fitness/f1_best"]) for r in rows]
    assert all(b >= a for a, b in zip(best, best[1:])) and best[-1] > best[0]
    assert float(rows[0]["fitness/best"]) == float(rows[0]["fitness/f1_best"])


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_three_then_resumed_three_equals_six(zdt_runs, algorithm):
    out = zdt_runs[0] / algorithm
    whole = read_history(out / "whole" / "history.csv")
    split = read_history(out / "split" / "history.csv")
    assert [r["generation"] for r in split] == [r["generation"] for r in whole]
    for column in whole[0]:
        if column != "wall_s":
            assert [r[column] for r in split] == [r[column] for r in whole], column
    assert (json.loads((out / "split" / "population.json").read_text())
            == json.loads((out / "whole" / "population.json").read_text()))
    if algorithm != "ga":  # the archive is restored exactly
        assert ((out / "split" / "pareto.csv").read_text()
                == (out / "whole" / "pareto.csv").read_text())


def test_unknown_problems_and_objectives_are_one_line_errors(capsys):
    with pytest.raises(ValueError, match="unknown problem 'nope'; choose one of coevolution"):
        problems.make(RunConfig(problem="nope", objectives=("walk",)))
    with pytest.raises(SystemExit) as exit_info:
        cli.coevolve_main(["--problem", "nope", "--no-progress", "--describe-genome"])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and len(err.splitlines()) == 1
    assert "unknown problem 'nope'" in err


# Every simulation setting declared once


def _flag(field: str) -> str:
    return "--" + field.replace("_", "-")


def _help(parse, cls, prog, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        parse(cls, ["--help"], prog=prog)
    assert exit_info.value.code == 0
    return capsys.readouterr().out


def test_every_simulation_setting_is_a_flag_of_every_command_line(capsys):
    from conftest import load_experiment

    benchmark, fidelity = load_experiment("benchmark"), load_experiment("fidelity")
    helps = {"coevolve": _help(lambda _, argv, prog: cli.parse_coevolve(argv), None, "coevolve",
                               capsys),
             "benchmark": _help(cli.parse, benchmark.Benchmark, "benchmark.py", capsys)}
    fields = [f.name for f in dataclasses.fields(SimConfig)]
    for name, text in helps.items():
        missing = [f for f in fields if _flag(f) not in text]
        assert not missing, (name, missing)
    # Each flag sets its field (a value other than the default, of the field's type)
    from pinojax.engine.sim_config import SIM_RANGES

    for field in fields:
        default = getattr(SimConfig(), field)
        if field == "integrator":
            value = "rk4"
        elif isinstance(default, int):
            value = str(default + 1)
        else:  # between the default and the top of the field's range
            high = min(SIM_RANGES[field][1], 2 * default if default > 0 else 1.0)
            value = str((default + high) / 2 if default != high else default / 2)
            if field in ("push_earliest_fraction", "friction_scale_min"):
                value = "0.5"  # stays below push_latest_fraction, friction_scale_max
        parsed = cli.parse_coevolve([_flag(field), value]).config.sim
        assert getattr(parsed, field) != default, field
        # fidelity's candidates name settings by field
        candidate = fidelity.parse_candidate(f"{field}={value}", SimConfig())
        assert getattr(candidate, field) == getattr(parsed, field), field


def test_every_simulation_setting_reaches_config_json_and_robot_xml(tmp_path):
    sim = SimConfig(timestep_s=0.002, integrator="rk4", solver_iterations=3,
                    line_search_iterations=7, episode_s=2.5, walk_pace_m_s=0.125)
    config = RunConfig(problem="coevolution", objectives=("walk",), sim=sim)
    saved = json.loads(json.dumps(config.to_dict()))
    assert RunConfig.from_dict(saved, SimConfig) == config
    assert set(saved["sim"]) == {f.name for f in dataclasses.fields(SimConfig)}

    xml = mjcf.with_settings(BIPED10.mjcf(None, BIPED10.spec), sim)
    model = mujoco.MjModel.from_xml_string(xml)
    assert model.opt.timestep == 0.002 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert (model.opt.iterations, model.opt.ls_iterations) == (3, 7)
    assert mjcf.read_settings(model) == sim

    # A setting added later is one field: the MJCF writer reads the fields, not a list
    @dataclasses.dataclass(frozen=True)
    class Extended(SimConfig):
        new_setting_m: float = 0.25
        """A setting that did not exist when the writer was written."""

    model = mujoco.MjModel.from_xml_string(mjcf.with_settings(BIPED10.mjcf(None, BIPED10.spec),
                                                              Extended()))
    assert float(model.numeric("pinojax/sim/new_setting_m").data[0]) == 0.25

    # A robot.xml written before a setting of ADDED_LATER existed reads it as its default;
    # one missing any other setting is not a pinojax robot.xml
    def without(xml, field):
        return "\n".join(line for line in xml.splitlines() if f"pinojax/sim/{field}\"" not in line)

    older = without(xml, "slope_max_deg")
    assert "slope_max_deg" not in older and "slope_max_deg" in ADDED_LATER
    assert mjcf.read_settings(mujoco.MjModel.from_xml_string(older)) == sim
    with pytest.raises(KeyError):
        mjcf.read_settings(mujoco.MjModel.from_xml_string(without(xml, "episode_s")))


def test_a_robot_whose_body_changed_has_another_fingerprint():
    """A checkpoint of a robot whose parameter table changed under the same name is foreign."""
    stronger = dataclasses.replace(
        BIPED10, spec=dataclasses.replace(BIPED10.spec, torque_limit_nm=5.0))
    assert stronger.name == BIPED10.name
    assert stronger.digest() != BIPED10.digest()
    problem = problems.make(problems.presets("coevolution")["default"])
    assert problem.fingerprint()["robot_mjcf_sha256"] == BIPED10.digest()


def test_remembers_recent_simulates_a_repeated_genome_once():
    from pinojax.problems.base import remembers_recent

    calls = []
    fn = remembers_recent(lambda genes: calls.append(1) or len(calls), size=2)
    genes = np.arange(4, dtype=np.float32)
    assert fn(genes) == 1 and fn(genes.copy()) == 1  # same values: the remembered result
    assert fn(genes.astype(np.float64)) == 2  # another dtype is another call
    assert fn(genes) == 1  # still among the last two, and now the most recent
    assert fn(genes + 1) == 3 and fn(genes) == 1  # float64 was the oldest: forgotten
    assert fn(genes.astype(np.float64)) == 4
    assert len(calls) == 4


def test_a_front_is_written_as_distinct_designs_with_their_gait_and_walkers(tmp_path):
    """`write_front` of a front with a repeated design, where a stub's `describe` says which
    designs walk (its `front_kept` column): pareto.csv holds each design once with its gait class, front/member-<i>/
    holds each walker (i: its row), walking_end/ the walker of the highest first objective,
    trivial_end/ the last row, and the figure is drawn."""
    from zdt_problem import ZDT1

    from pinojax.io import results

    class Walkers(ZDT1):
        front_kept, front_label = "walks", "gait"  # the columns write_front reads
        front_kept_end = "walking_end"  # where it writes the first member kept

        def describe(self, genes):
            walks = np.asarray(genes)[:, 0] > 0.5
            return {**super().describe(genes), "walks": walks,
                    "gait": np.where(walks, "walks", "falls")}

    genomes = np.array([[0.9] + [0.0] * 7, [0.7] + [0.0] * 7, [0.9] + [0.0] * 7,
                        [0.2] + [0.0] * 7, [0.6] + [0.0] * 7])
    fitness = np.array([[3.0, 0.1], [2.0, 0.2], [3.0, 0.1], [0.5, 0.9], [1.0, 0.5]])
    results.write_front(tmp_path, Walkers(), genomes, fitness, seed=0)
    front = read_history(tmp_path / results.PARETO)
    assert [float(r["f1"]) for r in front] == [3.0, 2.0, 1.0, 0.5]  # the repeat once, sorted
    assert [r["gait"] for r in front] == ["walks", "walks", "walks", "falls"]
    members = sorted(p.name for p in (tmp_path / "front").glob("member-*"))
    assert members == ["member-0", "member-1", "member-2"]

    def genes_of(name):
        return json.loads((tmp_path / "front" / name / "genome.json").read_text())["genes"]
    assert genes_of("walking_end") == genomes[0].tolist()
    assert genes_of("trivial_end") == genomes[3].tolist()
    assert (tmp_path / "front" / "knee" / "genome.json").is_file()
    assert (tmp_path / "figures" / "pareto.png").stat().st_size > 0
    # written again with fewer walkers, the former members go
    results.write_front(tmp_path, Walkers(), genomes[3:4], fitness[3:4], seed=0)
    assert not list((tmp_path / "front").glob("member-*"))
    assert not (tmp_path / "front" / "walking_end").exists()


def test_an_exported_trajectory_keeps_every_tenth_step_and_the_last(tmp_path):
    from pinojax.io import results

    path = tmp_path / "trajectory.npz"
    qpos = np.arange(25 * 3, dtype=np.float32).reshape(25, 3)
    np.savez_compressed(path, time_s=np.arange(1, 26) * 1e-3, qpos=qpos,
                        alive=np.arange(25) < 22, episode_s=np.float32(0.025))
    results.thin_trajectory(path)
    thinned = results.load_trajectory(path)
    rows = [0, 10, 20, 24]
    np.testing.assert_array_equal(thinned["qpos"], qpos[rows])
    np.testing.assert_allclose(thinned["time_s"], np.array(rows) * 1e-3 + 1e-3)
    np.testing.assert_array_equal(thinned["alive"], [True, True, True, False])
    assert thinned["episode_s"] == np.float32(0.025)  # not a per-step array: kept


@pytest.mark.parametrize("problem_name", ["coevolution", "pino_controller"])
def test_several_episodes_a_genome_share_their_draws_across_the_generation(problem_name):
    """With episodes_per_genome K, one evaluation draws K conditions and every genome meets
    all K (common random numbers); with 1, each genome has a draw of its own, as before."""
    import jax

    preset = problems.presets(problem_name)["default"]
    sim = dataclasses.replace(preset.sim, push_max_m_s=0.1, episodes_per_genome=3)
    problem = problems.make(dataclasses.replace(preset, sim=sim))
    conditions = problem.sample_conditions(jax.random.key(0), 5)
    push = getattr(conditions, "push", conditions)
    assert push.time_s.shape == (5, 3) and push.velocity_m_s.shape == (5, 3, 2)
    assert np.all(np.asarray(push.time_s) == np.asarray(push.time_s)[0])  # every genome
    assert len(np.unique(np.asarray(push.time_s)[0])) == 3  # three different draws
    single = problems.make(dataclasses.replace(preset, sim=dataclasses.replace(
        sim, episodes_per_genome=1))).sample_conditions(jax.random.key(0), 5)
    times = np.asarray(getattr(single, "push", single).time_s)
    assert times.shape == (5,) and len(np.unique(times)) == 5
    assert problem.memory_bytes(10) == 3 * problems.make(dataclasses.replace(
        preset, sim=dataclasses.replace(sim, episodes_per_genome=1))).memory_bytes(10)


@pytest.mark.slow  # compiles one short biped rollout of 3 x 2 robots
def test_the_fitness_of_several_episodes_is_the_mean_of_each_alone():
    """Each of a genome's K episodes is its own: episode k's metrics do not depend on what
    the other columns simulate, and the fitness is the mean of the K episodes' fitness."""
    import jax
    import jax.numpy as jnp

    sim = SimConfig(timestep_s=0.002, episode_s=0.2, push_max_m_s=0.3,
                    push_earliest_fraction=0.1, push_latest_fraction=0.3, episodes_per_genome=2)
    config = RunConfig(problem="coevolution", sim=sim, objectives=("distance",))
    problem = problems.make(config)
    population = jax.random.uniform(jax.random.key(1), (3, problem.genome.size))
    conditions = problem.sample_conditions(jax.random.key(2), 3)  # (3, 2)
    metrics = problem.jit_evaluate(population, conditions)
    assert metrics.distance_m.shape == (3, 2)
    fitness = np.asarray(problem.fitness(metrics))
    each = []
    for k in range(2):  # both columns meet draw k: the same program, episode k twice
        twice = jax.tree_util.tree_map(lambda x, k=k: jnp.stack([x[:, k], x[:, k]], 1),
                                       conditions)
        alone = problem.jit_evaluate(population, twice)
        np.testing.assert_array_equal(alone.distance_m[:, 0], alone.distance_m[:, 1])
        np.testing.assert_array_equal(alone.distance_m[:, k], metrics.distance_m[:, k])
        each.append(np.asarray(problem.fitness(alone)))
    assert not np.allclose(each[0], each[1])  # the two pushes differ
    np.testing.assert_allclose(fitness, (each[0] + each[1]) / 2, rtol=1e-6, atol=1e-9)
    assert jnp.asarray(problem.summary(problem.fitness(metrics), metrics, population)[
        "episode/distance_best_m"]).shape == ()
