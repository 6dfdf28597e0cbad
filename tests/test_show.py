"""Seeing and checking an evolved robot: the biped's `show` on a tiny run, and the native replay.

The replay is checked against MJX as the oracle: the suite is float64 on both sides with the same
timestep, so the C engine must reproduce the MJX episode almost to round-off, and end it the
same way. Measured: over the tiny run's 0.3 s, distance within 2e-15 m and pelvis within 1e-12 m;
over 0.8 s for a standing (stalling), two falling and a walking genome, distance within 4e-13 m
and every qpos entry within 3e-11. The tolerance, 1e-9, leaves room for other CPUs and versions.
"""

import dataclasses
import functools
import json
import pathlib
import os
import warnings

import imageio.v3 as iio
import jax
import jax.numpy as jnp
import matplotlib.image
import mujoco
import numpy as np
import pytest
from test_evolve import TINY  # tests/ is on sys.path under pytest's default import mode

from pinojax import cli, problems, runner
from pinojax.problems.coevolution import LAYOUT, show
from pinojax.problems.coevolution import problem as biped
from pinojax.io.checkpoint import CheckpointError
from pinojax.viz import render


# Same SimConfig as test_evolve's TINY, so the compiled generation step and the recorded
# trajectory are shared through runner's caches when both files run in one session.
SHOW_RUN = dataclasses.replace(TINY, generations=2)
REPLAY_TOLERANCE_M = 1e-9  # measured at most 3e-11; see the docstring


# A run, its video and the C engine's replay: deselect with -m "not slow".
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def shown(tmp_path_factory):
    """A tiny run and what `show` made of it: (folder, show's dict, logged lines)."""
    folder = tmp_path_factory.mktemp("runs") / "show"
    runner.run(SHOW_RUN, folder, problem=problems.make(SHOW_RUN), progress=False, log=lambda *_: None)
    lines = []
    with warnings.catch_warnings():
        # imageio runs ffmpeg as a subprocess (fork + exec, no Python in the child)
        warnings.filterwarnings("ignore", "os.fork\\(\\) was called", RuntimeWarning)
        out = show.show(folder, log=lines.append)
    return folder, out, lines


@pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")  # ffmpeg reader
def test_video_has_one_frame_per_30th_of_a_second_until_half_a_second_after_the_stop(shown):
    folder, out, _ = shown
    trajectory = np.load(folder / "best" / "trajectory.npz")
    dt = SHOW_RUN.sim.control_dt_s
    end = show.video_end_index(trajectory["alive"], dt)
    expected = len(render.frame_indices(end, dt, show.VIDEO_FPS))
    video = iio.imread(folder / "videos" / "best.mp4", plugin="FFMPEG", index=None)
    assert video.shape == (expected, 480, 640, 3) and out["video_frames"] == expected
    assert expected == 9  # 150 steps of 2 ms: frames at 0, 1/30, ..., 8/30 s
    # The robot moves: consecutive frames differ, and no frame is a flat colour
    assert all(np.abs(np.diff(video.astype(int), axis=0)).mean(axis=(1, 2, 3)) > 0.05)
    assert video.reshape(len(video), -1).std(axis=1).min() > 10
    gif = iio.imread(folder / "videos" / "best.gif", index=None)
    assert gif.shape[:3] == (expected, 240, 320)


def test_filmstrip_shows_eight_labelled_frames(shown):
    folder, out, _ = shown
    image = matplotlib.image.imread(folder / "figures" / "filmstrip.png")
    assert out["filmstrip"] == str(folder / "figures" / "filmstrip.png")
    assert image.shape[1] == 8 * 240 + 7 * 4 and image.shape[0] > 320
    frames = [image[:320, k * 244:k * 244 + 240, :3] for k in range(8)]
    assert min(f.std() for f in frames) > 0.05  # robot and floor, not a blank frame
    assert np.abs(frames[0] - frames[-1]).mean() > 0.005  # the pose changed
    assert image[330:, :, :3].min() < 0.5  # dark label text in the white band


def test_joint_plot_is_written(shown):
    folder, _, _ = shown
    image = matplotlib.image.imread(folder / "figures" / "joints.png")
    assert image.shape[0] > 500 and image.shape[1] > 1000
    assert image[..., :3].std() > 0.05


