"""rollout.foot_forces_n against MuJoCo's touch sensors (sensor stage on), along MJX episodes.

16 random genomes (seed = the first argument), nominal body, 2000 control steps each:
    python touch_check.py 0
"""
import functools
import sys

import jax
import numpy as np

from pinojax.engine._mjx import mjx
from pinojax.engine.sim_config import SimConfig
from pinojax.problems.coevolution import CoevolutionProblem
from pinojax.engine import rollout
p = CoevolutionProblem(SimConfig())
layout, sim = p.layout, p.sim
model_on = mjx.put_model(rollout.with_options(p.mj_model, sim))
def episode(genes, steps=2000):
    ph = p.decode(genes)
    g = p.pd_gains
    step = functools.partial(rollout.control_step, model_on, layout, sim, p.controller, ph.controller,
                             g["kp"], g["kd"], g["torque_limit"])
    def body(carry, _):
        carry = step(carry)
        return carry, (carry.data.sensordata[layout.foot_sensor_adr],
                       rollout.foot_forces_n(model_on, carry.data, layout))
    start = rollout._start(model_on, layout, sim, p.controller, ph.controller, ph.initial)
    return jax.lax.scan(body, start, None, length=steps)[1]
genes = jax.random.uniform(jax.random.PRNGKey(int(sys.argv[1])), (16, p.genome.size))
s, f = jax.jit(jax.vmap(episode))(genes)
s, f = np.asarray(s), np.asarray(f)
err = np.abs(s - f)
print("max |touch - foot_forces_n| [N]", err.max(), "of max", s.max(), "exact share", (err == 0).mean(),
      "touching share", (s > 0).mean())
