"""Tests of pinojax.viz: headless rendering, video and filmstrip files, and the plots.

The rendering tests need an OpenGL backend; where none works they fail with the RenderError that
names scripts/install_render_deps.sh (CI runs that script first), rather than skip.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib.image
import mujoco
import numpy as np
import pytest

from pinojax import viz

REPO_ROOT = Path(__file__).resolve().parents[1]

# A checkered floor, a light, and a free capsule "torso" with a hinged "arm", thrown along +x
SCENE_XML = """
<mujoco>
  <option timestep="0.005"/>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".8 .8 .8"
             width="64" height="64"/>
    <material name="grid" texture="grid" texrepeat="20 20"/>
  </asset>
  <worldbody>
    <light pos="0 -1 3" dir="0 0.3 -1"/>
    <geom type="plane" size="10 10 0.1" material="grid"/>
    <body name="torso" pos="0 0 0.3">
      <freejoint/>
      <geom type="capsule" size="0.04 0.15" euler="0 90 0" rgba="1 0 0 1"/>
      <body name="arm" pos="0.15 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" damping="0.01"/>
        <geom type="capsule" fromto="0 0 0 0.12 0 0" size="0.02" rgba="0 0 1 1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
TIMESTEP_S = 0.005
DURATION_S = 1.0
FPS = 30
WIDTH, HEIGHT = 96, 64
NUM_FRAMES = 31  # frames at 0, 1/30, ..., 30/30 s


@pytest.fixture(scope="module")
def scene():
    """The model and 1 s of its native-MuJoCo trajectory: qpos (201, nq), every 5 ms."""
    mj_model = mujoco.MjModel.from_xml_string(SCENE_XML)
    data = mujoco.MjData(mj_model)
    data.qvel[0] = 1.5  # forward along +x
    data.qvel[4] = 2.0  # tumbling about +y
    qpos = [data.qpos.copy()]
    for _ in range(round(DURATION_S / TIMESTEP_S)):
        mujoco.mj_step(mj_model, data)
        qpos.append(data.qpos.copy())
    return mj_model, np.array(qpos)


@pytest.fixture(scope="module")
def frames(scene):
    mj_model, qpos = scene
    return viz.render_trajectory(
        mj_model, qpos, timestep_s=TIMESTEP_S, fps=FPS, width=WIDTH, height=HEIGHT,
        distance_m=1.2,
    )


# imageio runs ffmpeg through subprocess (fork + exec, no Python in the child): JAX's warning
# about forking a multithreaded process does not apply to it
FORK_WARNING = pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")


def _read_png(path):
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    assert image.std() > 0, "the PNG is blank"
    return image


# ---------------------------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------------------------


def test_frame_indices_subsample_to_fps():
    np.testing.assert_array_equal(viz.frame_indices(201, 0.005, 30)[:4], [0, 7, 13, 20])
    assert len(viz.frame_indices(201, 0.005, 30)) == 31
    assert len(viz.frame_indices(200, 0.005, 30)) == 30  # last sample at 0.995 s
    assert viz.frame_indices(201, 0.005, 30)[-1] == 200
    np.testing.assert_array_equal(viz.frame_indices(1, 0.005, 30), [0])
    with pytest.raises(ValueError):
        viz.frame_indices(10, 0.0, 30)


def test_gl_backend_is_chosen():
    backend = viz.select_gl_backend()
    assert backend == os.environ["MUJOCO_GL"].strip().lower()
    assert backend in ("egl", "osmesa", "glfw", "glx")


def test_render_trajectory_frames(scene, frames):
    mj_model, qpos = scene
    assert qpos.shape == (201, mj_model.nq)
    assert frames.shape == (NUM_FRAMES, HEIGHT, WIDTH, 3)
    assert frames.dtype == np.uint8
    assert frames.std() > 0
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0


