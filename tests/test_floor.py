"""The rough floor (`pinojax.engine.floor`): its surface is MuJoCo's, its bumps are as drawn, and the
episode's rules measure heights from it."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from pinojax.engine import floor, rollout
from pinojax.problems import coevolution
from pinojax.engine.conditions import Perturbation, randomize
from pinojax.robots import BIPED10, Layout
from pinojax.engine.sim_config import SimConfig


@pytest.fixture(scope="module")
def rough_model():
    """The biped on a rough floor whose bumps reach 2 cm, with random bumps in place."""
    mj_model = BIPED10.compile(rough_floor_m=0.02)
    grid = floor.Grid.from_model(mj_model)
    uniform = np.random.default_rng(1).uniform(0, 1, grid.size)
    mj_model.hfield_data[:] = floor.bumps(np, uniform, 0.02, grid)
    return mj_model, grid


def test_the_floor_height_is_the_surface_mujoco_collides_with(rough_model):
    """A ray cast straight down (MuJoCo's `mj_ray`, which intersects the heightfield's
    triangles) meets the floor where `floor.height` says, anywhere on the grid."""
    mj_model, grid = rough_model
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    geom = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, floor.GEOM)
    rng = np.random.default_rng(2)
    points = np.c_[rng.uniform(-0.9, 4.9, 200), rng.uniform(-1.4, 1.4, 200)]
    hit = np.zeros(1, np.int32)
    surface = []
    for x, y in points:
        distance = mujoco.mj_ray(mj_model, data, np.array([x, y, 1.0]), np.array([0, 0, -1.0]),
                                 None, 1, -1, hit)
        assert hit[0] == geom
        surface.append(1.0 - distance)
    ours = floor.height(np, grid, mj_model.hfield_data, points[:, 0], points[:, 1])
    np.testing.assert_allclose(ours, surface, atol=1e-7)
    assert np.ptp(ours) > 0.015  # a rough floor: bumps of up to 2 cm
    assert floor.height(np, None, None, points[:, 0], points[:, 1]).tolist() == [0.0] * 200


def test_bumps_are_uniform_up_to_the_roughness_and_flat_where_the_robot_starts(rough_model):
    _, grid = rough_model
    uniform = np.random.default_rng(3).uniform(0, 1, (2, grid.size))
    elevation = floor.bumps(np, uniform, np.array([0.01, 0.05]), grid)
    flat = grid.flat_patch()
    assert flat.sum() > 50 and np.all(elevation[:, flat] == 0)
    assert elevation[0].max() == pytest.approx(0.5, abs=1e-3)  # 1 cm of a 2-cm grid
    assert elevation[1].max() == pytest.approx(1.0, abs=1e-3)  # clipped to the grid's top
    # The plane floor compiles without the grid, and the rough one without bumps is flat
    assert floor.Grid.from_model(BIPED10.compile()) is None
    assert np.all(BIPED10.compile(rough_floor_m=0.02).hfield_data == 0)


def test_feet_and_fall_capsules_are_measured_from_the_floor_under_them(rough_model):
    """The rules' heights in both engines: a robot standing on the flat patch has the same
    foot heights as on the plane; raised by the floor under it, they are lower by as much."""
    from pinojax.engine import replay

    mj_model, _ = rough_model
    layout = Layout.from_model(BIPED10, mj_model)
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    on_patch = replay.native_foot_heights(mj_model, data, layout)
    plane = BIPED10.compile()
    plane_data = mujoco.MjData(plane)
    mujoco.mj_forward(plane, plane_data)
    np.testing.assert_allclose(on_patch, replay.native_foot_heights(
        plane, plane_data, Layout.from_model(BIPED10, plane)), atol=1e-12)
    raised = mujoco.MjModel.from_xml_string(BIPED10.mjcf(None, BIPED10.spec,
                                                         rough_floor_m=0.02))
    raised.hfield_data[:] = 0.5  # the whole floor 1 cm up
    raised_data = mujoco.MjData(raised)
    mujoco.mj_forward(raised, raised_data)
    np.testing.assert_allclose(replay.native_foot_heights(raised, raised_data, layout),
                               on_patch - 0.01, atol=1e-9)
    reading = replay.native_step_reading(raised, raised_data, layout)
    plane_reading = replay.native_step_reading(mj_model, data, layout)
    np.testing.assert_allclose(reading.lowest_fall_point_m,
                               plane_reading.lowest_fall_point_m - 0.01, atol=1e-9)


ROUGH = SimConfig(rough_max_m=0.02, episodes_per_genome=3, push_max_m_s=0.0,
                  conditions_seed=5)


def test_rough_floors_are_drawn_within_the_range_and_shared_by_every_genome():
    problem = coevolution.problem_for(ROUGH)
    drawn = problem.sample_conditions(jax.random.key(0), 4)
    assert isinstance(drawn, Perturbation)
    elevation = np.asarray(drawn.floor_elevation)
    grid = problem.layout.floor
    assert elevation.shape == (4, 3, grid.size)
    assert elevation.min() >= 0 and elevation.max() <= 1
    assert np.all(elevation[..., grid.flat_patch()] == 0)
    np.testing.assert_array_equal(elevation, np.broadcast_to(elevation[:1], elevation.shape))
    assert len({float(e.max()) for e in elevation[0]}) == 3  # three roughnesses
    # The MJX model and the C engine's robot.xml both have the grid; a flat run neither
    assert problem.layout.floor is not None
    xml = problem.solution_xml(np.full(problem.genome.size, 0.5))
    assert floor.Grid.from_model(mujoco.MjModel.from_xml_string(xml)) is not None
    flat = coevolution.problem_for(dataclasses.replace(ROUGH, rough_max_m=0.0))
    assert flat.layout.floor is None


def test_roughened_models_carry_one_floor_a_robot():
    problem = coevolution.problem_for(ROUGH)
    grid = problem.layout.floor
    elevation = jnp.stack([jnp.zeros(grid.size), jnp.full(grid.size, 0.25)])
    rough = Perturbation(push=None, friction_scale=jnp.ones(2), floor_elevation=elevation)
    models, axes = randomize(problem.model, None, rough, friction=False, grid=grid)
    second = rollout._take(models, axes, 1)
    assert np.asarray(second.hfield_data).tolist() == [0.25] * grid.size
    assert np.all(np.asarray(rollout._take(models, axes, 0).hfield_data) == 0)


@pytest.mark.parametrize("value", [-0.01, 0.5])
def test_a_roughness_out_of_range_is_a_one_line_error(value):
    with pytest.raises(ValueError, match="rough_max_m"):
        SimConfig(rough_max_m=value)
