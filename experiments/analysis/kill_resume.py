"""Stop a run at random moments, resume it, and compare its results with the uninterrupted
run's: the figure behind "a run resumed from a checkpoint continues exactly as the
uninterrupted run would have", results phase included.

    python experiments/analysis/kill_resume.py --trials 12 --json kills.json -- --pop 8 --generations 6
    python experiments/analysis/kill_resume.py --signal INT,TERM --trials 20 --json stops.json

Everything after `--` is the run's coevolve command line (default: a small co-evolution of the
biped, warm-up included: the quick preset with population 8, 6 generations, 1-s episodes, no
video). The uninterrupted run goes first, then the same run again is timed (the compilation
cache warm, as in the trials); each trial starts the same run in a fresh folder and, after a
time drawn uniformly from [0, that run's wall time] from the moment the process starts, sends it
a signal: SIGKILL (the default), or with `--signal INT,TERM` one of SIGINT and SIGTERM drawn
at random, which the run must answer by exiting with 128 + its number (130, 143) and exactly
one line on stderr. Then it does what a user would: `--resume` (or, if the run folder holds no
config.json yet, the same command again), and compares best/genome.json, best/selection.csv,
population.json and history.csv (wall times aside) with the uninterrupted run's. Where the
signal landed is read from the folder a kill left (before the folder, before the first
checkpoint, in the generations, or in the results phase: the last generation's checkpoint
written, its results not), and from the line a stopped run printed.
"""

from __future__ import annotations

import argparse
import csv
import json
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_RUN = ["--preset", "quick", "--pop", "8", "--generations", "6", "--episode-s", "1",
               "--checkpoint-every", "2"]
COMPARED = ("best/genome.json", "best/selection.csv", "population.json")


def _coevolve(flags: list[str], timeout: float | None = None, kill_after: float | None = None,
              sig: int = signal.SIGKILL):
    """Run `python -m pinojax coevolve FLAGS`; with `kill_after`, send it `sig` after that many
    seconds (if it still runs). Returns (exit status, wall seconds, stderr's lines, whether the
    signal was sent)."""
    command = [sys.executable, "-m", "pinojax", "coevolve", *flags, "--no-progress",
               "--no-render"]
    t0 = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
    sent = False
    try:
        if kill_after is not None:
            try:
                process.wait(timeout=kill_after)
            except subprocess.TimeoutExpired:
                process.send_signal(sig)
                sent = True
        try:
            err = process.communicate(timeout=timeout)[1]
        except subprocess.TimeoutExpired:  # hung: killed, and said so
            process.kill()
            err = process.communicate()[1] + f"\nkill_resume: no end after {timeout} s\n"
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, time.perf_counter() - t0, err.strip().splitlines(), sent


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


def _signals(text: str) -> list[int]:
    """`KILL`, or a comma-separated list such as `INT,TERM`, as signal numbers."""
    try:
        return [int(getattr(signal, "SIG" + name.strip().upper().removeprefix("SIG")))
                for name in text.split(",")]
    except AttributeError:
        raise argparse.ArgumentTypeError(f"unknown signal in {text!r}") from None


def _clean_stop(sig: int, status: int, err: list[str]) -> bool:
    """Whether a run sent `sig` ended as it must: SIGKILL however it may; SIGINT or SIGTERM
    with 128 + its number and exactly one line on stderr (or, where the run had finished
    just as the signal came, 0), never a traceback or an abort."""
    if sig == signal.SIGKILL:
        return True
    lines_ok = not any("Traceback" in line or "FATAL" in line for line in err)
    return lines_ok and ((status == 128 + sig and len(err) == 1) or status == 0)


def _write_json(path: Path, run: list[str], args, wall: float, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"run": run, "signals": [signal.Signals(s).name
                                                         for s in args.signal],
                                "seed": args.seed, "trials_asked": args.trials,
                                "uninterrupted_wall_s": wall, "trials": rows}, indent=1))


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    run = argv[argv.index("--") + 1:] if "--" in argv else list(DEFAULT_RUN)
    own = argv[:argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0, help="seed of the moments and signals")
    parser.add_argument("--signal", type=_signals, default=[signal.SIGKILL],
                        help="KILL (default), or signals drawn at random per trial: INT,TERM")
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
    status, wall, err, _ = _coevolve([*run, "--out", str(reference)])
    if status != 0:
        raise SystemExit(f"kill_resume: error: the uninterrupted run failed: {err[-1:]}")
    # Timed again, as the trials run: with the compilation cache the first run filled.
    timed = work / "timed"
    shutil.rmtree(timed, ignore_errors=True)
    status, wall, err, _ = _coevolve([*run, "--out", str(timed)])
    shutil.rmtree(timed, ignore_errors=True)
    print(f"uninterrupted run: {wall:.1f} s")
    moments = random.Random(args.seed)
    rows = []
    for trial in range(args.trials):
        folder = work / f"trial-{trial}"
        shutil.rmtree(folder, ignore_errors=True)
        after = moments.uniform(0.0, wall)
        # (one signal: no draw, so that a seed gives the moments it always gave)
        sig = args.signal[0] if len(args.signal) == 1 else moments.choice(args.signal)
        stopped, _, err, sent = _coevolve([*run, "--out", str(folder)], kill_after=after,
                                          sig=sig, timeout=max(600.0, 10 * wall))
        where = ("ended before the signal" if stopped == 0 and not sent
                 else "ended as the signal came" if stopped == 0
                 else _where(folder, generations))
        clean = _clean_stop(sig, stopped, err)
        again = ([*run, "--out", str(folder)] if not (folder / "config.json").is_file()
                 else ["--resume", str(folder)])
        status, last = stopped, []
        if stopped != 0:
            status, _, last, _ = _coevolve(again, timeout=max(600.0, 10 * wall))
        same = {name: (folder / name).is_file()
                and (folder / name).read_bytes() == (reference / name).read_bytes()
                for name in COMPARED}
        same["history.csv"] = (folder / "history.csv").is_file() and (
            _history(folder) == _history(reference))
        name = signal.Signals(sig).name
        row = {"trial": trial, "signal": name, "sent_after_s": round(after, 2),
               "exit_status": stopped, "stderr_lines": len(err),
               "stderr": [line.replace(str(work), "<work>") for line in err[-3:]],
               "clean_stop": clean, "landed": where, "resumed_status": status, **same,
               "identical": status == 0 and all(same.values())}
        rows.append(row)
        print(f"trial {trial:2d}: {name} after {after:5.1f} s, in {where}: status {stopped}, "
              f"{len(err)} line(s){'' if clean else ' NOT A CLEAN STOP'}; resumed with status "
              f"{status}; {'identical' if row['identical'] else 'DIFFERS: ' + str(last[-1:])}",
              flush=True)
        shutil.rmtree(folder, ignore_errors=True)
        if args.json:  # after every trial: a long measurement cut short keeps what it found
            _write_json(args.json, run, args, wall, rows)
    identical = sum(r["identical"] for r in rows)
    clean = sum(r["clean_stop"] for r in rows)
    in_results = sum(r["landed"] == "results phase" for r in rows)
    print(f"\n{identical} of {len(rows)} stopped runs resumed to results identical to the "
          f"uninterrupted run's ({in_results} signals in the results phase); {clean} of "
          f"{len(rows)} stops clean")
    return 0 if identical == len(rows) and clean == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
