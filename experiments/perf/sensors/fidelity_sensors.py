"""Fidelity of computing the soles' touch forces from the contact forces (sensor stage off).

Evaluates the final population of the committed H100 walkers run (h100-2026-12-15/walkers,
population.json: 100 genomes, the default setting) in MJX (float32, one batch, unpushed) with
the pinojax found on PYTHONPATH, and writes the distances to OUT.json. With --reference N it
also simulates the N robots that walk farthest in the converged C-engine reference of
experiments/analysis/fidelity.py and reports the errors against it.

    PYTHONPATH=OLD_TREE python fidelity_sensors.py old.json
    python fidelity_sensors.py new.json --reference 16 --compare old.json
"""
import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.engine.sim_config import SimConfig
from pinojax.problems import coevolution

HERE = Path(__file__).resolve().parent
RUN = HERE.parents[1] / "results" / "B-walking" / "h100_run"

parser = argparse.ArgumentParser()
parser.add_argument("out")
parser.add_argument("--reference", type=int, default=0)
parser.add_argument("--compare", default=None)
args = parser.parse_args()

config = json.loads((RUN / "config.json").read_text())["config"]
sim = SimConfig(**config["sim"])
genes = np.asarray(json.loads((RUN / "population.json").read_text())["genes"], np.float32)
problem = coevolution.problem_for(sim)
metrics = jax.device_get(jax.jit(problem.evaluate)(jnp.asarray(genes)))
result = {"distance_m": np.asarray(metrics.distance_m, float).tolist(),
          "time_alive_s": np.asarray(metrics.time_alive_s, float).tolist(),
          "fell": np.asarray(metrics.fell).tolist()}
print("MJX distances: median %.4f m, max %.4f m" % (np.median(result["distance_m"]),
                                                     np.max(result["distance_m"])))
if args.compare:
    old = json.loads(Path(args.compare).read_text())
    a, b = np.asarray(old["distance_m"]), np.asarray(result["distance_m"])
    change = np.abs(b - a) / np.maximum(a, 1e-3)
    result["against_old"] = {"median": float(np.median(change)), "max": float(change.max()),
                             "identical": float(np.mean(a == b)),
                             "within_5pct": float(np.mean(change <= 0.05))}
    print("against the touch sensors:", result["against_old"])
if args.reference:
    sys.path.insert(0, str(HERE.parents[1] / "analysis"))
    import fidelity
    top = np.argsort(result["distance_m"])[::-1][:args.reference]
    reference_sim = fidelity.reference_setting(sim)
    ref = fidelity.native_distances(genes[top], reference_sim, 1e-10)
    for name, run in (("new", result), ("old", old if args.compare else None)):
        if run is None:
            continue
        candidate = {k: np.asarray(run[k])[top] for k in ("distance_m", "fell")}
        scores = fidelity.compare(candidate, ref)
        result[f"reference_{name}"] = scores
        print(f"{name}: median {scores['median']:.2%}, within 5% {scores['within']:.0%}, "
              f"max {scores['max']:.2%}, best robot {scores['best_robot']:.2%}")
    result["reference_distance_m"] = np.asarray(ref["distance_m"]).tolist()
Path(args.out).write_text(json.dumps(result, indent=1))
