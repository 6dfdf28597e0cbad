"""Headless rendering of trajectories with MuJoCo's own renderer: frames, videos, filmstrips.

Rendering runs in native MuJoCo (the C engine), outside any jitted code: give it an `MjModel`
(for an evolved robot, the one compiled from its exported MJCF) and the `qpos` a rollout recorded.

OpenGL backend. `mujoco.Renderer` needs an OpenGL context, and MuJoCo decides which kind from the
environment variable `MUJOCO_GL`, read once, when `import mujoco` first runs; `import pinojax`
sets it first (`pinojax.engine._gl`: the user's choice, else EGL, else OSMesa). When none works this
module raises `RenderError`, one line naming `scripts/install_render_deps.sh`. On Debian, `bash scripts/install_render_deps.sh` installs what EGL needs (add `--osmesa` for the
fallback).

Shapes: `T` recorded timesteps, `nq` generalized positions, `N` rendered frames, `H` x `W`
pixels.
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from pinojax.engine import _gl

INSTALL_SCRIPT = "scripts/install_render_deps.sh"


class RenderError(RuntimeError):
    """No OpenGL backend can render here (or the chosen one failed); the message says what to do."""


# --------------------------------------------------------------------------------------------
# OpenGL backend
# --------------------------------------------------------------------------------------------


def _describe(error: BaseException) -> str:
    """`type: message` of an exception, also for PyOpenGL errors whose `str()` itself fails."""
    try:
        message = str(error)
    except Exception:  # noqa: BLE001 - PyOpenGL's EGLError.__str__ can raise
        message = repr(getattr(error, "err", "")) or "no message"
    return f"{type(error).__name__}: {message}".strip()


def _install_hint() -> str:
    return f"run `bash {INSTALL_SCRIPT}` as root (Debian), or set MUJOCO_GL to a backend that works"


def _renderer_class() -> type:
    """`mujoco.Renderer`, imported again if mujoco's own import swallowed its failure."""
    renderer_class = getattr(mujoco, "Renderer", None)
    if renderer_class is not None:
        return renderer_class
    # `import mujoco` hides an ImportError of its renderer (no PyOpenGL, or no glfw with
    # MUJOCO_GL unset); with MUJOCO_GL now chosen, the import can succeed.
    try:
        return importlib.import_module("mujoco.rendering.classic.renderer").Renderer
    except ImportError as error:
        raise RenderError(
            f"mujoco.Renderer cannot be imported ({_describe(error)}); "
            "it needs the PyOpenGL package (pip install pyopengl)"
        ) from error


def select_gl_backend() -> str:
    """The OpenGL backend `mujoco.Renderer` uses: `MUJOCO_GL`, as the user set it or as
    `import pinojax` chose it (`pinojax.engine._gl`), lower-cased.

    Raises:
      RenderError: `MUJOCO_GL` is unset: no headless backend works here, or mujoco was imported
        before pinojax.
    """
    backend = os.environ.get("MUJOCO_GL", "").strip().lower()
    if backend:
        return backend
    if _gl.mujoco_imported_first:
        raise RenderError("mujoco was imported before pinojax with MUJOCO_GL unset, so its "
                          "renderer wants a display: set MUJOCO_GL=egl (or osmesa) before "
                          "importing mujoco, or import pinojax first")
    raise RenderError(f"no headless OpenGL backend works here (tried EGL and OSMesa): "
                      f"{_install_hint()}")


def _make_renderer(mj_model: mujoco.MjModel, height: int, width: int):
    """A `mujoco.Renderer` on the selected backend, with errors turned into `RenderError`."""
    backend = select_gl_backend()
    try:
        return _renderer_class()(mj_model, height=height, width=width)
    except Exception as error:  # EGL, OSMesa and GLFW each raise their own types
        raise RenderError(
            f"MUJOCO_GL={backend} could not create an OpenGL context ({_describe(error)}): "
            f"{_install_hint()}"
        ) from error


