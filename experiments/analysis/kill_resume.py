"""SIGKILL a run at random moments, resume it, and compare its results with the uninterrupted
run's: the figure behind "a run resumed from a checkpoint continues exactly as the
uninterrupted run would have", results phase included.

    python experiments/analysis/kill_resume.py --trials 12 --json kills.json -- --pop 8 --generations 6

Everything after `--` is the run's coevolve command line (default: a small co-evolution of the
biped: population 8, 6 generations, 1-s episodes, no video). The uninterrupted run goes first,
then the same run again is timed (the compilation cache warm, as in the trials); each trial starts the same run in a fresh folder, kills it (SIGKILL) after a time drawn
uniformly from [0, that run's wall time], then does what a user would: `--resume` (or, if the
kill came before the run folder held a config.json, the same command again), and compares
best/genome.json, best/selection.csv, population.json and history.csv (wall times aside) with
the uninterrupted run's. Where the kill landed is read from the folder it left: before the
folder, before the first checkpoint, in the generations, or in the results phase (the last
generation's checkpoint written, its results not).
"""

from __future__ import annotations

import argparse
import csv
import json
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_RUN = ["--pop", "8", "--generations", "6", "--episode-s", "1", "--checkpoint-every", "2"]
COMPARED = ("best/genome.json", "best/selection.csv", "population.json")


def _coevolve(flags: list[str], timeout: float | None = None, kill_after: float | None = None):
    """Run `python -m pinojax coevolve FLAGS`; with `kill_after`, SIGKILL it after that many
    seconds. Returns (exit status, wall seconds, stderr's last line)."""
    command = [sys.executable, "-m", "pinojax", "coevolve", *flags, "--no-progress",
               "--no-render"]
    t0 = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
    try:
        if kill_after is not None:
            try:
                process.wait(timeout=kill_after)
            except subprocess.TimeoutExpired:
                process.kill()
        err = process.communicate(timeout=timeout)[1]
    finally:
        if process.poll() is None:
            process.kill()
    lines = err.strip().splitlines()
    return process.returncode, time.perf_counter() - t0, lines[-1] if lines else ""


def _history(folder: Path) -> list[dict]:
    with open(folder / "history.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def _where(folder: Path, generations: int) -> str:
    """Where a kill landed, from what it left in `folder`."""
    from pinojax.io import results

    if not (folder / "config.json").is_file():
        return "before the folder"
    last = results.last_checkpoint(folder)
    if last is None:
        return "before the first checkpoint"
    if last < generations:
        return f"generations (last checkpoint {last})"
    if results.results_generation(folder) == generations:
        return "after the results"
    return "results phase"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    run = argv[argv.index("--") + 1:] if "--" in argv else list(DEFAULT_RUN)
    own = argv[:argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--work", type=Path, default=None, help="folder for the runs")
    args = parser.parse_args(own)
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    generations = int(run[run.index("--generations") + 1]) if "--generations" in run else 300
    work = args.work or Path(tempfile.mkdtemp(prefix="kill_resume_"))
    work.mkdir(parents=True, exist_ok=True)

    reference = work / "uninterrupted"
    shutil.rmtree(reference, ignore_errors=True)
    status, wall, last = _coevolve([*run, "--out", str(reference)])
    if status != 0:
        raise SystemExit(f"kill_resume: error: the uninterrupted run failed: {last}")
    # Timed again, as the trials run: with the compilation cache the first run filled.
    timed = work / "timed"
    shutil.rmtree(timed, ignore_errors=True)
    status, wall, last = _coevolve([*run, "--out", str(timed)])
    shutil.rmtree(timed, ignore_errors=True)
    print(f"uninterrupted run: {wall:.1f} s")
    moments = random.Random(args.seed)
    rows = []
    for trial in range(args.trials):
        folder = work / f"trial-{trial}"
        shutil.rmtree(folder, ignore_errors=True)
        after = moments.uniform(0.0, wall)
        killed, _, _ = _coevolve([*run, "--out", str(folder)], kill_after=after)
        where = "ended before the kill" if killed == 0 else _where(folder, generations)
        again = ([*run, "--out", str(folder)] if not (folder / "config.json").is_file()
                 else ["--resume", str(folder)])
        status, last = killed, ""
        if killed != 0:
            status, _, last = _coevolve(again)
        same = {name: (folder / name).is_file()
                and (folder / name).read_bytes() == (reference / name).read_bytes()
                for name in COMPARED}
        same["history.csv"] = (folder / "history.csv").is_file() and (
            _history(folder) == _history(reference))
        row = {"trial": trial, "killed_after_s": round(after, 2), "landed": where,
               "resumed_status": status, **same, "identical": status == 0 and all(same.values())}
        rows.append(row)
        print(f"trial {trial:2d}: killed after {after:5.1f} s, in {where}; resumed with status "
              f"{status}; {'identical' if row['identical'] else 'DIFFERS: ' + last}", flush=True)
        shutil.rmtree(folder, ignore_errors=True)
    identical = sum(r["identical"] for r in rows)
    in_results = sum(r["landed"] == "results phase" for r in rows)
    print(f"\n{identical} of {len(rows)} killed runs resumed to results identical to the "
          f"uninterrupted run's ({in_results} kills in the results phase)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"run": run, "uninterrupted_wall_s": wall,
                                         "trials": rows}, indent=1))
    return 0 if identical == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
