"""Faults: every bad input is one line and exit status 2 and changes no file; a run stopped by a
signal says so in its exit status; a run killed at any moment resumes to the same history.

The runs here evolve ZDT1 (`zdt_problem.py`): no MuJoCo, a generation step that compiles in
about a second, so the suite can afford real processes and real signals.
"""

import csv
import json
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import time

import pytest

from pinojax import cli

TESTS = pathlib.Path(__file__).resolve().parent
ZDT = ["--problem", "zdt_problem:make", "--objectives", "f1", "f2", "--pop", "16",
       "--no-progress", "--no-render"]


def snapshot(folder: pathlib.Path) -> dict:
    """Every file below `folder` with its bytes, and every folder."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A folder with a finished ZDT run, a file, a non-empty folder and broken inputs."""
    ws = tmp_path_factory.mktemp("faults")
    assert cli.coevolve_main(ZDT + ["--generations", "2", "--out", str(ws / "run")]) == 0
    (ws / "file.txt").write_text("not a folder")
    (ws / "notempty").mkdir()
    (ws / "notempty" / "x").write_text("x")
    (ws / "garbage").mkdir()
    (ws / "garbage" / "config.json").write_text("{not json")
    (ws / "population.json").write_text('{"genes": [[0.5, 0.5]], "genome": []}')
    (ws / "notjson.json").write_text("\x00\x01")
    return ws


