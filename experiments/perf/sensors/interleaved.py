"""The benchmark's rollout (population 100, 0.5 s, falls off) with MuJoCo's sensor stage off
(the default) and on, both compiled in one process and timed alternately, 8 rounds:
    python interleaved.py
"""
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import benchmark  # noqa: E402

config = benchmark.parse_args(["--sizes", "100", "--episode-s", "0.5", "--no-native"])
key = jax.random.fold_in(jax.random.key(0), 100)
k_len, k_par, k_init, _ = jax.random.split(key, 4)
programs = {}
for stage in (False, True):
    setup = benchmark.make_setup(config.sim, stage)
    lengths = benchmark.random_lengths(k_len, 100, setup.spec)
    models, in_axes = benchmark.build_models(setup, lengths)
    args = (models, benchmark.random_params(k_par, 100), benchmark.random_initial(k_init, 100, setup.layout))
    compiled = jax.jit(benchmark.make_evaluate(setup, config.sim, in_axes)).lower(*args).compile()
    jax.block_until_ready(compiled(*args))
    programs["on" if stage else "off"] = (compiled, args)
times = {"off": [], "on": []}
for _ in range(8):
    for name, (compiled, args) in programs.items():
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        times[name].append(time.perf_counter() - start)
steps = 100 * config.physics_steps
for name, t in times.items():
    print(f"sensor stage {name}: best {min(t):.3f} s, median {np.median(t):.3f} s "
          f"({steps / min(t) / 1e3:.1f} K robot-steps/s best)")
print(f"saving: {1 - min(times['off']) / min(times['on']):.1%} (best), "
      f"{1 - np.median(times['off']) / np.median(times['on']):.1%} (median)")
