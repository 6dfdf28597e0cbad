"""Cost of MJX's sensor stage in a bare physics step of the nominal biped (100 copies, random
torques, 100 steps under scan; best of 3). The rollout's model is the second:
    python step_cost.py 100
    -> sensors on: 3436 us/step, sensors off: 3079 us/step
"""
import sys
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax.engine._mjx import mjx
from pinojax.engine.sim_config import SimConfig
from pinojax.engine import rollout
from pinojax.problems.coevolution import CoevolutionProblem
n = int(sys.argv[1])
p = CoevolutionProblem(SimConfig())
m0 = mjx.put_model(rollout.with_options(p.mj_model, p.sim))  # the sensor stage on
def run(model, label):
    d = mjx.make_data(model)
    d = mjx.forward(model, d)
    batch = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), d)
    key = jax.random.PRNGKey(0)
    ctrl = jax.random.uniform(key, (n, model.nu), minval=-1, maxval=1)
    def steps(b):
        def body(b, _):
            b = b.replace(ctrl=ctrl)
            return jax.vmap(mjx.step, in_axes=(None, 0))(model, b), None
        return jax.lax.scan(body, b, None, length=100)[0]
    f = jax.jit(steps).lower(batch).compile()
    out = f(batch); jax.block_until_ready(out)
    best = 1e9
    for _ in range(3):
        t = time.time(); out = f(batch); jax.block_until_ready(out); best = min(best, time.time() - t)
    print(f"{label}: {best / 100 * 1e6:.0f} us/step, sensordata[0] {np.asarray(out.sensordata)[0]}")
run(m0, "sensors on")
m1 = m0.tree_replace({"opt.disableflags": m0.opt.disableflags | mujoco.mjtDisableBit.mjDSBL_SENSOR})
run(m1, "sensors off")
