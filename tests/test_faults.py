"""Faults: every bad input is one line and exit status 2 and changes no file; a run stopped by a
signal says so in its exit status; a run killed at any moment resumes to the same history.

The runs here evolve ZDT1 (`zdt_problem.py`): no MuJoCo, a generation step that compiles in
about a second, so the suite can afford real processes and real signals.
"""

import contextlib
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

from pinojax import _tyro, cli


TESTS = pathlib.Path(__file__).resolve().parent
ZDT = ["--problem", "zdt_problem:make", "--objectives", "f1", "f2", "--pop", "16",
       "--no-progress", "--no-render"]


# Runs in separate processes, stopped and resumed: deselect with -m "not slow".
pytestmark = pytest.mark.slow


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
PLUGIN = ["--problem", "zdt_problem:make"]  # a run folder names a plug-in: the command line too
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
    (["--resume", "{ws}/run"], "names the plug-in problem 'zdt_problem:make', code from outside"),
    (["--resume", "{ws}/run", "--problem", "os:system"], "give --problem zdt_problem:make"),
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
    (["--problem", "os:getcwd"], "'os:getcwd' is not a problem factory"),
    (["--problem", "..evil:x"], "cannot load the problem '..evil:x'"),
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
    (["--resume", "{ws}/run", "--pop", "9", *PLUGIN], "cannot be changed when resuming"),
    (["--resume", "{ws}/run", "--out", "{ws}/elsewhere", *PLUGIN], "--out cannot be changed"),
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


def test_resume_with_nothing_to_do_warns_and_changes_nothing(workspace, capsys):
    before = snapshot(workspace / "run")
    assert cli.coevolve_main(["--resume", str(workspace / "run"), "--generations", "1",
                              *PLUGIN, "--no-progress", "--no-render"]) == 0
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
    assert cli.coevolve_main(["--resume", str(run), "--generations", "3", *PLUGIN,
                              "--no-progress", "--no-render"]) == 0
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
        delay = random.uniform(0.0, 1.5)  # a new moment each run, printed if it fails
        print(f"SIGKILL {delay:.3f} s after the generation step compiled")
        time.sleep(delay)
    process.kill()
    process.wait(timeout=60)
    resumed = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                              str(folder), *PLUGIN, "--no-progress", "--no-render"],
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
    assert _tyro.one_line(text) == "Error parsing config.sim: timestep_s must be a number"


# A run folder is data


def test_a_run_folder_never_imports_the_code_its_config_names(workspace, tmp_path, monkeypatch,
                                                               capsys):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    saved = json.loads((run / "config.json").read_text())
    saved["config"]["problem"] = "recorder_problem:make"
    (run / "config.json").write_text(json.dumps(saved))
    mark = tmp_path / "imported"
    monkeypatch.setenv("PINOJAX_RECORDER_MARK", str(mark))
    monkeypatch.delitem(sys.modules, "recorder_problem", raising=False)
    for command in (lambda: cli.coevolve_main(["--resume", str(run), "--generations", "5",
                                               "--no-progress", "--no-render"]),
                    lambda: cli.main(["show", str(run)])):
        with pytest.raises(SystemExit) as exit_info:
            command()
        err = capsys.readouterr().err.strip()
        assert exit_info.value.code == 2 and len(err.splitlines()) == 1, err
        assert "never loads code by itself: give --problem recorder_problem:make" in err, err
    assert "recorder_problem" not in sys.modules and not mark.exists()
    # Named on the command line, the plug-in is loaded (so the recorder does record)
    assert cli.main(["show", str(run), "--problem", "recorder_problem:make"]) == 0
    assert mark.read_text() == "imported"


# The results phase, locks and a full disk, in real processes


def _same_results(folder, reference) -> None:
    """The results of `folder` are those of `reference` (every file its results.json lists,
    figures aside) and so is its history."""
    listed = json.loads((reference / "results.json").read_text())["files"]
    names = [name for name in listed if not name.endswith(".png")]
    assert "best/genome.json" in names and "population.json" in names
    for name in names:
        assert (folder / name).read_bytes() == (reference / name).read_bytes(), name
    assert _history(folder) == _history(reference)