def test_camera_tracks_torso(scene, frames):
    """The red torso stays near the middle of the image while it slides along +x."""
    _, qpos = scene
    assert qpos[-1, 0] > 0.2  # it did move forward
    red = frames[..., 0].astype(int)
    other = frames[..., 1:].astype(int).max(axis=-1)
    torso_pixels = (red > 100) & (red > 2 * other)
    last_columns = np.flatnonzero(torso_pixels[-1].any(axis=0))
    assert len(last_columns) > 0, "torso not visible in the last frame"
    assert abs(last_columns.mean() - WIDTH / 2) < WIDTH / 6


def test_render_trajectory_rejects_bad_input(scene):
    mj_model, qpos = scene
    with pytest.raises(ValueError, match="qpos"):
        viz.render_trajectory(mj_model, qpos[:, :3], timestep_s=TIMESTEP_S)
    with pytest.raises(ValueError, match="pelvis"):
        viz.render_trajectory(mj_model, qpos, timestep_s=TIMESTEP_S, track_body="pelvis")


@FORK_WARNING
def test_importing_pinojax_chooses_a_headless_backend_before_mujoco():
    """With MUJOCO_GL unset, `import pinojax` sets it before mujoco reads it, so rendering
    works with no rebinding of MuJoCo's GL module; mujoco imported first gets a one-line error."""
    script = textwrap.dedent(
        """
        import os, sys
        if sys.argv[1] == "mujoco-first":
            import mujoco
        from pinojax.viz import RenderError, render_trajectory
        import mujoco
        model = mujoco.MjModel.from_xml_string(
            '<mujoco><worldbody><light pos="0 0 2"/><geom type="plane" size="1 1 .1"/>'
            '<body name="torso" pos="0 0 .2"><freejoint/><geom type="sphere" size=".1"/>'
            '</body></worldbody></mujoco>')
        try:
            frames = render_trajectory(model, model.qpos0[None], timestep_s=0.01, width=32,
                                       height=24)
            print(os.environ.get("MUJOCO_GL"), frames.shape, frames.std() > 0)
        except RenderError as error:
            print("RenderError", str(error).count(chr(10)), "MUJOCO_GL=egl" in str(error))
        """
    )
    environment = {name: value for name, value in os.environ.items() if name != "MUJOCO_GL"}
    outputs = {}
    for order in ("pinojax-first", "mujoco-first"):
        result = subprocess.run(
            [sys.executable, "-c", script, order], cwd=REPO_ROOT, env=environment,
            capture_output=True, text=True, timeout=120, check=False,
        )
        assert result.returncode == 0, result.stderr[-2000:]
        outputs[order] = result.stdout.strip()
    backend, shape = outputs["pinojax-first"].split(" ", 1)
    assert backend in ("egl", "osmesa")
    assert shape == "(1, 24, 32, 3) True"
    assert outputs["mujoco-first"] == "RenderError 0 True"


# ---------------------------------------------------------------------------------------------
# Video and filmstrip files
# ---------------------------------------------------------------------------------------------


@FORK_WARNING
def test_write_mp4_reads_back(frames, tmp_path):
    import imageio.v3 as iio

    path = viz.write_video(frames, tmp_path / "videos" / "best.mp4", fps=FPS)
    assert path.is_file() and path.stat().st_size > 0
    video = iio.imread(path, plugin="FFMPEG", index=None)
    assert video.shape == (NUM_FRAMES, HEIGHT, WIDTH, 3)
    # H.264 is lossy, but the picture must be the same one
    assert np.abs(video.astype(int) - frames.astype(int)).mean() < 12


@FORK_WARNING
def test_write_mp4_pads_odd_sizes(frames, tmp_path):
    import imageio.v3 as iio

    path = viz.write_video(frames[:5, : HEIGHT - 1, : WIDTH - 1], tmp_path / "odd.mp4", fps=FPS)
    assert iio.imread(path, plugin="FFMPEG", index=None).shape == (5, HEIGHT, WIDTH, 3)


