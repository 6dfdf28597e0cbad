"""PINO's MJX episode against its C-engine replay, float64, for two random controllers over
0.3 s, under scaled link masses and under its own: the gap is the same either way."""
import dataclasses
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
from pinojax.problems.pino_controller import problem as pc
sim = dataclasses.replace(pc.SIM, episode_s=0.3, mass_scale_max=0.1, push_max_m_s=0.0)
problem = pc.problem_for(sim)
genes = jax.random.uniform(jax.random.key(3), (2, problem.genome.size), jnp.float64)
cond = problem.sample_conditions(jax.random.key(5), 2)
ones = dataclasses.replace(cond, mass_scale=jnp.ones_like(cond.mass_scale))
f = jax.jit(problem.evaluate)
m, m1 = f(genes, cond), f(genes, ones)
for i in range(2):
    _, t = problem.native_episode(np.asarray(genes[i]), mass_scale=np.asarray(cond.mass_scale[i]), friction_scale=float(cond.friction_scale[i]))
    _, t1 = problem.native_episode(np.asarray(genes[i]), friction_scale=float(cond.friction_scale[i]))
    print(i, "scaled MJX %.6f C %.6f | own MJX %.6f C %.6f" % (float(m.forward_m[i]), float(t.metrics.forward_m), float(m1.forward_m[i]), float(t1.metrics.forward_m)))