@pytest.mark.parametrize("point, sig", [
    ("results:start", "SIGTERM"), ("results:moving", "SIGTERM"), ("results:staged", "SIGKILL"),
    ("results:moving", "SIGKILL"), ("results:written", "SIGKILL")])
def test_a_stop_in_the_results_phase_then_resume_writes_the_uninterrupted_results(
        uninterrupted, tmp_path, point, sig):
    from pinojax.io import results

    folder = tmp_path / "run"
    stopped = subprocess.run(
        [sys.executable, "-m", "pinojax", "coevolve", *ZDT, "--generations", str(GENERATIONS),
         "--checkpoint-every", "7", "--out", str(folder)], capture_output=True, text=True,
        env=dict(_env(), PINOJAX_FAULT=f"{point}:{sig}"), timeout=300)
    if sig == "SIGTERM":
        assert stopped.returncode == 143, stopped.stderr
        last = stopped.stderr.strip().splitlines()[-1]
        assert last.startswith("coevolve: stopped by SIGTERM while writing the results of "
                               f"generation {GENERATIONS}; finish them with --resume"), last
    else:
        assert stopped.returncode == -signal.SIGKILL, stopped.stderr
    if point == "results:written":  # killed after results.json: the results are whole
        results.check_results(folder)
    else:
        with pytest.raises(results.ResultsIncomplete, match="--resume"):
            results.check_results(folder)
    resumed = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                              str(folder), *PLUGIN, "--no-progress", "--no-render"],
                             capture_output=True, text=True, env=_env(), timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    results.check_results(folder)
    _same_results(folder, uninterrupted)
    assert not list(folder.glob(".results-*")) and not (folder / ".lock").exists()


def test_two_new_runs_on_one_folder_one_runs_and_one_is_refused(uninterrupted, tmp_path):
    folder = tmp_path / "run"
    runs = [_coevolve("--generations", str(GENERATIONS), "--checkpoint-every", "7",
                      "--out", str(folder)) for _ in range(2)]
    statuses = [run.wait(timeout=300) for run in runs]
    assert sorted(statuses) == [0, 2], statuses
    refused = runs[statuses.index(2)].stderr.read().strip()
    assert len(refused.splitlines()) == 1, refused
    assert "already holds a run" in refused or "is in use by process" in refused, refused
    _same_results(folder, uninterrupted)


def test_a_second_resume_of_a_folder_in_use_is_refused_naming_the_holder(tmp_path):
    folder = tmp_path / "run"
    assert _coevolve("--generations", "5", "--out", str(folder)).wait(timeout=300) == 0
    first = subprocess.Popen([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                              str(folder), *PLUGIN, "--generations", "1000000",
                              "--no-progress", "--no-render"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=_env())
    _wait_for(first, "the generation step")
    second = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                             str(folder), *PLUGIN, "--generations", "1000000",
                             "--no-progress", "--no-render"],
                            capture_output=True, text=True, env=_env(), timeout=300)
    first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=120) == 143
    assert second.returncode == 2, second.stderr
    assert second.stderr.strip() == (f"coevolve: error: {folder} is in use by process "
                                     f"{first.pid} (a run, resume or show writing it); wait "
                                     "for it to end")
    keys = [(row["generation"], row["seed"]) for row in _history(folder)]
    assert len(keys) == len(set(keys)) and len(keys) > 5


