"""The genome's start: both soles flat on the floor, hips over the feet, no kick at t = 0."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from conftest import build_models
from pinojax.engine import rollout
from pinojax.problems import coevolution
from pinojax.problems.coevolution import LAYOUT
from pinojax.robots import BIPED10


# The biped's episode compiled: deselect with -m "not slow".
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def starts(biped, nominal_mjx):
    """Initial MJX data and phenotypes of 16 random genomes (float64)."""
    genes = jax.random.uniform(jax.random.key(3), (16, LAYOUT.size), jnp.float64)
    phenotype = jax.vmap(lambda g: coevolution.decode(g, BIPED10.spec))(genes)
    models, in_axes = build_models(nominal_mjx, biped["index"], phenotype.lengths_m)
    start = jax.jit(jax.vmap(
        lambda m, i: rollout.initial_data(m, biped["layout"], i, penetration_m=0.0003),
        in_axes=(in_axes, 0)))
    return start(models, phenotype.initial), phenotype


def test_both_soles_rest_flat_on_the_floor(biped, starts):
    data, _ = starts
    spheres = biped["layout"].foot_geoms  # (2, 4)
    bottom = np.asarray(data.geom_xpos[:, spheres, 2]) - 0.003  # sphere radius
    # Every corner sphere of both feet is 0.3 mm into the floor, to 1 micrometre.
    np.testing.assert_allclose(bottom, -0.0003, atol=1e-6)


def test_the_hips_stand_over_the_feet(biped, starts):
    data, _ = starts
    segment = next(s for s in LAYOUT.segments if s.name == "initial_hip_ahead_m")
    low, high = segment.low, segment.high
    model = biped["mj_model"]
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    ankles = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{s}_foot") for s in "lr"]
    ahead = np.asarray(data.xpos[:, pelvis, 0])[:, None] - np.asarray(data.xpos[:, ankles, 0])
    assert np.all(ahead >= low - 1e-9) and np.all(ahead <= high + 1e-9)
    # The pelvis is level, so the upper body starts upright.
    np.testing.assert_allclose(np.asarray(data.xmat[:, pelvis, 2, 2]), 1.0, atol=1e-9)


def test_the_first_target_is_the_initial_posture(biped, starts):
    _, phenotype = starts
    controller = biped["controller"]
    for k in range(4):
        params = jax.tree_util.tree_map(lambda x: x[k], phenotype.controller)
        joints = phenotype.initial.joint_angles_rad[k]
        obs = rollout.Observation(
            joint_angles_rad=joints, joint_velocities_rad_s=jnp.zeros(10),
            foot_force_per_weight=jnp.array([0.5, 0.5]), trunk_pitch_rad=jnp.zeros(()),
            trunk_roll_rad=jnp.zeros(()), time_s=jnp.zeros(()))
        _, targets = controller.step(params, controller.init(params), obs, 0.001)
        np.testing.assert_allclose(np.asarray(targets), np.asarray(joints), atol=1e-12)
