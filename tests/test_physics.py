"""The MJX rollout against the C engine, and the episode bookkeeping (falls, NaN, limits)."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from conftest import PHYSICS_SIM, build_models, controller_params, edit_model
from pinojax.engine import floor, replay, rollout
from pinojax.problems import objectives
from pinojax.control import matsuoka
from pinojax.control.pd import pd_torque
from pinojax.robots import BIPED10, Layout, biped10


LENGTHS = biped10.lengths_from_leg(0.12, 0.09)  # not the nominal robot: the edit is exercised


# MJX rollouts compiled against the C engine: deselect with -m "not slow".
pytestmark = pytest.mark.slow


def records_mjx_and_native(biped, nominal_mjx, trajectory_fn, params, joints, velocity, steps):
    """The recorded episodes (first `steps` control steps) of the edited biped in MJX and in
    the C engine, from the same start under the same controller."""
    edited = edit_model(nominal_mjx, biped["index"], jnp.array(LENGTHS))
    initial = rollout.InitialState(jnp.asarray(joints, float), jnp.asarray(velocity, float))
    record, _ = trajectory_fn(edited, params, initial)
    native = replay.native_trajectory(
        BIPED10.compile(LENGTHS), biped["layout"], PHYSICS_SIM, biped["controller"], params,
        joints, velocity, steps=steps, **biped["pd"])
    return {k: np.asarray(v)[:steps] for k, v in record.items()}, native


def compare_with_native(biped, nominal_mjx, trajectory_fn, params, joints, velocity, steps):
    ours, native = records_mjx_and_native(biped, nominal_mjx, trajectory_fn, params, joints,
                                          velocity, steps)
    return ours["qpos"], native["qpos"], ours["alive"]


def test_standing_matches_native_for_one_second(biped, nominal_mjx, trajectory_fn):
    ours, native, alive = compare_with_native(
        biped, nominal_mjx, trajectory_fn, controller_params(0, 0, 0, 0), np.zeros(10),
        [0.0, 0.0], steps=1000)
    assert np.max(np.abs(ours - native)) <= 1e-6
    assert alive.all()
    assert abs(ours[-1, 2] - ours[0, 2]) < 0.01  # still upright: the pelvis did not drop


def test_foot_forces_are_what_the_touch_sensors_read(biped, nominal_mjx, trajectory_fn):
    """The rollout computes the soles' forces from the contact forces (MJX's sensor stage off);
    the C engine's touch sensors read the same along a fall."""
    assert nominal_mjx.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    joints = np.r_[0, -0.3, 0.2, 0.1, 0, 0, 0.3, 0.05, -0.35, 0]
    record, native = records_mjx_and_native(
        biped, nominal_mjx, trajectory_fn, controller_params(1.2, 1.0, 0.2, 0.5), joints,
        [1.0, 0.2], steps=500)
    ours = record["foot_force_per_weight"]
    theirs = np.asarray(native["foot_force_per_weight"])
    assert np.max(np.abs(ours - theirs)) <= 1e-5  # of forces up to 3 weights: as qpos's 1e-6
    assert (ours > 0.1).any(axis=0).all() and (ours == 0).any()  # both feet load, some lift


def test_falling_with_controller_matches_native(biped, nominal_mjx, trajectory_fn):
    joints = np.r_[0, -0.3, 0.2, 0.1, 0, 0, 0.3, 0.05, -0.35, 0]
    ours, native, _ = compare_with_native(
        biped, nominal_mjx, trajectory_fn, controller_params(1.2, 1.0, 0.2, 0.5), joints,
        [1.0, 0.2], steps=500)
    assert np.max(np.abs(ours - native)) <= 1e-6
    # It really is falling: the pelvis dropped by several centimetres in 0.5 s.
    assert ours[0, 2] - ours[-1, 2] > 0.03


