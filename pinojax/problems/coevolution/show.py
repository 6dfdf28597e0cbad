"""See and check an evolved robot: its video, filmstrip and joint plot, and a native replay.

`show(run_dir)` (also `python -m pinojax show runs/<name>`) reads a finished run folder and
writes, beside what the run wrote:

    videos/best.mp4        the best robot's recorded episode, cut 0.5 s after it stopped
    videos/best.gif        the same at half size, for pages that cannot play mp4
    figures/filmstrip.png  8 evenly spaced frames of the walked part, times underneath (fig. 8)
    figures/joints.png     its 10 joint angles with the foot contact phases shaded (fig. 9)
    figures/knee_filmstrip.png  the same as the filmstrip of a multi-objective run's knee point
    best/replay.json       the native replay's report (`replay_report`)

The native replay re-simulates the best genome in the C engine (`mujoco.mj_step` on the model
compiled from best/robot.xml), with the same JAX controller and PD law
(`pinojax.engine.replay.native_episode`), for the whole episode, and scores it by the rollout's rules.
It checks that a walker evolved in MJX also walks in plain MuJoCo. The replay is float64
throughout (the C engine is float64; the controller runs under `jax.enable_x64`); an MJX run
made in float32, as on a GPU, therefore drifts from it, and a chaotic gait can end differently.
The report states both sides and their difference; it asserts nothing.

Shapes: `T` recorded control steps, `nq` generalized positions, `N` video frames.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from pinojax import problems
from pinojax.config import RunConfig
from pinojax.engine import mjcf, replay
from pinojax.io import inside, results
from pinojax.io.checkpoint import CheckpointError
from pinojax.problems import robot_show
from pinojax.problems.robot_show import (  # noqa: F401  (also this module's names)
    AFTER_STOP_S, COMPARED, FILMSTRIP_FRAMES, VIDEO_FPS, format_report, stop_index,
    video_end_index)

CONTACT_FORCE_PER_WEIGHT = 0.05
"""A foot whose normal force exceeds this fraction of the robot's weight touches the ground."""
TRACK_BODY = "pelvis"


@dataclasses.dataclass(frozen=True, eq=False)
class Run:
    """A finished run folder, loaded: what `show` and `replay_report` read."""

    folder: Path
    config: RunConfig
    best: dict
    """best/genome.json: genes, decoded values, lengths_m, the MJX episode metrics."""
    trajectory: dict
    """best/trajectory.npz: time_s (T,), qpos (T, nq), joint_angles_rad (T, J),
    foot_force_per_weight (T, 2), alive (T,), recorded every control step."""
    mj_model: mujoco.MjModel
    """Compiled from best/robot.xml."""
    best_dir: Path
    """The folder of genome.json, robot.xml and trajectory.npz (`folder`/best by default)."""


def load_run(run_dir, best_dir: str = "best") -> Run:
    """Load a run folder; a one-line `CheckpointError` (a ValueError) if it is not a finished run.

    `best_dir` is the folder of the robot to show, relative to the run folder: best (the best of
    the run) or, in a run of several seeds, seeds/seed-<k>.
    """
    folder = Path(run_dir)
    if folder.exists() and not folder.is_dir():
        raise CheckpointError(f"{folder} is a file, not a pinojax run folder")
    if not folder.is_dir():
        raise CheckpointError(f"{folder} is not a pinojax run folder (no such folder)")
    config = problems.load_config(folder)
    results.check_results(folder)
    best = results.load_best(folder, best_dir)
    genes, episode = best.get("genes"), best.get("episode")
    size = problems.make(config).genome.size
    if (not isinstance(genes, list) or len(genes) != size
            or not all(_number(g) and 0 <= g <= 1 for g in genes)
            or not isinstance(episode, dict)
            or not all(_number(episode.get(k)) for k in ("distance_m", "time_alive_s"))
            or not all(isinstance(episode.get(k), bool) for k in ("fell", "stalled",
                                                                   "diverged"))):
        raise CheckpointError(f"{folder / best_dir / 'genome.json'} holds no genome of this "
                              f"robot (expected 'genes', a list of {size} numbers in [0, 1], "
                              "and 'episode', its MJX episode's metrics)")
    path = folder / best_dir / "trajectory.npz"
    trajectory = results.load_trajectory(
        path, ("time_s", "qpos", "joint_angles_rad", "foot_force_per_weight", "alive"))
    xml = folder / best_dir / "robot.xml"
    inside.check_mjcf_inside(folder, xml)
    try:
        mj_model = mjcf.load_model(xml)
    except ValueError as error:
        raise CheckpointError(str(error)) from None
    if trajectory["qpos"].ndim != 2 or trajectory["qpos"].shape[1] != mj_model.nq:
        raise CheckpointError(f"{path} holds qpos of shape {trajectory['qpos'].shape}, "
                              f"not (T, {mj_model.nq}) for {xml.name}")
    return Run(folder=folder, config=config, best=best, trajectory=trajectory,
               mj_model=mj_model, best_dir=folder / best_dir)


