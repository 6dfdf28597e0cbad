"""Smoke test of experiments/perf/benchmark.py: the tiniest run writes positive numbers to JSON.

The profile's test comes first and compiles the rollout of population 3 over 20 steps afresh
(its kernels need the program's own names); the tiny benchmark then runs that program, loaded
from the run's persistent compilation cache (whose key ignores names), instead of compiling it
a second time.
"""

import json
import os
import sys

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from conftest import load_experiment


# The benchmark and profile scripts' compiles: deselect with -m "not slow".
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def benchmark():
    module = load_experiment("benchmark")
    yield module
    del sys.modules[module.__name__]


@pytest.fixture(scope="module")
def profile_step():
    module = load_experiment("profile_step")
    yield module
    del sys.modules[module.__name__]


def test_stages_come_from_the_name_stack(profile_step):
    step = "jit(evaluate)/rollout/while/body/vmap()/while/body/closed_call/while/body/"
    assert profile_step.stage_of(step + "step/forward/solve/while/body/add") == "solver"
    assert profile_step.stage_of(step + "step/forward/fwd_position/collision/min") == (
        "collision")
    # factor_m inside the integrator is the integrator's, not the mass matrix's.
    assert profile_step.stage_of(step + "step/euler/factor_m/mul") == "integrator"
    assert profile_step.stage_of(step + "step/forward/fwd_position/crb/mul") == "mass matrix"
    assert profile_step.stage_of(step + "controller/tanh") == "controller"
    assert profile_step.stage_of(step + "closed_call") == profile_step.PLUMBING
    # The episode's first mjx.forward is outside the step loop.
    assert profile_step.stage_of("jit(evaluate)/vmap(forward)/solve/mul") == (
        profile_step.OUTSIDE)


def test_instructions_without_a_name_stack_take_their_operands(profile_step):
    hlo = """
      %fusion.1 = f32[4]{0} fusion(%p.0), kind=kLoop, metadata={op_name="a/step/euler/mul"}
      %copy.2 = f32[4]{0} copy(%fusion.1)
      ROOT %dot.3 = f32[] dot(%copy.2, %copy.2), lhs_contracting_dims={0}
    """
    names = profile_step.instruction_names(hlo)
    assert names["fusion.1"] == names["copy.2"] == names["dot.3"] == "a/step/euler/mul"
    assert names["copy_2"] == "a/step/euler/mul"  # the form GPU kernel names take
    assert "p.0" not in names


def test_profile_counts_the_kernels_of_a_step(profile_step, tmp_path, capsys):
    # Population 3: a program no test before this one compiles. In this process the persistent
    # cache is already on, and a program cached by another test would lack the profile's names;
    # the tiny benchmark below loads this one.
    path = tmp_path / "profile.json"
    with jax.debug_key_reuse(True):
        result = profile_step.main(["--pop", "3", "--episode-s", "0.02", "--json", str(path)])
    assert json.loads(path.read_text())["physics_steps"] == 20
    stages = result["stages"]
    for stage in ("solver", "kinematics", "collision", "controller", "metrics"):
        assert stages[stage]["kernels_per_step"] > 0, stage
    assert result["kernels_per_step"] == pytest.approx(
        sum(row["kernels_per_step"] for row in stages.values()))
    assert result["kernels_outside_step_loop"] > 0
    assert sum(row["share_of_kernel_time"] for row in stages.values()) == pytest.approx(1.0)
    assert "kernels per physics step" in capsys.readouterr().out


def test_tiny_run_writes_positive_throughput(benchmark, tmp_path, capsys):
    path = tmp_path / "bench.json"
    with jax.debug_key_reuse(True):
        # The profile's population and episode: its program, from the persistent cache
        benchmark.main(["--sizes", "3", "--episode-s", "0.02", "--repeats", "1",
                        "--json", str(path)])
    report = json.loads(path.read_text())
    (row,) = report["results"]
    assert row["robots"] == 3
    for engine in ("mjx", "native"):
        assert row[engine]["status"] == "ok"
        assert row[engine]["steps_per_s"] > 0
        assert row[engine]["generation_s"] > 0
    assert row["mjx"]["compile_s"] > 0
    assert row["mjx"]["diverged"] == 0
    assert report["config"]["physics_steps"] == 20
    assert report["versions"]["mujoco"] == mujoco.__version__
    assert report["device"]["backend"] == jax.default_backend()
    assert report["device"]["xla_flags"] == os.environ.get("XLA_FLAGS", "")
    # conftest.py switches x64 on for the suite; the benchmark records what it ran in.
    assert row["mjx"]["dtype"] == report["device"]["jax_float"]
    out = capsys.readouterr().out
    assert "MJX/native" in out
    assert f"XLA_FLAGS: {os.environ.get('XLA_FLAGS') or '(none)'}." in out


