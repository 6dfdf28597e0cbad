"""How much the upper body of experiment A's walkers turns, and what a slower, smaller sway
does to it: a survey for the comparison's angular-velocity criterion.

    python experiments/analysis/pino_turning.py runs/pino_s4 --json turning.json
    python experiments/analysis/pino_turning.py experiments/results/A-pino/s03 \
        --variant-seed all --starts 20 --perturbation-seed 0 --json turning.json

For the run's final population (when the folder has one), each seed's best and the
hand-designed gait, over 8 perturbed starts (a 0.1 m/s push at a random time and direction,
floor friction 0.5-1.5x; perturbation seed 1): falls, walks, the upper-body angular-velocity
integral [rad] and its mean per second alive [rad/s], forward distance [m], head tilt [deg],
pino_walk. Then variants of one seed's best (`--variant-seed`, default 3, or `all`) with the
frequency set to 2.6, 2.2 and 1.9 Hz and the sway amplitude halved, over the same starts and
unpushed. The folder is a run (seeds/seed-<k>/genome.json) or an export (seed-<k>/); with
`--starts 20 --perturbation-seed 0` the starts are the comparison's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from pinojax import problems
from pinojax.engine import gait
from pinojax.problems import objectives
from pinojax.problems import pino_controller as pc

STARTS = 8


def _evaluate(problem, genes, perturbation):
    """Metrics of every genome (N, G) over every start (S,): arrays (N, S)."""
    count, starts = len(genes), perturbation.friction_scale.shape[0]
    tiled = jax.tree_util.tree_map(lambda x: jnp.tile(x, (count,) + (1,) * (x.ndim - 1)),
                                   perturbation)
    batch = jnp.asarray(np.repeat(genes, starts, axis=0), problem.model.opt.timestep.dtype)
    m = problem.jit_evaluate(batch, tiled)
    fitness = objectives.evaluate(("pino_walk",), m, problem.sim)[..., 0]

    def per(x):
        return np.asarray(x, float).reshape(count, starts)

    return {"falls": per(m.fell), "walks": per(gait.walks(m, problem.sim)),
            "turning_rad": per(m.angular_velocity_integral_rad),
            "turning_rate_rad_s": per(objectives.turning_rate_rad_s(m, problem.sim)),
            "forward_m": per(m.forward_m), "head_tilt_deg": per(m.tilt_max_deg),
            "pino_walk": per(fitness)}


def _segment(layout, name):
    offset = 0
    for segment in layout.segments:
        if segment.name == name:
            return slice(offset, offset + segment.size), segment
        offset += segment.size
    raise KeyError(name)


def variants(problem, genes, frequencies=(None, 2.6, 2.2, 1.9), sways=(1.0, 0.5)):
    """(labels, genomes): `genes` with its frequency set and its sway amplitude scaled."""
    labels, out = [], []
    for hz in frequencies:
        for sway in sways:
            g = np.array(genes, float)
            if hz is not None:
                sl, s = _segment(problem.genome, "frequency_hz")
                g[sl] = (hz - s.low) / (s.high - s.low)
            sl, s = _segment(problem.genome, "sway_amplitude_rad")
            amplitude = (s.low + g[sl] * (s.high - s.low)) * sway
            g[sl] = (amplitude - s.low) / (s.high - s.low)
            labels.append(f"{'as evolved' if hz is None else f'{hz} Hz'}, sway x{sway}")
            out.append(g)
    return labels, np.stack(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--variant-seed", default="3",
                        help="the seed whose best is varied, or 'all'")
    parser.add_argument("--starts", type=int, default=STARTS)
    parser.add_argument("--perturbation-seed", type=int, default=1)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    config = problems.load_config(args.run)
    problem = problems.make(config)
    pop_file = args.run / "population.json"
    population = (np.asarray(json.loads(pop_file.read_text())["genes"]) if pop_file.is_file()
                  else np.zeros((0, problem.genome.size)))
    seeds = (sorted(args.run.glob("seeds/seed-*/genome.json"))
             or sorted(args.run.glob("seed-*/genome.json")))
    bests = [np.asarray(json.loads(p.read_text())["genes"]) for p in seeds]
    hand = problem.encode_gait(pc.hand_designed_gait())
    perturbation = problem.perturbations(jax.random.key(args.perturbation_seed), args.starts,
                                         0.1)
    labels = (["population"] * len(population) + [p.parent.name for p in seeds]
              + ["hand-designed"])
    genomes = np.concatenate([population, np.stack(bests), hand[None]])
    m = _evaluate(problem, genomes, perturbation)
    varied = range(len(bests)) if args.variant_seed == "all" else [int(args.variant_seed)]
    names, candidates = [], []
    for k in varied:
        labels_k, genomes_k = variants(problem, bests[k])
        names += [f"{seeds[k].parent.name} {label}" for label in labels_k]
        candidates.append(genomes_k)
    candidates = np.concatenate(candidates)
    names.append("hand-designed")
    candidates = np.concatenate([candidates, hand[None]])
    v = _evaluate(problem, candidates, perturbation)
    still = jax.tree_util.tree_map(lambda x: jnp.zeros_like(x[:1]), perturbation)
    still = pc.Perturbation(push=still.push, friction_scale=jnp.ones(1, jnp.float32))
    u = _evaluate(problem, candidates, still)
    rows = []
    for label, table, k in ([(labels[i], m, i) for i in range(len(labels))]
                            + [(f"variant {names[i]}", v, i) for i in range(len(names))]):
        row = {"gait": label, **{key: float(val[k].mean()) for key, val in table.items()},
               "turning_std_rad": float(table["turning_rad"][k].std())}
        if table is v:
            row.update({f"unpushed_{key}": float(val[k, 0]) for key, val in u.items()})
        rows.append(row)
        print(f"{label:34s} falls {row['falls']:.2f} turning {row['turning_rad']:5.2f} +- "
              f"{row['turning_std_rad']:4.2f} rad ({row['turning_rate_rad_s']:.2f} rad/s) "
              f"forward {row['forward_m']:5.2f} m tilt {row['head_tilt_deg']:5.1f} deg "
              f"pino_walk {row['pino_walk']:6.1f}"
              + (f" | unpushed: turning {row['unpushed_turning_rad']:.2f} rad, forward "
                 f"{row['unpushed_forward_m']:.2f} m" if table is v else ""))
    if args.json:
        args.json.write_text(json.dumps({"run": str(args.run), "starts": args.starts,
                                         "perturbation_seed": args.perturbation_seed,
                                         "push_m_s": 0.1, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