@contextlib.contextmanager
def tmpfs(mount: pathlib.Path, size: str):
    """A tmpfs of `size` at `mount` (skips where this process may not mount one); yields a
    function that enlarges it to 64 MiB."""
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.strip() or made.returncode}")
    try:
        yield lambda: subprocess.run(["mount", "-o", "remount,size=64m", str(mount)],
                                     check=True)
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 400 KiB tmpfs that `grow()` enlarges: (its folder, grow)."""
    with tmpfs(tmp_path / "disk", "400k") as grow:
        yield tmp_path / "disk", grow


def test_a_full_disk_in_the_first_checkpoint_is_one_line_and_leaves_nothing_behind(tmp_path):
    mount = tmp_path / "disk"
    # 16 KiB: config.json fits, the checkpoint does not (orbax's threads fail after its save)
    with tmpfs(mount, "16k") as grow:
        command = [sys.executable, "-m", "pinojax", "coevolve", *ZDT, "--generations", "2",
                   "--out", str(mount / "run")]
        full = subprocess.run(command, capture_output=True, text=True, env=_env(),
                              timeout=300)
        err = full.stderr.strip().splitlines()
        assert full.returncode == 2 and len(err) == 1, err
        assert err[0].startswith("coevolve: error: cannot write the checkpoint of "
                                 "generation 0") and "No space left on device" in err[0]
        assert "orbax's report" not in err[0]  # it went with the folder
        time.sleep(0.5)  # orbax's threads, had they outlived the process
        assert list(mount.iterdir()) == []
        grow()  # the same command: not refused for a folder left "not empty"
        assert subprocess.run(command, capture_output=True, env=_env(),
                              timeout=300).returncode == 0


def test_a_full_disk_is_a_few_lines_and_the_run_resumes_once_space_is_back(
        uninterrupted, small_disk):
    mount, grow = small_disk
    folder = mount / "run"
    # The 400 KiB fill up near generation 400 (measured: 406); the resume runs the rest
    full = subprocess.run(
        [sys.executable, "-m", "pinojax", "coevolve", *ZDT, "--generations", "600",
         "--checkpoint-every", "7", "--out", str(folder)], capture_output=True, text=True,
        env=_env(), timeout=300)
    assert full.returncode == 2, full.stderr[-2000:]
    err = full.stderr.strip().splitlines()
    assert 1 <= len(err) <= 3 and "No space left on device" in err[-1], err
    grow()
    resumed = subprocess.run([sys.executable, "-m", "pinojax", "coevolve", "--resume",
                              str(folder), *PLUGIN, "--no-progress", "--no-render"],
                             capture_output=True, text=True, env=_env(), timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    history = _history(folder)
    assert [int(row["generation"]) for row in history] == list(range(600))
    assert history[:GENERATIONS] == _history(uninterrupted)


# experiments/pino_controller.py and `show` under the same discipline

PINO_CASES = [
    (["--starts", "x"], "--starts needs an integer, got 'x'"),
    (["--starts", "0"], "--starts must be at least 1"),
    (["--push-m-s", "nan"], "--push-m-s in [0, 10]"),
    (["--preset", "fast"], "unknown preset 'fast'; choose one of paper, default, quick"),
    (["--problem", "coevolution"], "unknown problem 'coevolution'"),
    (["--export", "{ws}/run"], "--export needs --out DIR"),
    (["--compare-only", "{ws}/missing"], "holds no finished run (no best/genome.json)"),
    (["--compare-only", "{ws}/run"], "names the plug-in problem 'zdt_problem:make'"),
    (["--resume", "{ws}/run"], "names the plug-in problem 'zdt_problem:make'"),
    (["--resume", "{ws}/garbage"], "config.json is not a readable pinojax config"),
    (["--resume"], "--resume needs a value"),
]


@pytest.mark.parametrize("flags, words", PINO_CASES, ids=[" ".join(c[0]) for c in PINO_CASES])
def test_pino_controller_bad_input_is_one_line_exit_2(workspace, capsys, flags, words):
    from conftest import load_experiment

    script = load_experiment("pino_controller")
    before = snapshot(workspace)
    assert script.main([f.format(ws=workspace) for f in flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("pino_controller: error: "), err
    assert words in err, err
    assert snapshot(workspace) == before


SHOW_CASES = [
    (["{ws}/missing"], "missing is not a pinojax run folder (no such folder)"),
    (["{ws}/file.txt"], "file.txt is not a pinojax run folder"),
    (["{ws}/garbage"], "config.json is not a readable pinojax config"),
    (["{ws}/notempty"], "notempty is not a pinojax run folder (no config.json)"),
]


@pytest.mark.parametrize("flags, words", SHOW_CASES, ids=[" ".join(c[0]) for c in SHOW_CASES])
def test_show_bad_input_is_one_line_exit_2(workspace, capsys, flags, words):
    before = snapshot(workspace)
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["show", *[f.format(ws=workspace) for f in flags]])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and len(err.splitlines()) == 1, err
    assert words in err, err
    assert snapshot(workspace) == before


def test_show_refuses_results_that_results_json_does_not_vouch_for(workspace, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    genome = run / "best" / "genome.json"
    genome.write_text(genome.read_text().replace('"seed": 0', '"seed": 7'))
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["show", str(run), *PLUGIN])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2, err
    assert err == (f"pinojax: error: {genome} is missing or is not the file the run wrote; "
                   f"finish them with --resume {run}")


def test_a_run_folder_lock_is_exclusive_and_a_dead_holders_file_does_not_block(tmp_path):
    from pinojax.io.lock import RunFolderBusy, RunFolderLock

    (tmp_path / ".lock").write_text("999999\n")  # left by a process that was killed
    with RunFolderLock(tmp_path) as held:
        assert held.held and (tmp_path / ".lock").read_text() == f"{os.getpid()}\n"
        with pytest.raises(RunFolderBusy, match=f"in use by process {os.getpid()} "):
            RunFolderLock(tmp_path).acquire()
    assert not (tmp_path / ".lock").exists()
    RunFolderLock(tmp_path).acquire().release()  # free again


# A run folder cannot reach outside itself


def _outside(tmp_path) -> pathlib.Path:
    """A folder beside the run with a file the run must never write: the link's target."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "victim").write_text("precious\n")
    (outside / "best.mp4").write_text("not the run's\n")
    return outside


