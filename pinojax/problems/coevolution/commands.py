"""The biped co-evolution's own command: `python -m pinojax refine PATH [flags]`.

The task's registry entry names it (`pinojax.problems`), so the command line imports this
module only when the command runs. Its flags are generated from `Refine` and
`refine.RefineConfig` by tyro, like every other command's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import sys
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import tyro

from pinojax import cli
from pinojax.problems.coevolution import refine

PROG = "pinojax refine"


@dataclasses.dataclass(frozen=True)
class Refine:
    """Refine an evolved biped by gradient ascent through the MJX episode (optax), checked by
    C-engine replays; writes the refined robot only if the C engine walks it farther."""

    path: tyro.conf.Positional[Path]
    """A run folder (its best/) or a folder with genome.json and robot.xml."""
    config: Annotated[refine.RefineConfig, tyro.conf.arg(name="")] = refine.RefineConfig()
    gradient_report: bool = False
    """First measure the gradient against the truncation window (gradient.json)."""
    out: Optional[Path] = None
    """Where the refined robot goes (default: PATH/refined, or RUN/refined for a run folder)."""


def refine_main(argv) -> int:
    """`python -m pinojax refine ...` (`argv`: the flags after `refine`): refine, write, say
    what came of it. Exit 0 with a refined robot, 1 when none walks farther in the C engine,
    2 with one line for a bad command line or folder."""
    args = cli.parse_or_exit(Refine, argv, prog=PROG)
    try:
        return run(args)
    except (ValueError, OSError) as error:
        cli.fail(PROG, str(error))
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None


def run(args: Refine, *, log=print) -> int:
    """Refine the robot `args.path` names into `args.out`: refine.json always (the settings
    and every step), the refined robot (`refine.write_refined`) only if the C engine agrees."""
    from pinojax.io.lock import RunFolderLock

    solution = refine.load_solution(args.path)
    run_dir = solution.folder.parent if solution.folder.name == "best" else None
    out = args.out or ((run_dir or solution.folder) / "refined")
    genes = np.asarray(solution.genome["genes"])
    with RunFolderLock(run_dir) if run_dir is not None else contextlib.nullcontext():
        problem = solution.problem()
        out.mkdir(parents=True, exist_ok=True)
        if args.gradient_report:
            rows = refine.gradient_report(problem, genes)
            (out / "gradient.json").write_text(json.dumps(rows, indent=1))
            for row in rows:
                log(f"window {row['window_s']:5.2f} s: |grad| {row['grad_norm_mean']:.3g} +- "
                    f"{row['grad_norm_std']:.3g}, direction spread "
                    f"{row['direction_spread']:.3f}")
        result = refine.refine(problem, genes, args.config, log=log)
        best = result["best"]
        (out / "refine.json").write_text(json.dumps(
            {"config": dataclasses.asdict(args.config), "start": result["start"],
             "best_step": None if best is None else best["step"],
             "history": result["history"]}, indent=1))
        if best is None:
            log(f"refine: no refined genome walked farther than the original in the C engine "
                f"({result['start']['forward_m']:.3f} m); nothing written but "
                f"{out / 'refine.json'}")
            return 1
        refine.write_refined(out, problem, result, solution.genome)
    native = best["native"]
    log(f"refined (step {best['step']}): the C engine walks {native['forward_m']:.3f} m in "
        f"{native['time_alive_s']:.2f} s (was {result['start']['forward_m']:.3f} m); robot "
        f"in {out}")
    return 0
