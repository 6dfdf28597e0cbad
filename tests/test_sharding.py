"""The population sharded over several devices, of one process or of several (jax.distributed),
gives the single-device results."""

import csv
import dataclasses
import os
import socket
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import problems, runner
from pinojax.io.checkpoint import restore_checkpoint

pytestmark = pytest.mark.slow  # separate processes: deselect with -m "not slow"

GENERATIONS, POPULATION, SEEDS = 3, 16, 2

#: The one-process run, as coevolve flags: ZDT1 (tests/zdt_problem.py), with the GA and with
#: VEGA, whose archive is replicated over the devices while the population is split. Sharding
#: splits only the population axis; the problem's evaluation is per genome, so what this
#: checks (the layout, the gathers selection needs, the archive) does not depend on the
#: problem, and ZDT1 compiles in a second where the biped took a minute and a half.
RUN_FLAGS = ["--problem", "zdt_problem:make", "--objectives", "f1", "f2", "--pop",
             str(POPULATION), "--generations", str(GENERATIONS), "--seeds", str(SEEDS)]

SCRIPT = textwrap.dedent(f"""
    import sys
    import jax, numpy as np
    from pinojax import cli, problems, runner

    assert len(jax.devices()) == 4, jax.devices()
    saved = {{}}
    for algorithm in ("ga", "vega"):
        config = cli.parse_coevolve({RUN_FLAGS!r} + ["--algorithm", algorithm]).config
        problem = problems.make(config)
        results = {{}}
        for devices in (1, 4):
            step, _ = runner.compiled_step(problem, config.ga, {SEEDS}, devices)
            state = runner.place(runner.initial_state(config, problem),
                                 runner.state_sharding(devices, config.ga))
            history = []
            for _ in range(config.generations):
                state, metrics = step(state, config.ga)
                history.append(np.asarray(metrics["fitness/mean"]))
            if devices == 4:
                assert len(state.population.sharding.device_set) == 4, state.population.sharding
            results[devices] = (np.asarray(state.population), np.array(history),
                                jax.tree_util.tree_map(np.asarray, state.archive))
        np.testing.assert_allclose(results[1][1], results[4][1], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(results[1][0], results[4][0], rtol=1e-5, atol=1e-6)
        for name in results[1][2]:
            np.testing.assert_allclose(results[1][2][name], results[4][2][name], rtol=1e-5,
                                       atol=1e-6)
        saved[algorithm + "_population"] = results[1][0]
        saved[algorithm + "_fitness_mean"] = results[1][1]
    np.savez(sys.argv[1], **saved)
    print("SHARDED-EQUAL", sorted(saved))
""")


def _env(host_devices: int) -> dict:
    return dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={host_devices}",
                JAX_PLATFORMS="cpu")


@pytest.fixture(scope="module")
def single_device(tmp_path_factory):
    """The run on one device and on four of one process: (stdout, saved single-device arrays)."""
    path = tmp_path_factory.mktemp("sharding") / "single.npz"
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(path)], env=_zdt_env(4),
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout, np.load(path)


def test_sharded_run_equals_single_device(single_device):
    stdout, saved = single_device
    assert "SHARDED-EQUAL" in stdout
    assert saved["vega_population"].shape == (SEEDS, POPULATION, 8)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


#: The two-process run evolves ZDT1 (tests/zdt_problem.py): what it checks (jax.distributed,
#: process 0 writing the results, checkpoints of a population split over processes) does not
#: depend on the problem, and ZDT1 compiles in a second where the biped takes a minute.
ZDT_FLAGS = ["--problem", "zdt_problem:make", "--objectives", "f1", "f2", "--pop", "16",
             "--generations", str(GENERATIONS), "--seeds", str(SEEDS), "--checkpoint-every", "2",
             "--no-render", "--no-progress"]


def _zdt_env(host_devices: int) -> dict:
    tests = os.path.dirname(os.path.abspath(__file__))
    return dict(_env(host_devices), PYTHONPATH=os.pathsep.join(
        [tests, os.environ.get("PYTHONPATH", "")]))


def _read_rows(folder) -> list[dict]:
    with (folder / "history.csv").open() as f:
        return list(csv.DictReader(f))


def test_two_processes_equal_single_device(tmp_path):
    """`coevolve --distributed` in two processes of two devices each: the same history, and a
    checkpoint of the same population, as one device."""
    reference, run = tmp_path / "reference", tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", *ZDT_FLAGS, "--out",
                           str(reference)], env=_zdt_env(1), capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    port = _free_port()
    processes = [subprocess.Popen(
        [sys.executable, "-m", "pinojax", "coevolve", *ZDT_FLAGS, "--devices", "4",
         "--coordinator", f"localhost:{port}", "--num-processes", "2", "--process-id", str(i),
         "--out", str(run)],
        env=_zdt_env(2), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in (0, 1)]
    try:
        outputs = [p.communicate(timeout=600) for p in processes]
    finally:
        for p in processes:
            p.kill()
    for p, (_, err) in zip(processes, outputs):
        assert p.returncode == 0, err[-3000:]
    assert "results in" in outputs[0][0] and "results in" not in outputs[1][0]

    rows, expected = _read_rows(run), _read_rows(reference)
    assert len(rows) == GENERATIONS * SEEDS  # written once, by process 0
    for column in ("fitness/best", "fitness/mean", "fitness/f2_mean", "zdt/non_dominated"):
        np.testing.assert_allclose([float(r[column]) for r in rows],
                                   [float(r[column]) for r in expected], rtol=1e-5, atol=1e-6)

    config = problems.load_config(run, problem="zdt_problem:make")
    assert config == dataclasses.replace(
        problems.load_config(reference, problem="zdt_problem:make"), devices=4)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    problem = problems.make(config)

    def float32(x):  # the run's dtype; this test process runs in x64
        return (jax.ShapeDtypeStruct(x.shape, np.float32)
                if jnp.issubdtype(x.dtype, jnp.floating) else x)

    template = jax.tree_util.tree_map(float32, runner.initial_state(config, problem))
    metadata = config.fingerprint(problem.fingerprint())
    generation, state = restore_checkpoint(run, template, metadata)
    _, single = restore_checkpoint(reference, template, metadata)
    assert generation == GENERATIONS
    np.testing.assert_allclose(np.asarray(state.population), np.asarray(single.population),
                               rtol=1e-5, atol=1e-6)