def test_a_slope_is_replayed_as_simulated_and_tips_a_standing_robot_downhill(
        biped, nominal_mjx, trajectory_fn):
    """On a floor descending 8 deg along +x (gravity tilted, `floor.slope_gravity`) the MJX
    episode and the C engine's replay under the same slope agree as on the flat floor, and the
    held posture, which stands on the flat floor, tips forward: its centre of mass moves
    downhill by centimetres in 0.5 s."""
    slope = np.deg2rad(8.0)
    edited = edit_model(nominal_mjx, biped["index"], jnp.array(LENGTHS))
    tilted = edited.tree_replace(
        {"opt.gravity": floor.slope_gravity(jnp, edited.opt.gravity, slope)})
    np.testing.assert_allclose(np.asarray(tilted.opt.gravity),
                               9.81 * np.array([np.sin(slope), 0.0, -np.cos(slope)]), rtol=1e-12)
    params = controller_params(0, 0, 0, 0)
    initial = rollout.InitialState(jnp.zeros(10), jnp.zeros(2))
    record, _ = trajectory_fn(tilted, params, initial)
    native, _ = replay.native_episode(
        BIPED10.compile(LENGTHS), biped["layout"], PHYSICS_SIM, biped["controller"], params,
        np.zeros(10), np.zeros(2), steps=500, slope_rad=slope, **biped["pd"])
    ours = np.asarray(record["qpos"])[:500]
    assert np.max(np.abs(ours - native["qpos"])) <= 1e-6
    flat, _ = records_mjx_and_native(biped, nominal_mjx, trajectory_fn, params, np.zeros(10),
                                     [0.0, 0.0], steps=500)
    downhill = record["com_m"][499, 0] - record["com_m"][0, 0]
    assert downhill - (flat["com_m"][499, 0] - flat["com_m"][0, 0]) > 0.01, downhill


def test_link_masses_are_replayed_as_simulated(biped, nominal_mjx, trajectory_fn):
    """Each link's mass and inertia scaled (`engine.conditions.randomize`, the conditions of
    `SimConfig.mass_scale_max`): the constants MJX derives again are the C engine's after
    `mj_setConst`, and the falling robot's MJX episode and its replay under the same masses
    agree as with the robot's own masses, which give another episode."""
    from test_conditions import jitted_massed

    edited = edit_model(nominal_mjx, biped["index"], jnp.array(LENGTHS))
    scale = np.random.default_rng(0).uniform(0.9, 1.1, edited.nbody)
    scale[0] = 1.0
    # Two rows (the second unscaled), as test_conditions' batch: its compiled randomize is shared
    models, axes = jitted_massed(edited, jnp.stack([jnp.asarray(scale), jnp.ones(edited.nbody)]))
    heavy = rollout._take(models, axes, 0)
    native_model = BIPED10.compile(LENGTHS)
    replay.scale_masses(native_model, scale)
    unscaled = BIPED10.compile(LENGTHS)
    replay.scale_masses(unscaled, np.ones(edited.nbody))  # the compiler's own constants back
    assert unscaled.stat.meaninertia == pytest.approx(BIPED10.compile(LENGTHS).stat.meaninertia,
                                                      1e-12)
    for name in ("body_subtreemass", "body_invweight0", "dof_invweight0"):
        np.testing.assert_allclose(np.asarray(getattr(heavy, name)), getattr(native_model, name),
                                   rtol=1e-9, err_msg=name)
    assert float(heavy.stat.meaninertia) == pytest.approx(native_model.stat.meaninertia, 1e-9)

    params = controller_params(1.2, 1.0, 0.2, 0.5)
    joints = np.r_[0, -0.3, 0.2, 0.1, 0, 0, 0.3, 0.05, -0.35, 0]
    initial = rollout.InitialState(jnp.asarray(joints), jnp.asarray([1.0, 0.2]))
    record, _ = trajectory_fn(heavy, params, initial)
    native, _ = replay.native_episode(
        BIPED10.compile(LENGTHS), biped["layout"], PHYSICS_SIM, biped["controller"], params,
        joints, np.array([1.0, 0.2]), steps=500, mass_scale=scale, **biped["pd"])
    ours = np.asarray(record["qpos"])[:500]
    assert np.max(np.abs(ours - native["qpos"])) <= 1e-6
    own, _ = records_mjx_and_native(biped, nominal_mjx, trajectory_fn, params, joints,
                                    [1.0, 0.2], steps=500)
    assert np.max(np.abs(own["qpos"] - ours)) > 1e-4


