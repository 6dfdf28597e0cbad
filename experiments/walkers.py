"""The best robot of every seed of a run: does it walk, in MJX and in the C engine?

    python experiments/walkers.py runs/walkers --out experiments/results/walkers

For a run of several seeds (`coevolve --seeds S`, which writes seeds/seed-<k>/), this copies
each seed's genome.json, robot.xml and trajectory.npz into OUT/seed-<k>/, replays the genome in
the C engine (float64) on that robot.xml (replay.json), draws filmstrip.png and stride.png
(one stride, close up from the side), and checks the gait a second time from the recorded qpos
alone: the feet's and the centre of mass's heights come from the C engine's forward kinematics
of each recorded pose, and the steps are counted from those (`pinojax.gait`). It prints a table and writes OUT/summary.json and OUT/summary.md.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import mujoco
import numpy as np

from pinojax import gait, replay
from pinojax.io.checkpoint import CheckpointError
from pinojax.problems.coevolution import PAPER_BODY_M, show
from pinojax.robots import BIPED10, Layout

PAPER_LENGTHS_M = dict(zip(BIPED10.length_names, PAPER_BODY_M))


def check_from_qpos(run: show.Run) -> dict:
    """The gait of the recorded episode, from its qpos only (C-engine kinematics)."""
    model, sim = run.mj_model, run.config.sim
    layout = Layout.from_model(BIPED10, model)
    data = mujoco.MjData(model)
    counter = gait.start_counter(np)
    com, first_stop = [], None
    alive = np.asarray(run.trajectory["alive"], bool)
    for i, qpos in enumerate(run.trajectory["qpos"]):
        if not alive[i]:
            first_stop = i
            break
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        com.append(data.subtree_com[layout.root_body].copy())
        counter = gait.count_steps(counter, replay.native_foot_heights(model, data, layout),
                                   sim, np)
    com = np.asarray(com)
    walked = len(com) if first_stop is None else first_stop
    time_s = np.asarray(run.trajectory["time_s"])
    return {"time_alive_s": float(time_s[walked - 1]) if walked else 0.0,
            "steps": int(counter.steps),
            "com_height_min_m": float(com[:, 2].min()),
            "com_height_start_m": float(com[0, 2]),
            "forward_m": float(com[-1, 0] - com[0, 0])}


def seed_report(run_dir: Path, best_dir: str, out: Path) -> dict:
    """Copy one seed's best robot into `out`, replay it natively, draw it; returns its row."""
    from pinojax.viz.render import RenderError

    run = show.load_run(run_dir, best_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("genome.json", "robot.xml", "trajectory.npz"):
        shutil.copy2(run.best_dir / name, out / name)
    report = show.replay_report(run_dir, write=False, best_dir=best_dir)
    (out / "replay.json").write_text(json.dumps(report, indent=2))
    try:
        show.write_filmstrip(run, out / "filmstrip.png")
        show.write_stride_filmstrip(run, out / "stride.png")
    except RenderError as error:
        print(f"{best_dir}: no filmstrip ({error})")
    episode, native = run.best["episode"], report["native"]
    return {
        "seed": run.best["seed"], "fitness": run.best["fitness"],
        "walks_mjx": episode["walks"], "walks_native": native["walks"],
        "steps": episode["steps"], "distance_m": episode["distance_m"],
        "forward_m": episode["forward_m"], "speed_m_s": episode["speed_m_s"],
        "time_alive_s": episode["time_alive_s"], "tilt_max_deg": episode["tilt_max_deg"],
        "native_distance_m": native["distance_m"], "native_time_alive_s": native["time_alive_s"],
        "native_steps": native["steps"],
        "native_distance_error": (native["distance_m"] - episode["distance_m"])
        / max(episode["distance_m"], 1e-9),
        "from_qpos": check_from_qpos(run),
        "lengths_m": run.best["lengths_m"],
    }


def markdown(rows: list[dict]) -> str:
    """The per-seed table and the body statistics as Markdown."""
    lines = ["| seed | walks (MJX / C) | steps | distance m | speed m/s | alive s | C distance m "
             "(error) | upper body / thigh / shank m |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lengths = " / ".join(f"{r['lengths_m'][k]:.4f}" for k in PAPER_LENGTHS_M)
        lines.append(
            f"| {r['seed']} | {'yes' if r['walks_mjx'] else 'no'} / "
            f"{'yes' if r['walks_native'] else 'no'} | {r['steps']} | {r['distance_m']:.3f} | "
            f"{r['speed_m_s']:.3f} | {r['time_alive_s']:.2f} | {r['native_distance_m']:.3f} "
            f"({r['native_distance_error']:+.1%}) | {lengths} |")
    lengths = np.array([[r["lengths_m"][k] for k in PAPER_LENGTHS_M] for r in rows])
    lines.append("")
    lines.append("| length | mean m | std m | paper m |")
    lines.append("|---|---|---|---|")
    for k, (name, paper) in enumerate(PAPER_LENGTHS_M.items()):
        lines.append(f"| {name} | {lengths[:, k].mean():.4f} | {lengths[:, k].std():.4f} | "
                     f"{paper} |")
    walkers = sum(r["walks_mjx"] for r in rows)
    lines.append(f"\n{walkers} of {len(rows)} seeds' best robots walk the whole episode in MJX, "
                 f"{sum(r['walks_native'] for r in rows)} in the C engine.")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, required=True, help="folder for seed-<k>/ and the summary")
    args = parser.parse_args(argv)
    seeds = sorted((args.run_dir / "seeds").glob("seed-*"),
                   key=lambda p: int(p.name.split("-")[1]))
    if not seeds:
        print(f"walkers: error: {args.run_dir} has no seeds/seed-<k>/ folders (a run of "
              "--seeds 2 or more writes them)", file=sys.stderr)
        return 2
    rows = []
    try:
        for folder in seeds:
            rows.append(seed_report(args.run_dir, f"seeds/{folder.name}", args.out / folder.name))
            r = rows[-1]
            print(f"{folder.name}: walks {r['walks_mjx']} (C engine {r['walks_native']}), "
                  f"{r['steps']} steps, {r['distance_m']:.3f} m in {r['time_alive_s']:.2f} s, "
                  f"C engine {r['native_distance_m']:.3f} m", flush=True)
    except (CheckpointError, OSError) as error:
        print(f"walkers: error: {error}", file=sys.stderr)
        return 2
    (args.out / "summary.json").write_text(json.dumps(rows, indent=2))
    text = markdown(rows)
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