# --------------------------------------------------------------------------------------------
# Frames
# --------------------------------------------------------------------------------------------


def frame_indices(num_steps: int, timestep_s: float, fps: float) -> np.ndarray:
    """Indices into a trajectory of `num_steps` samples, one per video frame.

    Sample `i` is at time `i * timestep_s`; frame `k` shows time `k / fps`, for every `k` with
    `k / fps <= (num_steps - 1) * timestep_s`, so N = floor((num_steps - 1) * timestep_s * fps)
    + 1 frames, each the nearest sample. For example 1 s recorded at 5 ms (201 samples, both ends
    included) gives 31 frames at 30 fps.

    Returns:
      (N,) int64 indices in [0, num_steps).
    """
    if num_steps < 1:
        raise ValueError(f"a trajectory needs at least one sample, got num_steps={num_steps}")
    if timestep_s <= 0 or fps <= 0:
        raise ValueError(f"timestep_s and fps must be positive, got {timestep_s} and {fps}")
    duration_s = (num_steps - 1) * timestep_s
    num_frames = math.floor(duration_s * fps + 1e-9) + 1
    frame_times_s = np.arange(num_frames) / fps
    indices = np.rint(frame_times_s / timestep_s).astype(np.int64)
    return np.clip(indices, 0, num_steps - 1)


def _body_id(mj_model: mujoco.MjModel, track_body: str | int) -> int:
    if isinstance(track_body, (int, np.integer)):
        body_id = int(track_body)
        if not 0 <= body_id < mj_model.nbody:
            raise ValueError(f"body id {body_id} out of range [0, {mj_model.nbody})")
        return body_id
    body_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, track_body)
    if body_id < 0:
        names = [mj_model.body(i).name for i in range(mj_model.nbody)]
        raise ValueError(f"no body named {track_body!r} in the model; bodies: {names}")
    return body_id


def _body_positions_m(mj_model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray,
                      body_id: int) -> np.ndarray:
    """(N, 3) position of body `body_id` [m] at each row of `qpos` (N, nq)."""
    positions = np.empty((len(qpos), 3))
    for frame, row in enumerate(qpos):
        data.qpos[:] = row
        mujoco.mj_kinematics(mj_model, data)
        positions[frame] = data.xpos[body_id]
    return positions


