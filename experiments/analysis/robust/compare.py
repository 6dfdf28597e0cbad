"""The table of experiments/ROBUST.md ("Eight lineages on one set"): the robust run's 8 robots
against the committed flat-ground walkers on the held-out set (15 s, C engine), from the JSON
files experiments/analysis/robustness.py wrote. Survival: episodes that run the 15 s, of all, and the
per-seed share (mean +- std over the 8 seeds); forward distance: mean +- std over episodes.

    python experiments/analysis/robust/compare.py
"""
import json
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parents[2] / "results"
FILES = {  # condition group: (committed walkers' file, the robust run's file)
    "unpushed": ("robust/held_out/walkers_15s_masses.json", "robust/lineages/robust_15s.json"),
    "pushes 0.04 m/s": ("robust/held_out/walkers_15s_masses.json",
                        "robust/lineages/robust_15s.json"),
    "link masses +-10 %": ("robust/held_out/walkers_15s_masses.json",
                           "robust/lineages/robust_15s.json"),
    "pushes 0.08 m/s": ("robust/held_out/walkers_15s_push008.json",
                        "robust/lineages/robust_15s_push008.json"),
    "rough floor 1 mm": ("robust/rough/walkers_rough_0.001.json",
                         "robust/lineages/robust_rough_0.001.json"),
    "rough floor 3 mm": ("robust/rough/walkers_rough_0.003.json",
                         "robust/lineages/robust_rough_0.003.json"),
}
PREFIX = {"unpushed": "unpushed", "pushes 0.04 m/s": "push", "link masses +-10 %": "masses",
          "pushes 0.08 m/s": "push", "rough floor 1 mm": "rough", "rough floor 3 mm": "rough"}


def cell(path: Path, prefix: str) -> str:
    if not path.is_file():
        return "(not measured)"
    rows = [r for r in json.loads(path.read_text())["rows"] if r["condition"].startswith(prefix)]
    seeds = sorted({r["seed"] for r in rows})
    share = [np.mean([r["survived"] for r in rows if r["seed"] == s]) for s in seeds]
    forward = [r["forward_m"] for r in rows]
    return (f"{sum(r['survived'] for r in rows)} of {len(rows)} "
            f"({np.mean(share):.2f} +- {np.std(share):.2f} a seed); "
            f"{np.mean(forward):.2f} +- {np.std(forward):.2f} m")


print("| held-out condition (15 s) | committed flat-ground walkers | robust run |")
print("|---|---|---|")
for group, (walkers, robust) in FILES.items():
    print(f"| {group} | {cell(RESULTS / walkers, PREFIX[group])} | "
          f"{cell(RESULTS / robust, PREFIX[group])} |")
