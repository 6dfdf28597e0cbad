"""Smoke test of experiments/benchmark.py: the tiniest run writes positive numbers to JSON.

It compiles its own rollout (population 2, 20 steps; about 25 s on a 2-core CPU, most of it
compiling) and shares no compiled program with other tests.
"""

import json
import sys

import jax
import mujoco
import pytest

from conftest import load_experiment


@pytest.fixture(scope="module")
def benchmark():
    module = load_experiment("benchmark")
    yield module
    del sys.modules[module.__name__]


def test_tiny_run_writes_positive_throughput(benchmark, tmp_path, capsys):
    path = tmp_path / "bench.json"
    with jax.debug_key_reuse(True):
        benchmark.main(["--sizes", "2", "--episode-s", "0.02", "--repeats", "1",
                        "--json", str(path)])
    report = json.loads(path.read_text())
    (row,) = report["results"]
    assert row["robots"] == 2
    for engine in ("mjx", "native"):
        assert row[engine]["status"] == "ok"
        assert row[engine]["steps_per_s"] > 0
        assert row[engine]["generation_s"] > 0
    assert row["mjx"]["compile_s"] > 0
    assert row["mjx"]["diverged"] == 0
    assert report["config"]["physics_steps"] == 20
    assert report["versions"]["mujoco"] == mujoco.__version__
    assert report["device"]["backend"] == jax.default_backend()
    # conftest.py switches x64 on for the suite; the benchmark records what it ran in.
    assert row["mjx"]["dtype"] == report["device"]["jax_float"]
    assert "MJX/native" in capsys.readouterr().out


def test_bad_arguments_exit_with_one_line(benchmark, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(["--sizes", "8,-3"])
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "benchmark.py: error: --sizes must be positive integers, got '8,-3'")
