"""`python -m pinojax robustness RUN_OR_SET...`: the graded push test (`push_test`) of each
run folder or set of robots, its survival by push size as a table (printed, and written as
push_test.md, push_test.csv of every episode and push_test.json) and a figure (push_test.png:
survival share by push size, one line per set and solver).

    python -m pinojax robustness experiments/results/B-walking/walkers --out OUT
    python -m pinojax robustness SET_A SET_B --label A B --sizes 0 0.1 0.2 --per-size 8

The episodes run in `--workers` processes (each episode is the same whatever the process, so
the results do not depend on their number).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pinojax.problems import push_test

#: The columns of push_test.csv, in order.
COLUMNS = ("set", "member", "solver", "condition", "size_m_s", "draw", "direction", "phase",
           "time_s", "friction", "survived", "walks", "fell", "stalled", "diverged",
           "time_alive_s", "forward_m", "steps", "head_tilt_max_deg", "episode_length_s")


def summary(rows: list[dict]) -> list[dict]:
    """Per set, solver and condition (the nominal episodes, then each push size): episodes,
    the share that survive and walk, forward distance [m] (mean, std) and the head tilt's
    maximum [deg] (mean)."""
    out = []
    keys = dict.fromkeys((r["set"], r["solver"]) for r in rows)
    for set_, solver in keys:
        mine = [r for r in rows if r["set"] == set_ and r["solver"] == solver]
        groups = {"nominal": [r for r in mine if r["condition"] == "nominal"]}
        for size in sorted({r["size_m_s"] for r in mine if r["condition"] == "pushed"}):
            groups[size] = [r for r in mine if r["condition"] == "pushed"
                            and r["size_m_s"] == size]
        for size, group in groups.items():
            forward = np.array([r["forward_m"] for r in group])
            out.append({"set": set_, "solver": solver, "push_m_s": size,
                        "episodes": len(group),
                        "survive": float(np.mean([r["survived"] for r in group])),
                        "walk": float(np.mean([r["walks"] for r in group])),
                        "falls": int(sum(r["fell"] for r in group)),
                        "forward_m": float(forward.mean()), "forward_std_m": float(forward.std()),
                        "head_tilt_max_deg": float(np.mean([r["head_tilt_max_deg"]
                                                            for r in group]))})
    return out


def table(lines: list[dict]) -> str:
    """Markdown of `summary`'s lines."""
    text = ["| set | solver | push m/s | episodes | survive | walk | falls | forward m "
            "(mean +- std) | head tilt max deg (mean) |", "|---" * 9 + "|"]
    for s in lines:
        size = s["push_m_s"] if s["push_m_s"] == "nominal" else f"{s['push_m_s']:g}"
        text.append(f"| {s['set']} | {s['solver']} | {size} | {s['episodes']} | "
                    f"{s['survive']:.0%} | {s['walk']:.0%} | {s['falls']} | "
                    f"{s['forward_m']:.2f} +- {s['forward_std_m']:.2f} | "
                    f"{s['head_tilt_max_deg']:.1f} |")
    return "\n".join(text)