def test_replay_reproduces_the_mjx_episode(shown):
    folder, out, lines = shown
    report = out["replay"]
    mjx, native = report["mjx"], report["native"]
    assert json.loads((folder / "best" / "replay.json").read_text()) == report
    assert report["settings"]["mjx_dtype"] == "float64"
    assert report["settings"]["steps"] == SHOW_RUN.sim.control_steps
    for flag in ("fell", "stalled", "diverged"):
        assert native[flag] == mjx[flag], flag
    assert native["distance_m"] == pytest.approx(mjx["distance_m"], abs=REPLAY_TOLERANCE_M)
    assert native["time_alive_s"] == pytest.approx(mjx["time_alive_s"], abs=1e-12)
    assert report["difference"]["max_pelvis_gap_episode_m"] < REPLAY_TOLERANCE_M
    assert mjx["distance_m"] > 0.01  # something to compare: the robot moved
    # The table is printed with both columns
    table = "\n".join(lines)
    assert "distance_m" in table and "native" in table and "same ending" in table


def test_replay_report_alone_equals_the_one_show_wrote(shown):
    folder, out, _ = shown
    assert show.replay_report(folder, write=False) == out["replay"]


@pytest.fixture(scope="module")
def long_trajectory():
    """The MJX trajectory over 0.8 s (past the 0.3 s episode) at TINY's timestep, compiled once."""
    problem = problems.make(TINY)
    return jax.jit(functools.partial(problem.trajectory, steps=400))


def _genes(**values):
    """A genome at the middle of every range, with some segments set to gene values."""
    genes = np.full(LAYOUT.size, 0.5)
    for name, value in values.items():
        genes[LAYOUT.slices()[name]] = value
    return genes


def test_native_metrics_follow_the_rollout_rules_for_walking_falling_and_stalling(
        long_trajectory):
    # A robot that stands still (stalls at 0.5 s) and random ones whose oscillation starts at
    # once with the largest gains (two of these three fall within 0.8 s, one keeps going)
    standing = _genes(hip_gain_rad=0.0, knee_gain_rad=0.0, roll_amplitude_rad=0.0,
                      sway_drive=0.0, initial_vx_m_s=0.0, initial_knee_rad=0.0)
    rng = np.random.default_rng(0)
    genomes = [standing]
    for _ in range(3):
        genes = rng.uniform(size=LAYOUT.size)
        for name, value in (("ramp_s", 0.0), ("hip_gain_rad", 1.0), ("knee_gain_rad", 1.0)):
            genes[LAYOUT.slices()[name]] = value
        genomes.append(genes)
    endings = []
    for genes in genomes:
        record, metrics = long_trajectory(jnp.asarray(genes))
        native_record, native = biped.replay_genome(genes, TINY.sim, steps=400)
        native = show.replay.native_summary(native, TINY.sim)
        mjx = {"distance_m": float(metrics.distance_m), "fell": bool(metrics.fell),
               "stalled": bool(metrics.stalled), "diverged": bool(metrics.diverged),
               "time_alive_s": float(metrics.time_alive_s)}
        for flag in ("fell", "stalled", "diverged"):
            assert native[flag] == mjx[flag], (flag, mjx, native)
        assert native["time_alive_s"] == pytest.approx(mjx["time_alive_s"], abs=1e-12)
        assert native["distance_m"] == pytest.approx(mjx["distance_m"], abs=REPLAY_TOLERANCE_M)
        np.testing.assert_array_equal(native_record["alive"], np.asarray(record["alive"]))
        np.testing.assert_allclose(native_record["qpos"], np.asarray(record["qpos"]),
                                   atol=REPLAY_TOLERANCE_M)
        endings.append("fell" if mjx["fell"] else "stalled" if mjx["stalled"] else "walked")
    # The cases the rules distinguish are all covered
    assert endings[0] == "stalled" and {"fell", "walked"} <= set(endings[1:]), endings


def test_stop_and_video_end_indices():
    alive = np.array([True] * 10 + [False] * 90)
    assert show.stop_index(alive) == 10
    assert show.video_end_index(alive, 0.01) == 10 + 1 + 50
    assert show.video_end_index(alive, 0.1) == 16
    assert show.stop_index(np.ones(7, bool)) == 6
    assert show.video_end_index(np.ones(7, bool), 0.01) == 7