# (flags, words the one line must contain). Each case runs `coevolve` with --out
# <workspace>/new-run appended unless it names its own --out or --resume.
CASES = [
    (["--no-such-flag"], "Unrecognized options: --no-such-flag"),
    (["--pop", "1"], "population_size must be a number in [2, 100000000], got 1"),
    (["--pop", "1000000000000"], "population_size must be a number in [2"),
    (["--pop", "ten"], "--pop"),
    (["--pop", "100000000"], "GiB per cpu device"),  # in range, but not in memory
    (["--algorithm", "nsga3"], "unknown algorithm 'nsga3'; choose one of ga, vega, nsga2"),
    (["--compaction", "9"], "compaction must be a number in [0, 8], got 9"),
    (["--islands", "4", "--migrate-every", "-1"], "migrate_every must be a number in [0"),
    (["--resume", "{ws}/run", "--islands", "2"], "--islands is a setting of a new run"),
    (["--pop", "8", "--archive-size", "8"], "archive_size must be a number in [0, 7], got 8"),
    (["--objectives", "movability,nope"], "unknown objective nope"),
    (["--mutation-rate", "1.5"], "mutation_rate must be a number in [0.0, 1.0], got 1.5"),
    (["--mutation-rate", "nan"], "mutation_rate must be a number in [0.0, 1.0], got nan"),
    (["--crossover-rate", "-0.1"], "crossover_rate must be a number in [0.0, 1.0]"),
    (["--mutation-scale", "nan"], "mutation_scale must be a number in [0.0, 10.0], got nan"),
    (["--mutation-scale", "inf"], "mutation_scale must be a number in [0.0, 10.0], got inf"),
    (["--blx-alpha", "nan"], "blx_alpha must be a number in [0.0, 10.0], got nan"),
    (["--blx-alpha", "inf"], "blx_alpha must be a number in [0.0, 10.0], got inf"),
    (["--elites", "100"], "num_elites must be a number in [0, 99], got 100"),
    (["--elites", "-1"], "num_elites must be a number in [0, 99], got -1"),
    (["--tournament-size", "0"], "tournament_size must be a number in [1"),
    (["--selection", "best"], "unknown selection 'best'; choose one of roulette, tournament"),
    (["--integrator", "implicit"], "unknown integrator 'implicit'"),
    (["--timestep-s", "0"], "timestep_s must be a number in [1e-06, 0.1], got 0.0"),
    (["--timestep-s", "1e-300"], "timestep_s must be a number in [1e-06, 0.1], got 1e-300"),
    (["--timestep-s", "nan"], "timestep_s must be a number in [1e-06, 0.1], got nan"),
    (["--episode-s", "inf"], "episode_s must be a number in [0.001, 3600.0], got inf"),
    (["--episode-s", "1e300"], "episode_s must be a number in [0.001, 3600.0], got 1e+300"),
    (["--episode-s", "-1"], "episode_s must be a number in [0.001, 3600.0], got -1.0"),
    (["--timestep-s", "1e-6", "--episode-s", "3000"], "more than 2147483647"),
    (["--control-every", "0"], "control_every must be a number in [1, 1000], got 0"),
    (["--solver-iterations", "0"], "solver_iterations must be a number in [1, 1000]"),
    (["--ls-iterations", "0"], "line_search_iterations must be a number in [1, 1000]"),
    (["--push-max-m-s", "-0.1"], "push_max_m_s must be a number in [0.0, 10.0]"),
    (["--push-earliest-fraction", "0.9"], "is after push_latest_fraction (0.8)"),
    (["--upright-tilt-deg", "200"], "upright_tilt_deg must be a number in [0.0, 180.0]"),
    (["--seed", "-1"], "seed must be a number in [0, 2147483646], got -1"),
    (["--seed", "100000000000000000000"], "seed must be a number in [0, 2147483646]"),
    (["--seeds", "0"], "seeds must be a number in [1, 100000], got 0"),
    (["--generations", "0"], "generations must be a number in [1, 1000000000], got 0"),
    (["--checkpoint-every", "0"], "checkpoint_every must be a number in [1, 1000000000]"),
    (["--best-candidates", "0"], "best_candidates must be a number in [1, 10000], got 0"),
    (["--devices", "0"], "devices must be a number in [1, 100000], got 0"),
    (["--devices", "3"], "population size 100 is not divisible by 3 devices"),
    (["--devices", "4"], "4 devices asked for, but only 1 cpu device(s) are visible"),
    (["--objective", "speed"], "unknown objective speed; choose from walk"),
    (["--objectives"], "give at least one objective"),
    (["--problem", "nope"], "unknown problem 'nope'; choose one of coevolution"),
    (["--problem", "no_such_module:make"], "cannot load the problem 'no_such_module:make'"),
    (["--preset", "fast"], "--preset"),
    (["--initial-population", "{ws}/missing.json"], "cannot read the population"),
    (["--initial-population", "{ws}/population.json"], "population.json holds genomes of another"),
    (["--initial-population", "{ws}/notjson.json"], "cannot read the population"),
    (["--out", "{ws}/file.txt"], "file.txt is a file, not a folder"),
    (["--out", "/proc/pinojax-run"], "cannot create the run folder /proc/pinojax-run"),
    (["--out", "{ws}/run"], "already holds a run; resume it with --resume"),
    (["--out", "{ws}/notempty"], "notempty is not empty"),
    (["--resume", "{ws}/missing"], "missing is not a pinojax run folder (no config.json)"),
    (["--resume", "{ws}/file.txt"], "file.txt is not a pinojax run folder"),
    (["--resume", "{ws}/garbage"], "config.json is not a readable pinojax config"),
    (["--resume", "{ws}/run", "--pop", "9"], "cannot be changed when resuming"),
    (["--resume", "{ws}/run", "--out", "{ws}/elsewhere"], "--out cannot be changed"),
    (["--num-processes", "0"], "--num-processes must be at least 1, got 0"),
    (["--num-processes", "2", "--process-id", "3"], "--process-id must be in [0, 2), got 3"),
]


