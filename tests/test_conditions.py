"""The conditions a population is evaluated under: a fixed, seeded set, slopes and link
masses."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax import evolve
from pinojax.engine import floor, rollout
from pinojax.problems import coevolution
from pinojax.engine.conditions import Perturbation, randomize
from pinojax.engine.sim_config import SimConfig

SLOPED = SimConfig(slope_max_deg=5.0, episodes_per_genome=3)


def _conditions(sim, generation):
    problem = coevolution.problem_for(sim)
    state = evolve.init_state(jax.random.key(7), 4, problem.genome.size)
    state = dataclasses.replace(state, generation=jnp.array(generation, jnp.int32))
    return jax.tree_util.tree_map(
        np.asarray, problem.sample_conditions(evolve.evaluation_key(state), 4))


def test_slopes_are_drawn_within_the_range_and_shared_by_every_genome():
    drawn = _conditions(SLOPED, 0)
    assert isinstance(drawn, Perturbation) and drawn.slope_rad.shape == (4, 3)
    assert np.all(np.abs(drawn.slope_rad) <= np.deg2rad(5.0) + 1e-7)
    assert np.ptp(drawn.slope_rad[0]) > 0  # three different floors a genome
    for leaf in jax.tree_util.tree_leaves(drawn):  # common random numbers: every row the same
        np.testing.assert_array_equal(leaf, np.broadcast_to(leaf[:1], leaf.shape))
    # A flat floor draws no slope, and the pushes do not depend on whether slopes are drawn
    flat = _conditions(dataclasses.replace(SLOPED, slope_max_deg=0.0), 0)
    assert not isinstance(flat, Perturbation)
    np.testing.assert_array_equal(flat.velocity_m_s, drawn.push.velocity_m_s)


def test_a_seeded_condition_set_is_the_same_in_every_generation():
    """With `conditions_seed` the set is one fixed draw: the same at generation 0 and 57 (a
    resume restarts at a generation and so draws it again), and another seed draws another."""
    fixed = dataclasses.replace(SLOPED, conditions_seed=11)
    first, later = _conditions(fixed, 0), _conditions(fixed, 57)
    for a, b in zip(jax.tree_util.tree_leaves(first), jax.tree_util.tree_leaves(later)):
        np.testing.assert_array_equal(a, b)
    other = _conditions(dataclasses.replace(fixed, conditions_seed=12), 0)
    assert not np.array_equal(other.slope_rad, first.slope_rad)
    redrawn = _conditions(SLOPED, 57)
    assert not np.array_equal(redrawn.slope_rad, _conditions(SLOPED, 0).slope_rad)


def test_sloped_models_carry_one_gravity_a_robot():
    problem = coevolution.problem_for(SimConfig())
    slopes = jnp.array([-0.1, 0.0, 0.2])
    models, axes = randomize(problem.model, None, Perturbation(
        push=None, friction_scale=jnp.ones(3), slope_rad=slopes), friction=False)
    assert axes.opt.gravity == 0 and axes.geom_friction is None
    gravity = jax.vmap(lambda m: m.opt.gravity, in_axes=(axes,))(models)
    np.testing.assert_allclose(np.asarray(gravity),
                               np.asarray(floor.slope_gravity(np, np.array([0, 0, -9.81]),
                                                                np.asarray(slopes))), rtol=1e-6)
    assert float(gravity[1, 0]) == 0.0 and float(gravity[2, 0]) > 0  # downhill pulls +x
    np.testing.assert_allclose(np.linalg.norm(np.asarray(gravity), axis=1), 9.81, rtol=1e-6)


@pytest.mark.parametrize("value", [-1.0, 46.0, float("nan")])
def test_a_slope_out_of_range_is_a_one_line_error(value):
    with pytest.raises(ValueError, match="slope_max_deg"):
        SimConfig(slope_max_deg=value)


MASSED = SimConfig(mass_scale_max=0.1, episodes_per_genome=2)


def test_link_masses_are_drawn_within_the_range_one_factor_a_body():
    """`mass_scale_max`: a factor in [0.9, 1.1] for each body but the world's (1), the same
    for every genome of the generation, with the pushes those of the unmassed conditions."""
    drawn = _conditions(MASSED, 0)
    problem = coevolution.problem_for(SimConfig())
    assert drawn.mass_scale.shape == (4, 2, problem.model.nbody)
    assert np.all(drawn.mass_scale[..., 0] == 1.0)
    bodies = drawn.mass_scale[..., 1:]
    assert np.all((bodies >= 0.9) & (bodies <= 1.1)) and np.ptp(bodies[0, 0]) > 0.02
    np.testing.assert_array_equal(drawn.mass_scale, np.broadcast_to(drawn.mass_scale[:1],
                                                                    drawn.mass_scale.shape))
    plain = _conditions(dataclasses.replace(MASSED, mass_scale_max=0.0), 0)
    np.testing.assert_array_equal(plain.velocity_m_s, drawn.push.velocity_m_s)


def jitted_massed(model, factors):
    """`randomize` of link masses `factors` (N, nbody) on one model, compiled (op by op, deriving the constants of two models
    took most of a minute on the 2-core CPU), its in_axes taken from the trace."""
    static = {}

    def run(model, factors):
        massed = Perturbation(push=None, friction_scale=jnp.ones(factors.shape[0]),
                              mass_scale=factors)
        models, static["axes"] = randomize(model, None, massed, friction=False)
        return models

    return jax.jit(run)(model, factors), static["axes"]


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_massed_models_scale_each_body_and_derive_its_constants_again():
    """Doubling every link doubles the subtree masses and lowers every inverse weight (less
    than by half: the motors' armature is not scaled) and raises the mean inertia; factors of
    one give the model's own constants back. (That they are MuJoCo's own for any factors is
    tests/test_physics.py's.)"""
    problem = coevolution.problem_for(SimConfig())
    model, nbody = problem.model, problem.model.nbody
    factors = jnp.stack([jnp.ones(nbody), jnp.full(nbody, 2.0).at[0].set(1.0)])
    models, axes = jitted_massed(model, factors)
    assert axes.body_mass == 0 and axes.body_invweight0 == 0 and axes.stat.meaninertia == 0
    same, double = (rollout._take(models, axes, i) for i in range(2))
    for name in ("body_mass", "body_inertia", "body_subtreemass", "body_invweight0",
                 "dof_invweight0"):
        np.testing.assert_allclose(getattr(same, name), getattr(model, name), rtol=1e-5,
                                   atol=1e-6, err_msg=name)
    np.testing.assert_allclose(double.body_subtreemass, 2 * model.body_subtreemass, rtol=1e-6)
    assert np.all(np.asarray(double.dof_invweight0) < np.asarray(model.dof_invweight0))
    assert np.all(np.asarray(double.dof_invweight0) > np.asarray(model.dof_invweight0) / 2)
    assert float(same.stat.meaninertia) == pytest.approx(float(model.stat.meaninertia), 1e-5)
    assert float(double.stat.meaninertia) > 1.5 * float(model.stat.meaninertia)


@pytest.mark.parametrize("value", [-0.1, 0.95, float("nan")])
def test_a_mass_range_out_of_range_is_a_one_line_error(value):
    with pytest.raises(ValueError, match="mass_scale_max"):
        SimConfig(mass_scale_max=value)
