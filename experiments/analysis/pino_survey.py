"""How often random eq. 1 gaits of the PINO humanoid stay up, step and walk: the measure behind
experiments/PINO.md (what experiments/analysis/walking_survey.py is for the biped).

    python experiments/analysis/pino_survey.py --genomes 200
    python experiments/analysis/pino_survey.py --genomes 200 --gait paper --kp 30 --knee 0.3
    python experiments/analysis/pino_survey.py --genomes 200 --fade-in 0 --uncentred

Draws `--genomes` uniformly random genomes of experiment A's problem (seed `--seed`) for the
gait `--gait` (symmetric, the default, or paper), simulates them unpushed in MJX under the
problem's setting (float32, Euler at 1 ms, 10-s episodes) and prints the share that stay up the
whole episode, that fall and stall, the median time alive, the steps, the walkers
(`pinojax.engine.gait.walks`: upright, alternating steps, 0.05 m/s forward) and the median and best
fitness under `pino` and `pino_walk`. `--kp` (the walking joints' PD stiffness, kd = kp / 100)
and `--knee` (the initial knee bend) change the robot, `--fade-in` and `--uncentred` the target
law. `--json` saves the numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
import time

import jax
import numpy as np

from pinojax.engine import gait
from pinojax.problems import objectives
from pinojax.problems import pino_controller as pc
from pinojax.robots import PINO26


def survey(genomes: int, seed: int, *, gait_name: str = "symmetric", kp: float | None = None,
           knee: float | None = None, fade_in_s: float | None = None,
           centred: bool | None = None,
           frequency_hz: tuple[float, float] | None = None) -> dict:
    """Survival statistics of `genomes` random controllers under the given variant
    (`frequency_hz`: the range of the symmetric gait's frequency gene)."""
    spec = PINO26.spec
    if kp is not None:
        spec = dataclasses.replace(spec, kp_nm_per_rad=kp, kd_nms_per_rad=kp / 100)
    if knee is not None:
        spec = dataclasses.replace(spec, initial_knee_rad=knee)
    form = pc.GAITS[gait_name]
    changes = {k: v for k, v in (("fade_in_s", fade_in_s), ("centred", centred)) if v is not None}
    if frequency_hz is not None:
        segments = tuple(dataclasses.replace(s, low=frequency_hz[0], high=frequency_hz[1])
                         if s.name == "frequency_hz" else s for s in form.layout.segments)
        if gait_name != "symmetric":
            raise ValueError("--frequency applies to the symmetric gait")
        changes["layout"] = dataclasses.replace(form.layout, segments=segments)
        changes["decode"] = functools.partial(pc.decode_symmetric, layout=changes["layout"])
    if changes:  # a variant of the gait, registered for this survey
        gait_name = f"{gait_name}-survey"
        pc.GAITS[gait_name] = dataclasses.replace(form, **changes)
    sim = dataclasses.replace(pc.SIM, push_max_m_s=0.0, friction_scale_min=1.0,
                              friction_scale_max=1.0)
    problem = pc.PinoControllerProblem(sim, ("pino", "pino_walk"), gait_name,
                                       robot=dataclasses.replace(PINO26, spec=spec))
    population = jax.random.uniform(jax.random.key(seed), (genomes, problem.genome.size))
    t0 = time.perf_counter()
    metrics = jax.tree_util.tree_map(np.asarray, jax.jit(problem.evaluate)(population))
    wall = time.perf_counter() - t0
    alive = metrics.time_alive_s
    episode = sim.episode_length_s
    fitness = np.asarray(objectives.evaluate(("pino", "pino_walk"), metrics, sim))
    return {
        "genomes": genomes, "seed": seed, "gait": gait_name, "kp_nm_per_rad": spec.kp_nm_per_rad,
        "initial_knee_rad": spec.initial_knee_rad, "fade_in_s": problem.form.fade_in_s,
        "centred": problem.form.centred, "wall_s": wall,
        "survive": float(np.mean(~metrics.fell & ~metrics.diverged)),
        "survive_moving": float(np.mean(alive >= episode - 0.5 * sim.control_dt_s)),
        "fell": float(np.mean(metrics.fell)), "stalled": float(np.mean(metrics.stalled)),
        "diverged": float(np.mean(metrics.diverged)),
        "time_alive_median_s": float(np.median(alive)),
        "steps_median": float(np.median(metrics.steps)), "steps_max": int(np.max(metrics.steps)),
        "walkers": int(np.sum(gait.walks(metrics, sim))),
        "pino_median": float(np.median(fitness[:, 0])), "pino_max": float(np.max(fitness[:, 0])),
        "pino_walk_median": float(np.median(fitness[:, 1])),
        "pino_walk_max": float(np.max(fitness[:, 1])),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--genomes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gait", choices=tuple(pc.GAITS), default="symmetric")
    parser.add_argument("--kp", type=float, default=None,
                        help="PD stiffness of the walking joints [N*m/rad]")
    parser.add_argument("--knee", type=float, default=None, help="initial knee bend [rad]")
    parser.add_argument("--fade-in", type=float, default=None, help="fade-in time [s]")
    parser.add_argument("--uncentred", action="store_true",
                        help="integrate the targets from the posture (the paper's reading)")
    parser.add_argument("--frequency", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                        help="range of the symmetric gait's frequency gene [Hz]")
    parser.add_argument("--json", default=None, help="write the numbers to this file")
    args = parser.parse_args(argv)
    if args.genomes < 1 or (args.kp is not None and args.kp <= 0):
        parser.exit(2, "pino_survey: error: --genomes must be at least 1 and --kp positive\n")
    result = survey(args.genomes, args.seed, gait_name=args.gait, kp=args.kp, knee=args.knee,
                    fade_in_s=args.fade_in, centred=False if args.uncentred else None,
                    frequency_hz=args.frequency)
    for key, value in result.items():
        print(f"{key:>22}: {value:.4g}" if isinstance(value, float) else f"{key:>22}: {value}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
