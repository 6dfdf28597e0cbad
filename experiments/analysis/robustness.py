"""Evolved bipeds in the C engine under conditions they were not evolved on: a longer episode,
pushes from four directions and, when asked, slopes and other link masses.

    python experiments/analysis/robustness.py experiments/results/B-walking/walkers --json robust.json
    python experiments/analysis/robustness.py OUT_A OUT_B --problem coevolution coevolution_paper_body

Each folder holds seed-<k>/ with genome.json and robot.xml (as experiments/analysis/walkers.py exports
them). Every genome is replayed in the C engine (float64) on its robot.xml, with the settings
recorded there (the defaults where it records none) and an episode of --episode-s: once unpushed, and once for each push, which
changes the root's horizontal velocity by --push-m-s at --push-at-s towards +x (forward), -x,
+y (left) and -y; with --slope-deg A also unpushed on a floor descending along +x by A
(downhill) and by -A (uphill), simulated as gravity tilted by that angle (`floor.slope_gravity`,
as the evolution's `--slope-max-deg` conditions); with --mass-scale F and --mass-draws N also
unpushed with each link's mass and inertia scaled by a factor in [1 - F, 1 + F], N draws from
--mass-seed (`mass_draws`: the same N bodies for every folder and seed; as the evolution's
`--mass-scale-max`, `replay.scale_masses`); with --rough-m R and --rough-draws N also unpushed
on N rough floors whose bumps are uniform up to R (`rough_draws`: heightfields of
`pinojax.engine.floor`, from --rough-seed, the same N floors for every folder and seed; as the
evolution's `--rough-max-m`, at its largest roughness). An episode *survives* when it runs to its end without a fall, stall or
divergence; it *walks* as `pinojax.engine.gait.walks` says. The table gives, per folder and condition,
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
MASSES = "masses"  # conditions "masses 0", "masses 1", ...: the rows of `mass_draws`
ROUGH = "rough"  # conditions "rough 0", "rough 1", ...: the rows of `rough_draws`


def mass_draws(nbody: int, count: int, scale: float, seed: int) -> np.ndarray:
    """(count, nbody) factors on each body's mass and inertia, uniform in [1 - scale,
    1 + scale], the world's (body 0) 1: the held-out link masses, the same for any robot of
    `nbody` bodies."""
    factors = np.random.default_rng(seed).uniform(1 - scale, 1 + scale, (count, nbody))
    factors[:, 0] = 1.0
    return factors


def rough_draws(grid, count: int, roughness_m: float, seed: int) -> np.ndarray:
    """(count, nrow * ncol) elevation data of rough floors (`pinojax.engine.floor.bumps`) whose bumps
    are uniform between 0 and `roughness_m` [m]: the held-out floors, the same for any robot."""
    from pinojax.engine import floor

    uniform = np.random.default_rng(seed).uniform(0.0, 1.0, (count, grid.size))
    return floor.bumps(np, uniform, np.full(count, roughness_m), grid)


def episode(job: tuple) -> dict:
    """One C-engine episode: (folder, seed folder, problem name, condition, episode s, push
    size m/s, push time s, slope deg, (mass scale, mass seed, mass draws), (roughness m,
    rough seed, rough draws)) -> its row."""
    from pinojax import problems
    from pinojax.engine import gait
    from pinojax.engine import mjcf
    from pinojax.engine.rollout import Push
    from pinojax.engine.sim_config import SimConfig

    (folder, seed_dir, problem_name, condition, episode_s, push_m_s, push_at_s, slope_deg,
     (mass_scale, mass_seed, mass_count), (rough_m, rough_seed, rough_count)) = job
    genome = json.loads((seed_dir / "genome.json").read_text())
    model = mjcf.load_model(seed_dir / "robot.xml")
    try:
        sim = mjcf.read_settings(model)
    except KeyError:  # an MJCF written before the settings were recorded in it: the defaults
        sim = SimConfig()
    sim = dataclasses.replace(sim, episode_s=episode_s)
    problem = problems.make(dataclasses.replace(problems.presets(problem_name)["default"], sim=sim))
    masses = elevation = None
    if condition.startswith(ROUGH):  # the same robot.xml, on the rough floor instead
        direction, slope_sign = None, 0
        sim = dataclasses.replace(sim, rough_max_m=rough_m)
        problem = problems.make(dataclasses.replace(problems.presets(problem_name)["default"], sim=sim))
        model = problem.native_model(np.asarray(genome["genes"]))
        grid = problem.layout.floor
        elevation = rough_draws(grid, rough_count, rough_m, rough_seed)[int(condition.split()[1])]
    elif condition.startswith(MASSES):
        direction, slope_sign = None, 0
        masses = mass_draws(model.nbody, mass_count, mass_scale, mass_seed)[
            int(condition.split()[1])]
    else:
        direction, slope_sign = CONDITIONS[condition]
    push = None if direction is None else Push(
        time_s=np.float64(push_at_s), velocity_m_s=push_m_s * np.asarray(direction))
    _, tally = problem.native_episode(np.asarray(genome["genes"]), mj_model=model,
                                      until_stopped=True, push=push,
                                      slope_rad=float(np.deg2rad(slope_sign * slope_deg)),
                                      mass_scale=masses, floor_elevation=elevation)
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
        for condition in dict.fromkeys(r["condition"] for r in rows):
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
        for kind, label in ((MASSES, "all masses"), (ROUGH, "all rough floors")):
            group = [r for r in rows if r["folder"] == folder and r["condition"].startswith(kind)]
            if group:
                lines.append(f"| {folder} | {label} | {len(group)} | "
                             f"{sum(r['survived'] for r in group)} | "
                             f"{sum(r['walks'] for r in group)} | "
                             f"{np.mean([r['forward_m'] for r in group]):.3f} +- "
                             f"{np.std([r['forward_m'] for r in group]):.3f} |")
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
    for size, kind, seed, what in (
            ("--mass-scale", "mass", 1000,
             "also walk with the links' masses scaled by up to this fraction"),
            ("--rough-m", "rough", 2000,
             "also walk on rough floors whose bumps reach up to this [m]")):
        parser.add_argument(size, type=float, default=0.0, help=what)
        parser.add_argument(f"--{kind}-draws", type=int, default=4,
                            help=f"how many draws (with {size})")
        parser.add_argument(f"--{kind}-seed", type=int, default=seed,
                            help="the seed of those draws (not one the evolution used)")
    parser.add_argument("--only", choices=("pushes", "masses", "rough"), default=None,
                        help="only the unpushed episode and these conditions")
    parser.add_argument("--workers", type=int, default=2, help="processes (1: this one)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if len(args.problem) not in (1, len(args.folders)):
        parser.error("--problem takes one name, or one per folder")
    if not (args.episode_s > 0 and args.push_m_s >= 0 and 0 <= args.push_at_s < args.episode_s):
        parser.error("need --episode-s > 0, --push-m-s >= 0 and 0 <= --push-at-s < --episode-s")
    if not 0 <= args.slope_deg <= 45:
        parser.error(f"--slope-deg must be in [0, 45], got {args.slope_deg}")
    if not (0 <= args.mass_scale < 1 and args.mass_draws >= 1):
        parser.error("need 0 <= --mass-scale < 1 and --mass-draws >= 1")
    if not (0 <= args.rough_m <= 0.2 and args.rough_draws >= 1):
        parser.error("need 0 <= --rough-m <= 0.2 and --rough-draws >= 1")
    conditions = [c for c in CONDITIONS if args.slope_deg or c not in SLOPED]
    if args.mass_scale:
        conditions += [f"{MASSES} {k}" for k in range(args.mass_draws)]
    if args.rough_m:
        conditions += [f"{ROUGH} {k}" for k in range(args.rough_draws)]
    if args.only is not None:
        kind = {"pushes": "push", "masses": MASSES, "rough": ROUGH}[args.only]
        conditions = [c for c in conditions if c == "unpushed" or c.startswith(kind)]
    masses = (args.mass_scale, args.mass_seed, args.mass_draws)
    rough = (args.rough_m, args.rough_seed, args.rough_draws)
    names = args.problem * len(args.folders) if len(args.problem) == 1 else args.problem
    jobs = []
    for folder, name in zip(args.folders, names):
        seeds = sorted(folder.glob("seed-*/genome.json"))
        if not seeds:
            parser.error(f"{folder} holds no seed-<k>/genome.json")
        jobs += [(folder, s.parent, name, c, args.episode_s, args.push_m_s, args.push_at_s,
                  args.slope_deg, masses, rough) for s in seeds for c in conditions]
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
                                         "slope_deg": args.slope_deg,
                                         "mass_scale": args.mass_scale,
                                         "mass_draws": args.mass_draws,
                                         "mass_seed": args.mass_seed,
                                         "rough_m": args.rough_m,
                                         "rough_draws": args.rough_draws,
                                         "rough_seed": args.rough_seed, "rows": rows,
                                         "table": text}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
