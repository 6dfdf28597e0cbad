"""Gradient refinement (`pinojax.refine`) of the committed walkers, before and after.

    python experiments/analysis/refine_walkers.py --seeds 0 1 2 3 --out experiments/results/refine/walkers

For each walker in experiments/results/B-walking/walkers/seed-<k>/: the gradient report (norm and
direction spread of the surrogate's gradient against the truncation window), then `refine`
with the default settings; every few steps the C engine replays the refined genome. Writes
<out>/seed-<k>/ (refine.json, gradient.json and, when a refined genome walks farther in the C
engine, the refined robot: genome.json, robot.xml, trajectory.npz, replay.json) and
<out>/summary.json / summary.md: distance and walking in the C engine before and after.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from pinojax import refine
from pinojax.io import results

WALKERS = Path(__file__).resolve().parents[1] / "results" / "B-walking" / "walkers"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--walkers", type=Path, default=WALKERS)
    parser.add_argument("--steps", type=int, default=refine.RefineConfig.steps)
    parser.add_argument("--window-s", type=float, default=refine.RefineConfig.window_s)
    parser.add_argument("--learning-rate", type=float,
                        default=refine.RefineConfig.learning_rate)
    parser.add_argument("--no-report", action="store_true", help="skip the gradient report")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    config = refine.RefineConfig(steps=args.steps, window_s=args.window_s,
                                 learning_rate=args.learning_rate)
    summary = args.out / "summary.json"
    earlier = json.loads(summary.read_text()) if summary.is_file() else []
    rows = [r for r in earlier if r["seed"] not in args.seeds]
    for seed in args.seeds:
        folder, original, sim = refine.load_solution(args.walkers / f"seed-{seed}")
        problem = refine.coevolution_problem(sim)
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
            {"config": vars(args) | {"out": str(args.out), "walkers": str(args.walkers)},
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