def test_a_folder_that_is_not_a_run_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(ValueError, match="not a pinojax run folder"):
        show.show(tmp_path)
    with pytest.raises(ValueError, match="no such folder"):
        show.replay_report(tmp_path / "missing")
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["show", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert exit_info.value.code == 2
    assert "not a pinojax run folder" in err and len(err.splitlines()) == 1, err


def test_a_run_without_its_trajectory_is_a_one_line_error(shown, tmp_path):
    folder, _, _ = shown
    partial = tmp_path / "partial"
    (partial / "best").mkdir(parents=True)
    for name in ("config.json", "best/genome.json"):
        (partial / name).write_bytes((folder / name).read_bytes())
    with pytest.raises(CheckpointError, match="best has no trajectory.npz") as error:
        show.show(partial)
    assert len(str(error.value).splitlines()) == 1


def test_a_native_replay_asked_again_is_remembered_and_equals_a_fresh_one(shown):
    folder, _, _ = shown
    run = show.load_run(folder)
    genes, sim = run.best["genes"], run.config.sim
    biped._RECENT_REPLAYS.clear()
    stopped = biped.replay_genome(genes, sim, mj_model=run.mj_model, steps=40, until_stopped=True)
    assert len(biped._RECENT_REPLAYS) == 1
    # The same robot loaded again (another MjModel, the same compiled bytes), the full episode
    # asked for: served from the episode above, which did not stop in 40 steps
    assert bool(stopped[1].alive) and len(stopped[0]["time_s"]) == 40
    again = biped.replay_genome(genes, sim, mj_model=mujoco.MjModel.from_xml_path(
        str(folder / "best" / "robot.xml")), steps=40)
    assert len(biped._RECENT_REPLAYS) == 1
    biped._RECENT_REPLAYS.clear()
    fresh = biped.replay_genome(genes, sim, mj_model=run.mj_model, steps=40)
    for record in (stopped[0], again[0]):
        for name, values in fresh[0].items():
            np.testing.assert_array_equal(record[name], values)
    # Another number of steps is another episode
    biped.replay_genome(genes, sim, mj_model=run.mj_model, steps=20)
    assert len(biped._RECENT_REPLAYS) == 2


@pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")  # ffmpeg
@pytest.mark.parametrize("flags, written", [([], "videos/best."),  # the mp4 may fit
                                            (["--no-video"], "figures/filmstrip.png")])
def test_show_on_a_full_disk_is_one_line_naming_the_file_and_leaves_no_partial_file(
        shown, tmp_path, capsys, flags, written):
    import shutil
    import subprocess

    folder, _, _ = shown
    mount = tmp_path / "disk"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.strip() or made.returncode}")
    try:
        run = mount / "run"
        shutil.copytree(folder, run, ignore=shutil.ignore_patterns("videos"))
        listed = json.loads((run / "results.json").read_text())["files"]
        for figure in (run / "figures").iterdir():  # what show drew, not the run
            if f"figures/{figure.name}" not in listed:
                figure.unlink()
        used = os.statvfs(mount)
        used_kib = (used.f_blocks - used.f_bfree) * used.f_frsize // 1024
        # 8 KiB to spare: less than any video or figure
        subprocess.run(["mount", "-o", f"remount,size={used_kib + 8}k", str(mount)],
                       check=True)
        before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
        with pytest.raises(SystemExit) as exit_info:
            cli.main(["show", str(run), *flags])
        err = capsys.readouterr().err.strip()
        assert exit_info.value.code == 2 and len(err.splitlines()) == 1, err
        assert err.startswith(f"pinojax: error: cannot write {run / written}"), err
        assert err.endswith(": No space left on device"), err
        failed = pathlib.Path(err.split("cannot write ")[1].split(": ")[0])
        after = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
        assert {p: after.get(p) for p in before} == before and not failed.exists()
        new = [p for p in after if p not in before]  # an mp4 written whole before the gif
        assert all(after[p] and ".partial" not in p.name for p in new), new
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)