def test_bad_arguments_exit_with_one_line(benchmark, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(["--sizes", "8,-3"])
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "benchmark.py: error: --sizes must be positive integers, got '8,-3'")


def test_evolved_population_repeats_the_genomes_in_order(benchmark):
    from pinojax.problems import coevolution
    from pinojax.robots import BIPED10
    genes = np.random.default_rng(0).uniform(size=(2, coevolution.LAYOUT.size))
    lengths, params, initial = benchmark.evolved_population(genes, 5, BIPED10.spec)
    for row in range(5):
        expected = coevolution.decode(jnp.asarray(genes[row % 2]), BIPED10.spec)
        np.testing.assert_allclose(lengths[row], expected.lengths_m, rtol=1e-6)
        np.testing.assert_allclose(params.beta[row], expected.controller.beta, rtol=1e-6)
        np.testing.assert_allclose(initial.joint_angles_rad[row],
                                   expected.initial.joint_angles_rad, rtol=1e-6)
    assert not np.allclose(lengths[0], lengths[1])


def test_foreign_population_exits_with_one_line(benchmark, tmp_path, capsys):
    (tmp_path / "population.json").write_text('{"genome": {}, "genes": [[0.5]]}')
    with pytest.raises(SystemExit):
        benchmark.main(["--population", str(tmp_path)])
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f"benchmark.py: error: --population: {tmp_path / 'population.json'} holds genomes of "
        "another layout than this problem's")


def test_first_walker_sums_generation_times_up_to_the_first_walker(tmp_path, capsys):
    first_walker = load_experiment("first_walker")
    rows = ["generation,seed,wall_s,gait/walkers,fitness/best,gait/walker_distance_best_m"]
    for generation, walkers in enumerate([(0, 0), (0, 0), (0, 3), (1, 4)]):
        for seed, count in enumerate(walkers):
            rows.append(f"{generation},{seed},{1.5 + generation},{count},0.{generation},0.2")
    (tmp_path / "history.csv").write_text("\n".join(rows) + "\n")
    log = tmp_path / "run.log"
    log.write_text("compiled the generation step in 30.5 s (tracing 7.0 s, XLA 23.5 s)\n")
    result = first_walker.main([f"{tmp_path}={log}"])[str(tmp_path)]
    first = result["first_walker"]
    assert first["generation"] == 2 and first["seeds_with_walkers"] == 1
    assert first["generation_wall_s"] == pytest.approx(1.5 + 2.5 + 3.5)
    assert first["from_start_s"] == pytest.approx(30.5 + 7.5)
    assert result["walkers_last"] == 5 and result["seeds"] == 2
    assert "generation 2" in capsys.readouterr().out
    del sys.modules[first_walker.__name__]


def test_compile_time_splits_xla_by_its_pass_log():
    compile_time = load_experiment("compile_time")
    step = "jit_seeds_generation_step"
    lines = [
        "I1216 23:59:59.500000    7 hlo_pass_pipeline.cc:303] Running HLO pass pipeline on "
        "module jit_small: simplification",
        "I1216 23:59:59.600000    7 hlo_pass_pipeline.cc:176] HLO pass: algsimp time: 90 ms "
        "(90000 us) (cumulative: 90 ms, max: 90 ms, #called: 1)",
        f"I1217 00:00:01.000000    9 hlo_pass_pipeline.cc:303] Running HLO pass pipeline on "
        f"module {step}: simplification",
        "I1217 00:00:01.500000    9 hlo_pass_pipeline.cc:176] HLO pass: algsimp time: 400 ms "
        "(400000 us) (cumulative: 1 s, max: 1 s, #called: 2)",
        "I1217 00:00:02.000000    9 hlo_pass_pipeline.cc:176] HLO pass: simplification "
        "time: 1 s (1000000 us) (cumulative: 2 s, max: 1 s, #called: 3)",
        "I1217 00:00:03.000000    9 hlo_pass_pipeline.cc:176] HLO pass: fusion time: 700 ms "
        "(700000 us) (cumulative: 3 s, max: 1 s, #called: 4)",
    ]
    lines = [line for line in lines if compile_time._LOG_LINE.match(line)]
    assert len(lines) == 6  # every line is read as XLA's log
    started = 23 * 3600 + 59 * 60 + 59.0  # XLA began at 23:59:59.0
    result = compile_time._pass_summary(lines, started, xla_s=10.0)
    assert result["module"] == step
    assert result["to_hlo_s"] == pytest.approx(2.0)  # across midnight
    assert result["hlo_passes_s"] == pytest.approx(2.0)
    assert result["codegen_s"] == pytest.approx(6.0)
    # The pipeline "simplification" also logs as a pass; it is not one of the slowest passes.
    assert result["slowest"] == [("fusion", 0.7), ("algsimp", 0.4)]
    del sys.modules[compile_time.__name__]
