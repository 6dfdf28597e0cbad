"""Experiment C: the paper's two multi-objective calculations on the co-evolution biped.

    python experiments/multiobjective.py --calc 1 --algorithm vega --out runs/c1_vega
    python experiments/multiobjective.py --calc 2 --algorithm nsga2 --out runs/c2_nsga2
    python experiments/multiobjective.py --calc 1 --movability eq11      # eq. 11 as written
    python experiments/multiobjective.py --calc 1 --pop 16 --generations 30 --seeds 2
    python experiments/multiobjective.py --export runs/c1_vega --out experiments/results/fronts

Calculation 1 is movability and efficiency (eq. 11, 12), calculation 2 movability and
stability (eq. 11, 13), each with VEGA and Pareto preservation (`--algorithm vega`, the paper's
method, section 6) or NSGA-II (`nsga2`), table 2's GA (population 100, 300 generations unless
--pop and --generations say otherwise) and the default simulation. Movability is
`walk_distance` (the forward distance while upright, times the squared share of the episode
upright: a robot scores by walking, not by where it falls) unless `--movability eq11` asks for
the paper's distance of the centre of mass (`movability`). Any other coevolve flag may follow.
The run folder holds pareto.csv (each distinct design of the final front once, with its gait
class), front/member-<i>/ for each walker of the front, front/knee, walking_end and trivial_end,
and after `show` (run here unless --no-render) their filmstrips and the walkers' C-engine
replays.
"""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

CALCULATIONS = {"1": "efficiency", "2": "stability"}
MOVABILITY = {"walk": "walk_distance", "eq11": "movability"}


class UsageError(ValueError):
    """A command line or run folder this script cannot serve (one line, exit status 2)."""


def _take(argv: list[str], flag: str, default: str, choices) -> str:
    if flag not in argv:
        return default
    i = argv.index(flag)
    if i + 1 >= len(argv) or argv[i + 1] not in choices:
        raise UsageError(f"{flag} takes one of {', '.join(choices)}")
    value = argv[i + 1]
    del argv[i:i + 2]
    return value


def run_flags(argv: list[str]) -> list[str]:
    """The coevolve command line of this script's flags."""
    argv = list(argv)
    calc = _take(argv, "--calc", "1", CALCULATIONS)
    movability = MOVABILITY[_take(argv, "--movability", "walk", MOVABILITY)]
    algorithm = _take(argv, "--algorithm", "vega", ("vega", "nsga2"))
    if any(a.split("=")[0] in ("--objectives", "--objective") for a in argv):
        raise UsageError("the calculation sets the objectives; give --calc and --movability "
                         "instead")
    return ["--objectives", f"{movability},{CALCULATIONS[calc]}", "--algorithm", algorithm,
            *argv]


def export(run_dir: Path, out: Path, name: str, log=print) -> list[dict]:
    """Each seed's final front of a run into OUT/<name>-seed<k>/: pareto.csv, the run's
    config.json and history.csv (every seed, with the hypervolume per generation), figures/pareto.png, and for
    the front's walkers member-<i>/ (genome.json, robot.xml, trajectory.npz every 10 ms and
    replay.json, the C engine's replay) plus the filmstrips of the walking end, the knee and
    the trivial end.
    Returns a row a seed: front size, walkers in MJX and in the C engine."""
    from pinojax.problems.coevolution import show
    from pinojax.io import results
    from pinojax.problems import robot

    rows = []
    fronts = [run_dir] + sorted(run_dir.glob("seeds/seed-*"))
    for folder in fronts:
        if not (folder / results.PARETO).is_file():
            continue
        seed = 0 if folder == run_dir else int(folder.name.split("-")[1])
        target = out / f"{name}-seed{seed}"
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir(parents=True)
        shutil.copy2(folder / results.PARETO, target / results.PARETO)
        shutil.copy2(run_dir / results.HISTORY, target / results.HISTORY)
        shutil.copy2(run_dir / "config.json", target / "config.json")  # the run's scale
        if (folder / "figures" / "pareto.png").is_file():
            shutil.copy2(folder / "figures" / "pareto.png", target / "pareto.png")
        relative = folder.relative_to(run_dir)
        native = 0
        for member in sorted((folder / "front").glob("member-*")):
            shutil.copytree(member, target / member.name)
            results.thin_trajectory(target / member.name / "trajectory.npz")
            report = show.replay_report(run_dir, write=False,
                                        best_dir=str(relative / "front" / member.name))
            (target / member.name / robot.REPLAY).write_text(json.dumps(report, indent=2))
            native += bool(report["native"]["walks"])
        for end in ("knee", "walking_end", "trivial_end"):
            if (folder / "front" / end / "genome.json").is_file():
                run = show.load_run(run_dir, str(relative / "front" / end))
                show.write_filmstrip(run, target / f"{end}_filmstrip.png", folder=target)
        with (folder / results.PARETO).open(newline="") as f:
            front = list(csv.DictReader(f))
        row = {"run": name, "seed": seed, "front": len(front),
               "walk_mjx": sum(r.get("walks") == "True" for r in front),
               "walk_native": native,
               "gaits": {g: sum(r.get("gait") == g for r in front)
                         for g in ("walks", "falls", "stands still", "moves")}}
        rows.append(row)
        log(json.dumps(row))
    return rows


