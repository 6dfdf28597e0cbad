"""The hand search's top designs of experiment A as exported robots, for the push test.

    python experiments/analysis/pino_hand_designs.py --top 3 \
        --out experiments/results/A-pino/hand_designs

Reads the ranked hand-design grid (experiments/results/A-pino/surveys/hand_search.json, as
`experiments/pino_controller.py --hand-search` writes it: ranked by the farthest unpushed walk
among the gaits that stay up the 10 s) and writes its first `--top` designs as
design-<rank>/genome.json (the symmetric gait's genes, the design's settings and its unpushed
MJX episode of the search) with robot.xml, the robot and settings of the committed evolved
seeds (experiments/results/A-pino/seeds/seed-0/robot.xml), so that `python -m pinojax
robustness` replays both under the same physics. Rank 0 is the default hand-designed gait
(`pinojax.problems.pino_controller.hand_designed_gait()`).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parents[1] / "results" / "A-pino"
SETTINGS = ("step_hz", "sway_rad", "stride_rad", "lift_rad", "stride_phase_rad")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--search", type=Path, default=RESULTS / "surveys" / "hand_search.json")
    parser.add_argument("--robot", type=Path, default=RESULTS / "seeds" / "seed-0" / "robot.xml")
    parser.add_argument("--top", type=int, default=3)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.top < 1:
        parser.error("--top must be at least 1")
    import jax.numpy as jnp

    from pinojax.problems import pino_controller as pc

    ranked = json.loads(args.search.read_text())["ranked"][:args.top]
    problem = pc.problem_for(pc.SIM)
    for rank, design in enumerate(ranked):
        settings = {k: design[k] for k in SETTINGS}
        coordinates = pc.hand_designed_gait(**settings)
        genes = problem.encode_gait(coordinates)
        held = pc.symmetric_coordinates(jnp.asarray(genes), problem.genome)
        if not np.isclose(float(held.frequency_rad_s), float(coordinates.frequency_rad_s)):
            parser.error(f"design {rank}'s frequency is outside the symmetric genome's range")
        folder = args.out / f"design-{rank}"
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps({
            "gait": "symmetric", "genes": np.asarray(genes, float).tolist(), "rank": rank,
            "hand_design": settings,
            "search_episode": {k: design[k] for k in design if k not in SETTINGS}},
            indent=1) + "\n")
        shutil.copyfile(args.robot, folder / "robot.xml")
        print(f"{folder}: {settings}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