def figure(lines: list[dict], path: Path) -> None:
    """Survival share by push size, one line per set and solver (dashed: converged)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    sets = list(dict.fromkeys(s["set"] for s in lines))
    colours = plt.get_cmap("tab10" if len(sets) <= 10 else "tab20")
    for k, set_ in enumerate(sets):
        for solver in dict.fromkeys(s["solver"] for s in lines if s["set"] == set_):
            mine = [s for s in lines if s["set"] == set_ and s["solver"] == solver
                    and s["push_m_s"] != "nominal"]
            ax.plot([s["push_m_s"] for s in mine], [s["survive"] for s in mine],
                    "o-" if solver == "run" else "s--", color=colours(k % colours.N),
                    label=f"{set_} ({solver})", markersize=4)
    ax.set_xlabel("push: change of the root's horizontal velocity [m/s]")
    ax.set_ylabel("share of episodes that survive")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def run(sets: dict[str, list[Path]], grid: push_test.Grid, episode_s, workers: int,
        log=print) -> list[dict]:
    """Every robot's nominal episodes, then its pushed ones (`push_test`), in `workers`
    processes; rows in the order of the jobs."""
    pool = ProcessPoolExecutor(max_workers=workers) if workers > 1 else None
    run_all = pool.map if pool else map
    try:
        nominal = list(run_all(push_test.episode, push_test.nominal_jobs(sets, grid, episode_s)))
        for row in nominal:
            log(f"{row['set']} {row['member']} {row['solver']}: nominal "
                f"{'survives' if row['survived'] else 'stops'} at {row['time_alive_s']:.2f} s, "
                f"{row['forward_m']:.3f} m, {row['steps']} steps")
        pushed = []
        for row in run_all(push_test.episode, push_test.pushed_jobs(nominal, grid)):
            pushed.append(row)
            if len(pushed) % 50 == 0:
                log(f"{len(pushed)} pushed episodes done")
    finally:
        if pool:
            pool.shutdown()
    return nominal + pushed


def write(out: Path, rows: list[dict], grid: push_test.Grid, command: list[str]) -> str:
    """push_test.csv, .json, .md and .png into `out`; returns the table."""
    out.mkdir(parents=True, exist_ok=True)
    lines = summary(rows)
    text = table(lines)
    with (out / "push_test.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({**r, "direction": " ".join(map(str, r.get("direction", ())))}
                         for r in rows)
    (out / "push_test.json").write_text(json.dumps(
        {"command": command, "grid": {**vars(grid), "solver_settings": push_test.SOLVERS},
         "summary": lines}, indent=1) + "\n")
    (out / "push_test.md").write_text(text + "\n")
    figure(lines, out / "push_test.png")
    return text


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pinojax robustness",
                                     description=__doc__.split("\n\n")[0])
    parser.error = lambda message: parser.exit(2, f"pinojax robustness: error: {message}\n")
    grid = push_test.Grid()
    parser.add_argument("paths", type=Path, nargs="+", metavar="RUN_OR_SET")
    parser.add_argument("--label", nargs="+", help="a name for each path (default: its path)")
    parser.add_argument("--out", type=Path, required=True, help="folder of the outputs")
    parser.add_argument("--sizes", type=float, nargs="+", default=list(grid.sizes),
                        help="push sizes [m/s]")
    for name, value, what in (("directions", grid.directions, "push directions"),
                              ("phases", grid.phases, "push times over a stride"),
                              ("per-size", grid.per_size, "episodes a push size"),
                              ("seed", grid.seed, "seed of the masses' and friction's draws"),
                              ("workers", 2, "processes (1: this one)")):
        parser.add_argument(f"--{name}", type=int, default=value, help=what)
    parser.add_argument("--mass-scale", type=float, default=grid.mass_scale,
                        help="links' masses drawn in [1 - this, 1 + this]")
    parser.add_argument("--friction", type=float, nargs=2, default=list(grid.friction),
                        metavar=("LOW", "HIGH"), help="the floor friction's factor")
    parser.add_argument("--solvers", nargs="+", default=list(grid.solvers),
                        help=f"solver settings ({', '.join(push_test.SOLVERS)})")
    parser.add_argument("--episode-s", type=float, default=None,
                        help="episode length [s] (default: the task's: 15 s for the "
                        "co-evolution, 10 s for experiment A)")
    return parser


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    grid = push_test.Grid(sizes=tuple(args.sizes), directions=args.directions,
                          phases=args.phases, per_size=args.per_size,
                          mass_scale=args.mass_scale, friction=tuple(args.friction),
                          seed=args.seed, solvers=tuple(args.solvers))
    labels = args.label or [str(p) for p in args.paths]
    try:
        grid.check()
        if len(labels) != len(args.paths):
            raise ValueError("--label takes one name per path")
        if args.workers < 1:
            raise ValueError("--workers must be at least 1")
        if args.episode_s is not None and not 1e-3 <= args.episode_s <= 3600:
            raise ValueError("--episode-s must be in [0.001, 3600]")
        sets = {label: push_test.members(path) for label, path in zip(labels, args.paths)}
        rows = run(sets, grid, args.episode_s, args.workers)
        command = ["python", "-m", "pinojax", "robustness",
                   *(sys.argv[1:] if argv is None else argv)]
        text = write(args.out, rows, grid, command)
    except (ValueError, OSError) as error:
        parser.error(str(error))
    print(text)
    print(f"wrote {args.out}/push_test.md, .csv, .json and .png")
    return 0