def plot_hypervolume(runs: dict[str, Path], path: Path, title: str) -> Path:
    """The hypervolume per generation of each run {label: run folder} (history.csv), the mean
    over its seeds as a line and their range shaded, into `path` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figure, ax = plt.subplots(figsize=(5.0, 3.4))
    for label, run_dir in runs.items():
        with (run_dir / "history.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
        seeds = sorted({int(r["seed"]) for r in rows})
        generations = sorted({int(r["generation"]) for r in rows})
        values = np.full((len(seeds), len(generations)), np.nan)
        for r in rows:
            values[seeds.index(int(r["seed"])), generations.index(int(r["generation"]))] = float(
                r["pareto/hypervolume"])
        line, = ax.plot(generations, values.mean(axis=0), label=f"{label} ({len(seeds)} seeds)")
        ax.fill_between(generations, values.min(axis=0), values.max(axis=0), alpha=0.2,
                        color=line.get_color())
    ax.set_xlabel("generation")
    ax.set_ylabel("hypervolume")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=150)
    plt.close(figure)
    return path


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    except (ValueError, OSError) as error:  # UsageError, a run folder that cannot be read
        print(f"multiobjective: error: {error}", file=sys.stderr)
        return 2


def _main(argv: list[str]) -> int:
    if "--export" in argv:
        i = argv.index("--export")
        try:
            run_dir, out = Path(argv[i + 1]), Path(argv[argv.index("--out") + 1])
        except (IndexError, ValueError):
            raise UsageError("--export RUN needs --out DIR") from None
        if not (run_dir / "pareto.csv").is_file():
            raise UsageError(f"{run_dir} holds no final front (no pareto.csv): is it a "
                             "finished multi-objective run?")
        export(run_dir, out, run_dir.name)
        return 0
    if "--hypervolume" in argv:
        # --hypervolume PNG LABEL=RUN...: the curves of several runs side by side.
        i = argv.index("--hypervolume")
        try:
            path, pairs = Path(argv[i + 1]), [a.split("=", 1) for a in argv[i + 2:]]
            runs = {label: Path(run) for label, run in pairs}
        except (IndexError, ValueError):
            raise UsageError("--hypervolume PNG LABEL=RUN...") from None
        missing = [str(r) for r in runs.values() if not (r / "history.csv").is_file()]
        if not runs or missing:
            raise UsageError(f"no history.csv in {', '.join(missing) or 'any run'}")
        for run_dir in runs.values():
            with (run_dir / "history.csv").open(newline="") as f:
                header = next(csv.reader(f), [])
            if "pareto/hypervolume" not in header:
                raise UsageError(f"{run_dir / 'history.csv'} has no hypervolume: is it a "
                                 "multi-objective run?")
        plot_hypervolume(runs, path, f"{path.stem}: " + ", ".join(runs))
        print(path)
        return 0
    from pinojax import cli

    return cli.coevolve_main(run_flags(argv))


if __name__ == "__main__":
    from pinojax.cli import run_program

    run_program(main)
