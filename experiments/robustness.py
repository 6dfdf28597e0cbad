"""Evolved bipeds in the C engine under conditions they were not evolved on: a longer episode,
pushes from four directions and, when asked, slopes.

    python experiments/robustness.py experiments/results/walkers --json robust.json
    python experiments/robustness.py OUT_A OUT_B --problem coevolution coevolution_paper_body

Each folder holds seed-<k>/ with genome.json and robot.xml (as experiments/walkers.py exports
them). Every genome is replayed in the C engine (float64) on its robot.xml, with the settings
recorded there (the defaults where it records none) and an episode of --episode-s: once unpushed, and once for each push, which
changes the root's horizontal velocity by --push-m-s at --push-at-s towards +x (forward), -x,
+y (left) and -y; with --slope-deg A also unpushed on a floor descending along +x by A
(downhill) and by -A (uphill), simulated as gravity tilted by that angle (`rollout.slope_gravity`,
as the evolution's `--slope-max-deg` conditions). An episode *survives* when it runs to its end without a fall, stall or
divergence; it *walks* as `pinojax.gait.walks` says. The table gives, per folder and condition,
the share of seeds that survive and walk and the forward distance (mean +- std over seeds);
--json writes every episode.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

#: Each condition's push direction (None: unpushed) and slope sign (times --slope-deg).
CONDITIONS = {"unpushed": (None, 0), "push +x": ((1.0, 0.0), 0), "push -x": ((-1.0, 0.0), 0),
              "push +y": ((0.0, 1.0), 0), "push -y": ((0.0, -1.0), 0),
              "downhill": (None, 1), "uphill": (None, -1)}
SLOPED = ("downhill", "uphill")


def episode(job: tuple) -> dict:
    """One C-engine episode: (folder, seed folder, problem name, condition, episode s, push
    size m/s, push time s, slope deg) -> its row."""
    from pinojax import gait, problems
    from pinojax.config import RunConfig
    from pinojax.io import mjcf
    from pinojax.rollout import Push
    from pinojax.sim_config import SimConfig

    folder, seed_dir, problem_name, condition, episode_s, push_m_s, push_at_s, slope_deg = job
    genome = json.loads((seed_dir / "genome.json").read_text())
    model = mjcf.load_model(seed_dir / "robot.xml")
    try:
        sim = mjcf.read_settings(model)
    except KeyError:  # an MJCF written before the settings were recorded in it: the defaults
        sim = SimConfig()
    sim = dataclasses.replace(sim, episode_s=episode_s)
    problem = problems.make(RunConfig(sim=sim, problem=problem_name))
    direction, slope_sign = CONDITIONS[condition]
    push = None if direction is None else Push(
        time_s=np.float64(push_at_s), velocity_m_s=push_m_s * np.asarray(direction))
    _, tally = problem.native_episode(np.asarray(genome["genes"]), mj_model=model,
                                      until_stopped=True, push=push,
                                      slope_rad=float(np.deg2rad(slope_sign * slope_deg)))
    m = tally.metrics
    survived = not (bool(m.fell) or bool(m.stalled) or bool(m.diverged))
    return {"folder": str(folder), "seed": seed_dir.name, "condition": condition,
            "survived": survived, "walks": bool(gait.walks(m, sim)),
            "time_alive_s": float(m.time_alive_s), "forward_m": float(m.forward_m),
            "steps": int(m.steps), "fell": bool(m.fell), "stalled": bool(m.stalled)}


def table(rows: list[dict]) -> str:
    """Markdown: per folder and condition, survival, walks and forward distance over seeds."""
    lines = ["| folder | condition | seeds | survive | walk | forward m (mean +- std) |",
             "|---|---|---|---|---|---|"]
    for folder in dict.fromkeys(r["folder"] for r in rows):
        for condition in CONDITIONS:
            group = [r for r in rows if r["folder"] == folder and r["condition"] == condition]
            if not group:
                continue
            forward = np.array([r["forward_m"] for r in group])
            lines.append(f"| {folder} | {condition} | {len(group)} | "
                         f"{sum(r['survived'] for r in group)} | {sum(r['walks'] for r in group)} "
                         f"| {forward.mean():.3f} +- {forward.std():.3f} |")
        pushed = [r for r in rows if r["folder"] == folder and r["condition"].startswith("push")]
        if pushed:
            lines.append(f"| {folder} | all pushes | {len(pushed)} | "
                         f"{sum(r['survived'] for r in pushed)} | "
                         f"{sum(r['walks'] for r in pushed)} | "
                         f"{np.mean([r['forward_m'] for r in pushed]):.3f} +- "
                         f"{np.std([r['forward_m'] for r in pushed]):.3f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="+")
    parser.add_argument("--problem", nargs="+", default=["coevolution"],
                        help="the problem of each folder (one name for all, or one per folder)")
    parser.add_argument("--episode-s", type=float, default=15.0)
    parser.add_argument("--push-m-s", type=float, default=0.04)
    parser.add_argument("--push-at-s", type=float, default=2.5)
    parser.add_argument("--slope-deg", type=float, default=0.0,
                        help="also walk downhill and uphill at this slope [deg] (0: flat only)")
    parser.add_argument("--workers", type=int, default=2, help="processes (1: this one)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if len(args.problem) not in (1, len(args.folders)):
        parser.error("--problem takes one name, or one per folder")
    if not (args.episode_s > 0 and args.push_m_s >= 0 and 0 <= args.push_at_s < args.episode_s):
        parser.error("need --episode-s > 0, --push-m-s >= 0 and 0 <= --push-at-s < --episode-s")
    if not 0 <= args.slope_deg <= 45:
        parser.error(f"--slope-deg must be in [0, 45], got {args.slope_deg}")
    conditions = [c for c in CONDITIONS if args.slope_deg or c not in SLOPED]
    names = args.problem * len(args.folders) if len(args.problem) == 1 else args.problem
    jobs = []
    for folder, name in zip(args.folders, names):
        seeds = sorted(folder.glob("seed-*/genome.json"))
        if not seeds:
            parser.error(f"{folder} holds no seed-<k>/genome.json")
        jobs += [(folder, s.parent, name, c, args.episode_s, args.push_m_s, args.push_at_s,
                  args.slope_deg) for s in seeds for c in conditions]
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    rows = []
    pool = ProcessPoolExecutor(max_workers=args.workers) if args.workers > 1 else None
    try:
        for row in (pool.map(episode, jobs) if pool else map(episode, jobs)):
            rows.append(row)
            print(f"{row['folder']} {row['seed']} {row['condition']}: "
                  f"{'survives' if row['survived'] else 'stops'} at {row['time_alive_s']:.2f} s, "
                  f"{row['forward_m']:.3f} m, {row['steps']} steps", flush=True)
    finally:
        if pool:
            pool.shutdown()
    text = table(rows)
    print(text)
    if args.json:
        args.json.write_text(json.dumps({"episode_s": args.episode_s, "push_m_s": args.push_m_s,
                                         "push_at_s": args.push_at_s,
                                         "slope_deg": args.slope_deg, "rows": rows,
                                         "table": text}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