# (the name in the run folder made a link, its target in `outside`, the words of the one line
# where the resume refuses it: None where the resume replaces the link and runs)
LINKS = [(".lock", "victim", None), ("config.json.tmp", "victim", None),
         ("results.json.tmp", "victim", None), (".results-new", ".", None),
         ("videos", ".", None), ("history.csv", "victim", "history.csv is a link out of")]


@pytest.mark.parametrize("name, target, refused", LINKS, ids=[c[0] for c in LINKS])
def test_a_link_in_a_run_folder_is_replaced_or_refused_never_written_through(
        workspace, tmp_path, capsys, name, target, refused):
    run, outside = tmp_path / "run", _outside(tmp_path)
    shutil.copytree(workspace / "run", run)
    (run / name).unlink(missing_ok=True)
    (run / name).symlink_to(outside / target)
    before = snapshot(outside)
    resume = ["--resume", str(run), "--generations", "3", *PLUGIN, "--no-progress",
              "--no-render"]
    if refused is None:
        assert cli.coevolve_main(resume) == 0
        from pinojax.io import results

        results.check_results(run)
        assert not (run / ".lock").exists() and not (run / "config.json").is_symlink()
    else:
        with pytest.raises(SystemExit) as exit_info:
            cli.coevolve_main(resume)
        err = capsys.readouterr().err.strip()
        assert exit_info.value.code == 2 and len(err.splitlines()) == 1, err
        assert refused in err, err
    assert snapshot(outside) == before


def test_a_lock_file_hard_linked_to_a_file_outside_is_replaced_not_written(
        workspace, tmp_path):
    run, outside = tmp_path / "run", _outside(tmp_path)
    shutil.copytree(workspace / "run", run)
    os.link(outside / "victim", run / ".lock")
    assert cli.coevolve_main(["--resume", str(run), "--generations", "3", *PLUGIN,
                              "--no-progress", "--no-render"]) == 0
    assert (outside / "victim").read_text() == "precious\n"
    assert os.stat(outside / "victim").st_nlink == 1 and not (run / ".lock").exists()