def test_a_rough_floor_is_replayed_as_simulated_and_trips_a_falling_robot_earlier(
        biped, nominal_mjx, trajectory_fn):
    """A ridge 1.5 cm high across the robot's path, on the rough floor's heightfield
    (`pinojax.engine.floor`, its elevation set by `engine.conditions.randomize` as the conditions of
    `SimConfig.rough_max_m` are): the MJX episode and the C engine's replay on the same floor
    agree while the robot is up (the two engines' heightfield contacts are not the same
    points: qpos agrees to 1.1e-4 over the 0.46 s, against 1e-6 on the plane), both end with
    its fall at the same step, and the fall comes earlier than on the flat floor."""
    from pinojax.engine.conditions import Perturbation, randomize

    mj_model = BIPED10.compile(LENGTHS, rough_floor_m=0.02)
    layout = Layout.from_model(BIPED10, mj_model)
    grid = layout.floor
    x = grid.vertices_m()[..., 0].ravel()
    ridge = np.where((x > 0.12) & (x < 0.3), 0.75, 0.0)
    model = rollout.configure(mj_model, PHYSICS_SIM)  # compiled with LENGTHS: no edit
    rough = Perturbation(push=None, friction_scale=jnp.ones(1),
                         floor_elevation=jnp.asarray(ridge)[None])
    models, axes = randomize(model, None, rough, friction=False, grid=grid)
    spec = rollout.Episode(layout, PHYSICS_SIM, biped["controller"], **biped["pd"])
    params = controller_params(1.2, 1.0, 0.2, 0.5)
    joints = np.r_[0, -0.3, 0.2, 0.1, 0, 0, 0.3, 0.05, -0.35, 0]
    initial = rollout.InitialState(jnp.asarray(joints), jnp.asarray([1.0, 0.2]))
    record, metrics = jax.jit(lambda m: rollout.trajectory(spec, m, params, initial))(
        rollout._take(models, axes, 0))
    native, tally = replay.native_episode(
        mj_model, layout, PHYSICS_SIM, biped["controller"], params, joints,
        np.array([1.0, 0.2]), steps=1000, floor_elevation=ridge, **biped["pd"])
    alive = np.asarray(record["alive"])
    assert bool(metrics.fell) and bool(tally.metrics.fell)
    np.testing.assert_array_equal(alive, native["alive"])
    up = np.asarray(record["qpos"])[alive]
    assert np.max(np.abs(up - native["qpos"][alive])) <= 3e-4
    flat, _ = records_mjx_and_native(biped, nominal_mjx, trajectory_fn, params, joints,
                                     [1.0, 0.2], steps=1000)
    assert alive.sum() < flat["alive"].sum(), (alive.sum(), flat["alive"].sum())
    assert floor.height(np, grid, ridge, 0.2, 0.0) == pytest.approx(0.015)


@pytest.fixture(scope="module")
def batches(biped, nominal_mjx):
    """Five robots: standing, pushed over at the start, NaN start, walking gait, standing and
    pushed sideways at 0.3 s; rolled out by `simulate_population` (as evolution does) and by
    `jax.vmap(simulate)`."""
    lengths = jnp.array([LENGTHS] * 5)
    models, in_axes = build_models(nominal_mjx, biped["index"], lengths)
    stand, walk = controller_params(0, 0, 0, 0), controller_params()
    params = jax.tree_util.tree_map(lambda *x: jnp.stack(x), stand, stand, stand, walk, stand)
    joints = jnp.zeros((5, 10))
    velocity = jnp.array([[0.0, 0.0], [2.5, 0.0], [jnp.nan, 0.0], [0.3, 0.0], [0.0, 0.0]])
    push = rollout.Push(time_s=jnp.array([jnp.inf] * 4 + [PUSH_TIME_S]),
                        velocity_m_s=jnp.array([[0.0, 0.0]] * 4 + [[0.0, 1.5]]))
    initial, sim = rollout.InitialState(joints, velocity), PHYSICS_SIM
    spec = rollout.Episode(biped["layout"], sim, biped["controller"], **biped["pd"])
    population = jax.jit(lambda m, p, i, k: rollout.simulate_population(
        spec, m, in_axes, p, i, k))
    one_by_one = jax.jit(jax.vmap(lambda m, p, i, k: rollout.simulate(spec, m, p, i, k),
                                  in_axes=(in_axes, 0, 0, 0)))
    return (population(models, params, initial, push), one_by_one(models, params, initial, push))


@pytest.fixture(scope="module")
def batch_metrics(batches):
    """The population rollout's metrics, the one evolution runs."""
    return batches[0]


