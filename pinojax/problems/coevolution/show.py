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
import json
import warnings
from pathlib import Path

import mujoco
import numpy as np

from pinojax import problems
from pinojax.config import RunConfig
from pinojax.engine import mjcf, replay
from pinojax.io import inside, results
from pinojax.io.checkpoint import CheckpointError
from pinojax.problems import robot

VIDEO_FPS = 30.0
AFTER_STOP_S = 0.5
"""The video runs on this long after the robot stopped, so the fall is seen."""
FILMSTRIP_FRAMES = 8
CONTACT_FORCE_PER_WEIGHT = 0.05
"""A foot whose normal force exceeds this fraction of the robot's weight touches the ground."""
TRACK_BODY = "pelvis"
COMPARED = ("distance_m", "time_alive_s", "fell", "stalled", "diverged", "steps", "walks")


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


def stop_index(alive: np.ndarray) -> int:
    """Index of the last walked sample: the step at which the robot stopped (fell, stalled or
    diverged), or the last sample if it never did. `alive` (T,) is False from that step on."""
    alive = np.asarray(alive, dtype=bool)
    stopped = np.flatnonzero(~alive)
    return int(stopped[0]) if len(stopped) else len(alive) - 1


def video_end_index(alive: np.ndarray, control_dt_s: float,
                    after_stop_s: float = AFTER_STOP_S) -> int:
    """Exclusive end index of the video: `after_stop_s` past the stop, at most the whole record."""
    return min(len(alive), stop_index(alive) + 1 + round(after_stop_s / control_dt_s))


# --------------------------------------------------------------------------------------------
# Video, filmstrip, joint plot
# --------------------------------------------------------------------------------------------


def write_videos(run: Run, gif: bool = True) -> dict:
    """videos/best.mp4 (640 x 480, 30 fps, following the pelvis) and, with `gif`, videos/best.gif
    at half size, of the recorded episode until `AFTER_STOP_S` after the stop.

    Returns {"video": path, "gif": path, "video_frames": N}.
    """
    from pinojax.viz import render

    dt = run.config.sim.control_dt_s
    end = video_end_index(run.trajectory["alive"], dt)
    frames = render.render_trajectory(run.mj_model, run.trajectory["qpos"][:end], timestep_s=dt,
                                      fps=VIDEO_FPS, track_body=TRACK_BODY)
    with warnings.catch_warnings():
        # imageio runs ffmpeg by fork + exec, with no Python in the child: JAX's warning about
        # forking a multithreaded process does not apply
        warnings.filterwarnings("ignore", r"os\.fork\(\) was called", RuntimeWarning)
        with inside.atomic_output(run.folder, run.folder / robot.VIDEO) as partial:
            render.write_video(frames, partial, fps=VIDEO_FPS)
    out = {"video": str(run.folder / robot.VIDEO), "video_frames": len(frames)}
    if gif:  # half size: a few seconds and a few MB even for a 5 s episode
        with inside.atomic_output(run.folder, run.folder / robot.GIF) as partial:
            render.write_video(frames[:, ::2, ::2], partial, fps=VIDEO_FPS)
        out["gif"] = str(run.folder / robot.GIF)
    return out


def write_filmstrip(run: Run, path=None, folder=None) -> str:
    """8 frames of the walked part, labelled with their times, in one PNG (fig. 8) at `path`
    (figures/filmstrip.png) inside `folder` (the run's; an export names its own)."""
    from pinojax.viz import render

    t = run.trajectory
    path, folder = path or run.folder / robot.FILMSTRIP, folder or run.folder
    with inside.atomic_output(folder, path) as partial:
        render.episode_filmstrip(run.mj_model, t["qpos"], t["time_s"], t["alive"], partial,
                                 num_frames=FILMSTRIP_FRAMES, distance_m=2.0,
                                 track_body=TRACK_BODY)
    return str(path)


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
    path = run.folder / robot.STRIDE_FILMSTRIP if path is None else path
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
    path = run.folder / robot.JOINTS if path is None else path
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
    `replay_report` returns)."""
    record, metrics = native_replay(run)
    native = replay.native_summary(metrics, run.config.sim)
    mjx = {k: run.best["episode"].get(k) for k in COMPARED}
    # Where both engines recorded the same steps: how far apart the pelvis got
    recorded = run.trajectory
    walked = stop_index(recorded["alive"]) + 1
    gap = np.linalg.norm(record["qpos"][:, :3] - recorded["qpos"][:, :3], axis=-1)
    sim = run.config.sim
    return {
        "mjx": mjx,
        "native": {k: native[k] for k in COMPARED},
        "difference": {
            "distance_m": native["distance_m"] - mjx["distance_m"],
            "time_alive_s": native["time_alive_s"] - mjx["time_alive_s"],
            "same_ending": all(native[k] == mjx[k] for k in ("fell", "stalled", "diverged")),
            "max_pelvis_gap_walked_m": float(np.max(gap[:walked])),
            "max_pelvis_gap_episode_m": float(np.max(gap)),
        },
        "settings": {
            "timestep_s": sim.timestep_s, "integrator": sim.integrator,
            "control_every": sim.control_every, "episode_s": sim.episode_s,
            "mjx_dtype": str(recorded["qpos"].dtype), "native_dtype": "float64",
            "steps": len(record["time_s"]),
        },
    }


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
    path = run.best_dir / robot.REPLAY
    inside.write_atomically(run.folder, path, json.dumps(report, indent=2))
    return path


def format_report(report: dict) -> str:
    """The MJX-vs-native comparison as a small text table."""
    def cell(value):
        return f"{value:.4f}" if isinstance(value, float) else str(value)

    s = report["settings"]
    lines = [(f"native replay (C engine, float64) vs MJX ({s['mjx_dtype']}), "
              f"{s['integrator']} at {s['timestep_s'] * 1e3:g} ms:"),
             f"  {'':14}{'MJX':>10}{'native':>10}{'native-MJX':>12}"]
    for key in COMPARED:
        mjx, native = report["mjx"][key], report["native"][key]
        difference = f"{native - mjx:.1e}" if isinstance(mjx, float) else ""
        lines.append(f"  {key:14}{cell(mjx):>10}{cell(native):>10}{difference:>12}")
    d = report["difference"]
    for engine in ("mjx", "native"):
        e = report[engine]
        if e.get("walks") is not None:
            lines.append(f"  {engine}: the best robot {'WALKS' if e['walks'] else 'does not walk'}"
                         f" ({e['steps']} alternating steps, {e['distance_m']:.3f} m in "
                         f"{e['time_alive_s']:.2f} s)")
    lines.append(f"  pelvis gap: {d['max_pelvis_gap_walked_m']:.2e} m at most while walking, "
                 f"{d['max_pelvis_gap_episode_m']:.2e} m over the episode; "
                 f"{'same ending' if d['same_ending'] else 'DIFFERENT ending'}")
    return "\n".join(lines)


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
        for member, figure in robot.FRONT_ENDS.items():  # a multi-objective run's front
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
            f"(front/member-*/{robot.REPLAY})")
    return out