@pytest.mark.parametrize("header", [False, True], ids=["empty", "header only"])
def test_a_resume_of_an_emptied_history_warns_and_writes_the_generations_it_runs(
        workspace, tmp_path, capsys, header):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    first = (run / "history.csv").read_text().splitlines(keepends=True)[0]
    (run / "history.csv").write_text(first if header else "")
    assert cli.coevolve_main(["--resume", str(run), "--generations", "4", *PLUGIN,
                              "--no-progress", "--no-render"]) == 0
    out = capsys.readouterr().out
    assert "history.csv is missing or empty: the history of generations 0-1 is lost" in out
    assert [int(row["generation"]) for row in _history(run)] == [2, 3]


def test_show_writes_its_report_over_a_link_not_through_it(tmp_path):
    from pinojax.io import inside

    outside = _outside(tmp_path)
    (tmp_path / "run" / "best").mkdir(parents=True)
    (tmp_path / "run" / "best" / "replay.json").symlink_to(outside / "victim")
    inside.write_atomically(tmp_path / "run", tmp_path / "run" / "best" / "replay.json", "{}")
    assert (tmp_path / "run" / "best" / "replay.json").read_text() == "{}"
    assert not (tmp_path / "run" / "best" / "replay.json").is_symlink()
    (tmp_path / "run" / "videos").symlink_to(outside)
    with pytest.raises(inside.OutsideFolder, match="videos is a link out of the run folder"):
        with inside.atomic_output(tmp_path / "run", tmp_path / "run" / "videos" / "best.mp4"):
            pass
    assert sorted(p.name for p in outside.iterdir()) == ["best.mp4", "victim"]
    assert (outside / "victim").read_text() == "precious\n"


def test_an_output_that_fails_leaves_the_former_file_and_names_the_new_one(tmp_path):
    from pinojax.io import inside

    path = tmp_path / "figures" / "filmstrip.png"
    path.parent.mkdir()
    path.write_bytes(b"former")
    with pytest.raises(OSError, match=f"^cannot write {path}: No space left on device$"):
        with inside.atomic_output(tmp_path, path) as partial:
            partial.write_bytes(b"half")
            raise OSError(28, "No space left on device")
    assert path.read_bytes() == b"former" and sorted(os.listdir(path.parent)) == ["filmstrip.png"]


@pytest.mark.parametrize("xml", ['<include file="../outside.xml"/>',
                                 '<asset><mesh file="/etc/hostname"/></asset>',
                                 '<compiler meshdir="../../"/>'])
def test_a_robot_xml_may_read_no_file_outside_its_run_folder(tmp_path, xml):
    from pinojax.io import inside

    (tmp_path / "run" / "best").mkdir(parents=True)
    robot = tmp_path / "run" / "best" / "robot.xml"
    robot.write_text(f"<mujoco>{xml}</mujoco>")
    with pytest.raises(inside.OutsideFolder, match="outside the run folder"):
        inside.check_mjcf_inside(tmp_path / "run", robot)
    robot.write_text('<mujoco><include file="parts.xml"/></mujoco>')  # inside: read
    inside.check_mjcf_inside(tmp_path / "run", robot)


