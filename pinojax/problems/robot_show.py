"""What every robot task shows of a finished run: a video, a filmstrip and the C-engine replay.

`RobotProblem.show` writes, beside what the run wrote:

    videos/best.mp4        the best robot's recorded episode, cut 0.5 s after it stopped
    figures/filmstrip.png  8 evenly spaced frames of the walked part, times underneath
    best/replay.json       the C engine's replay beside the MJX episode (`engines_report`)

A task adds its own drawings by overriding `show` (the biped's joint plot and stride, say).
replay.json has one schema for every robot task: `mjx` and `native`, the same keys of each
engine's episode (the problem's `replay_keys`), `difference` (native - MJX, whether both ended
the same way, how far apart the root body got) and `settings`. Files written before `difference`
existed lack it; `format_report` reads them as well.

Shapes: `T` recorded control steps, `nq` generalized positions, `N` video frames.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from pinojax.engine import mjcf
from pinojax.io import inside, results

#: What a robot's `show` draws of best/ (videos, filmstrips, the joint plot, the C-engine
#: replay), relative to the run folder. Written again, best/ may hold another genome, so the
#: results phase removes these (`RobotProblem.shown`, until `show` draws them again): a folder
#: never shows a robot that best/ does not hold.
VIDEO, GIF = "videos/best.mp4", "videos/best.gif"
FILMSTRIP, KNEE_FILMSTRIP = "figures/filmstrip.png", "figures/knee_filmstrip.png"
STRIDE_FILMSTRIP = "figures/stride.png"
JOINTS = "figures/joints.png"
REPLAY = "replay.json"
"""The C-engine replay's report, beside the genome it replays (best/ or front/knee/)."""
TRAJECTORY_ARRAYS = ("time_s", "qpos", "alive")
"""What a robot's trajectory.npz holds at least (`pinojax.io.results.load_trajectory`)."""
#: A multi-objective run's front members written as best/ is (`pinojax.io.front`): the knee
#: point, the walker of the highest first objective, and the member of the lowest (the trivial
#: end), each with the filmstrip `show` draws of it.
FRONT_ENDS = {"front/knee": KNEE_FILMSTRIP,
              "front/walking_end": "figures/walking_end_filmstrip.png",
              "front/trivial_end": "figures/trivial_end_filmstrip.png"}
SHOWN = (VIDEO, GIF, FILMSTRIP, STRIDE_FILMSTRIP, *FRONT_ENDS.values(), JOINTS,
         f"best/{REPLAY}")

VIDEO_FPS = 30.0
AFTER_STOP_S = 0.5
"""The video runs on this long after the robot stopped, so the fall is seen."""
FILMSTRIP_FRAMES = 8
#: Episode keys every robot task's replay.json compares (`RobotProblem.replay_keys`).
COMPARED = ("distance_m", "time_alive_s", "fell", "stalled", "diverged", "steps", "walks")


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


def load_best(problem, run_dir, best_dir: str = "best"):
    """(genome.json, trajectory.npz's arrays, robot.xml's MjModel) of `best_dir` of a run,
    checked whole (one-line ValueErrors): what is shown must be one robot."""
    folder = Path(run_dir) / best_dir
    best = results.load_best(run_dir, best_dir, genome=problem.genome)
    if not isinstance(best.get("episode"), dict):
        raise ValueError(f"{folder / 'genome.json'} holds no 'episode'")
    trajectory = results.load_trajectory(folder / "trajectory.npz", TRAJECTORY_ARRAYS)
    inside.check_mjcf_inside(run_dir, folder / "robot.xml")
    model = mjcf.load_model(folder / "robot.xml")
    if trajectory["qpos"].ndim != 2 or trajectory["qpos"].shape[1] != model.nq:
        raise ValueError(f"{folder / 'trajectory.npz'} holds qpos of shape "
                         f"{trajectory['qpos'].shape}, not (T, {model.nq}) for robot.xml")
    return best, trajectory, model


def write_video(mj_model, trajectory: dict, path, control_dt_s: float, *, folder, track_body,
                distance_m: float = 2.5, gif_path=None) -> dict:
    """The recorded episode until `AFTER_STOP_S` after the stop as a 640 x 480 video at
    `VIDEO_FPS` following `track_body` and, with `gif_path`, at half size as a GIF, each
    written whole or not at all inside the run folder `folder` (`inside.atomic_output`).
    Returns {"video": path, "video_frames": N} (and "gif")."""
    from pinojax.viz import render

    end = video_end_index(trajectory["alive"], control_dt_s)
    frames = render.render_trajectory(mj_model, trajectory["qpos"][:end],
                                      timestep_s=control_dt_s, fps=VIDEO_FPS,
                                      track_body=track_body, distance_m=distance_m)
    with warnings.catch_warnings():
        # imageio runs ffmpeg by fork + exec, with no Python in the child: JAX's warning about
        # forking a multithreaded process does not apply
        warnings.filterwarnings("ignore", r"os\.fork\(\) was called", RuntimeWarning)
        with inside.atomic_output(folder, path) as partial:
            render.write_video(frames, partial, fps=VIDEO_FPS)
        out = {"video": str(path), "video_frames": len(frames)}
        if gif_path is not None:  # half size: a few seconds and a few MB even for 5 s
            with inside.atomic_output(folder, gif_path) as partial:
                render.write_video(frames[:, ::2, ::2], partial, fps=VIDEO_FPS)
            out["gif"] = str(gif_path)
    return out