def test_write_gif(frames, tmp_path):
    from PIL import Image

    path = viz.write_video(frames, tmp_path / "best.gif", fps=FPS)
    assert path.is_file() and path.stat().st_size > 0
    with Image.open(path) as gif:
        assert gif.size == (WIDTH, HEIGHT)
        assert 2 <= gif.n_frames <= NUM_FRAMES


def test_write_video_rejects_other_suffixes(frames, tmp_path):
    with pytest.raises(ValueError, match=r"\.mp4 or \.gif"):
        viz.write_video(frames, tmp_path / "best.avi", fps=FPS)
    with pytest.raises(ValueError, match="uint8"):
        viz.write_video(frames.astype(np.float32), tmp_path / "best.gif", fps=FPS)


@pytest.mark.parametrize("num_frames, shown", [(8, 8), (50, NUM_FRAMES)])
def test_filmstrip_layout(frames, tmp_path, num_frames, shown):
    times_s = np.arange(len(frames)) / FPS
    path = viz.filmstrip(frames, tmp_path / "filmstrip.png", num_frames, times_s, gap_px=4)
    image = _read_png(path)
    assert image.shape[1] == shown * WIDTH + (shown - 1) * 4
    assert image.shape[0] > HEIGHT  # room for the time labels
    # The first frame is pasted unchanged in the top-left corner
    np.testing.assert_array_equal(
        np.rint(image[:HEIGHT, :WIDTH, :3] * 255).astype(np.uint8), frames[0]
    )


# ---------------------------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------------------------


def test_plot_fitness(tmp_path):
    generations = np.arange(30)
    best = np.sqrt(generations) * 0.3
    mean = best * 0.5
    mean[0] = -np.inf  # a generation where every genome diverged
    path = viz.plot_fitness(
        generations, best, mean, tmp_path / "figures" / "fitness.png", std=0.1 + 0 * best,
        ylabel="distance walked (m)",
    )
    assert path == tmp_path / "figures" / "fitness.png"
    _read_png(path)


def test_plot_joint_angles(tmp_path):
    times_s = np.arange(0, 2, 0.01)
    phase = 2 * np.pi * times_s
    names = ["hip roll", "hip pitch", "knee", "ankle pitch", "ankle roll"]
    angles_rad = np.stack([0.3 * np.sin(phase + k) for k in range(10)], axis=1)
    contact = np.stack([np.sin(phase) > -0.3, np.sin(phase) < 0.3], axis=1)
    for joints in (3, 10):
        path = viz.plot_joint_angles(
            times_s, angles_rad[:, :joints], (names + names)[:joints], contact,
            tmp_path / f"joints_{joints}.png",
        )
        _read_png(path)
    with pytest.raises(ValueError, match="foot_contact"):
        viz.plot_joint_angles(times_s, angles_rad, names + names, contact[:10], tmp_path / "x.png")


def test_plot_morphology(tmp_path):
    generations = np.arange(40)
    best = np.stack([0.514 + 0.004 * generations, 0.14 - 0.0002 * generations,
                     0.14 - 0.0017 * generations], axis=1)
    path = viz.plot_morphology(
        generations, best, ["upper body", "thigh", "shank"], tmp_path / "morphology.png",
        mean_lengths=best * 0.97,
    )
    _read_png(path)


def test_plot_pareto(tmp_path):
    key = np.random.default_rng(0)
    objectives = key.uniform(0, 1, size=(60, 2))
    objectives[0] = [-np.inf, 0.5]
    dominated = (
        (objectives[None, :, 0] >= objectives[:, None, 0])
        & (objectives[None, :, 1] >= objectives[:, None, 1])
        & np.any(objectives[None, :] > objectives[:, None], axis=-1)
    ).any(axis=1)
    path = viz.plot_pareto(
        objectives, ~dominated, ["movability (m)", "efficiency"], tmp_path / "pareto.png",
        title="calculation 1",
    )
    _read_png(path)
