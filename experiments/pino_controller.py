"""Experiment A: evolve a walking controller (eq. 1) for the PINO-like humanoid, then compare it
with a hand-designed gait over perturbed starts.

    python experiments/pino_controller.py --preset quick --out runs/pino_quick
    python experiments/pino_controller.py --preset paper --out runs/pino      # table 1
    python experiments/pino_controller.py --resume runs/pino                 # continue exactly
    python experiments/pino_controller.py --compare-only runs/pino           # the comparison
    python experiments/pino_controller.py --hand-search --out hand.json      # the reference gait
    python experiments/pino_controller.py --export runs/pino --out DIR       # each seed's best
    python experiments/pino_controller.py --problem pino_controller_paper    # the 41-gene layout

A run is `coevolve --problem pino_controller --preset NAME` (the same run folder, progress,
checkpoints, exact resume, `python -m pinojax show`): the problem's presets hold experiment A's
setting (eq. 2 read as `pino_walk`, 10-s episodes, table 1's GA: crossover 0.9, mutation 0.02;
`paper` and `default`: population 100 and 300 generations; `quick`: 24 x 8); any other coevolve
flag may follow. When it has finished, the best evolved controller and the hand-designed gait
(`pinojax.problems.pino_controller.hand_designed_gait`) are each simulated from the same
`--starts` perturbed starts (a push of `--push-m-s` in a random direction at a random time
between 30 % and 80 % of the episode, the floor's friction scaled uniformly in 0.5-1.5), and
comparison.csv (mean, standard deviation and quartiles of every metric per gait),
comparison.json (every start) and figures/comparison.png are written into the run folder.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

PROBLEMS = ("pino_controller", "pino_controller_paper", "pino_controller_slow")
PRESETS = ("paper", "default", "quick")
METRICS = (("time_walked_s", "time walked (s)"), ("forward_m", "forward (m)"),
           ("steps", "alternating steps"),
           ("head_tilt_max_deg", "head tilt, max (deg)"),
           ("angular_velocity_integral_rad", "upper-body angular velocity integral (rad)"),
           ("angular_velocity_mean_rad_s", "... per second alive (rad/s)"),
           ("energy_j", "energy (J)"), ("fitness_eq2", "eq. 2 fitness (pino)"),
           ("fitness_pino_walk", "pino_walk fitness"))
FLAGS = ("fell", "walks")


class UsageError(Exception):
    """A command line this script cannot run; the message is one line."""


def _take(argv: list[str], flag: str, default=None, has_value=True, kind=str):
    """Remove `flag` (and its value) from argv; return the value (as `kind`, or True), else
    default."""
    if flag not in argv:
        return default
    i = argv.index(flag)
    if not has_value:
        del argv[i]
        return True
    if i + 1 >= len(argv):
        raise UsageError(f"{flag} needs a value")
    value = argv[i + 1]
    del argv[i:i + 2]
    try:
        return kind(value)
    except ValueError:
        noun = {int: "an integer", float: "a number"}.get(kind, "a value")
        raise UsageError(f"{flag} needs {noun}, got {value!r}") from None


def compare_all(run_dir: Path, starts: int, push_m_s: float, log=print) -> None:
    """`compare` for best/ (into the run folder) and, for a run of several seeds, for each
    seed's best (into seeds/seed-<k>/), holding the run folder's lock while it writes there."""
    from pinojax.io.lock import RunFolderLock

    with RunFolderLock(run_dir):
        compare(run_dir, starts, push_m_s, log=log)
        for folder in sorted(Path(run_dir).glob("seeds/seed-*")):
            if (folder / "genome.json").is_file():
                log(f"== {folder.name}")
                compare(run_dir, starts, push_m_s, log=log,
                        best_dir=folder.relative_to(run_dir))


def compare(run_dir: Path, starts: int, push_m_s: float, seed: int = 0, log=print,
            best_dir: Path | str = "best") -> dict:
    """Simulate the run's best controller (or the one in `best_dir`) and the hand-designed gait
    from the same perturbed starts and write comparison.csv, comparison.json and
    figures/comparison.png (into the run folder for best/, else into `best_dir`)."""
    import dataclasses

    import jax
    import jax.numpy as jnp

    from pinojax import problems
    from pinojax.config import RunConfig
    from pinojax.io import results
    from pinojax.problems import pino_controller as pc

    config = problems.load_config(run_dir)
    if config.problem not in PROBLEMS:
        raise UsageError(f"{run_dir} is a run of {config.problem!r}, not of experiment A "
                         f"({', '.join(PROBLEMS)})")
    problem = problems.make(config)
    best = results.load_best(run_dir, str(best_dir))
    out_dir = run_dir if str(best_dir) == "best" else run_dir / best_dir
    hand = pc.hand_designed_gait()
    perturbation = problem.perturbations(jax.random.key(seed), starts, push_m_s)
    measured = problem.compare({"evolved": np.asarray(best["genes"])}, perturbation)
    # The hand gait simulated by a genome that holds it (a narrower layout would clip its
    # frequency): the same robot, setting and starts
    hand_problem = problem
    held = pc.symmetric_coordinates(jnp.asarray(problem.encode_gait(hand)), problem.genome) \
        if problem.name != "pino_controller_paper" else None
    if held is not None and not np.isclose(float(held.frequency_rad_s),
                                           float(hand.frequency_rad_s)):
        hand_problem = problems.make(dataclasses.replace(config, problem=PROBLEMS[0]))
    measured.update(hand_problem.compare(
        {"hand-designed": hand_problem.encode_gait(hand)}, perturbation))
    rows = []
    for gait, values in measured.items():
        for name in [m for m, _ in METRICS] + list(FLAGS):
            v = np.asarray(values[name], float)
            rows.append({"gait": gait, "metric": name, "mean": v.mean(), "std": v.std(),
                         "q25": np.quantile(v, 0.25), "median": np.median(v),
                         "q75": np.quantile(v, 0.75), "starts": len(v)})
    with (out_dir / "comparison.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out_dir / "comparison.json").write_text(json.dumps({
        "starts": starts, "push_m_s": push_m_s, "friction_scale": [0.5, 1.5], "seed": seed,
        "push_time_s": np.asarray(perturbation.push.time_s).tolist(),
        "push_velocity_m_s": np.asarray(perturbation.push.velocity_m_s).tolist(),
        "friction": np.asarray(perturbation.friction_scale).tolist(),
        "gaits": {g: {k: np.asarray(v).tolist() for k, v in m.items()}
                  for g, m in measured.items()}}, indent=1))
    _plot(measured, out_dir / "figures" / "comparison.png", starts, push_m_s)
    for row in rows:
        if row["metric"] in ("fell", "walks", "forward_m", "head_tilt_max_deg",
                             "angular_velocity_integral_rad", "angular_velocity_mean_rad_s"):
            log(f"{row['gait']:>14}  {row['metric']:<30} mean {row['mean']:.3f}  "
                f"std {row['std']:.3f}")
    log(f"wrote {out_dir / 'comparison.csv'} and {out_dir / 'figures' / 'comparison.png'}")
    return measured


def _plot(measured: dict, path: Path, starts: int, push_m_s: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, len(METRICS), figsize=(2.2 * len(METRICS), 2.8))
    names = list(measured)
    for ax, (metric, label) in zip(axes, METRICS):
        ax.boxplot([np.asarray(measured[g][metric], float) for g in names], widths=0.6)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=20, fontsize=7)
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
    figure.suptitle(f"evolved vs hand-designed gait, {starts} perturbed starts "
                    f"(push {push_m_s} m/s, friction 0.5-1.5x)", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)


#: The designer's grid of `hand_designed_gait` settings (288 gaits): the step frequencies a
#: small servo robot walks at, sways up to the 0.12 rad that puts the pelvis over a foot, small
#: strides, knee lifts up to half the initial knee bend, and the stride a quarter period ahead
#: of the sway or behind it.
GRID = {"step_hz": (1.5, 2.0, 2.5, 3.0), "sway_rad": (0.0, 0.04, 0.08, 0.12),
        "stride_rad": (0.0, 0.03, 0.06), "lift_rad": (0.0, 0.1, 0.2),
        "stride_phase_rad": (math.pi / 2, -math.pi / 2)}


def hand_search(out: Path | None, log=print, grid: dict = GRID) -> dict:
    """The small search behind the hand-designed gait's defaults: every combination of `grid`,
    unpushed, for the 10-s episode in one MJX batch of the problem; the best is the one that
    walks farthest forward among those that stay up the whole episode. Returns its settings
    and episode; with `out`, writes the whole ranked table there (JSON)."""
    import dataclasses
    import itertools

    import jax
    import jax.numpy as jnp

    from pinojax.engine import gait
    from pinojax.problems import pino_controller as pc

    unperturbed = dataclasses.replace(pc.SIM, push_max_m_s=0.0, friction_scale_min=1.0,
                                      friction_scale_max=1.0)
    problem = pc.problem_for(unperturbed)
    combos = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    genes = np.stack([problem.encode_gait(pc.hand_designed_gait(**c)) for c in combos])
    m = jax.tree_util.tree_map(np.asarray, problem.jit_evaluate(jnp.asarray(genes, jnp.float32)))
    walks = np.asarray(gait.walks(m, problem.sim))
    episode_s = problem.sim.episode_length_s
    table = [{**c, "time_alive_s": float(m.time_alive_s[k]), "forward_m": float(m.forward_m[k]),
              "steps": int(m.steps[k]), "walks": bool(walks[k]), "fell": bool(m.fell[k])}
             for k, c in enumerate(combos)]
    table.sort(key=lambda r: (not r["fell"] and r["time_alive_s"] >= episode_s - 0.01,
                              r["forward_m"]), reverse=True)
    for row in table[:10]:
        log(json.dumps(row))
    log(f"{sum(r['walks'] for r in table)} of {len(table)} gaits walk, "
        f"{sum(not r['fell'] for r in table)} stay up")
    if out:
        Path(out).write_text(json.dumps({"grid": grid, "ranked": table}, indent=1))
    return table[0]


#: The most perturbed starts one comparison simulates, in one batch: 10,000 is a few GiB.
MAX_STARTS = 10_000


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    except (UsageError, ValueError, OSError) as error:  # OSError: a folder that can't be read
        print(f"pino_controller: error: {error}", file=sys.stderr)
        return 2


def _main(argv: list[str]) -> int:
    starts = _take(argv, "--starts", 20, kind=int)
    push_m_s = _take(argv, "--push-m-s", 0.1, kind=float)
    if not 1 <= starts <= MAX_STARTS or not 0 <= push_m_s <= 10:
        raise UsageError(f"--starts must be at least 1 and at most {MAX_STARTS:,} (one batch "
                         "of episodes), and --push-m-s in [0, 10]")
    if _take(argv, "--hand-search", False, has_value=False):
        out = _take(argv, "--out")
        hand_search(Path(out) if out else None)
        return 0
    exported = _take(argv, "--export")
    if exported:
        out = _take(argv, "--out")
        if out is None:
            raise UsageError("--export needs --out DIR")
        export(Path(exported), Path(out))
        return 0
    only = _take(argv, "--compare-only")
    if only:
        if not (Path(only) / "best" / "genome.json").is_file():
            raise UsageError(f"{only} holds no finished run (no best/genome.json)")
        compare_all(Path(only), starts, push_m_s)
        return 0
    from pinojax import cli

    flags, run_dir = run_flags(argv)
    status = cli.coevolve_main(flags)
    if status == 0 and (run_dir / "best" / "genome.json").is_file():
        compare_all(run_dir, starts, push_m_s)
    return status


def run_flags(argv: list[str]) -> tuple[list[str], Path]:
    """The coevolve command line of this script's run flags, and the run folder: a new run of
    `--problem` (pino_controller) from `--preset` (paper), or `--resume` of a folder of
    experiment A."""
    argv = list(argv)
    if "--resume" in argv:
        i = argv.index("--resume")
        if i + 1 >= len(argv):
            raise UsageError("--resume needs a value")
        run_dir = Path(argv[i + 1])
        _check_experiment_a(run_dir)
        return argv, run_dir
    preset = _take(argv, "--preset", "paper")
    problem = _take(argv, "--problem", PROBLEMS[0])
    if preset not in PRESETS:
        raise UsageError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if problem not in PROBLEMS:
        raise UsageError(f"unknown problem {problem!r}; choose one of {', '.join(PROBLEMS)}")
    flags = ["--problem", problem, "--preset", preset] + argv
    run_dir = Path(_take(list(flags), "--out", f"runs/pino_{preset}"))
    if "--out" not in flags:
        flags += ["--out", str(run_dir)]
    return flags, run_dir


def export(run_dir: Path, out: Path, log=print) -> list[dict]:
    """Each seed's best of a run (seeds/seed-<k>/, or best/ of a single seed) into
    OUT/seed-<k>/: genome.json, robot.xml, trajectory.npz (every 10 ms: `results.THIN`), its
    comparison (comparison.csv, comparison.json, comparison.png, where `compare_all` wrote
    them), its C-engine replay (replay.json) and filmstrip.png; OUT/summary.json and summary.md
    tabulate them."""
    from pinojax import problems
    from pinojax.config import RunConfig
    from pinojax.io import inside, results

    _check_experiment_a(run_dir)
    problem = problems.make(problems.load_config(run_dir))
    folders = sorted(run_dir.glob("seeds/seed-*")) or [run_dir / "best"]
    rows = []
    for folder in folders:
        best = json.loads((folder / "genome.json").read_text())
        seed = best.get("seed") if isinstance(best, dict) else None
        if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**31:
            raise ValueError(f"{folder / 'genome.json'} holds no seed (a number in "
                             f"[0, 2147483647]), got {seed!r}")
        target = inside.make_folder(out, out / f"seed-{seed}")
        for name in ("genome.json", "robot.xml", "trajectory.npz"):
            _copy(folder / name, out, target / name)
        results.thin_trajectory(target / "trajectory.npz")
        compared = run_dir if folder.name == "best" else folder
        for name in ("comparison.csv", "comparison.json", "figures/comparison.png"):
            if (compared / name).is_file():
                _copy(compared / name, out, target / Path(name).name)
        report = problem.native_report(out, target.name)
        problem.write_filmstrip(target, target / "filmstrip.png")
        row = {"seed": best["seed"], **{f"mjx_{k}": v for k, v in report["mjx"].items()},
               **{f"native_{k}": v for k, v in report["native"].items()}}
        if (target / "comparison.json").is_file():
            gaits = json.loads((target / "comparison.json").read_text())["gaits"]
            for gait, values in gaits.items():
                for metric in ("fell", "forward_m", "head_tilt_max_deg",
                               "angular_velocity_integral_rad", "angular_velocity_mean_rad_s"):
                    v = np.asarray(values[metric], float)
                    row[f"{gait}_{metric}_mean"], row[f"{gait}_{metric}_std"] = v.mean(), v.std()
        rows.append(row)
        log(f"seed {row['seed']}: walks in MJX {row['mjx_walks']}, in the C engine "
            f"{row['native_walks']} ({row['native_forward_m']:.3f} m, {row['native_steps']} "
            f"steps)")
    inside.write_atomically(out, out / "summary.json", json.dumps(rows, indent=1))
    inside.write_atomically(out, out / "summary.md", _summary_table(rows))
    return rows


def _copy(source: Path, out: Path, target: Path) -> None:
    """`source` copied to `target` inside `out`, replacing a link there, never through it."""
    import shutil

    from pinojax.io import inside

    inside.check_inside(out, target)
    if target.is_symlink():
        target.unlink()
    shutil.copy2(source, target)


def _summary_table(rows: list[dict]) -> str:
    """summary.md: one line a seed, MJX and the C engine, then the comparison's means +- std."""
    lines = ["| seed | walks (MJX / C) | forward m (MJX / C) | steps (MJX / C) | falls (evolved / "
             "hand) | forward m (evolved / hand) | head tilt deg (evolved / hand) | "
             "angular-velocity integral rad (evolved / hand) | ... per second alive rad/s "
             "(evolved / hand) |", "|---" * 9 + "|"]
    for r in rows:
        def pair(metric):
            if f"evolved_{metric}_mean" not in r:
                return "-"
            return " / ".join(f"{r[f'{g}_{metric}_mean']:.2f} +- {r[f'{g}_{metric}_std']:.2f}"
                              for g in ("evolved", "hand-designed"))
        lines.append(
            f"| {r['seed']} | {'yes' if r['mjx_walks'] else 'no'} / "
            f"{'yes' if r['native_walks'] else 'no'} | {r['mjx_forward_m']:.3f} / "
            f"{r['native_forward_m']:.3f} | {r['mjx_steps']} / {r['native_steps']} | "
            f"{pair('fell')} | {pair('forward_m')} | {pair('head_tilt_max_deg')} | "
            f"{pair('angular_velocity_integral_rad')} | {pair('angular_velocity_mean_rad_s')} |")
    walkers = sum(r["mjx_walks"] and r["native_walks"] for r in rows)
    lines.append(f"\n{walkers} of {len(rows)} seeds' best walk the whole episode in MJX and in "
                 "the C engine.\n")
    return "\n".join(lines)


def _check_experiment_a(run_dir: Path) -> None:
    """A one-line UsageError unless `run_dir` is a run folder of experiment A."""
    from pinojax import problems

    config = problems.load_config(run_dir)
    if config.problem not in PROBLEMS:
        raise UsageError(f"{run_dir} is a run of {config.problem!r}, not of experiment A; "
                         "resume it with experiments/coevolve.py")


if __name__ == "__main__":
    from pinojax.cli import run_program

    run_program(main)