@pytest.mark.parametrize("flags, words", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_is_one_line_exit_2_and_changes_nothing(workspace, capsys, flags, words):
    flags = [f.format(ws=workspace) for f in flags]
    if not {"--out", "--resume"} & set(flags):
        flags += ["--out", str(workspace / "new-run")]
    before = snapshot(workspace)
    with pytest.raises(SystemExit) as exit_info:
        cli.coevolve_main(flags + ["--no-progress", "--no-render"])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("coevolve: error: ") and words in err, err
    assert snapshot(workspace) == before


def test_there_are_at_least_40_cases():
    assert len(CASES) >= 40


def test_resume_with_nothing_to_do_warns_and_changes_nothing(workspace, capsys):
    before = snapshot(workspace / "run")
    assert cli.coevolve_main(["--resume", str(workspace / "run"), "--generations", "1",
                              "--no-progress", "--no-render"]) == 0
    out = capsys.readouterr().out
    assert "is at generation 2 already, not before --generations 1: nothing to do" in out
    assert "compiled" not in out
    assert snapshot(workspace / "run") == before


def test_results_written_again_drop_what_showed_the_former_best(workspace, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    stale = [run / "best" / "replay.json", run / "figures" / "filmstrip.png",
             run / "videos" / "best.mp4"]
    for path in stale:
        path.parent.mkdir(exist_ok=True)
        path.write_text("of the former best")
    assert cli.coevolve_main(["--resume", str(run), "--generations", "3", "--no-progress",
                              "--no-render"]) == 0
    assert [path for path in stale if path.exists()] == []
    assert (run / "best" / "genome.json").is_file()


# Real processes, real signals


def _env() -> dict:
    return dict(os.environ, JAX_ENABLE_X64="0", PYTHONUNBUFFERED="1", PYTHONPATH=os.pathsep.join(
        [str(TESTS), os.environ.get("PYTHONPATH", "")]))


def _coevolve(*flags) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pinojax", "coevolve", *ZDT, *flags],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())


def _history(folder) -> list[dict]:
    with open(folder / "history.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def _wait_for(process: subprocess.Popen, text: str) -> None:
    """Read the process's stdout until a line contains `text`."""
    for line in process.stdout:
        if text in line:
            return
    raise AssertionError(f"the run ended before printing {text!r}: {process.stderr.read()}")


GENERATIONS = 300


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("whole") / "run"
    process = _coevolve("--generations", str(GENERATIONS), "--checkpoint-every", "7",
                        "--out", str(folder))
    assert process.wait(timeout=300) == 0, process.stderr.read()
    return folder


def test_sigterm_stops_with_status_143_and_a_resumable_checkpoint(uninterrupted, tmp_path):
    folder = tmp_path / "run"
    process = _coevolve("--generations", "100000", "--checkpoint-every", "1000",
                        "--out", str(folder))
    _wait_for(process, "the generation step")
    time.sleep(1.0)
    process.send_signal(signal.SIGTERM)
    status = process.wait(timeout=120)
    err = process.stderr.read().strip().splitlines()
    assert status == 143, err
    assert err[-1].startswith("coevolve: stopped by SIGTERM at generation "), err
    generation = int(err[-1].split("generation ")[1].split(";")[0])
    assert 0 < generation < 100000
    steps = sorted(int(p.name) for p in (folder / "checkpoints").iterdir())
    assert steps[-1] == generation and len(_history(folder)) == generation


@pytest.mark.parametrize("moment", ["before the first generation", "at a random moment"])
def test_sigkill_at_any_moment_then_resume_equals_the_uninterrupted_run(
        uninterrupted, tmp_path, moment):
    folder = tmp_path / "run"
    process = _coevolve("--generations", str(GENERATIONS), "--checkpoint-every", "7",
                        "--out", str(folder))
    if moment == "before the first generation":  # while compiling, after the folder exists
        deadline = time.monotonic() + 120
        while not (folder / "checkpoints").exists() and time.monotonic() < deadline:
            time.sleep(0.01)
    else:
        _wait_for(process, "the generation step")
        time.sleep(random.Random(moment).uniform(0.0, 1.5))
    process.kill()
    process.wait(timeout=60)
    resumed = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                              str(folder), "--no-progress", "--no-render"],
                             capture_output=True, text=True, env=_env(), timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert _history(folder) == _history(uninterrupted)
    best = json.loads((folder / "best" / "genome.json").read_text())
    assert best == json.loads((uninterrupted / "best" / "genome.json").read_text())


@pytest.mark.parametrize("text", [
    # boxed, where the terminal has box characters
    "╭─ Value error ──────╮\n│ Error parsing config.sim: timestep_s must be │\n│ a number │\n"
    "│ ──────── │\n│ For full helptext, run coevolve --help │\n╰──────────╯\n",
    # plain: title, rules of dashes, message, hint
    " Value error \n ------------ \n  Error parsing config.sim: timestep_s must be\n  a number \n"
    " ------------\n  For full helptext, run coevolve --help \n",
])
def test_tyro_messages_become_one_line(text):
    assert cli._one_line(text) == "Error parsing config.sim: timestep_s must be a number"
