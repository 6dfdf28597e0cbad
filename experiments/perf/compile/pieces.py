"""XLA compile seconds of pieces of the rollout, each jitted alone (2-core CPU): `python pieces.py [models start steploop evaluate edit derived kin fwd]`."""
import functools, sys, time
import jax, jax.numpy as jnp
from pinojax import problems, runner
from pinojax.engine import rollout, morphology
from pinojax.problems.coevolution import presets as coevolution_presets
from mujoco import mjx

config = coevolution_presets.PRESETS["default"]
problem = problems.make(config)
P = 100
genes = jax.ShapeDtypeStruct((P, problem.genome.size), jnp.float32)

def timed(name, fn, *args):
    t0 = time.perf_counter(); low = jax.jit(fn).lower(*args); t1 = time.perf_counter()
    low.compile(); t2 = time.perf_counter()
    text = low.as_text()
    print(f"{name:28s} trace {t1-t0:5.1f} s  xla {t2-t1:5.1f} s  stablehlo {len(text)/1e6:.1f} MB", flush=True)

def start_only(population):
    self = problem
    ph = jax.vmap(self.decode)(population)
    edit = functools.partial(self.robot.edit_fields, self.model, self.index)
    models, axes = morphology.build_models(self.model, edit, ph.lengths_m)
    start = jax.vmap(lambda m, p, i: rollout._start(m, self.layout, self.sim, self.controller, p, i),
                     in_axes=(axes, 0, 0))(models, ph.controller, ph.initial)
    return start.data.qacc

def models_only(population):
    self = problem
    ph = jax.vmap(self.decode)(population)
    edit = functools.partial(self.robot.edit_fields, self.model, self.index)
    models, axes = morphology.build_models(self.model, edit, ph.lengths_m)
    return jax.tree_util.tree_leaves(models)

def step_loop(qpos):
    m = problem.model
    d = jax.vmap(lambda q: mjx.make_data(m).replace(qpos=q))(qpos)
    d = jax.lax.fori_loop(0, 10, lambda _, d: jax.vmap(lambda d: mjx.step(m, d))(d), d)
    return d.qpos

which = sys.argv[1:] or ["models", "start", "steploop", "evaluate"]
if "models" in which: timed("build_models", models_only, genes)
if "start" in which: timed("build_models + _start", start_only, genes)
if "steploop" in which: timed("fori(mjx.step) fixed model", step_loop, jax.ShapeDtypeStruct((P, problem.model.nq), jnp.float32))
if "evaluate" in which: timed("problem.evaluate", problem.evaluate, genes)

def edit_only(population):
    self = problem
    ph = jax.vmap(self.decode)(population)
    edit = functools.partial(self.robot.edit_fields, self.model, self.index)
    return jax.vmap(edit)(ph.lengths_m)

def derived_only(body_mass):
    m = problem.model
    return jax.vmap(lambda bm: morphology.derived_constants(m.tree_replace({"body_mass": bm})))(body_mass)

def kin_only(qpos):
    m = problem.model
    return jax.vmap(lambda q: mjx.kinematics(m, mjx.make_data(m).replace(qpos=q)).xpos)(qpos)

def fwd_only(qpos):
    m = problem.model
    return jax.vmap(lambda q: mjx.forward(m, mjx.make_data(m).replace(qpos=q)).qacc)(qpos)

if "edit" in which: timed("edit_geometry", edit_only, genes)
if "derived" in which: timed("derived_constants", derived_only, jax.ShapeDtypeStruct((P, problem.model.nbody), jnp.float32))
if "kin" in which: timed("kinematics", kin_only, jax.ShapeDtypeStruct((P, problem.model.nq), jnp.float32))
if "fwd" in which: timed("forward", fwd_only, jax.ShapeDtypeStruct((P, problem.model.nq), jnp.float32))
