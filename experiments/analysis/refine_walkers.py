"""Gradient refinement (`pinojax.problems.coevolution.refine`) of the committed walkers.

    python experiments/analysis/refine_walkers.py --seeds 0 1 2 3 --out experiments/results/refine/walkers

For each walker in experiments/results/B-walking/walkers/seed-<k>/: the gradient report (norm and
direction spread of the surrogate's gradient against the truncation window), then `refine`
with the default settings; every few steps the C engine replays the refined genome. Writes
<out>/seed-<k>/ (refine.json, gradient.json and, when a refined genome walks farther in the C
engine, the refined robot: genome.json, robot.xml, trajectory.npz, replay.json) and
<out>/summary.json / summary.md: distance and walking in the C engine before and after.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import tyro

from pinojax import cli
from pinojax.io import results
from pinojax.problems.coevolution import refine

WALKERS = Path(__file__).resolve().parents[1] / "results" / "B-walking" / "walkers"


@dataclasses.dataclass(frozen=True)
class Args:
    """Gradient refinement of the committed walkers, before and after."""

    out: Path
    """Where seed-<k>/ and the summary go."""
    seeds: tuple[int, ...] = (0, 1, 2, 3)
    """The walkers to refine (experiments/results/B-walking/walkers/seed-<k>)."""
    walkers: Path = WALKERS
    """The folder of the walkers."""
    config: Annotated[refine.RefineConfig, tyro.conf.arg(name="")] = refine.RefineConfig()
    no_report: bool = False
    """Skip the gradient report."""


def main(argv=None) -> int:
    args = cli.parse_or_exit(Args, argv, prog="refine_walkers")
    config = args.config
    summary = args.out / "summary.json"
    earlier = json.loads(summary.read_text()) if summary.is_file() else []
    rows = [r for r in earlier if r["seed"] not in args.seeds]
    for seed in args.seeds:
        solution = refine.load_solution(args.walkers / f"seed-{seed}")
        problem, original = solution.problem(), solution.genome
        out = args.out / f"seed-{seed}"
        out.mkdir(parents=True, exist_ok=True)
        print(f"== seed {seed}", flush=True)
        t = time.perf_counter()
        if not args.no_report:
            report = refine.gradient_report(problem, np.asarray(original["genes"]))
            (out / "gradient.json").write_text(json.dumps(report, indent=1))
            for r in report:
                print(f"window {r['window_s']:5.2f} s: J {r['surrogate_m']:.3f} m, |grad| "
                      f"{r['grad_norm_mean']:.3g} +- {r['grad_norm_std']:.3g}, direction "
                      f"spread {r['direction_spread']:.3f}", flush=True)
        result = refine.refine(problem, np.asarray(original["genes"]), config,
                               log=lambda line: print(line, flush=True))
        (out / "refine.json").write_text(json.dumps(
            {"config": dataclasses.asdict(args),
             "start": result["start"],
             "best_step": None if result["best"] is None else result["best"]["step"],
             "history": result["history"]}, indent=1, default=str))
        if result["best"] is not None:
            refine.write_refined(out, problem, result, original)
            results.thin_trajectory(out / "trajectory.npz")
        surrogate = [h["surrogate_m"] for h in result["history"]]
        rows.append({"seed": seed, "before": result["start"],
                     "after": None if result["best"] is None else result["best"]["native"],
                     "best_step": None if result["best"] is None else result["best"]["step"],
                     "surrogate_first_m": surrogate[0], "surrogate_max_m": max(surrogate),
                     "surrogate_last_m": surrogate[-1], "seconds": time.perf_counter() - t})
        rows.sort(key=lambda r: r["seed"])
        summary.write_text(json.dumps(rows, indent=1))
    lines = ["| seed | C engine before: m, walks | after: m, walks (step) | surrogate J first / "
             "max / last (m) |", "|---|---|---|---|"]
    for r in rows:
        b, a = r["before"], r["after"]
        after = ("no refined genome walked farther" if a is None else
                 f"{a['forward_m']:.3f}, {'yes' if a['walks'] else 'no'} ({r['best_step']})")
        lines.append(f"| {r['seed']} | {b['forward_m']:.3f}, {'yes' if b['walks'] else 'no'} | "
                     f"{after} | {r['surrogate_first_m']:.3f} / {r['surrogate_max_m']:.3f} / "
                     f"{r['surrogate_last_m']:.3f} |")
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