def write_filmstrip(mj_model, trajectory: dict, path, *, folder, track_body,
                    distance_m: float = 2.0) -> str:
    """`FILMSTRIP_FRAMES` evenly spaced frames of the walked part (first and stop sample
    included), each labelled with its time, side by side in one PNG at `path`, written whole
    or not at all inside `folder` (a run folder, or an export's own)."""
    from pinojax.viz import render

    t = trajectory
    with inside.atomic_output(folder, path) as partial:
        render.episode_filmstrip(mj_model, t["qpos"], t["time_s"], t["alive"], partial,
                                 num_frames=FILMSTRIP_FRAMES, distance_m=distance_m,
                                 track_body=track_body)
    return str(path)


def engines_report(mjx: dict, native: dict, recorded: dict, record: dict, sim,
                   keys=COMPARED) -> dict:
    """replay.json: the C engine's episode `native` (its record `record`, of (T, ...)) beside
    the MJX one `mjx` (genome.json's episode, its record `recorded`, trajectory.npz), `keys`
    of each, their difference and the settings."""
    walked = stop_index(recorded["alive"]) + 1
    # At the steps both engines recorded (an exported trajectory.npz keeps every tenth step:
    # the C engine's steps at its times): how far apart the root body got
    same = np.clip(np.searchsorted(record["time_s"], np.asarray(recorded["time_s"]) - 1e-9),
                   0, len(record["time_s"]) - 1)
    gap = np.linalg.norm(record["qpos"][same, :3] - recorded["qpos"][:, :3], axis=-1)
    return {
        "mjx": {k: mjx.get(k) for k in keys},
        "native": {k: native[k] for k in keys},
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


def write_report(run_dir, folder, report: dict) -> Path:
    """`report` as `folder`/replay.json, written whole inside the run folder `run_dir`."""
    path = Path(folder) / REPLAY
    inside.write_atomically(run_dir, path, json.dumps(report, indent=2))
    return path


def format_report(report: dict) -> str:
    """The MJX-vs-native comparison as a small text table (also of a replay.json written
    before it had `difference` and every key of `COMPARED`)."""
    def cell(value):
        return f"{value:.4f}" if isinstance(value, float) else str(value)

    s = report["settings"]
    lines = [(f"native replay (C engine, float64) vs MJX ({s.get('mjx_dtype', '?')}), "
              f"{s['integrator']} at {s['timestep_s'] * 1e3:g} ms:"),
             f"  {'':18}{'MJX':>10}{'native':>10}{'native-MJX':>12}"]
    for key in report["native"]:
        mjx, native = report["mjx"].get(key), report["native"][key]
        both = isinstance(mjx, float) and isinstance(native, float)
        difference = f"{native - mjx:.1e}" if both else ""
        lines.append(f"  {key:18}{cell(mjx):>10}{cell(native):>10}{difference:>12}")
    for engine in ("mjx", "native"):
        e = report[engine]
        if e.get("walks") is not None:
            distance = e.get("distance_m", e.get("forward_m"))
            lines.append(f"  {engine}: the best robot {'WALKS' if e['walks'] else 'does not walk'}"
                         f" ({e['steps']} alternating steps, {distance:.3f} m in "
                         f"{e['time_alive_s']:.2f} s)")
    d = report.get("difference")
    if d is not None:
        lines.append(f"  root gap: {d['max_pelvis_gap_walked_m']:.2e} m at most while walking, "
                     f"{d['max_pelvis_gap_episode_m']:.2e} m over the episode; "
                     f"{'same ending' if d['same_ending'] else 'DIFFERENT ending'}")
    return "\n".join(lines)


def show(problem, run_dir, *, video: bool = True, log=print) -> dict:
    """A robot task's show of a finished run: the video (with `video`) and filmstrip of best/'s
    recorded episode and its C-engine replay (best/replay.json, logged as a table). If no
    OpenGL backend works, the drawings are skipped with a logged one-line reason
    (`render_error`) and the replay is still done. Returns the paths written and `replay`."""
    from pinojax.viz.render import RenderError

    run_dir = Path(run_dir)
    best, trajectory, model = load_best(problem, run_dir)  # all of best/ before any drawing
    out = {}
    try:
        if video:
            out.update(write_video(model, trajectory, run_dir / VIDEO, problem.sim.control_dt_s,
                                   folder=run_dir, track_body=problem.robot.root_body,
                                   distance_m=problem.view_distance_m))
            log(f"wrote {out['video']} ({out['video_frames']} frames at {VIDEO_FPS:g} fps)")
        out["filmstrip"] = write_filmstrip(model, trajectory, run_dir / FILMSTRIP,
                                           folder=run_dir, track_body=problem.robot.root_body,
                                           distance_m=problem.view_distance_m)
        log(f"wrote {out['filmstrip']}")
    except RenderError as error:
        out["render_error"] = str(error)
        log(f"skipped the video and filmstrip: {error}")
    report = problem.native_report(run_dir)
    out["replay_path"] = str(run_dir / "best" / REPLAY)
    out["replay"] = report
    log(format_report(report))
    return out