def _free_camera(distance_m: float, elevation_deg: float, azimuth_deg: float):
    """A free camera at that distance [m], elevation and azimuth [deg]; its look-at unset."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.elevation, camera.azimuth = distance_m, elevation_deg, azimuth_deg
    return camera


def render_trajectory(
    mj_model: mujoco.MjModel,
    qpos: np.ndarray,
    *,
    timestep_s: float,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    track_body: str | int = "torso",
    distance_m: float = 2.5,
    elevation_deg: float = -10.0,
    azimuth_deg: float = 90.0,
    lookat_height_m: float | None = None,
    shadow_size_px: int | None = 1024,
) -> np.ndarray:
    """Render a recorded trajectory as video frames seen from the side, following one body.

    The trajectory is subsampled to `fps` (see `frame_indices`); for each frame `qpos` is set,
    `mj_forward` runs, and a free camera looks at the tracked body. The camera follows the body's
    x and y and keeps a fixed height, so the ground stays still in the picture while the robot
    walks along +x. With the default azimuth of 90 deg the camera looks along +y, and +x runs
    left to right in the image.

    Args:
      mj_model: the model to draw (its offscreen buffer is enlarged for the call if needed).
      qpos: (T, nq) generalized positions, one row every `timestep_s` seconds.
      timestep_s: seconds between rows of `qpos`.
      fps: frames per second of the output.
      width, height: image size in pixels.
      track_body: name or id of the body the camera follows.
      distance_m: distance from the camera to its look-at point, in metres.
      elevation_deg: camera elevation in degrees (negative looks down).
      azimuth_deg: camera azimuth in degrees about +z (90: looking along +y; -90: along -y).
      lookat_height_m: height of the look-at point in metres; None: the tracked body's median
        height over the frames.
      shadow_size_px: side of the shadow map in pixels, at most the model's own
        `visual/quality/shadowsize`; None keeps the model's. MuJoCo's default of 4096 made each
        frame 2-5x slower on the software renderer (llvmpipe) with no visible gain at video
        sizes.

    Returns:
      (N, height, width, 3) uint8 RGB frames.

    Raises:
      RenderError: no OpenGL backend works (the message says which script installs one).
      ValueError: `qpos` is not (T, nq), or `track_body` is not in the model.
    """
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.ndim != 2 or qpos.shape[1] != mj_model.nq:
        raise ValueError(f"qpos must be (T, nq={mj_model.nq}), got shape {qpos.shape}")
    body_id = _body_id(mj_model, track_body)
    indices = frame_indices(qpos.shape[0], timestep_s, fps)
    data = mujoco.MjData(mj_model)

    body_positions_m = _body_positions_m(mj_model, data, qpos[indices], body_id)
    if lookat_height_m is None:
        lookat_height_m = float(np.median(body_positions_m[:, 2]))
    camera = _free_camera(distance_m, elevation_deg, azimuth_deg)

    # Render, with the offscreen buffer at least as large as the image (restored afterwards)
    frames = np.empty((len(indices), height, width, 3), dtype=np.uint8)
    buffer, quality = mj_model.vis.global_, mj_model.vis.quality
    old_settings = (buffer.offwidth, buffer.offheight, quality.shadowsize)
    buffer.offwidth, buffer.offheight = max(buffer.offwidth, width), max(buffer.offheight, height)
    if shadow_size_px is not None:
        quality.shadowsize = min(quality.shadowsize, shadow_size_px)
    try:
        with _make_renderer(mj_model, height, width) as renderer:
            for frame, index in enumerate(indices):
                data.qpos[:] = qpos[index]
                mujoco.mj_forward(mj_model, data)
                camera.lookat[:] = (*body_positions_m[frame, :2], lookat_height_m)
                renderer.update_scene(data, camera=camera)
                renderer.render(out=frames[frame])
    finally:
        buffer.offwidth, buffer.offheight, quality.shadowsize = old_settings
    return frames


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def _check_frames(frames: np.ndarray) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.shape[0] == 0:
        raise ValueError(f"frames must be (N, H, W, 3) with N >= 1, got shape {frames.shape}")
    if frames.dtype != np.uint8:
        raise ValueError(f"frames must be uint8, got {frames.dtype}")
    return frames


def write_video(frames: np.ndarray, path: str | os.PathLike, fps: float = 30.0) -> Path:
    """Write frames as a video, its format chosen by the suffix of `path`.

    `.mp4`: H.264 (yuv420p, plays everywhere) through imageio with the ffmpeg that the
    `imageio-ffmpeg` package bundles; odd widths or heights are padded by one edge pixel.
    `.gif`: through Pillow, looping; GIF stores frame durations in 10 ms steps.

    Args:
      frames: (N, H, W, 3) uint8 RGB frames.
      path: output file, ending in .mp4 or .gif; parent folders are created.
      fps: frames per second.

    Returns:
      The path written.
    """
    frames = _check_frames(frames)
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"cannot write video {str(path)!r}: the suffix must be .mp4 or .gif")
    path.parent.mkdir(parents=True, exist_ok=True)

    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(frame) for frame in frames]
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=1000.0 / fps, loop=0
        )
        return path

    try:
        import imageio.v3 as iio
        import imageio_ffmpeg  # noqa: F401 - the ffmpeg binary imageio's FFMPEG plugin runs
    except ImportError as error:
        raise RuntimeError(
            f"writing {path.name} needs imageio and imageio-ffmpeg (pip install imageio "
            f"imageio-ffmpeg), or write a .gif instead ({_describe(error)})"
        ) from error
    pad_height, pad_width = frames.shape[1] % 2, frames.shape[2] % 2
    if pad_height or pad_width:
        frames = np.pad(frames, ((0, 0), (0, pad_height), (0, pad_width), (0, 0)), mode="edge")
    iio.imwrite(
        path,
        frames,
        plugin="FFMPEG",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
    )
    return path


def filmstrip(
    frames: np.ndarray,
    path: str | os.PathLike,
    num_frames: int = 8,
    times_s: Sequence[float] | np.ndarray | None = None,
    *,
    gap_px: int = 4,
) -> Path:
    """Write one PNG of evenly spaced frames side by side, each labelled underneath.

    Image layout, exact in pixels: n = min(num_frames, N) frames, first and last included, with
    `gap_px` white pixels between them, so the PNG is `n * W + (n - 1) * gap_px` wide; a white
    band under the frames holds each frame's label ("0.50 s", or "frame 12" without `times_s`).

    Args:
      frames: (N, H, W, 3) uint8 RGB frames.
      path: output .png file; parent folders are created.
      num_frames: how many frames to show.
      times_s: (N,) time of each frame in seconds, e.g. `np.arange(N) / fps`; None labels the
        frames by index.
      gap_px: white pixels between neighbouring frames.

    Returns:
      The path written.
    """
    from PIL import Image, ImageDraw, ImageFont

    frames = _check_frames(frames)
    total, height, width = frames.shape[:3]
    if times_s is not None and len(times_s) != total:
        raise ValueError(f"times_s must have one entry per frame ({total}), got {len(times_s)}")
    if num_frames < 1:
        raise ValueError(f"num_frames must be at least 1, got {num_frames}")
    shown = np.unique(np.rint(np.linspace(0, total - 1, min(num_frames, total))).astype(int))

    # Lay out the frames and the label band
    font_size_px = max(10, round(height / 12))
    try:
        font = ImageFont.load_default(size=font_size_px)
    except TypeError:  # Pillow < 10.1 has only its fixed bitmap font
        font = ImageFont.load_default()
    label_height_px = round(1.8 * font_size_px)
    strip_width_px = len(shown) * width + (len(shown) - 1) * gap_px
    strip = Image.new("RGB", (strip_width_px, height + label_height_px), "white")
    draw = ImageDraw.Draw(strip)
    for slot, index in enumerate(shown):
        left_px = slot * (width + gap_px)
        strip.paste(Image.fromarray(frames[index]), (left_px, 0))
        label = f"{float(times_s[index]):.2f} s" if times_s is not None else f"frame {index}"
        draw.text(
            (left_px + width / 2, height + label_height_px / 2),
            label,
            fill="black",
            font=font,
            anchor="mm",
        )

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    strip.save(path)
    return path


def episode_filmstrip(mj_model: mujoco.MjModel, qpos: np.ndarray, time_s: np.ndarray,
                      alive: np.ndarray, path: str | os.PathLike, *, num_frames: int = 8,
                      distance_m: float = 2.0, track_body: str | int = "pelvis") -> Path:
    """`num_frames` evenly spaced frames (240 x 320) of the walked part of a recorded episode
    (from the first sample to the one at which the robot stopped, both included), each labelled
    with its time [s], side by side in one PNG at `path` (`filmstrip`).

    `qpos` (T, nq), `time_s` (T,) and `alive` (T,), as trajectory.npz holds them; `alive` is
    False from the step the robot stopped (fell, stalled or diverged)."""
    alive = np.asarray(alive, dtype=bool)
    stopped = np.flatnonzero(~alive)
    stop = int(stopped[0]) if len(stopped) else len(alive) - 1
    shown = np.unique(np.rint(np.linspace(0, stop, num_frames)).astype(int))
    # One row of qpos per frame: timestep 1 s at 1 fps renders every row given
    frames = render_trajectory(mj_model, np.asarray(qpos)[shown], timestep_s=1.0, fps=1.0,
                               width=240, height=320, distance_m=distance_m,
                               track_body=track_body)
    return filmstrip(frames, path, num_frames=len(shown), times_s=np.asarray(time_s)[shown])