def test_population_rollout_equals_vmapped_episodes_bit_for_bit(batches):
    population, one_by_one = batches
    assert bool(population.diverged[2]) and bool(population.fell[1])  # the batch has both
    for name, value in vars(population).items():
        np.testing.assert_array_equal(np.asarray(value), np.asarray(getattr(one_by_one, name)),
                                      err_msg=name)


PUSH_TIME_S = 0.3


def test_a_push_comes_when_it_is_due(batch_metrics):
    # The same standing robot as robot 0, pushed sideways at 0.3 s: it falls, after the push.
    assert not bool(batch_metrics.fell[0]) and bool(batch_metrics.fell[4])
    assert PUSH_TIME_S < float(batch_metrics.time_alive_s[4]) < 1.0
    assert abs(float(batch_metrics.com_end_m[4, 1])) > abs(float(batch_metrics.com_end_m[4, 0]))


def test_standing_robot_is_not_fallen(batch_metrics):
    assert not bool(batch_metrics.fell[0]) and not bool(batch_metrics.diverged[0])
    assert float(batch_metrics.time_alive_s[0]) == pytest.approx(1.0, abs=1e-9)


def test_pushed_robot_is_flagged_fallen(batch_metrics):
    assert bool(batch_metrics.fell[1])
    assert float(batch_metrics.time_alive_s[1]) < 1.0
    assert float(batch_metrics.tilt_max_deg[1]) > 30


def test_nan_genome_is_quarantined(batch_metrics):
    assert bool(batch_metrics.diverged[2])
    fitness = objectives.evaluate(["distance", "efficiency", "walk"], batch_metrics, PHYSICS_SIM)
    assert np.all(np.isneginf(np.asarray(fitness[2])))
    assert np.all(np.isfinite(np.asarray(fitness)[[0, 1, 3]]))
    # Its neighbours in the batch are untouched by the NaN.
    assert np.isfinite(np.asarray(batch_metrics.energy_j)).all()


def test_metrics_are_physical(batch_metrics):
    m = batch_metrics
    assert np.all(np.asarray(m.torque_integral_nms)[[0, 1, 3]] >= 0)
    # Sum |tau| can never exceed 10 joints x the torque limit, so neither can its integral.
    assert np.all(np.asarray(m.torque_integral_nms) <= 10 * 2.942 * np.asarray(m.time_alive_s)
                  + 1e-9)
    assert float(m.distance_m[1]) > float(m.distance_m[0])


def test_pd_never_exceeds_the_torque_limit():
    key_t, key_q, key_v = jax.random.split(jax.random.key(0), 3)
    target = 10 * jax.random.normal(key_t, (1000, 10))
    angle = 10 * jax.random.normal(key_q, (1000, 10))
    velocity = 100 * jax.random.normal(key_v, (1000, 10))
    torque = pd_torque(target, angle, velocity, 30.0, 0.3, 2.942)
    assert float(jnp.max(jnp.abs(torque))) <= 2.942
    assert float(jnp.max(jnp.abs(torque))) == pytest.approx(2.942)  # it does saturate
    small = pd_torque(jnp.array([0.01]), jnp.array([0.0]), jnp.array([0.0]), 30.0, 0.3, 2.942)
    assert float(small[0]) == pytest.approx(0.3)


def oscillation_period(T, T_adapt, seconds=8.0, dt=1e-3):
    weights = jnp.array([[0.0, 2.5], [2.5, 0.0]])
    params = matsuoka.MatsuokaParams(weights, T, T_adapt, 2.5, 1.0, 10.0)

    def body(state, _):
        state = matsuoka.step(params, state, jnp.zeros(2), dt)
        y = matsuoka.output(params, state)
        return state, y[0] - y[1]

    _, out = jax.lax.scan(body, matsuoka.init(jnp.array([0.1, 0.0])), None,
                          length=int(seconds / dt))
    out = np.asarray(out)[int(3.0 / dt):]  # skip the transient
    rising = np.where((out[:-1] < 0) & (out[1:] >= 0))[0]
    assert len(rising) >= 3, "the network does not oscillate"
    assert out.std() > 0.3
    return np.diff(rising).mean() * dt


def test_oscillator_period_grows_with_both_time_constants():
    base = oscillation_period(0.05, 0.1)
    assert oscillation_period(0.1, 0.1) > 1.2 * base
    assert oscillation_period(0.05, 0.3) > 1.2 * base