def _number(value) -> bool:
    """A finite JSON number (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and bool(np.isfinite(value)))


# --------------------------------------------------------------------------------------------
# Where the walk ends
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# Video, filmstrip, joint plot
# --------------------------------------------------------------------------------------------


def write_videos(run: Run, gif: bool = True) -> dict:
    """videos/best.mp4 (640 x 480, 30 fps, following the pelvis) and, with `gif`, videos/best.gif
    at half size, of the recorded episode until `AFTER_STOP_S` after the stop.

    Returns {"video": path, "gif": path, "video_frames": N}.
    """
    return robot_show.write_video(run.mj_model, run.trajectory, run.folder / robot_show.VIDEO,
                                  run.config.sim.control_dt_s, folder=run.folder,
                                  track_body=TRACK_BODY,
                                  gif_path=run.folder / robot_show.GIF if gif else None)


def write_filmstrip(run: Run, path=None, folder=None) -> str:
    """8 frames of the walked part, labelled with their times, in one PNG (fig. 8) at `path`
    (figures/filmstrip.png) inside `folder` (the run's; an export names its own)."""
    path, folder = path or run.folder / robot_show.FILMSTRIP, folder or run.folder
    return robot_show.write_filmstrip(run.mj_model, run.trajectory, path, folder=folder,
                                      track_body=TRACK_BODY)


def left_touchdowns(foot_height_m: np.ndarray, sim) -> np.ndarray:
    """Sample indices at which the left foot touches down, as `pinojax.engine.gait` counts a step: it
    rose above `sim.step_clearance_m` since its last touchdown and is back within
    `sim.touchdown_height_m` of the floor. `foot_height_m` is (T, 2), left then right."""
    from pinojax.engine import gait

    counter, found = gait.start_counter(np), []
    for index, heights in enumerate(np.asarray(foot_height_m)):
        lifted = bool(counter.lifted[0])
        counter = gait.count_steps(counter, heights, sim, np)
        # Its touchdown is what clears a foot's lifted flag (`gait.count_steps`).
        if lifted and not counter.lifted[0]:
            found.append(index)
    return np.asarray(found, dtype=int)


def stride_window(run: Run) -> tuple[int, int] | None:
    """(first, last) sample of the walked part's middle stride: from one touchdown of the left
    foot to its next one; None where the walk has fewer than two."""
    from pinojax.robots import BIPED10, Layout

    t = run.trajectory
    walked = stop_index(t["alive"]) + 1
    layout = Layout.from_model(BIPED10, run.mj_model)
    data = mujoco.MjData(run.mj_model)
    heights = np.empty((walked, 2))
    for index, qpos in enumerate(t["qpos"][:walked]):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(run.mj_model, data)
        heights[index] = replay.native_foot_heights(run.mj_model, data, layout)
    touchdowns = left_touchdowns(heights, run.config.sim)
    if len(touchdowns) < 2:
        return None
    k = int(np.clip(np.searchsorted(touchdowns, walked // 2), 1, len(touchdowns) - 1))
    return int(touchdowns[k - 1]), int(touchdowns[k])


def write_stride_filmstrip(run: Run, path=None) -> str | None:
    """8 frames of one stride (the middle one: a touchdown of the left foot to its next),
    seen from the side and close enough that the legs fill the frame, each labelled with its
    time; default path figures/stride.png. None (nothing written) where the robot took fewer
    than two steps with its left foot."""
    from pinojax.viz import render

    window = stride_window(run)
    if window is None:
        return None
    t = run.trajectory
    shown = np.unique(np.rint(np.linspace(*window, FILMSTRIP_FRAMES)).astype(int))
    frames = render.render_trajectory(run.mj_model, t["qpos"][shown], timestep_s=1.0, fps=1.0,
                                      width=240, height=320, distance_m=1.0,
                                      elevation_deg=-3.0, track_body=TRACK_BODY)
    path = run.folder / robot_show.STRIDE_FILMSTRIP if path is None else path
    with inside.atomic_output(run.folder, path) as partial:
        render.filmstrip(frames, partial, num_frames=len(shown),
                         times_s=np.asarray(t["time_s"])[shown])
    return str(path)


def write_joint_plot(run: Run, path=None) -> str:
    """The 10 joint angles over the walked part, foot contact (normal force above
    `CONTACT_FORCE_PER_WEIGHT` of the weight) shaded (fig. 9); default figures/joints.png."""
    from pinojax.robots import BIPED10
    from pinojax.viz import plots

    t = run.trajectory
    walked = slice(0, stop_index(t["alive"]) + 1)
    path = run.folder / robot_show.JOINTS if path is None else path
    with inside.atomic_output(run.folder, path) as partial:
        plots.plot_joint_angles(
            t["time_s"][walked], t["joint_angles_rad"][walked], BIPED10.joint_names,
            t["foot_force_per_weight"][walked] > CONTACT_FORCE_PER_WEIGHT, partial)
    return str(path)


# --------------------------------------------------------------------------------------------
# Native replay
# --------------------------------------------------------------------------------------------


def native_replay(run: Run):
    """The best genome's full episode in the C engine on best/robot.xml: (record, metrics)."""
    return problems.make(run.config).native_episode(run.best["genes"], mj_model=run.mj_model)


def engines_report(run: Run) -> dict:
    """The C engine's replay of a loaded run's robot beside its recorded MJX episode (what
    `replay_report` returns; `pinojax.problems.robot_show.engines_report`)."""
    record, tally = native_replay(run)
    native = replay.native_summary(tally, run.config.sim)
    return robot_show.engines_report(run.best["episode"], native, run.trajectory, record,
                                     run.config.sim)


def replay_report(run_dir, *, write: bool = True, best_dir: str = "best") -> dict:
    """Replay a run's best genome natively and compare its episode with the MJX one.

    Returns a dict: `mjx` and `native` each with distance_m (eq. 10), time_alive_s, fell,
    stalled, diverged; `difference` (native - MJX, whether both ended the same way, and the
    largest distance between the two pelvis positions over the walked part and the whole
    episode [m]); `settings` (timestep, integrator, the MJX run's dtype). With `write`, also
    saved as replay.json beside the genome (`best_dir`, best/ by default). `format_report`
    prints it as a table.
    """
    run = load_run(run_dir, best_dir)
    report = engines_report(run)
    if write:
        _write_report(run, report)
    return report


def _write_report(run: Run, report: dict) -> Path:
    return robot_show.write_report(run.folder, run.best_dir, report)


# --------------------------------------------------------------------------------------------
# Everything
# --------------------------------------------------------------------------------------------


def show(run_dir, *, video: bool = True, log=print) -> dict:
    """Write the video, filmstrip and joint plot of a run's best robot and replay it natively.

    Args:
      run_dir: a run folder written by `pinojax.runner.run`.
      video: write videos/best.mp4 and videos/best.gif (the filmstrip is always drawn, and
        figures/knee_filmstrip.png of a multi-objective run's knee point).
      log: where progress lines and the replay table go (`print` by default).

    Returns:
      A dict of the paths written (video, gif, filmstrip, joints, replay), video_frames, and
      the replay report under `replay`. If no OpenGL backend works, the video and filmstrip are
      skipped with a logged one-line reason (`render_error`) and the rest is still done.

    Raises:
      CheckpointError (a ValueError): `run_dir` is not a finished run folder.
    """
    from pinojax.viz.render import RenderError

    run = load_run(run_dir)
    out = {}
    try:
        if video:
            out.update(write_videos(run))
            log(f"wrote {out['video']} ({out['video_frames']} frames at {VIDEO_FPS:g} fps)")
        out["filmstrip"] = write_filmstrip(run)
        log(f"wrote {out['filmstrip']}")
        stride = write_stride_filmstrip(run)
        if stride is not None:
            out["stride"] = stride
            log(f"wrote {stride}")
        for member, figure in robot_show.FRONT_ENDS.items():  # a multi-objective run's front
            if (run.folder / member / "genome.json").is_file():
                name = Path(figure).stem
                out[name] = write_filmstrip(load_run(run_dir, member), run.folder / figure)
                log(f"wrote {out[name]}")
    except RenderError as error:
        out["render_error"] = str(error)
        log(f"skipped the video and filmstrip: {error}")
    out["joints"] = write_joint_plot(run)
    log(f"wrote {out['joints']}")
    report = engines_report(run)
    out["replay_path"] = str(_write_report(run, report))
    out["replay"] = report
    log(format_report(report))
    members = sorted(p.parent.name for p in run.folder.glob("front/member-*/genome.json"))
    if members:  # the front's walkers, replayed in the C engine too
        walks = [replay_report(run_dir, best_dir=f"front/{m}")["native"]["walks"]
                 for m in members]
        out["front_walkers_native"] = int(sum(walks))
        log(f"front: {len(members)} members walk in MJX, {sum(walks)} of them in the C engine "
            f"(front/member-*/{robot_show.REPLAY})")
    return out
