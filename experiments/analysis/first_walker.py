"""Time to the first walker of co-evolution runs, from their history.csv.

For each run folder (or history.csv / history.csv.gz) it prints the first generation in which
`gait/walkers` counts a walking robot in any seed, the wall seconds of the generations up to and
including it (history's `wall_s`), and, when the run's log is given as `RUN=LOG`, the compile
time read from the log's "compiled the generation step ... in X s" line and their sum: the
wall seconds from the start of the evolution until the first walker (the Python start-up
before compiling, a few seconds, is not counted). Also the best fitness and walker distance at
the last generation.

    python experiments/analysis/first_walker.py runs/pop100=runs/pop100.log runs/islands8 --json t.json
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import os
import re
import sys

from pinojax.io import results

_COMPILED = re.compile(r"compiled the generation step .*?in ([0-9.]+) s")


def read_history(path: str) -> list[dict]:
    """Rows of a run folder's history.csv, or of a history file (.csv or .csv.gz, as the
    committed results keep them), values as floats."""
    if os.path.isdir(path):
        rows = results.read_history(path)
        if not rows:
            raise FileNotFoundError(f"{path}: no history.csv in this folder")
        return rows
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt", newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def compile_seconds(log_path: str) -> float | None:
    """The compile time a run's log reports, or None if it has none (a resume reports its own:
    the first one counts)."""
    with open(log_path, errors="replace") as f:
        match = _COMPILED.search(f.read())
    return float(match.group(1)) if match else None


def first_walker(rows: list[dict]) -> dict:
    """The first generation with a walker and the generation wall seconds up to it."""
    generations: dict[int, list[dict]] = {}
    for row in rows:
        generations.setdefault(int(row["generation"]), []).append(row)
    elapsed, found = 0.0, None
    for generation in sorted(generations):
        group = generations[generation]
        elapsed += group[0]["wall_s"]  # one wall time for all seeds of a generation
        walkers = sum(row.get("gait/walkers", 0.0) for row in group)
        if found is None and walkers > 0:
            found = {"generation": generation, "generation_wall_s": elapsed,
                     "walkers": walkers,
                     "seeds_with_walkers": sum(r.get("gait/walkers", 0.0) > 0 for r in group)}
    last = generations[max(generations)]
    return {
        "generations": len(generations), "seeds": len(last), "wall_s": elapsed,
        "first_walker": found,
        "best_fitness_last": max(r["fitness/best"] for r in last),
        "walker_distance_best_m_last": max(r.get("gait/walker_distance_best_m", 0.0)
                                           for r in last),
        "walkers_last": sum(r.get("gait/walkers", 0.0) for r in last),
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(prog="first_walker.py", description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="RUN[=LOG]",
                        help="a run folder or history file, optionally =its log")
    parser.add_argument("--json", default=None, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    result = {}
    for spec in args.runs:
        run, _, log = spec.partition("=")
        try:
            summary = first_walker(read_history(run))
            summary["compile_s"] = compile_seconds(log) if log else None
        except (OSError, KeyError, ValueError) as error:
            sys.exit(f"first_walker.py: error: {run}: {error}")
        first = summary["first_walker"]
        if first and summary["compile_s"] is not None:
            first["from_start_s"] = summary["compile_s"] + first["generation_wall_s"]
        result[run] = summary
        where = (f"generation {first['generation']}, {first['generation_wall_s']:.1f} s of "
                 f"generations" + (f" + {summary['compile_s']:.1f} s compile = "
                                   f"{first['from_start_s']:.1f} s" if "from_start_s" in first
                                   else "")) if first else "none"
        print(f"{run}: {summary['seeds']} seed(s), {summary['generations']} generations in "
              f"{summary['wall_s']:.1f} s; first walker: {where}; at the end: best fitness "
              f"{summary['best_fitness_last']:.4f}, walkers {summary['walkers_last']:.0f}, "
              f"best walker distance {summary['walker_distance_best_m_last']:.3f} m")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
