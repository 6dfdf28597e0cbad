"""Metrics and a trajectory of both robot tasks in a short pushed batch, float64: an npz to
compare across code versions (run it with PYTHONPATH at each tree, then np.array_equal every
array of the two files).

    PYTHONPATH=TREE python bitcheck.py OUT.npz

Run both trees under the same XLA_FLAGS: float64 results move with XLA's optimisation level
(the test suite's --xla_backend_optimization_level=0 against the default differ in 26 of the
44 arrays), not with the code.
"""
import dataclasses, sys
import jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
import numpy as np
from pinojax.problems.coevolution import problem as co
from pinojax.problems.pino_controller import problem as pc

out = {}
for name, mod in (("biped", co), ("pino", pc)):
    sim = dataclasses.replace(mod.SIM if hasattr(mod, "SIM") else co.SimConfig(), episode_s=0.4,
                              push_earliest_fraction=0.1, push_latest_fraction=0.3,
                              push_max_m_s=0.3)
    problem = mod.problem_for(sim)
    genes = jax.random.uniform(jax.random.key(3), (4, problem.genome.size), jnp.float64)
    cond = problem.sample_conditions(jax.random.key(5), 4)
    m = jax.jit(problem.evaluate)(genes, cond)
    for k, v in dataclasses.asdict(m).items():
        out[f"{name}_{k}"] = np.asarray(v)
    record, tm = jax.jit(problem.trajectory)(genes[0])
    for k, v in record.items():
        out[f"{name}_traj_{k}"] = np.asarray(v)
    print(name, problem.dtype, float(m.forward_m[0]))
np.savez(sys.argv[1], **out)