def test_pino_controller_export_refuses_a_seed_that_names_a_path(tmp_path, capsys):
    from conftest import load_experiment

    from pinojax import problems
    from pinojax.io import results

    run, out = tmp_path / "run", tmp_path / "out"
    (run / "best").mkdir(parents=True)
    results.write_config(run, problems.presets("pino_controller")["default"].to_dict())
    (run / "best" / "genome.json").write_text(json.dumps({"seed": "x/../../../victim"}))
    script = load_experiment("pino_controller")
    assert script.main(["--export", str(run), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "holds no seed" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


MULTIOBJECTIVE_CASES = [
    (["--calc", "9"], "--calc takes one of 1, 2"),
    (["--objectives", "walk"], "the calculation sets the objectives"),
    (["--export", "{ws}/missing", "--out", "{ws}/exported"], "holds no final front"),
    (["--export", "{ws}/run"], "--export RUN needs --out DIR"),
    (["--hypervolume", "{ws}/hv.png", "one={ws}/garbage"], "no history.csv in"),
]


@pytest.mark.parametrize("flags, words", MULTIOBJECTIVE_CASES,
                         ids=[" ".join(c[0]) for c in MULTIOBJECTIVE_CASES])
def test_multiobjective_bad_input_is_one_line_exit_2(workspace, capsys, flags, words):
    from conftest import load_experiment

    script = load_experiment("multiobjective")
    before = snapshot(workspace)
    assert script.main([f.format(ws=workspace) for f in flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("multiobjective: error: "), err
    assert words in err, err
    assert snapshot(workspace) == before


# Edited folders


def _resume_refused(run, capsys, words) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.coevolve_main(["--resume", str(run), "--generations", "5", *PLUGIN,
                           "--no-progress", "--no-render"])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2 and len(err.splitlines()) == 1, err
    assert words in err, err


def test_a_checkpoint_renamed_to_another_generation_is_refused(workspace, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    (run / "checkpoints" / "2").rename(run / "checkpoints" / "4")
    before = snapshot(run)
    _resume_refused(run, capsys, "holds the state of generation 2, not 4")
    assert snapshot(run) == before


def test_a_history_with_a_row_twice_is_refused_and_one_cut_mid_row_resumes(
        workspace, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    text = (run / "history.csv").read_text()
    rows = text.splitlines(keepends=True)
    (run / "history.csv").write_text(text + rows[-1])
    _resume_refused(run, capsys, "holds generation 1.0 of seed 0.0 twice")
    (run / "history.csv").write_text(text + rows[-1][:7])  # a write cut by a kill
    assert cli.coevolve_main(["--resume", str(run), "--generations", "3", *PLUGIN,
                              "--no-progress", "--no-render"]) == 0
    assert [int(row["generation"]) for row in _history(run)] == [0, 1, 2]


def test_a_resume_that_cannot_read_its_initial_population_keeps_its_history(
        workspace, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(workspace / "run", run)
    shutil.rmtree(run / "checkpoints")
    saved = json.loads((run / "config.json").read_text())
    saved["config"]["initial_population"] = str(tmp_path / "missing.json")
    (run / "config.json").write_text(json.dumps(saved))
    before = snapshot(run)
    _resume_refused(run, capsys, "cannot read the population")
    assert snapshot(run) == before


# A task with a warm-up: every stop ends with one line and 130 or 143, never an abort


def _warm_run(folder, iterations: int, *flags) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pinojax", "coevolve", "--problem", "warm_problem:make",
         *ZDT[2:], "--checkpoint-every", "1000", "--out", str(folder), *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=dict(_env(), PINOJAX_WARM_UP_ITERATIONS=str(iterations)))


@pytest.mark.parametrize("sig, moment", [
    ("SIGINT", "while the warm-up runs"),
    ("SIGTERM", "twice, the second while the results wait for the warm-up")])
def test_a_stop_while_the_warm_up_is_inside_xla_ends_cleanly_and_resumes(
        uninterrupted, tmp_path, sig, moment):
    folder = tmp_path / "run"
    twice = moment.startswith("twice")
    process = _warm_run(folder, 10**10 if twice else 3 * 10**7, "--generations",
                        "100000")
    _wait_for(process, "the generation step")
    number = getattr(signal, sig)
    process.send_signal(number)
    if twice:
        time.sleep(0.5)
        process.send_signal(number)
    status = process.wait(timeout=120)
    err = process.stderr.read().strip().splitlines()
    assert status == 128 + number and len(err) == 1, (status, err)
    assert ("stopped at once by a second " if twice else "stopped by ") + sig in err[0], err
    resumed = subprocess.run(
        [sys.executable, "-m", "pinojax", "coevolve", "--resume", str(folder),
         "--problem", "warm_problem:make", "--generations", str(GENERATIONS),
         "--no-progress", "--no-render"], capture_output=True, text=True, env=_env(),
        timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    history = _history(folder)[:GENERATIONS]
    assert history == _history(uninterrupted)[:len(history)]
